"""The batched closed-loop rollout: B copies of the arm, each with its own PID gains.

Host side (once): the MJX model, the home state, index arrays, the physics (`Physics`: pidtune's
chain step, `pidtune.sim.chain`, where the model is a contact-free tree of hinges and slides, else
`mjx.step`). Device side (jitted): `vmap` over the batch (in tiles of `TILE` per device with the
chain step), `lax.scan` over control steps, an inner `lax.scan` over physics substeps.

Time convention: at control step k (t_k = k * ctrl_dt) the PID reads q_k, v_k, computes the
torque u_k and the friction force f_k = -frictionloss * tanh(v_k / v_s), holds both over
`substeps` physics steps, and the state becomes q_{k+1}. The reward integrates |q*_k - q_k| over
the motion with the trapezoid rule (`pidtune.reward.trapezoid_weights`).
"""


from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from pidtune import gains as G, settings as S
from pidtune.robots.apple_arm import load_arm
from pidtune.robots.arm import Arm, build_arm
from pidtune.sim import chain as chain_step, device, feasibility, plant
from pidtune.sim.device import TILE, Hook, Inputs, Physics, RolloutResult, Static, Traces, mjx
from pidtune.sim.reward import trapezoid_weights
from pidtune.sim.trajectory import Trajectories

__all__ = ["MAX_PER_DEVICE", "TILE", "Hook", "Physics", "RolloutResult", "Simulator", "Traces"]


#: Largest per-device batch of one jitted call when the batch is sharded over several XLA *host*
#: devices. Measured here (jax 0.10.2, 2 host devices on 2 cores, with and without the tuned flags):
#: 1024 rollouts per device run; 2048 or more never return, every XLA thread asleep in a futex
#: wait (the CPU client's shared thread pool wedges). One device runs 4096 and more. Larger
#: batches are therefore split into calls of at most this many rollouts per device.
MAX_PER_DEVICE = 1024


