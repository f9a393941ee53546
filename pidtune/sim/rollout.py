"""The batched closed-loop rollout: B MJX copies of the arm, each with its own PID gains.

Host side (once): the MJX model, the home state, index arrays. Device side (jitted): `vmap` over
the batch, `lax.scan` over control steps, an inner `lax.scan` over physics substeps.

Time convention: at control step k (t_k = k * ctrl_dt) the PID reads q_k, v_k, computes the
torque u_k and the friction force f_k = -frictionloss * tanh(v_k / v_s), holds both over
`substeps` physics steps, and the state becomes q_{k+1}. The reward integrates |q*_k - q_k| over
the motion with the trapezoid rule (`pidtune.reward.trapezoid_weights`).
"""

from __future__ import annotations

import contextlib
import functools
import io
import sys

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

# mujoco-mjx prints "Failed to import warp" to *stdout* when the optional Warp backend is absent;
# that would corrupt `pidtune evaluate --json`. Swallow exactly those lines, pass anything else on.
with contextlib.redirect_stdout(io.StringIO()) as _out:
  from mujoco import mjx
for _line in _out.getvalue().splitlines():
  if not _line.startswith(("Failed to import warp", "Failed to import mujoco_warp")):
    print(_line, file=sys.stderr)

from pidtune import gains as G, settings as S
from pidtune.robots.arm import Arm, build_arm, load_arm
from pidtune.sim import law, plant
from pidtune.sim.reward import trapezoid_weights
from pidtune.sim.trajectory import Trajectories


#: Largest per-device batch of one jitted call when the batch is sharded over several XLA *host*
#: devices. Measured here (jax 0.10.2, 2 host devices on 2 cores, with and without the tuned flags):
#: 1024 rollouts per device run; 2048 or more never return, every XLA thread asleep in a futex
#: wait (the CPU client's shared thread pool wedges). One device runs 4096 and more. Larger
#: batches are therefore split into calls of at most this many rollouts per device.
MAX_PER_DEVICE = 1024


@struct.dataclass
class Traces:
  """Per-step records, `[B, T, ...]`: the measured state fed to the PID at each step, the command,
  the applied ctrl/qfrc_applied (held over the step) and qpos after the step."""

  q: jnp.ndarray  # [B, T, J_all]
  v: jnp.ndarray  # [B, T, J_all]
  q_cmd: jnp.ndarray  # [B, T, J_all]
  v_cmd: jnp.ndarray  # [B, T, J_all]
  ctrl: jnp.ndarray  # [B, T, nu]
  qfrc_applied: jnp.ndarray  # [B, T, nv]
  qpos: jnp.ndarray  # [B, T, nq]


@struct.dataclass
class RolloutResult:
  """reward `[B]` (crashed -> crash_reward), crashed `[B]` bool, joint_error `[B, J]` the integral
  of |e| dt per tuned joint (rad s; frozen at the crash step for a crashed rollout), traces."""

  reward: jnp.ndarray
  crashed: jnp.ndarray
  joint_error: jnp.ndarray
  traces: Traces | None = None


