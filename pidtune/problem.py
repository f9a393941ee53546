"""A Problem: a robot, the motions it is asked to make (a task), the plant and the settings, built
once — the arm compiled once, the drives file read once, the motions planned once on the host —
and the one objective every tuner, sweep, report, gate and command scores gains with.

    problem = load_problem(robot="arm.toml", task="points.toml", sim=S.SimSettings(plant="ideal"))
    problem.rollout(gains)              # [B, J, G] -> RolloutResult (reward, crashed, figures)
    data, fn = problem.objective()      # a pure (data, gains, idx, key) -> (reward, crashed) for jit

Host side only until `simulator` is first read (that imports JAX and builds the MJX model), so
every check of `load_problem` — the robot file, the MJCF, the task file, the joints, the drives
file — is answered before JAX is imported. Every bad input is one `InputError` naming the file,
the field, the value and what is allowed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
from pathlib import Path

import numpy as np

from pidtune import gains as G, settings as S
from pidtune.files import InputError

#: The thesis arm's default tuned joints (thesis 5.1: the shoulder and the elbow).
THESIS_JOINTS = ("J1", "J2")
#: The thesis arm's robot name: a robot file of that name is a copy of it (its IK, its apple).
THESIS_NAME = "apple_arm"


class Problem:
  """Robot + task + plant + settings -> the planned motions and one objective.

  Attributes:
    robot: the `Robot` description; `arm`: its compiled model (`Arm`, MuJoCo only).
    task: the motions (`Task`; the thesis' apples are one, `kind == "apples"`).
    joints: the tuned joints (robot names); `sim`, `traj_settings`: the settings.
    traj: the task's motions planned once (`Trajectories`, `[N, T, J_all]`).
  """

  def __init__(self, arm, task, joints, sim: S.SimSettings, traj_settings: S.TrajectorySettings,
               robot_file: str | None = None, task_file: str | None = None, probe_contacts: bool = False):
    import mujoco

    from pidtune.sim.trajectory import plan_task

    robot = arm.robot
    self.robot, self.arm, self.task = robot, arm, task
    self.joints = G.check_joints(joints, robot)
    G.check_controller(self.joints, sim.antiwindup, sim.terms, robot)
    if sim.plant != "realistic" and any(t in S.LOOP_COLUMNS for t in sim.terms):
      raise ValueError("--loops velocity / effort tunes a module's own loops, which run on the realistic plant only "
                       "(the ideal plant is the thesis' Gazebo: the host PID on every joint)")
    self.sim, self.traj_settings = sim, traj_settings
    self.robot_file, self.task_file = robot_file, task_file
    self.traj = plan_task(arm, task, traj_settings, sim.ctrl_dt)
    #: whether the model as read has contacts on (before the contact probe may turn them off)
    self.mjcf_contacts = not arm.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    #: what the user should know of how the model is simulated (entry points print them)
    self.notes = list(arm.notes) + (contacts(arm, self.traj, robot.contacts) if probe_contacts else [])
    from pidtune.robots.arm import damping_note

    kinds = robot.load_drives().kind if sim.plant == "realistic" and robot.drives is not None else None
    effort = [n for n in arm.names if kinds is None or kinds(robot.names.index(n)) == "effort"]
    self.notes += damping_note(arm, effort)

  def __len__(self) -> int:
    return len(self.task)

  @functools.cached_property
  def simulator(self):
    """The MJX simulator of this arm and plant (imports JAX; built on first use, once)."""
    from pidtune.sim.rollout import Simulator

    return Simulator(self.sim, arm=self.arm)

  def welds(self) -> tuple[tuple, dict]:
    """`(weld, report)` of `pidtune.sim.freeze.choose_welds` for these motions and joints (probed
    in C MuJoCo once per Problem)."""
    if "_welds" not in self.__dict__:
      from pidtune.sim.freeze import choose_welds

      self.__dict__["_welds"] = choose_welds(self.simulator.arm, self.sim, self.traj, self.joints)
    return self.__dict__["_welds"]

  def welded_simulator(self, weld):
    """The simulator of this plant on the model with `weld` fixed in place (built once per weld)."""
    if not weld:
      return self.simulator
    sims = self.__dict__.setdefault("_welded", {})
    if weld not in sims:
      from pidtune.sim.rollout import Simulator

      sims[weld] = Simulator(self.sim, arm=self.simulator.arm, weld=weld)
    return sims[weld]

  def with_task(self, task, joints=None) -> "Problem":
    """The same robot, plant and compiled simulator on other motions (held-out targets, the gate's)."""
    from pidtune.sim.trajectory import plan_task

    p = self.with_joints(self.joints if joints is None else joints)
    p.task, p.traj = task, plan_task(self.arm, task, self.traj_settings, self.sim.ctrl_dt)
    return p

  def with_joints(self, joints) -> "Problem":
    """The same robot, plant, motions and compiled simulator with other tuned joints."""
    p = Problem.__new__(Problem)
    p.__dict__.update({k: v for k, v in self.__dict__.items() if k not in ("_welds", "_welded")})
    p.joints = G.check_joints(joints, self.robot)
    G.check_controller(p.joints, self.sim.antiwindup, self.sim.terms, self.robot)
    return p

  # ---- gains ----------------------------------------------------------------------------------

  @property
  def gain_names(self) -> tuple[str, ...]:
    """The columns of a tuned joint's gain row: Kp, Ki, Kd and the controller's terms
    (`SimSettings.antiwindup`, `SimSettings.terms`)."""
    return self.sim.gain_names

  @property
  def columns(self) -> tuple[str, ...]:
    """The term columns after Kd (`pidtune.settings.term_columns`)."""
    return self.sim.term_columns

  def baseline(self, joints=None) -> np.ndarray:
    """`[J, G]` the robot's default gains of the tuned joints (with `sim.pid`'s overrides)."""
    return G.baseline(self.joints if joints is None else joints, self.sim.pid, self.robot, self.columns)

  def bounds(self) -> tuple[np.ndarray, np.ndarray]:
    return G.bounds(self.joints, self.robot, self.columns)

  def check_gains(self, gains) -> np.ndarray:
    return G.check_gains(gains, self.joints, self.robot, self.columns)

  def gains_with(self, given: dict) -> np.ndarray:
    """`[J, 3]`: the baseline of the tuned joints with the `given` joints' gains, checked."""
    gains = self.baseline()
    for k, j in enumerate(self.joints):
      if j in given:
        if len(given[j]) != len(self.gain_names):
          raise ValueError(f"gains of {j}: {len(given[j])} numbers for the columns {', '.join(self.gain_names)} "
                           f"(--antiwindup / --terms name the columns after Kd)")
        gains[k] = given[j]
    return self.check_gains(gains[None])[0]

  def poses(self, per_motion: int = 5) -> np.ndarray:
    """`[P, J_all]`: the margins' linearisation points, `per_motion` poses of each motion
    (`pidtune.sim.margins.sample_poses`)."""
    from pidtune.sim import margins as MG

    return MG.sample_poses(self.traj, per_motion)

  def full_gains(self, gains) -> np.ndarray:
    """`[B, J_all, G]`: gain sets `[B, J, G]` of the tuned joints (checked) among every controlled
    joint's defaults."""
    from pidtune.sim import margins as MG

    return MG.full_gains(G.defaults_all(self.arm, self.sim), [self.arm.index(j) for j in self.joints],
                         self.check_gains(gains))

  def margins(self, gains, per_motion: int = 5, params=None, response: bool = False):
    """The stability margins (`pidtune.sim.margins.Margins`, `[B, J]`) of gain sets `[B, J, G]` for
    the tuned joints, the other joints at their defaults, worst over `per_motion` poses of every
    motion and over the plants `params` (one `PlantParams`, a list of them — `plants` draws them —
    or None: the nominal), each plant structure's linearisation compiled once per Problem;
    `response`: `(Margins, Response)`, the loop gains and step responses too
    (`pidtune.sim.margins.margins`)."""
    from pidtune.sim import margins as MG

    loops = MG.loops_for(self, self.arm, self.sim, [self.arm.index(j) for j in self.joints])
    return MG.margins(self.arm, self.sim, self.full_gains(gains), self.joints, self.poses(per_motion), params, loops,
                      response)

  def plants(self, n: int, seed: int = 0, perturb: S.Perturbations | None = None) -> list:
    """`n` perturbed plants (`PlantParams` each) around the nominal one, drawn as the gate and the
    robustness report draw theirs (`pidtune.sim.plant.draw_plants`; default `Perturbations()`)."""
    from pidtune.sim.plant import draw_plants, unstack

    return unstack(draw_plants(self.simulator, n, perturb or S.Perturbations(), seed)[0], n)

  # ---- scoring --------------------------------------------------------------------------------

  def rollout(self, gains, motions=None, **kw):
    """Host call: gain sets `[B, J, 3]` on the motions `motions` (indices `[B]` or one index;
    default all motions, or motion 0 for every set when B differs). Keyword arguments go to
    `Simulator.rollout` (params, key, metrics, traces, hook)."""
    g = self.check_gains(gains)
    if motions is None:
      motions = np.arange(len(self.traj)) if len(g) == len(self.traj) else np.zeros(1, int)
    return self.simulator.rollout(g, self.traj.take(np.atleast_1d(motions)), self.joints, **kw)

  def objective(self, perturb: S.Perturbations | None = None, samples: int = 1, objective: str = "mean",
                remat: bool = False, traj=None):
    """`(data, fn)`: the device arrays of the motions and the pure `fn(data, gains [B, J, 3],
    idx [B], key) -> (reward [B], crashed [B])` of `reward_fn` (jit-able)."""
    sim = self.simulator
    fn = reward_fn(sim, self.joints, perturb=perturb, samples=samples, objective=objective, remat=remat)
    return sim.traj_data(self.traj if traj is None else traj), fn


#: The contact probe's margin (m): the commanded poses must keep every geom pair this far apart, a
#: reserve for the tracking error (the gate's crash test allows 0.5 rad, far more; a motion that
#: strays that far is a crash, whatever the contacts would have done).
CONTACT_MARGIN = 0.01
#: The probe looks at every this-many-th control step of each motion (1 ms steps: every 10 ms).
CONTACT_STRIDE = 10


def contacts(arm, traj, setting="auto") -> list[str]:
  """Contacts and the constraint solver in pidtune's compiled copy of the model (`arm.model`,
  changed in place; the MJCF on disk never is). `setting` is the robot file's `contacts`:
  False: both off; True: as the MJCF has them; "auto": off when no geom pair comes within
  `CONTACT_MARGIN` at any commanded pose of the motions (C MuJoCo's own collision detection at
  every `CONTACT_STRIDE`-th step), else kept. The constraint solver goes off with the contacts
  only where it has nothing else to do (no equality constraints, no limited tendons): joint
  limits need none, as a motion past a joint's range is a crash. Returns the notes to print."""
  import mujoco

  m = arm.model
  off = mujoco.mjtDisableBit
  if m.opt.disableflags & off.mjDSBL_CONTACT or m.ngeom == 0:
    return []
  if setting is True:
    return ["contacts and the constraint solver stay on (robot file: contacts = true): each physics step "
            "detects and solves them, which MJX pays for on every rollout (pidtune bench measures it)"]
  hit = None
  if setting == "auto":
    d = mujoco.MjData(m)
    margin = m.geom_margin.copy()
    m.geom_margin[:] = margin + CONTACT_MARGIN
    try:
      for i in range(len(traj)):
        steps = np.flatnonzero(traj.mask[i])[::CONTACT_STRIDE]
        for k in steps:
          d.qpos[:] = arm.home_qpos
          d.qpos[arm.qpos_adr] = traj.q_cmd[i, k]
          mujoco.mj_kinematics(m, d)
          mujoco.mj_collision(m, d)
          if d.ncon:
            c = d.contact[0]
            hit = (i, float(traj.t[k]), m.geom(c.geom1).name or f"geom {c.geom1}",
                   m.geom(c.geom2).name or f"geom {c.geom2}")
            break
        if hit:
          break
    finally:
      m.geom_margin[:] = margin
  if hit is not None:
    i, t, g1, g2 = hit
    return [f"contacts stay on: at motion {i}, t = {t:.2f} s, the commanded pose brings {g1} and {g2} within "
            f"{CONTACT_MARGIN * 100:g} cm; MJX detects and solves contacts on every physics step, which is "
            f"much slower (pidtune bench measures it); contacts = false in the robot file turns them off"]
  m.opt.disableflags |= off.mjDSBL_CONTACT
  why = ("robot file: contacts = false" if setting is False else
         f"no geom pair comes within {CONTACT_MARGIN * 100:g} cm along the commanded motions")
  solver = m.neq == 0 and not np.any(m.tendon_limited if m.ntendon else [])
  if solver:
    m.opt.disableflags |= off.mjDSBL_CONSTRAINT
  return [f"contacts {'and the constraint solver ' if solver else ''}are off in pidtune's copy of the model "
          f"({why}; the MJCF is unchanged)" + ("" if solver else "; the constraint solver stays on for the "
                                               "model's equality constraints or tendon limits")]


@contextlib.contextmanager
def _input_errors(where: str = ""):
  """A bad input found inside (a ValueError or a missing file) as one `InputError`, prefixed by
  `where` (e.g. the robot file) unless it is an `InputError` already, which names its file."""
  try:
    yield
  except InputError:
    raise
  except (ValueError, FileNotFoundError) as err:
    raise InputError(f"{where}{err}") from None


def _robot(robot_file):
  from pidtune.robots import apple_arm
  from pidtune.robots.robot import load_robot

  if robot_file is None:
    return apple_arm.robot()
  with _input_errors():
    return load_robot(robot_file)


def build_arm(robot, sim_dt: float, robot_file=None):
  """The robot's compiled model; an MJCF problem (a missing joint, no torque limit, ...) as one
  `InputError` naming the robot file."""
  with _input_errors(f"robot file {str(robot_file)!r}: " if robot_file is not None else ""):
    return robot.load(sim_dt)


def load_task(task_file, arm, apples=None):
  """The motions: a task file, or (the thesis arm) apples; one `InputError` for a bad one."""
  from pidtune.robots import tasks
  from pidtune.robots.apple_arm.apples import apple_task

  if task_file is not None and apples is not None:
    raise InputError("give either --task FILE or --apple X,Y,Z, not both")
  with _input_errors():
    return tasks.load_task(task_file, arm) if task_file is not None else apple_task(arm, apples)


def load_problem(robot: str | Path | None = None, task: str | Path | None = None, apples=None,
                 joints=None, sim: S.SimSettings = S.SimSettings(),
                 traj: S.TrajectorySettings = S.TrajectorySettings()) -> Problem:
  """Builds a `Problem` from files (no JAX): `robot` (a robot file; None: the thesis arm),
  `task` (a task file) or `apples` (`[N, 3]`, the thesis arm only; default its thesis apple),
  `joints` (default: J1 J2 on the thesis arm, every tunable joint of another robot).

  Raises:
    InputError: one line naming the file / flag, the value and what is allowed.
  """
  from pidtune.robots.apple_arm import constants as AA

  sim.validate()
  rob = _robot(robot)
  # a robot file named as the thesis arm (a copy of it: `pidtune calibrate`'s, a drives variant)
  # keeps the thesis arm's kinematics, its closed-form IK and its default apple
  thesis = robot is None or rob.name == THESIS_NAME
  if not thesis and task is None and apples is None:
    raise InputError(f"robot {rob.name!r} ({robot}) needs a task: --task FILE (targets by joint name or "
                     f"site points; docs/robots.md)")
  if not thesis and apples is not None:
    raise InputError("--apple is for the thesis arm (its closed-form IK); give another robot a --task FILE")
  sim = at_robots_rate(sim, rob)
  if sim.plant == "realistic" or traj.motion == "fast":
    with _input_errors():
      rob.load_drives()
  arm = build_arm(rob, sim.sim_dt, robot)
  if sim.plant == "realistic":
    from pidtune.robots.drives import body_ids

    with _input_errors():
      body_ids(rob.load_drives(), arm.model)
  if task is None and apples is None:
    apples = [list(AA.THESIS_APPLE)]
  motions = load_task(task, arm, apples)
  if joints is None:
    joints = THESIS_JOINTS if thesis else rob.tuned
  with _input_errors():
    return Problem(arm, motions, tuple(joints), sim, traj, robot_file=None if robot is None else str(robot),
                   task_file=None if task is None else str(task), probe_contacts=True)


def at_robots_rate(sim: S.SimSettings, robot) -> S.SimSettings:
  """`sim` at the robot's own control rate (`Robot.control_rate`: its controller_manager's), control
  and physics period alike, where `sim` keeps the default periods; else `sim` as given (a
  `--ctrl-dt` / `--sim-dt` of the user's wins)."""
  rate = getattr(robot, "control_rate", None)
  default = S.SimSettings()
  if rate is None or (sim.ctrl_dt, sim.sim_dt) != (default.ctrl_dt, default.sim_dt):
    return sim
  dt = 1.0 / rate
  return dataclasses.replace(sim, ctrl_dt=dt, sim_dt=dt)


def from_config(cfg) -> Problem:
  """The `Problem` of a run's settings (`pidtune.run.config.RunConfig`): its robot, its task file
  or training apples, tuned joints, plant and motion settings. Within one process the same
  settings give the same Problem (the last `FROM_CONFIG_CACHE` kept): its compiled simulator is
  shared by every run of them — a resumed run, the leaderboard's seeds and relay rules — which
  then trace and compile its rollouts once, not once a run. The same programs, the same numbers."""
  apples = None if cfg.task is not None else tuple(tuple(float(x) for x in a) for a in cfg.train_apples)
  return _from_settings(cfg.robot, cfg.task, apples, tuple(cfg.agent.joints), cfg.sim, cfg.traj)


#: Problems `from_config` keeps per process (each holds its MJX model and compiled rollouts).
FROM_CONFIG_CACHE = 8


@functools.lru_cache(maxsize=FROM_CONFIG_CACHE)
def _from_settings(robot, task, apples, joints, sim, traj) -> Problem:
  return load_problem(robot=robot, task=task, apples=None if apples is None else np.array(apples),
                      joints=joints, sim=sim, traj=traj)


def on_simulator(sim, apples=None, task=None, joints=THESIS_JOINTS,
                 traj: S.TrajectorySettings = S.TrajectorySettings()) -> Problem:
  """A `Problem` on an existing `Simulator` (its arm, plant and compiled rollouts): the motions to
  `apples` (the thesis arm; default its thesis apple) or of `task` (a `Task`), for studies and
  tests that share one simulator."""
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.robots.apple_arm.apples import apple_task

  arm = sim.full_arm
  if task is None:
    task = apple_task(arm, [list(AA.THESIS_APPLE)] if apples is None else apples)
  p = Problem(arm, task, joints, sim.sim, traj,
              robot_file=None if arm.robot.source == _robot(None).source else str(arm.robot.source))
  p.__dict__["simulator"] = sim  # the cached property, filled
  return p


def reward_fn(sim, joints, perturb: S.Perturbations | None = None, samples: int = 1, objective: str = "mean",
              remat: bool = False, gate=None):
  """The objective: a pure `(data, gains [B, J, 3], idx [B], key) -> (reward [B], crashed [B])`
  of the `Simulator` `sim` for use under jit (`data`: `sim.traj_data(traj)`). `key` (a `jax.random.key`) seeds the realistic plant's sensor noise and, with `perturb`,
  the perturbed plant each rollout draws (domain randomisation, `plant.sample`); the ideal
  plant's nominal rollout ignores it.

  `samples` > 1 scores each gain set on that many plants (each drawn afresh) and reduces them
  by `objective`: "mean" (the expected reward) or "p5" (its 5th percentile, a robust
  objective); a gain set counts as crashed if any of its plants crashes. The cost is
  `samples` rollouts per gain set.

  `objective` "constrained" (with `perturb` and `gate` = `(Tolerances, GateLimits)`, data with
  `gate_data`'s masks): the mean reward over `samples` plants subject to the gate's figures as
  constraints, scored by `feasibility.score` (feasible: the mean reward; infeasible: -(10 +
  violation)), on common random numbers: every gain set of one call sees the same `samples`
  plants and noise keys (one candidate's edge over another is not a luckier plant). Costs
  `samples` rollouts per gain set, each with the torque metrics and the gate's running maxima.

  A batch larger than `sim.chunk_size` is simulated `chunk_size` rollouts at a time
  (`lax.map` over chunks, the last padded by repetition), so the update's memory is bounded by
  the chunk, not by B, as in `rollout`. B <= chunk_size runs as one vmapped batch.
  `remat`: a function to differentiate (`jax.grad` with respect to the gains, `--tuner grad`):
  the control loop runs under `jax.checkpoint` in segments (`device._scan`), so the backward pass's
  memory grows as sqrt(T), not T. A crashed rollout's reward (the constant crash reward) has a
  zero gradient.

  No host-side validation happens here: the caller produces gains inside their ranges.

  The function is jitted and kept on `sim` by its arguments: the same arguments give the same
  function, so a second tuner on that simulator (a resumed run, the leaderboard's next seed)
  reuses its trace of the rollout where its shapes are the same (measured: the same rewards,
  bit for bit, as the function unjitted inside the tuner's own jit).
  """
  import jax
  import jax.numpy as jnp

  memo = sim.__dict__.setdefault("_objectives", {})
  memo_key = _frozen((tuple(joints), perturb, samples, objective, remat, gate))
  if memo_key in memo:
    return memo[memo_key]

  from pidtune.sim import device, feasibility, plant
  from pidtune.sim.device import Inputs, Static

  S.check_scoring(perturb is not None, samples, objective)
  constrained = objective == "constrained"
  if constrained != (gate is not None):
    raise ValueError("the constrained objective needs the gate's (tolerances, limits), and only it takes them")
  tuned = tuple(sim.arm.index(j) for j in G.check_joints(joints, sim.arm))
  if constrained:
    from pidtune.sim.feasibility import torque_rating

    tol, limits = gate
    rating = jnp.asarray(torque_rating(sim, joints), jnp.float32)
  chunk = sim.chunk_size
  plant_path = sim.realistic or perturb is not None or bool(sim.sim.payload)
  if plant_path:
    nominal = sim.nominal_params()
    payload = float(nominal.payload) > 0 if perturb is None else sim.payload_range(perturb)[1] > 0
    noise = bool(np.any(nominal.q_noise_std > 0))
    lines = (int(nominal.sensor_delay) + 1 + (perturb.latency if perturb is not None and sim.realistic else 0),
             int(nominal.actuator_delay) + 1)
    sim.build_perturbed(payload)

  def params_of(key, n):
    if perturb is None:
      p = jax.tree.map(lambda a: jnp.broadcast_to(jnp.asarray(a), (n,) + np.shape(a)), nominal)
    else:
      p = sim.sample_plants(key, n, perturb)
    return plant.to_welded(p, sim.full_arm.model, sim.arm.model, sim.cols) if sim.weld else p

  def batch_of(data, gains, idx, key, given=None):
    """Rollouts of `gains` on motions `idx`: plants and noise keys drawn from `key`, or `given`
    (`(params, key data)`, one row per rollout: the constrained objective's common plants)."""
    batch = (gains, data["q_cmd"][idx], data["v_cmd"][idx], data["w"][idx], data["mask"][idx])
    extra = {}
    if plant_path:
      if given is None:
        k_plant, k_noise = jax.random.split(key)
        n = gains.shape[0]
        given = (params_of(k_plant, n), jax.random.key_data(jax.random.split(k_noise, n)))
      batch = batch + (data["grasp"][idx], *given)
      extra = dict(noise=noise, payload=payload, lines=lines)
    if constrained:
      batch = batch + (None, None, tuple(data[k][idx] for k in ("win_path", "win_grasp", "win_held", "win_sign")))
      extra["metrics"] = True
    res = device.rollout(sim, Inputs(*batch), Static(tuned, remat=remat, **extra))
    if not constrained:
      return res.reward, res.crashed
    r = feasibility.ratios(jnp, res.figures, data["win_none"][idx], res.peak_torque / rating, res.saturation,
                           tol, limits)
    return res.reward, res.crashed, r

  def chunked(data, gains, idx, key, given=None):
    B = gains.shape[0]
    if B <= chunk:
      return batch_of(data, gains, idx, key, given)
    n = -(-B // chunk)
    rows = jnp.minimum(jnp.arange(n * chunk), B - 1)  # pad by repeating the last row
    split = lambda a: a[rows].reshape((n, chunk) + a.shape[1:])
    g, i = split(gains), split(idx)
    keys = jax.random.split(key, n)
    out = jax.lax.map(lambda a: batch_of(data, *a), (g, i, keys, jax.tree.map(split, given)))
    return jax.tree.map(lambda x: x.reshape((-1,) + x.shape[2:])[:B], out)

  def common(data, gains, idx, key):
    """The constrained objective: every gain set on the same `samples` plants and keys."""
    B = gains.shape[0]
    k_plant, k_noise = jax.random.split(key)
    p = params_of(k_plant, samples)
    tile = lambda a: jnp.tile(a, (B,) + (1,) * (a.ndim - 1))
    given = (jax.tree.map(tile, p), tile(jax.random.key_data(jax.random.split(k_noise, samples))))
    reward, crashed, r = chunked(data, jnp.repeat(gains, samples, axis=0), jnp.repeat(idx, samples), key, given)
    crashed = crashed.reshape(B, samples).any(-1)
    worst = {k: v.reshape(B, samples).max(-1) for k, v in r.items()}
    return feasibility.score(jnp, reward.reshape(B, samples).mean(-1), feasibility.violation(jnp, worst, crashed)), crashed

  def fn(data, gains, idx, key=None):
    key = jax.random.key(0) if key is None else key
    if constrained:
      return common(data, gains, idx, key)
    if samples == 1:
      return chunked(data, gains, idx, key)
    B = gains.shape[0]
    reward, crashed = chunked(data, jnp.repeat(gains, samples, axis=0), jnp.repeat(idx, samples), key)
    reward, crashed = reward.reshape(B, samples), crashed.reshape(B, samples)
    score = reward.mean(-1) if objective == "mean" else jnp.quantile(reward, 0.05, axis=-1)
    return score, crashed.any(-1)

  memo[memo_key] = fn = jax.jit(fn)
  return fn


def _frozen(x):
  """`x` as a hashable key: dataclasses by their fields, arrays by their dtype, shape and bytes."""
  if dataclasses.is_dataclass(x) and not isinstance(x, type):
    return (type(x).__name__, *(_frozen(getattr(x, f.name)) for f in dataclasses.fields(x)))
  if isinstance(x, np.ndarray):
    return (x.dtype.str, x.shape, x.tobytes())
  if isinstance(x, (tuple, list)):
    return tuple(_frozen(v) for v in x)
  return x