class Simulator:
  """Rolls out batches of PID-controlled motions of one arm model under one `SimSettings`.

  `weld`: `(joint name, position)` pairs (`Trajectories.constant_joints`) to fix in place: the
  rollouts then run on a model without those joints (`build_arm(weld=...)`, masses kept), which
  is faster (fewer degrees of freedom); trajectories and traces stay in the full arm's joint
  order for the inputs, the welded joints' columns are ignored. `self.arm` is the welded arm,
  `self.full_arm` the one given. Plant parameters are always given over the full arm's model.

  `lines`: the delay lines' least static lengths `(sensor, actuator)` of every rollout on a plant
  (each at least its batch's largest delays + 1): a simulator whose batches' delays vary (a fit's
  delay scan) is given the longest it will meet, so every batch runs one compiled program. The
  numbers do not depend on it (a delay reads its line's entry `d` steps back, however long the line).
  """

  def __init__(self, sim: S.SimSettings = S.SimSettings(), arm: Arm | None = None,
               weld: tuple[tuple[str, float], ...] = (), lines: tuple[int, int] = (1, 1)):
    sim.validate()  # before any model is built
    self.sim = sim
    self.lines = tuple(int(n) for n in lines)
    self.substeps = sim.substeps
    self.full_arm = arm if arm is not None else load_arm(sim_dt=sim.sim_dt)
    weld = tuple((str(n), float(q)) for n, q in weld)
    self.arm = build_arm(self.full_arm.robot, sim.sim_dt, weld=weld) if weld else self.full_arm
    # columns of the full arm's [.., J_all] arrays that the (welded) arm controls
    self.cols = np.array([self.full_arm.index(n) for n in self.arm.names])
    if abs(self.arm.model.opt.timestep - sim.sim_dt) > 1e-12:
      raise ValueError(f"arm timestep {self.arm.model.opt.timestep} != sim_dt {sim.sim_dt}")
    self.devices = jax.local_devices()  # see the sharding note below
    # MJX steps the model without its visuals while contacts are off (`Arm.stepped`): the same dynamics
    stepped = self.arm.stepped()
    self.mjx_model, self.mjx_data0, d = self._on_device(stepped)
    self.qpos0, self.qvel0 = d.qpos.copy(), d.qvel.copy()
    #: what steps the nominal model (`Physics`); `why_not_chain`: why it is not pidtune's chain step
    #: (`SimSettings.engine` "mjx", or what `chain.why_not` found in the model), or None
    self.physics, self.why_not_chain = self._physics_of(stepped)
    #: `[J, G]` every controlled joint's default gains: Kp, Ki, Kd and the term columns' baselines
    #: (`pidtune.robots.robot.TERM_BASELINE`; of a held joint's terms the law runs only its feed-forward)
    self.default_gains = G.defaults_all(self.arm, sim)
    self.realistic = sim.plant == "realistic"
    #: the payload carried as the site's body's composite inertia from the grasp on, not as a body
    #: of its own (`plant.composite_fields`): an extra body, even massless, cost a third of the
    #: rollout's speed (measured, B = 1024). False: the payload body, as the C reference keeps it.
    self.composite_payload = True
    # The realistic plant's drives (`pidtune.robots.drives`), over the full arm's joints.
    self.drives = self.full_arm.robot.load_drives() if self.realistic else None
    #: `[J]` the (welded) arm's joints with a series-elastic drive (realistic plant), or None
    self.behind_spring = (np.asarray(self.drives.series_elastic[self.cols])
                          if self.realistic and self.drives.series_elastic.any() else None)
    # Perturbed rollouts: by whether the batch carries a payload, (MJX model, home state, Layout),
    # built on first use. Without a payload the nominal structure is kept: the payload body
    # alone costs a third of the throughput (measured, B = 1024), so only a payload pays it.
    self.perturbed: dict[bool, tuple] = {}
    # Rollouts per jitted call: SimSettings.chunk_size, but at most MAX_PER_DEVICE per device when
    # the batch is sharded over several host devices (see MAX_PER_DEVICE).
    n_dev = len(self.devices)
    host = self.devices[0].platform == "cpu"
    self.chunk_size = min(sim.chunk_size, MAX_PER_DEVICE * n_dev) if host and n_dev > 1 else sim.chunk_size
    self._jit = jax.jit(functools.partial(device.rollout, self), static_argnames=("st",))
    # The batch axis is sharded over this process's devices (a 1-D mesh); one device: no-op.
    # In a multi-process run each process simulates its own share on its local devices.
    mesh = Mesh(np.array(self.devices), ("batch",))
    self.batch_sharding = NamedSharding(mesh, P("batch"))
    #: an array (or a tuner's state) replicated over the same devices
    self.replicated = NamedSharding(mesh, P())

  @property
  def weld(self) -> tuple[tuple[str, float], ...]:
    """The `(joint name, position)` pairs this simulator's model welds (`Arm.welded`)."""
    return self.arm.welded

  def _on_device(self, model):
    """`(mjx model, mjx home state, MjData at home)` of a C model: the keyframe, then forward."""
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key(self.arm.robot.home).id)
    mujoco.mj_forward(model, d)
    dev = self.devices[0]
    return mjx.put_model(model, device=dev), mjx.put_data(model, d, device=dev), d

  def _physics_of(self, model: mujoco.MjModel) -> tuple[Physics, str | None]:
    """`(Physics, why not the chain step)` of a C model this simulator steps."""
    why = "engine mjx" if self.sim.engine == "mjx" else chain_step.why_not(model)
    return Physics(chain_step.Chain(model) if why is None else None, self.substeps), why

  def build_perturbed(self, payload: bool) -> None:
    """The model perturbed rollouts run on (`plant.perturbed_model`), on the device, once:
    `(mjx model, home state, Layout, Physics)`."""
    if payload in self.perturbed:
      return
    pm, lay = plant.perturbed_model(self.arm, payload, robot=self.full_arm.robot, behind_spring=self.behind_spring,
                                    composite=self.composite_payload)
    if pm is self.arm.model:
      self.perturbed[payload] = (self.mjx_model, self.mjx_data0, lay, self.physics)
    else:
      self.perturbed[payload] = (*self._on_device(pm)[:2], lay, self._physics_of(pm)[0])

  # ---- host side ------------------------------------------------------------------------------

  @staticmethod
  def _keys(key, B: int) -> np.ndarray:
    """Key data `[B, 2]` of one key per rollout: `key` split B ways, or B keys as given."""
    if isinstance(key, jax.Array) and jax.dtypes.issubdtype(key.dtype, jax.dtypes.prng_key) and key.ndim == 1:
      if key.shape[0] != B:
        raise ValueError(f"{key.shape[0]} keys for {B} rollouts")
      return np.asarray(jax.random.key_data(key))
    key = jax.random.key(0 if key is None else key) if not isinstance(key, jax.Array) else key
    return np.asarray(jax.random.key_data(jax.random.split(key, B)))

  def nominal_params(self) -> plant.PlantParams:
    """This simulator's nominal plant over the full arm's model (unbatched): the realistic
    plant's drives-file noise, payload and delays, or the ideal plant's MJCF as it is."""
    m, J = self.full_arm.model, len(self.full_arm.names)
    p = (plant.PlantParams.nominal_realistic(m, self.drives, self.full_arm) if self.realistic
         else plant.PlantParams.nominal(m, J))
    return p if self.sim.payload is None else dataclasses.replace(p, payload=np.array(float(self.sim.payload)))

  @functools.cached_property
  def _drives_payload_range(self) -> tuple[float, float] | None:
    """The robot's drives file's payload range (read once; also on the ideal plant), or None."""
    if self.drives is not None:
      return self.drives.payload_range
    robot = self.full_arm.robot
    return robot.load_drives().payload_range if robot.drives is not None else None

  def payload_range(self, perturb: S.Perturbations) -> tuple[float, float]:
    """The payload range perturbed plants draw from (kg): the perturbation's, else the robot's
    drives file's (on either plant), else (no drives file) the nominal payload only."""
    if perturb.payload is not None:
      return tuple(perturb.payload)
    if self._drives_payload_range is not None:
      return self._drives_payload_range
    p = float(self.nominal_params().payload)
    return (p, p)

  def sample_plants(self, key, n: int, perturb: S.Perturbations) -> plant.PlantParams:
    """n plants drawn from `key` around this simulator's nominal one (`plant.sample`, in JAX:
    usable under jit and vmap), over the full arm's model; on the ideal plant, which has no
    latency, the latency is not perturbed."""
    if not self.realistic:
      perturb = dataclasses.replace(perturb, latency=0)
    return plant.sample(key, n, self.nominal_params(), perturb, self.payload_range(perturb), self.plant_intervals())

  @functools.cached_property
  def _intervals(self) -> dict | None:
    dr, arm = self.drives, self.full_arm
    if dr is None or not dr.intervals:
      return None
    from pidtune.robots.drives import body_ids

    m, J = arm.model, len(arm.names)
    nan = lambda k: (np.full(k, np.nan), np.full(k, np.nan))
    out = {f: nan(k) for f, k in (("mass_scale", m.nbody), ("friction_scale", J), ("damping_scale", m.nv),
                                  ("armature_scale", J), ("stiffness", J), ("torque_bandwidth", J))}
    ids = dict((n, b) for (n, _), (b, _) in zip(dr.body_mass_scale, body_ids(dr, m)))
    for (name, kind), (lo, hi) in dr.intervals.items():
      if kind == "mass_scale":
        if name not in ids:
          raise ValueError(f"drives file {str(dr.source)!r}: an interval for body {name!r}, which has no mass_scale")
        i, field, base = ids[name], "mass_scale", 1.0
      else:
        field, i, base = plant.drive_field(arm, name, kind)
        if not base > 0:
          raise ValueError(f"drives file {str(dr.source)!r}: {name}.{kind} has an interval but the MJCF's {kind} is 0")
      out[field][0][i], out[field][1][i] = lo / base, hi / base
    return {f: v for f, v in out.items() if np.any(np.isfinite(v[0]))}

  def plant_intervals(self) -> dict | None:
    """The drives file's `interval` tables as `plant.sample`'s `intervals` (None: none), over the
    full arm's model; the realistic plant only."""
    return self._intervals if self.realistic else None

  def rollout(self, gains, traj: Trajectories, joints=("J1", "J2"), params: plant.PlantParams | None = None,
              key=None, hook: Hook | None = None, offset=None, record: S.Record = S.Record()) -> RolloutResult:
    """Simulates every gain set on its trajectory.

    Args:
      gains: `[B, J, 3]` (Kp, Ki, Kd) for the tuned `joints`; the other joints use
        the robot's defaults (with `SimSettings.pid`'s overrides). Units as in `pidtune.sim.law`.
      traj: B trajectories, or one trajectory used for every gain set.
      joints: thesis names of the tuned joints, e.g. `("J1", "J2")`.
      params: `PlantParams` over the full arm's model, each field `[B, ...]` or unbatched (every
        rollout the same); None: the nominal plant (`nominal_params`; for the ideal plant the
        model folded into the program as a constant, the fastest).
      key: a `jax.random.key` (or an int seed) split into one key per rollout, for sensor
        noise; default seed 0. Or B keys (typed, `[B]`), one per rollout as given.
      hook: a law override (`Hook`: its params' fields `[B, ...]`), or None.
      offset: `[B or 1, T, len(joints)]` added to the encoder's input of the tuned joints at each
        control step (the realistic plant only: a log's own noise, replayed), or None.
      record: what to return beyond the reward (`Record`: the traces, the metrics, the gate's
        figures).

    Returns:
      A `RolloutResult` of numpy arrays. Work goes in chunks of `self.chunk_size` rollouts.

    Raises:
      ValueError: bad gains (shape, NaN, out of range), joints, plant parameters, or a
        batch-size mismatch.
    """
    traces, metrics, gate = record.traces, record.metrics, record.gate
    joints = G.check_joints(joints, self.arm)
    g = G.check_gains(gains, joints, self.arm, self.sim.term_columns)
    if abs(traj.dt - self.sim.ctrl_dt) > 1e-9:
      raise ValueError(f"trajectory sampled at {traj.dt} s, the simulator's ctrl_dt is {self.sim.ctrl_dt}")
    B = g.shape[0]
    if len(traj) == 1 and B > 1:
      sel = np.zeros(B, dtype=int)
    elif len(traj) == B:
      sel = np.arange(B)
    else:
      raise ValueError(f"{B} gain sets for {len(traj)} trajectories: give one trajectory or {B}")
    keys, noise, payload, lines = None, False, False, (1, 1)
    if params is None and (self.realistic or metrics or self.sim.payload or hook is not None or gate is not None):
      params = self.nominal_params()
    if params is not None:
      params = params.check(self.full_arm.model, len(self.full_arm.names))
      n = params.payload.shape[0]
      if n not in (1, B):
        raise ValueError(f"plant parameters for {n} rollouts, gains for {B}: give 1 or {B}")
      params = jax.tree.map(lambda a: np.broadcast_to(a, (B,) + a.shape[1:]), params)
      if self.weld:
        params = plant.to_welded(params, self.full_arm.model, self.arm.model, self.cols)
      keys = self._keys(key, B)
      payload = plant.has_payload(params)
      self.build_perturbed(payload)
      noise = bool(np.any(params.q_noise_std > 0))
      need = (int(params.sensor_delay.max()) + 1, int(params.actuator_delay.max()) + 1)
      lines = tuple(max(n, least) for n, least in zip(need, self.lines))
    w = trapezoid_weights(traj.mask, traj.dt)
    tuned = tuple(self.arm.index(j) for j in joints)
    if gate is not None:
      d = self.gate_data(traj, joints, gate)
      win = tuple(d[k][sel] for k in ("win_path", "win_grasp", "win_held", "win_sign"))  # per rollout, once
    if offset is not None:
      offset = np.asarray(offset, float)
      if not self.realistic:
        raise ValueError("a reading offset needs the realistic plant (the ideal plant reads the exact state)")
      if offset.ndim != 3 or offset.shape[0] not in (1, B) or offset.shape[1:] != (traj.q_cmd.shape[1], len(joints)):
        raise ValueError(f"offset of shape {offset.shape}: give [1 or {B}, {traj.q_cmd.shape[1]}, {len(joints)}]")
      full = np.zeros((offset.shape[0], offset.shape[1], len(self.arm.names)))
      full[..., list(tuned)] = offset
      offset = np.broadcast_to(full, (B,) + full.shape[1:])
    n_dev = len(self.devices)
    chunk = min(B, self.chunk_size)
    chunk = -(-chunk // n_dev) * n_dev  # a multiple of the device count
    put = lambda x, dtype=jnp.float32: jax.device_put(np.asarray(x, dtype), self.batch_sharding)
    parts = []
    for start in range(0, B, chunk):
      rows = np.arange(start, start + chunk).clip(max=B - 1)  # pad the last chunk by repetition
      t, c = sel[rows], self.cols
      extra = () if params is None else (
          put(traj.grasp[t], np.int32),
          jax.tree.map(lambda a: put(a[rows], np.int32 if a.dtype.kind in "iu" else jnp.float32), params),
          put(keys[rows], np.uint32))
      if hook is not None or offset is not None or gate is not None:
        kinds = {"b": bool, "i": np.int32, "u": np.int32}
        cast = lambda a: put(np.asarray(a)[rows], kinds.get(np.asarray(a).dtype.kind, np.float32))
        extra = extra + (None if hook is None else Hook(jax.tree.map(cast, hook.params), hook.fn),
                         None if offset is None else cast(offset),
                         None if gate is None else tuple(cast(a) for a in win))
      inp = Inputs(put(g[rows]), put(traj.q_cmd[t][..., c]), put(traj.v_cmd[t][..., c]), put(w[t]),
                   put(traj.mask[t], bool), *extra)
      res = self._jit(inp, st=Static(tuned, traces, noise, payload, lines, metrics))
      n = min(chunk, B - start)
      parts.append(jax.tree.map(lambda x: np.asarray(x)[:n], res))
    return jax.tree.map(lambda *xs: np.concatenate(xs), *parts)

  # ---- inside other jitted code (training) ---------------------------------------------------

  def traj_data(self, traj: Trajectories) -> dict:
    """The device arrays `reward_fn` gathers from: commands, trapezoid weights, masks and grasp
    steps `[N, ...]`."""
    w = trapezoid_weights(traj.mask, traj.dt)
    c = self.cols
    return {"q_cmd": jnp.asarray(traj.q_cmd[..., c], jnp.float32), "v_cmd": jnp.asarray(traj.v_cmd[..., c], jnp.float32),
            "w": jnp.asarray(w, jnp.float32), "mask": jnp.asarray(traj.mask),
            "grasp": jnp.asarray(traj.grasp, jnp.int32)}

  def gate_data(self, traj: Trajectories, joints, goal_time: float) -> dict:
    """The gate's per-step masks of `traj`'s motions over the tuned `joints` (numpy, `[N, ...]`,
    `feasibility.windows`), for `reward_fn`'s constrained objective (merge into `traj_data`'s)."""
    cols = [self.full_arm.index(j) for j in joints]
    w = feasibility.windows(traj.q_cmd[..., cols], traj.v_cmd[..., cols], traj.mask, traj.grasp, goal_time, traj.dt)
    return {"win_path": w["path"], "win_grasp": w["grasp"], "win_held": w["held"], "win_sign": w["sign"],
            "win_none": w["no_window"]}