class Simulator:
  """Rolls out batches of PID-controlled motions of one arm model under one `SimSettings`.

  `weld`: `(joint name, position)` pairs (`Trajectories.constant_joints`) to fix in place: the
  rollouts then run on a model without those joints (`build_arm(weld=...)`, masses kept), which
  is faster (fewer degrees of freedom); trajectories and traces stay in the full arm's joint
  order for the inputs, the welded joints' columns are ignored. `self.arm` is the welded arm,
  `self.full_arm` the one given. Plant parameters need the full model (no weld).
  """

  def __init__(self, sim: S.SimSettings = S.SimSettings(), arm: Arm | None = None,
               weld: tuple[tuple[str, float], ...] = ()):
    self.sim = sim
    self.substeps = sim.substeps
    self.full_arm = arm if arm is not None else load_arm(sim_dt=sim.sim_dt)
    weld = tuple((str(n), float(q)) for n, q in weld)
    self.arm = build_arm(self.full_arm.robot, sim.sim_dt, weld=weld) if weld else self.full_arm
    # columns of the full arm's [.., J_all] arrays that the (welded) arm controls
    self._cols = np.array([self.full_arm.index(n) for n in self.arm.names])
    if abs(self.arm.model.opt.timestep - sim.sim_dt) > 1e-12:
      raise ValueError(f"arm timestep {self.arm.model.opt.timestep} != sim_dt {sim.sim_dt}")
    self.devices = jax.local_devices()  # see the sharding note below
    self.mjx_model, self.mjx_data0, d = self._on_device(self.arm.model)
    self.qpos0, self.qvel0 = d.qpos.copy(), d.qvel.copy()
    self.default_gains = sim.pid.gain_array(self.arm)
    self.i_clamp = sim.pid.clamp_array(self.arm)
    # Perturbed rollouts: by whether the batch carries a payload, (MJX model, home state, Layout),
    # built on first use. Without a payload the nominal structure is kept: the payload body
    # alone costs a third of the throughput (measured, B = 1024), so only a payload pays it.
    self._perturbed: dict[bool, tuple] = {}
    # Rollouts per jitted call: SimSettings.chunk_size, but at most MAX_PER_DEVICE per device when
    # the batch is sharded over several host devices (see MAX_PER_DEVICE).
    n_dev = len(self.devices)
    host = self.devices[0].platform == "cpu"
    self.chunk_size = min(sim.chunk_size, MAX_PER_DEVICE * n_dev) if host and n_dev > 1 else sim.chunk_size
    self._jit = jax.jit(self._rollout, static_argnames=("tuned", "traces", "noise", "payload"))
    # The batch axis is sharded over this process's devices (a 1-D mesh); one device: no-op.
    # In a multi-process run each process simulates its own share on its local devices.
    self._batch_sharding = NamedSharding(Mesh(np.array(self.devices), ("batch",)), P("batch"))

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

  def _build_perturbed(self, payload: bool) -> None:
    """The model perturbed rollouts run on (`plant.perturbed_model`), on the device, once."""
    if payload in self._perturbed:
      return
    pm, lay = plant.perturbed_model(self.arm, payload)
    m, d0 = (self.mjx_model, self.mjx_data0) if pm is self.arm.model else self._on_device(pm)[:2]
    self._perturbed[payload] = (m, d0, lay)

  # ---- device side ----------------------------------------------------------------------------

  def _one(self, m, d0, gains_all, q_cmd, v_cmd, w, mask, params, key, traces: bool, noise: bool,
           payload: bool):
    """One rollout. `params`: this rollout's `PlantParams` (None: the nominal model as a
    constant); `key`: its PRNG key data, drawn from only when `noise` (a static flag: some
    encoder noise std > 0 in the batch), so a noise-free batch pays nothing for it."""
    arm, sim = self.arm, self.sim
    qadr, dadr, aid = arm.qpos_adr, arm.dof_adr, arm.act_id
    lo, hi = jnp.asarray(arm.joint_range[:, 0]), jnp.asarray(arm.joint_range[:, 1])
    u_max, fric = jnp.asarray(arm.torque_limit), jnp.asarray(arm.friction)
    i_clamp = jnp.asarray(self.i_clamp)
    nu, nv = arm.model.nu, arm.model.nv
    if params is not None:
      m = plant.apply_mjx(m, params, self._perturbed[payload][2])
      fric = fric * params.friction_scale
    if noise:
      key = jax.random.wrap_key_data(key)

    def substep(d, _):
      return mjx.step(m, d), None

    # Scatters into ctrl / qfrc_applied are skipped when the joints already are in model order.
    ctrl_of = (lambda u: u) if np.array_equal(aid, np.arange(nu)) else (
        lambda u: jnp.zeros(nu).at[aid].set(u))
    qfrc_of = (lambda f: f) if np.array_equal(dadr, np.arange(nv)) else (
        lambda f: jnp.zeros(nv).at[dadr].set(f))

    def control_step(carry, x):
      d, i_term, crashed, err = carry
      qc, vc, wk, mk = x[:4]
      q, v = d.qpos[qadr], d.qvel[dadr]
      q_meas = q
      if noise:  # an encoder's white noise, drawn from (key, step)
        q_meas = q + params.q_noise_std * jax.random.normal(jax.random.fold_in(key, x[4]), q.shape)
      u, i_term = law.pid(jnp, gains_all, i_clamp, u_max, i_term, q_meas, v, qc, vc, sim.ctrl_dt)
      f = law.friction(jnp, fric, v, sim.friction_velocity)
      ctrl, qfrc = ctrl_of(u), qfrc_of(f)
      d = d.replace(ctrl=ctrl, qfrc_applied=qfrc)
      if self.substeps == 1:
        d = mjx.step(m, d)
      else:
        d, _ = jax.lax.scan(substep, d, None, length=self.substeps)
      crashed = crashed | (law.crash(jnp, q, qc, lo, hi, sim.crash_error) & mk)
      # Outside the motion (mk False, w = 0) nothing is added, even if the padded tail went NaN.
      err = law.accumulate(jnp, err, crashed, mk, wk, q, qc)
      out = (q, v, qc, vc, ctrl, qfrc, d.qpos) if traces else None
      return (d, i_term, crashed, err), out

    J = gains_all.shape[0]
    carry0 = (d0, jnp.zeros(J), jnp.array(False), jnp.zeros(J))
    xs = (q_cmd, v_cmd, w, mask) + ((jnp.arange(q_cmd.shape[0]),) if noise else ())
    (_, _, crashed, err), out = jax.lax.scan(control_step, carry0, xs, unroll=sim.unroll)
    return crashed, err, out

  def _rollout(self, gains, q_cmd, v_cmd, w, mask, params=None, keys=None, *,
               tuned: tuple[int, ...], traces: bool, noise: bool = False, payload: bool = False):
    idx = np.asarray(tuned)
    gains_all = jnp.broadcast_to(jnp.asarray(self.default_gains, jnp.float32),
                                 (gains.shape[0],) + self.default_gains.shape)
    gains_all = gains_all.at[:, idx].set(gains)
    # The MJX model and home state enter as compile-time constants, not arguments: XLA then folds
    # the model-dependent arithmetic (tree indices, inertias, masks); measured 1.55x faster here
    # than passing the model as a traced argument. Gains, commands and the perturbed plant
    # fields (`PlantParams`, when given) stay arguments.
    m, d0 = (self.mjx_model, self.mjx_data0) if params is None else self._perturbed[payload][:2]
    one = functools.partial(self._one, m, d0, traces=traces, noise=noise, payload=payload)
    crashed, err, out = jax.vmap(one)(gains_all, q_cmd, v_cmd, w, mask, params, keys)
    joint_error = err[:, idx]
    reward = jnp.where(crashed, self.sim.crash_reward, -joint_error.sum(-1))
    tr = Traces(*out) if traces else None
    return RolloutResult(reward=reward, crashed=crashed, joint_error=joint_error, traces=tr)

  # ---- host side ------------------------------------------------------------------------------

  def rollout(self, gains, traj: Trajectories, joints=("J1", "J2"), traces: bool = False,
              params: plant.PlantParams | None = None, key=None) -> RolloutResult:
    """Simulates every gain set on its trajectory.

    Args:
      gains: `[B, J, 3]` (Kp, Ki, Kd) for the tuned `joints`; the other joints use
        the robot's defaults (with `SimSettings.pid`'s overrides). Units as in `pidtune.sim.law`.
      traj: B trajectories, or one trajectory used for every gain set.
      joints: thesis names of the tuned joints, e.g. `("J1", "J2")`.
      traces: also return the per-step `Traces` (memory grows as B * T).
      params: `PlantParams`, each field `[B, ...]` or unbatched (every rollout the same);
        None: the nominal model, folded into the program as a constant (the fastest).
      key: a `jax.random.key` (or an int seed) split into one key per rollout, for sensor
        noise; default seed 0. Used only with `params`.

    Returns:
      A `RolloutResult` of numpy arrays. Work goes in chunks of `self.chunk_size` rollouts.

    Raises:
      ValueError: bad gains (shape, NaN, out of range), joints, plant parameters, or a
        batch-size mismatch.
    """
    joints = G.check_joints(joints, self.arm)
    g = G.check_gains(gains, joints, self.arm)
    if abs(traj.dt - self.sim.ctrl_dt) > 1e-9:
      raise ValueError(f"trajectory sampled at {traj.dt} s, the simulator's ctrl_dt is {self.sim.ctrl_dt}")
    B = g.shape[0]
    if len(traj) == 1 and B > 1:
      sel = np.zeros(B, dtype=int)
    elif len(traj) == B:
      sel = np.arange(B)
    else:
      raise ValueError(f"{B} gain sets for {len(traj)} trajectories: give one trajectory or {B}")
    keys, noise, payload = None, False, False
    if params is not None and self.weld:
      raise ValueError(f"plant parameters need the full model; this simulator welds "
                       f"{', '.join(n for n, _ in self.weld)}")
    if params is not None:
      params = params.check(self.arm.model, len(self.default_gains))
      n = params.payload.shape[0]
      if n not in (1, B):
        raise ValueError(f"plant parameters for {n} rollouts, gains for {B}: give 1 or {B}")
      params = jax.tree.map(lambda a: np.broadcast_to(a, (B,) + a.shape[1:]), params)
      key = jax.random.key(0 if key is None else key) if not isinstance(key, jax.Array) else key
      keys = np.asarray(jax.random.key_data(jax.random.split(key, B)))
      payload = plant.has_payload(params)
      self._build_perturbed(payload)
      noise = bool(np.any(params.q_noise_std > 0))
    w = trapezoid_weights(traj.mask, traj.dt)
    tuned = tuple(self.arm.index(j) for j in joints)
    n_dev = len(self.devices)
    chunk = min(B, self.chunk_size)
    chunk = -(-chunk // n_dev) * n_dev  # a multiple of the device count
    put = lambda x, dtype=jnp.float32: jax.device_put(np.asarray(x, dtype), self._batch_sharding)
    parts = []
    for start in range(0, B, chunk):
      rows = np.arange(start, start + chunk).clip(max=B - 1)  # pad the last chunk by repetition
      t, c = sel[rows], self._cols
      extra = () if params is None else (jax.tree.map(lambda a: put(a[rows]), params),
                                          put(keys[rows], np.uint32))
      res = self._jit(put(g[rows]), put(traj.q_cmd[t][..., c]), put(traj.v_cmd[t][..., c]),
                      put(w[t]), put(traj.mask[t], bool), *extra,
                      tuned=tuned, traces=traces, noise=noise, payload=payload)
      n = min(chunk, B - start)
      parts.append(jax.tree.map(lambda x: np.asarray(x)[:n], res))
    return jax.tree.map(lambda *xs: np.concatenate(xs), *parts)

  # ---- inside other jitted code (training) ---------------------------------------------------

  def traj_data(self, traj: Trajectories) -> dict:
    """The device arrays `reward_fn` gathers from: commands, trapezoid weights and masks `[N, ...]`."""
    w = trapezoid_weights(traj.mask, traj.dt)
    c = self._cols
    return {"q_cmd": jnp.asarray(traj.q_cmd[..., c], jnp.float32), "v_cmd": jnp.asarray(traj.v_cmd[..., c], jnp.float32),
            "w": jnp.asarray(w, jnp.float32), "mask": jnp.asarray(traj.mask)}

  def reward_fn(self, joints):
    """A pure `(data, gains [B, J, 3], idx [B]) -> (reward [B], crashed [B])` for use under jit.

    A batch larger than `self.chunk_size` is simulated `chunk_size` rollouts at a time
    (`lax.map` over chunks, the last padded by repetition), so the update's memory is bounded by
    the chunk, not by B, as in `rollout`. B <= chunk_size runs as one vmapped batch.
    No host-side validation happens here: the caller produces gains inside their ranges.
    """
    tuned = tuple(self.arm.index(j) for j in G.check_joints(joints, self.arm))
    n_dev = len(self.devices)
    chunk = self.chunk_size

    def batch_of(data, gains, idx):
      batch = (gains, data["q_cmd"][idx], data["v_cmd"][idx], data["w"][idx], data["mask"][idx])
      if n_dev > 1 and gains.shape[0] % n_dev == 0:
        batch = jax.lax.with_sharding_constraint(batch, self._batch_sharding)
      res = self._rollout(*batch, tuned=tuned, traces=False)
      return res.reward, res.crashed

    def fn(data, gains, idx):
      B = gains.shape[0]
      if B <= chunk:
        return batch_of(data, gains, idx)
      n = -(-B // chunk)
      rows = jnp.minimum(jnp.arange(n * chunk), B - 1)  # pad by repeating the last row
      g, i = gains[rows].reshape((n, chunk) + gains.shape[1:]), idx[rows].reshape(n, chunk)
      reward, crashed = jax.lax.map(lambda gi: batch_of(data, *gi), (g, i))
      return reward.reshape(-1)[:B], crashed.reshape(-1)[:B]

    return fn
