"""A Problem: a robot, the motions it is asked to make (a task), the plant and the settings, built
once — the arm compiled once, the drives file read once, the motions planned once on the host —
and the one objective every tuner, sweep, report, gate and command scores gains with.

    problem = load_problem(robot="arm.toml", task="points.toml", sim=S.SimSettings(plant="ideal"))
    problem.rollout(gains)              # [B, J, 3] -> RolloutResult (reward, crashed, figures)
    data, fn = problem.objective()      # a pure (data, gains, idx, key) -> (reward, crashed) for jit

Host side only until `simulator` is first read (that imports JAX and builds the MJX model), so
every check of `load_problem` — the robot file, the MJCF, the task file, the joints, the drives
file — is answered before JAX is imported. Every bad input is one `InputError` naming the file,
the field, the value and what is allowed.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from pidtune import gains as G, settings as S
from pidtune.files import InputError

#: The thesis arm's default tuned joints (thesis 5.1: the shoulder and the elbow).
THESIS_JOINTS = ("J1", "J2")


class Problem:
  """Robot + task + plant + settings -> the planned motions and one objective.

  Attributes:
    robot: the `Robot` description; `arm`: its compiled model (`Arm`, MuJoCo only).
    task: the motions (`Task`; the thesis' apples are one, `kind == "apples"`).
    joints: the tuned joints (robot names); `sim`, `traj_settings`: the settings.
    traj: the task's motions planned once (`Trajectories`, `[N, T, J_all]`).
  """

  def __init__(self, robot, arm, task, joints, sim: S.SimSettings, traj_settings: S.TrajectorySettings,
               robot_file: str | None = None, task_file: str | None = None):
    from pidtune.sim.trajectory import plan_task

    self.robot, self.arm, self.task = robot, arm, task
    self.joints = G.check_joints(joints, robot)
    self.sim, self.traj_settings = sim, traj_settings
    self.robot_file, self.task_file = robot_file, task_file
    self.traj = plan_task(arm, task, traj_settings, sim.ctrl_dt)

  @property
  def is_thesis_arm(self) -> bool:
    return self.robot_file is None

  def __len__(self) -> int:
    return len(self.task)

  @functools.cached_property
  def simulator(self):
    """The MJX simulator of this arm and plant (imports JAX; built on first use, once)."""
    from pidtune.sim.rollout import Simulator

    return Simulator(self.sim, arm=self.arm)

  def with_task(self, task, joints=None) -> "Problem":
    """The same robot, plant and compiled simulator on other motions (held-out targets, the gate's)."""
    p = Problem.__new__(Problem)
    p.__dict__.update(self.__dict__)
    p.task = task
    p.joints = self.joints if joints is None else G.check_joints(joints, self.robot)
    from pidtune.sim.trajectory import plan_task

    p.traj = plan_task(self.arm, task, self.traj_settings, self.sim.ctrl_dt)
    return p

  # ---- gains ----------------------------------------------------------------------------------

  def baseline(self, joints=None) -> np.ndarray:
    """`[J, 3]` the robot's default gains of the tuned joints (with `sim.pid`'s overrides)."""
    return G.baseline(self.joints if joints is None else joints, self.sim.pid, self.robot)

  def bounds(self) -> tuple[np.ndarray, np.ndarray]:
    return G.bounds(self.joints, self.robot)

  def check_gains(self, gains) -> np.ndarray:
    return G.check_gains(gains, self.joints, self.robot)

  def gains_with(self, given: dict) -> np.ndarray:
    """`[J, 3]`: the baseline of the tuned joints with the `given` joints' gains, checked."""
    gains = self.baseline()
    for k, j in enumerate(self.joints):
      if j in given:
        gains[k] = given[j]
    return self.check_gains(gains[None])[0]

  # ---- scoring --------------------------------------------------------------------------------

  def rollout(self, gains, motions=None, **kw):
    """Host call: gain sets `[B, J, 3]` on the motions `motions` (indices `[B]` or one index;
    default all motions, or motion 0 for every set when B differs). Keyword arguments go to
    `Simulator.rollout` (params, key, metrics, traces, relay)."""
    g = self.check_gains(gains)
    if motions is None:
      motions = np.arange(len(self.traj)) if len(g) == len(self.traj) else np.zeros(1, int)
    return self.simulator.rollout(g, self.traj.take(np.atleast_1d(motions)), self.joints, **kw)

  def objective(self, perturb: S.Perturbations | None = None, samples: int = 1, objective: str = "mean",
                remat: bool = False, traj=None):
    """`(data, fn)`: the device arrays of the motions and the pure `fn(data, gains [B, J, 3],
    idx [B], key) -> (reward [B], crashed [B])` of `Simulator.reward_fn` (jit-able)."""
    sim = self.simulator
    fn = sim.reward_fn(self.joints, perturb=perturb, samples=samples, objective=objective, remat=remat)
    return sim.traj_data(self.traj if traj is None else traj), fn


def _robot(robot_file):
  from pidtune.robots import apple_arm
  from pidtune.robots.robot import load_robot

  if robot_file is None:
    return apple_arm.robot()
  try:
    return load_robot(robot_file)
  except FileNotFoundError as err:
    raise InputError(str(err)) from None


def build_arm(robot, sim_dt: float, robot_file=None):
  """The robot's compiled model; an MJCF problem (a missing joint, no torque limit, ...) as one
  `InputError` naming the robot file."""
  try:
    return robot.load(sim_dt)
  except InputError:
    raise
  except ValueError as err:
    where = f"robot file {str(robot_file)!r}: " if robot_file is not None else ""
    raise InputError(f"{where}{err}") from None


def load_task(task_file, arm, apples=None):
  """The motions: a task file, or (the thesis arm) apples; one `InputError` for a bad one."""
  from pidtune.robots import tasks

  if task_file is not None and apples is not None:
    raise InputError("give either --task FILE or --apple X,Y,Z, not both")
  if task_file is not None:
    try:
      return tasks.load_task(task_file, arm)
    except FileNotFoundError as err:
      raise InputError(str(err)) from None
    except ValueError as err:
      raise InputError(str(err)) from None
  from pidtune.robots.apple_arm.apples import apple_task

  try:
    return apple_task(arm, apples)
  except ValueError as err:
    raise InputError(str(err)) from None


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
  if robot is not None and task is None and apples is None:
    raise InputError(f"robot {rob.name!r} ({robot}) needs a task: --task FILE (targets by joint name or "
                     f"site points; README, 'Bring your own robot')")
  if robot is not None and apples is not None:
    raise InputError("--apple is for the thesis arm (its closed-form IK); give another robot a --task FILE")
  if sim.plant == "realistic" or traj.motion == "fast":
    try:
      rob.load_drives()
    except FileNotFoundError as err:
      raise InputError(str(err)) from None
    except InputError:
      raise
    except ValueError as err:
      raise InputError(str(err)) from None
  arm = build_arm(rob, sim.sim_dt, robot)
  if task is None and apples is None:
    apples = [list(AA.THESIS_APPLE)]
  motions = load_task(task, arm, apples)
  if joints is None:
    joints = THESIS_JOINTS if robot is None else rob.tuned
  try:
    joints = G.check_joints(tuple(joints), rob)
    return Problem(rob, arm, motions, joints, sim, traj, robot_file=None if robot is None else str(robot),
                   task_file=None if task is None else str(task))
  except InputError:
    raise
  except ValueError as err:
    raise InputError(str(err)) from None


def problem_from(problem: Problem, **changes) -> Problem:
  """`problem` rebuilt with other settings (`sim=`, `traj=`, `joints=`, `task=`/`apples=`)."""
  kw = dict(robot=problem.robot_file, task=problem.task_file, joints=problem.joints, sim=problem.sim,
            traj=problem.traj_settings)
  if problem.task.kind == "apples" and "task" not in changes:
    kw["apples"] = problem.task.points
  kw.update(changes)
  return load_problem(**kw)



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
  p = Problem(arm.robot, arm, task, joints, sim.sim, traj,
              robot_file=None if arm.robot.source == _robot(None).source else str(arm.robot.source))
  p.__dict__["simulator"] = sim  # the cached property, filled
  return p
