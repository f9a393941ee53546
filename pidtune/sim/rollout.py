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

import contextlib
import dataclasses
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
from pidtune.robots.apple_arm import load_arm
from pidtune.robots.arm import Arm, build_arm
from pidtune.sim import chain as chain_step, feasibility, plant, step
from pidtune.sim.reward import trapezoid_weights
from pidtune.sim.trajectory import Trajectories


#: Largest per-device batch of one jitted call when the batch is sharded over several XLA *host*
#: devices. Measured here (jax 0.10.2, 2 host devices on 2 cores, with and without the tuned flags):
#: 1024 rollouts per device run; 2048 or more never return, every XLA thread asleep in a futex
#: wait (the CPU client's shared thread pool wedges). One device runs 4096 and more. Larger
#: batches are therefore split into calls of at most this many rollouts per device.
MAX_PER_DEVICE = 1024

#: Rollouts per device that pidtune's chain step (`pidtune.sim.chain`) advances together: a larger
#: batch per device runs as `lax.map` over tiles of this size (the largest divisor of the batch up to
#: it). Every step's intermediates of a tile stay in the core's cache; measured on the thesis arm
#: (one device, 1024 rollouts in one call, 500 steps, the whole rollout, best of 3 alternating
#: rounds): tiles of 16 / 32 / 64 / 128 / 256 / 1024 ran 0.97 / 1.20 / 1.28 / 1.31 / 1.31 / 0.72x
#: `mjx.step` untiled (the bare step: 64 the best, 1.62x), which tiling does not speed up
#: (0.86-0.94x). `XLA_FLAGS="--xla_force_host_platform_device_count=1
#: --xla_cpu_use_fusion_emitters=false" python -m pidtune.studies.bench tiles 500 1024` measures it.
TILE = 64


@dataclasses.dataclass(frozen=True)
class Physics:
  """What advances one model in the control loop: pidtune's chain step (`chain`; the state is
  `(qpos [nq], qvel [nv])`) or, where `chain` is None, `mjx.step` (the state is MJX's `Data`)."""

  chain: chain_step.Chain | None
  substeps: int

  def start(self, d0):
    """The state at `d0` (MJX's home `Data`)."""
    return (d0.qpos, d0.qvel) if self.chain is not None else d0

  def qv(self, x):
    """`(qpos, qvel)` of a state."""
    return x if self.chain is not None else (x.qpos, x.qvel)

  def advance(self, m, x, ctrl, qfrc):
    """The state after `substeps` physics steps on the MJX model `m`, `ctrl [nu]` and
    `qfrc_applied [nv]` held over them."""
    if self.chain is not None:
      one = lambda qv: self.chain.step(m, *qv, ctrl, qfrc)
    else:
      x = x.replace(ctrl=ctrl, qfrc_applied=qfrc)
      one = lambda d: mjx.step(m, d)
    if self.substeps == 1:
      return one(x)
    return jax.lax.scan(lambda y, _: (one(y), None), x, None, length=self.substeps)[0]


@struct.dataclass
class Traces:
  """Per-step records, `[B, T, ...]`: the true state at each control step, the command, the
  applied ctrl/qfrc_applied (held over the step), qpos after the step, and the reading the PID
  used (the realistic plant's delayed encoder and velocity estimate; the ideal plant's state plus
  its noise): what a host would log."""

  q: jnp.ndarray  # [B, T, J]
  v: jnp.ndarray  # [B, T, J]
  q_cmd: jnp.ndarray  # [B, T, J]
  v_cmd: jnp.ndarray  # [B, T, J]
  ctrl: jnp.ndarray  # [B, T, nu]
  qfrc_applied: jnp.ndarray  # [B, T, nv]
  qpos: jnp.ndarray  # [B, T, nq]
  q_read: jnp.ndarray  # [B, T, J]
  v_read: jnp.ndarray  # [B, T, J]


@struct.dataclass
class Hook:
  """A law override inside a rollout (a tuner's experiment, e.g. the relay's): after the PID, at
  control step k, `fn(params, grasp, k, e_meas [J], u [J], state [J]) -> (u, state)` with this
  rollout's `params` (a pytree, fields `[B, ...]` as given to `Simulator.rollout`) and the
  motion's grasp step; its state starts at ones `[J]`. `fn` is static (part of the compiled
  program): the simulator knows no tuner, only this hook."""

  params: object
  fn: object = struct.field(pytree_node=False)


@struct.dataclass
class RolloutResult:
  """reward `[B]` (crashed -> crash_reward), crashed `[B]` bool, joint_error `[B, J]` the integral
  of |e| dt per tuned joint (rad s; frozen at the crash step for a crashed rollout), traces."""

  reward: jnp.ndarray
  crashed: jnp.ndarray
  joint_error: jnp.ndarray
  traces: Traces | None = None
  #: with `metrics=True`: the largest |applied torque| `[B, J]` over the motion (Nm or N), and the
  #: fraction of the motion's steps at the torque bound `[B, J]` (the speed-torque line of the
  #: realistic plant, the stall torque of the ideal one), per tuned joint.
  peak_torque: jnp.ndarray | None = None
  saturation: jnp.ndarray | None = None
  #: with `metrics` on the realistic plant: the fraction of the motion's steps `[B, J]` the drive's own
  #: output sat at its limit (its motor's speed-torque line; a HEBI module's PWM at +-1), reported
  #: beside `saturation` (the tuned loop's own output at its clamp), not gated; 0 on the ideal plant.
  drive_saturation: jnp.ndarray | None = None
  #: with the gate's masks (`win`, `feasibility.windows`): the running maxima `[B, J]` of the
  #: tuned joints' reading error over the path, the grasp and the settle window (`path`, `grasp`,
  #: `held`), |velocity estimate| over the window (`held_v`) and the overshoot (`over`).
  figures: dict | None = None


def _per_rollout(tree, batched):
  """`tree` as it is, each leaf marked as varying with `batched` (a value of this rollout; the
  select of a value with itself, which XLA folds away). Under `vmap`, `lax.scan` finds which
  carries are batched by batching its body again each time one more turns out to be (a fixpoint):
  the control loop's took three passes over the MJX step. With its initial carry batched
  throughout — the home state broadcast to the batch before the vmap (`Simulator._rollout`), the
  law's state (and the gate's maxima) marked with this — it takes one. Measured (thesis arm,
  100 control steps, B 8, one device, a second simulator of the same settings, two alternating
  runs each): the trace of a rollout 2.1 -> 1.3 s (realistic) and 1.9 -> 1.2 s (ideal); its
  rewards equal to the bit and its speed inside the noise (ideal, B 256, 500 steps, 10
  alternating pairs: 229 k vs 229 k env-steps/s)."""
  return jax.tree.map(lambda x: jnp.where(batched, x, x), tree)


class Simulator:
  """Rolls out batches of PID-controlled motions of one arm model under one `SimSettings`.

  `weld`: `(joint name, position)` pairs (`Trajectories.constant_joints`) to fix in place: the
  rollouts then run on a model without those joints (`build_arm(weld=...)`, masses kept), which
  is faster (fewer degrees of freedom); trajectories and traces stay in the full arm's joint
  order for the inputs, the welded joints' columns are ignored. `self.arm` is the welded arm,
  `self.full_arm` the one given. Plant parameters are always given over the full arm's model.
  """

  def __init__(self, sim: S.SimSettings = S.SimSettings(), arm: Arm | None = None,
               weld: tuple[tuple[str, float], ...] = ()):
    sim.validate()  # before any model is built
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
    # MJX steps the model without its visuals while contacts are off (`Arm.stepped`): the same dynamics
    stepped = self.arm.stepped()
    self.mjx_model, self.mjx_data0, d = self._on_device(stepped)
    self.qpos0, self.qvel0 = d.qpos.copy(), d.qvel.copy()
    #: what steps the nominal model (`Physics`); `why_not_chain`: why it is not pidtune's chain step
    #: (`SimSettings.engine` "mjx", or what `chain.why_not` found in the model), or None
    self.physics, self.why_not_chain = self._physics_of(stepped)
    #: `[J, G]` every controlled joint's default gains: Kp, Ki, Kd and the term columns' baselines
    #: (`pidtune.robots.robot.TERM_BASELINE`; a held joint's terms are off in the law whatever they are)
    cols = sim.term_columns
    self.default_gains = np.concatenate(
        [sim.pid.gain_array(self.arm),
         np.array(self.arm.robot.term_baselines(self.arm.names, cols)).reshape(len(self.arm.names), len(cols))],
        axis=1)
    self.realistic = sim.plant == "realistic"
    #: the payload carried as the site's body's composite inertia from the grasp on, not as a body
    #: of its own (`plant.composite_fields`): an extra body, even massless, cost a third of the
    #: rollout's speed (measured, B = 1024). False: the payload body, as the C reference keeps it.
    self.composite_payload = True
    # The realistic plant's drives (`pidtune.robots.drives`), over the full arm's joints.
    self.drives = self.full_arm.robot.load_drives() if self.realistic else None
    #: `[J]` the (welded) arm's joints with a series-elastic drive (realistic plant), or None
    self.behind_spring = (np.asarray(self.drives.series_elastic[self._cols])
                          if self.realistic and self.drives.series_elastic.any() else None)
    # Perturbed rollouts: by whether the batch carries a payload, (MJX model, home state, Layout),
    # built on first use. Without a payload the nominal structure is kept: the payload body
    # alone costs a third of the throughput (measured, B = 1024), so only a payload pays it.
    self._perturbed: dict[bool, tuple] = {}
    # Rollouts per jitted call: SimSettings.chunk_size, but at most MAX_PER_DEVICE per device when
    # the batch is sharded over several host devices (see MAX_PER_DEVICE).
    n_dev = len(self.devices)
    host = self.devices[0].platform == "cpu"
    self.chunk_size = min(sim.chunk_size, MAX_PER_DEVICE * n_dev) if host and n_dev > 1 else sim.chunk_size
    self._jit = jax.jit(self._rollout, static_argnames=("tuned", "traces", "noise", "payload", "lines", "metrics", "remat"))
    # The batch axis is sharded over this process's devices (a 1-D mesh); one device: no-op.
    # In a multi-process run each process simulates its own share on its local devices.
    mesh = Mesh(np.array(self.devices), ("batch",))
    self._batch_sharding = NamedSharding(mesh, P("batch"))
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

  def _build_perturbed(self, payload: bool) -> None:
    """The model perturbed rollouts run on (`plant.perturbed_model`), on the device, once:
    `(mjx model, home state, Layout, Physics)`."""
    if payload in self._perturbed:
      return
    pm, lay = plant.perturbed_model(self.arm, payload, robot=self.full_arm.robot, behind_spring=self.behind_spring,
                                    composite=self.composite_payload)
    if pm is self.arm.model:
      self._perturbed[payload] = (self.mjx_model, self.mjx_data0, lay, self.physics)
    else:
      self._perturbed[payload] = (*self._on_device(pm)[:2], lay, self._physics_of(pm)[0])

  # ---- device side ----------------------------------------------------------------------------

  def _scatters(self):
    """`(ctrl_of, qfrc_of)`: the controlled joints' torques `[J]` into `ctrl [nu]` and forces into
    `qfrc_applied [nv]`; the scatter is skipped when the joints already are in model order."""
    arm = self.arm
    nu, nv = arm.model.nu, arm.model.nv
    aid, dadr = arm.act_id, arm.dof_adr
    ctrl_of = (lambda u: u) if np.array_equal(aid, np.arange(nu)) else (lambda u: jnp.zeros(nu).at[aid].set(u))
    qfrc_of = (lambda f: f) if np.array_equal(dadr, np.arange(nv)) else (lambda f: jnp.zeros(nv).at[dadr].set(f))
    return ctrl_of, qfrc_of

  def _scan(self, control_step, carry0, xs, remat: bool):
    """The control loop over `xs = (q_cmd, v_cmd, w, mask, ...)`: one `lax.scan`, or with `remat`
    (a gradient through the rollout) a scan of ~sqrt(T) segments, each under `jax.checkpoint`, so
    the backward pass keeps ~2 sqrt(T) carries instead of T steps' intermediates. The padding up to
    whole segments holds the last command outside the motion (mask False, weight 0: nothing added)."""
    if not remat:
      return jax.lax.scan(control_step, carry0, xs, unroll=self.sim.unroll)
    T = xs[0].shape[0]
    seg = max(1, int(round(T ** 0.5)))
    n = -(-T // seg)
    pad = n * seg - T
    q_cmd, v_cmd, w, mask, *rest = xs
    zeros = lambda a: jnp.concatenate([a, jnp.zeros((pad,) + a.shape[1:], a.dtype)])
    # after the command, weights and mask: the step index (counted on), then per-step inputs
    # (reading offsets, the gate's masks: padded with zeros, which add and check nothing)
    padded = (jnp.concatenate([q_cmd, jnp.repeat(q_cmd[-1:], pad, axis=0)]), zeros(v_cmd), zeros(w), zeros(mask),
              *([jnp.arange(n * seg)] if rest else []), *jax.tree.map(zeros, tuple(rest[1:])))
    segments = jax.tree.map(lambda a: a.reshape((n, seg) + a.shape[1:]), padded)

    @jax.checkpoint
    def segment(carry, x):
      return jax.lax.scan(control_step, carry, x)

    carry, _ = jax.lax.scan(segment, carry0, segments)
    return carry, None

  def _plant(self, params=None, tuned=(), **drive) -> step.Plant:
    """The control step's constants of this simulator's arm (`step.constants`), as device arrays;
    `params` (`PlantParams`): the rollout's friction scale and delays; `tuned`: the tuned joints'
    indices, which the controller's terms apply to (`step.controller_terms`)."""
    terms = step.controller_terms(self.sim, self.arm, tuned)
    if params is None:
      return step.constants(jnp, self.arm, self.sim, terms=terms, **drive)
    return step.constants(jnp, self.arm, self.sim, jnp.asarray(self.arm.friction) * params.friction_scale,
                          sensor_delay=params.sensor_delay, actuator_delay=params.actuator_delay, terms=terms, **drive)

  def _gravity(self):
    """`g(q* [J]) -> [J]`: the gravity torque at a commanded pose (the other joints at home), zero
    velocity, on this simulator's nominal model (no payload, no perturbation: the controller's
    model of its arm) — MJX's recursive Newton-Euler (`mjx.rne`), as `mj_rne` gives it in C."""
    m, d0 = self.mjx_model, self.mjx_data0
    qadr, dadr = self.arm.qpos_adr, self.arm.dof_adr

    def g(qc):
      d = d0.replace(qpos=d0.qpos.at[qadr].set(qc), qvel=jnp.zeros_like(d0.qvel))
      d = mjx.com_pos(m, mjx.kinematics(m, d))
      d = d.replace(cvel=jnp.zeros_like(d.cvel), cdof_dot=jnp.zeros_like(d.cdof_dot))
      return mjx.rne(m, d).qfrc_bias[dadr]

    return g

  def _one(self, m, x0, gains_all, q_cmd, v_cmd, w, mask, traces: bool, remat: bool = False, tuned=()):
    """One rollout of the ideal plant's nominal model (a compile-time constant): the fastest
    path, and the one the thesis reproduction's pinned rewards come from."""
    qadr, dadr = self.arm.qpos_adr, self.arm.dof_adr
    pl = self._plant(tuned=tuned)
    grav = self._gravity() if pl.terms is not None and pl.terms.gravity is not None else None
    phys = self.physics
    ctrl_of, qfrc_of = self._scatters()

    def control_step(carry, x):
      state, s = carry
      qc, vc, wk, mk = x[:4]
      qpos, qvel = phys.qv(state)
      q, v = qpos[qadr], qvel[dadr]
      tau, f, _, s = step.control(jnp, pl, gains_all, s, q, v, qc, vc, u_ff=None if grav is None else grav(qc))
      ctrl, qfrc = ctrl_of(tau), qfrc_of(f)
      state = phys.advance(m, state, ctrl, qfrc)
      # Outside the motion (mk False, w = 0) nothing is added, even if the padded tail went NaN.
      s = step.account(jnp, pl, s, q, qc, mk, wk)
      out = (q, v, qc, vc, ctrl, qfrc, phys.qv(state)[0], q, v) if traces else None
      return (state, s), out

    carry0 = (x0, _per_rollout(step.init(jnp, pl, phys.qv(x0)[0][qadr]), mask[0]))
    xs = (q_cmd, v_cmd, w, mask)
    (_, s), out = self._scan(control_step, carry0, xs, remat)
    return s.crashed, s.err, out

  def _one_plant(self, m, phys, x0, gains_all, q_cmd, v_cmd, w, mask, grasp, params, key, offset, win, traces: bool,
                 noise: bool, payload: bool, lines: tuple[int, int], metrics: bool, remat: bool = False,
                 tuned: tuple[int, ...] = (), hook: Hook | None = None):
    """One rollout on a perturbed or realistic plant (`pidtune.sim.step`, both plants; the ideal
    plant's nominal rollout is `_one`). `params`: this rollout's `PlantParams` over this
    simulator's (possibly welded) model; `grasp`: the step the payload is picked up at; `lines`:
    the static lengths of the sensor and actuator delay lines (the batch's largest delay + 1);
    `remat`: a gradient rollout (`_scan`), `tuned`: its straight-through joints (`law.quantize`);
    `hook`: a law override (`Hook`), or None; `offset`: `[T, J]` added to the encoder's input at
    each step (a log's own noise, replayed: `pidtune.identify.fit`), or None; `win`: the gate's
    per-step masks of this motion (`feasibility.windows`: path, grasp, held `[T]`, sign `[T, J]`
    over the tuned joints), whose running maxima of the errors the carry keeps, or None."""
    arm, sim = self.arm, self.sim
    qadr, dadr = arm.qpos_adr, arm.dof_adr
    dt = sim.ctrl_dt
    cols, J_full = self._cols, len(self.full_arm.names)
    lay = self._perturbed[payload][2]
    m_load = plant.apply_mjx(m, params, lay)
    fields = ("body_mass", "body_inertia", "body_subtreemass")
    if payload and lay.carrier is not None:  # the payload as the site's body's composite inertia
      fields = fields + ("body_ipos", "body_iquat")
      free = {f: getattr(m_load, f) for f in fields}  # no payload body: m_load is the free model
      load = plant.composite_fields(jnp, free, params.payload, lay)
    elif payload:
      m_free = plant.apply_mjx(m, params.replace(payload=jnp.zeros_like(params.payload)), lay)
      free, load = ({f: getattr(x, f) for f in fields} for x in (m_free, m_load))
    n_seq = None
    if noise:  # an encoder's white noise, drawn from (key, step) over the full arm's joints, for every
      # step at once before the loop: the same draws as one per step inside it, in fewer small operations
      # per step (`[T, J]` more memory per rollout; its speed-up is inside this machine's noise, README)
      key = jax.random.wrap_key_data(key)
      draws = jax.vmap(lambda k: jax.random.normal(jax.random.fold_in(key, k), (J_full,)))(jnp.arange(q_cmd.shape[0]))
      n_seq = params.q_noise_std * draws[:, cols]
    if self.realistic:
      # a gradient's straight-through rounding on the tuned joints (`law.quantize`)
      through = None if not remat else jnp.zeros(len(cols), bool).at[np.asarray(tuned)].set(True)
      pl = self._plant(params, tuned, through=through, **step.drive_fields(jnp, arm, self.drives, dt, cols, params))
    else:
      pl = self._plant(params, tuned)
    grav = self._gravity() if pl.terms is not None and pl.terms.gravity is not None else None
    law_hook = None if hook is None else functools.partial(hook.fn, hook.params, grasp)
    ctrl_of, qfrc_of = self._scatters()

    tix = np.asarray(tuned)

    def figures(fig, q_r, v_r, q_after, qc, win_k):
      """The gate's running maxima after step k (`feasibility`)."""
      path_k, grasp_k, held_k, sign_k = win_k
      e = jnp.abs(qc[tix] - q_r[tix])
      over = (q_after[tix] - qc[tix]) * sign_k
      return {"path": jnp.where(path_k, jnp.maximum(fig["path"], e), fig["path"]),
              "grasp": jnp.where(grasp_k, jnp.maximum(fig["grasp"], e), fig["grasp"]),
              "held": jnp.where(held_k, jnp.maximum(fig["held"], e), fig["held"]),
              "held_v": jnp.where(held_k, jnp.maximum(fig["held_v"], jnp.abs(v_r[tix])), fig["held_v"]),
              "over": jnp.where(sign_k != 0, jnp.maximum(fig["over"], over), fig["over"])}

    def control_step(carry, x):
      state, s, fig = carry
      qc, vc, wk, mk, k, noise_k, off_k, win_k = x
      qpos, qvel = phys.qv(state)
      q, v = qpos[qadr], qvel[dadr]
      n_k = 0.0 if noise_k is None else noise_k
      if off_k is not None:
        n_k = n_k + off_k
      tau, f, sat, s = step.control(jnp, pl, gains_all, s, q, v, qc, vc, n_k, k, law_hook,
                                    None if grav is None else grav(qc))
      ctrl, qfrc = ctrl_of(tau), qfrc_of(f)
      mk_model = m_load.replace(**plant.carried(free, load, k >= grasp)) if payload else m_load
      state = phys.advance(mk_model, state, ctrl, qfrc)
      qpos_after = phys.qv(state)[0]
      s = step.account(jnp, pl, s, q, qc, mk, wk, tau, sat, metrics)
      out = None
      if traces or win_k is not None:
        q_r, v_r = step.reading(jnp, pl, s, q, v, n_k)
      if win_k is not None:
        fig = figures(fig, q_r, v_r, qpos_after[qadr], qc, win_k)
      if traces:
        out = (q, v, qc, vc, ctrl, qfrc, qpos_after, q_r, v_r)
      return (state, s, fig), out

    fig0 = None if win is None else {k: jnp.zeros(len(tix)) for k in ("path", "grasp", "held", "held_v", "over")}
    carry0 = (x0, *_per_rollout((step.init(jnp, pl, phys.qv(x0)[0][qadr], lines), fig0), mask[0]))
    xs = (q_cmd, v_cmd, w, mask, jnp.arange(q_cmd.shape[0]), n_seq, offset, win)
    (_, s, fig), out = self._scan(control_step, carry0, xs, remat)
    n = jnp.maximum(mask.sum(), 1)
    dsat = jnp.zeros(s.nsat.shape) if s.ndrive is None else s.ndrive / n
    return s.crashed, s.err, out, s.peak, s.nsat / n, fig, dsat

  def _rollout(self, gains, q_cmd, v_cmd, w, mask, grasp=None, params=None, keys=None, hook=None, offset=None,
               win=None, *,
               tuned: tuple[int, ...], traces: bool, noise: bool = False, payload: bool = False,
               lines: tuple[int, int] = (1, 1), metrics: bool = False, remat: bool = False):
    if remat and traces:
      raise ValueError("traces are not kept in a rematerialised (gradient) rollout")
    idx = np.asarray(tuned)
    gains_all = jnp.broadcast_to(jnp.asarray(self.default_gains, jnp.float32),
                                 (gains.shape[0],) + self.default_gains.shape)
    gains_all = gains_all.at[:, idx].set(gains)
    # The MJX model and home state enter as compile-time constants, not arguments: XLA then folds
    # the model-dependent arithmetic (tree indices, inertias, masks); measured 1.55x faster here
    # than passing the model as a traced argument. Gains, commands and the perturbed plant
    # fields (`PlantParams`, when given) stay arguments.
    # the home state broadcast to the batch before the vmap (still a constant): with the law's
    # state marked per rollout inside it (`_per_rollout`), the control loop's scan is batched in one pass
    B = gains.shape[0]
    home = lambda d0: jax.tree.map(lambda x: jnp.broadcast_to(x, (B,) + x.shape), d0)
    if params is None:
      one = functools.partial(self._one, self.mjx_model, traces=traces, remat=remat, tuned=tuned)
      crashed, err, out = self._batched(jax.vmap(one), self.physics,
                                        (home(self.physics.start(self.mjx_data0)), gains_all, q_cmd, v_cmd, w, mask))
      peak = sat = fig = dsat = None
    else:
      m, d0, _, phys = self._perturbed[payload]
      one = functools.partial(self._one_plant, m, phys, traces=traces, noise=noise, payload=payload,
                              lines=lines, metrics=metrics, remat=remat, tuned=tuned)
      # hook and offset: None (an empty pytree) or batched like the rest
      crashed, err, out, peak, sat, fig, dsat = self._batched(
          jax.vmap(lambda *a: one(*a[:-1], hook=a[-1])), phys,
          (home(phys.start(d0)), gains_all, q_cmd, v_cmd, w, mask, grasp, params, keys, offset, win, hook))
      peak, sat, dsat = (peak[:, idx], sat[:, idx], dsat[:, idx]) if metrics else (None, None, None)
    joint_error = err[:, idx]
    reward = jnp.where(crashed, self.sim.crash_reward, -joint_error.sum(-1))
    tr = Traces(*out) if traces else None
    return RolloutResult(reward=reward, crashed=crashed, joint_error=joint_error, traces=tr,
                         peak_torque=peak, saturation=sat, figures=fig, drive_saturation=dsat)

  def _batched(self, f, phys: Physics, args):
    """`f(*args)` (a vmapped rollout, every leaf of `args` `[B, ...]`): at once, or with the chain
    step in tiles of up to `TILE` rollouts per device (`lax.map`; the tiles keep the batch's
    sharding: tile i takes rows i of every device's share)."""
    if phys.chain is None:
      return f(*args)
    B = jax.tree.leaves(args)[0].shape[0]
    n_dev = len(self.devices) if B % len(self.devices) == 0 else 1
    per = B // n_dev
    t = max(d for d in range(1, min(TILE, per) + 1) if per % d == 0)
    if t == per or 2 * t < TILE:
      return f(*args)
    n = per // t
    tiles = lambda x: jnp.moveaxis(x.reshape((n_dev, n, t) + x.shape[1:]), 1, 0).reshape((n, n_dev * t) + x.shape[1:])
    back = lambda x: jnp.moveaxis(x.reshape((n, n_dev, t) + x.shape[2:]), 0, 1).reshape((B,) + x.shape[2:])
    return jax.tree.map(back, jax.lax.map(lambda a: f(*a), jax.tree.map(tiles, args)))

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

  def rollout(self, gains, traj: Trajectories, joints=("J1", "J2"), traces: bool = False,
              params: plant.PlantParams | None = None, key=None, metrics: bool = False,
              hook: Hook | None = None, offset=None, gate: float | None = None) -> RolloutResult:
    """Simulates every gain set on its trajectory.

    Args:
      gains: `[B, J, 3]` (Kp, Ki, Kd) for the tuned `joints`; the other joints use
        the robot's defaults (with `SimSettings.pid`'s overrides). Units as in `pidtune.sim.law`.
      traj: B trajectories, or one trajectory used for every gain set.
      joints: thesis names of the tuned joints, e.g. `("J1", "J2")`.
      traces: also return the per-step `Traces` (memory grows as B * T).
      params: `PlantParams` over the full arm's model, each field `[B, ...]` or unbatched (every
        rollout the same); None: the nominal plant (`nominal_params`; for the ideal plant the
        model folded into the program as a constant, the fastest).
      key: a `jax.random.key` (or an int seed) split into one key per rollout, for sensor
        noise; default seed 0. Or B keys (typed, `[B]`), one per rollout as given.
      metrics: also return each tuned joint's peak torque and time at the torque bound.
      hook: a law override (`Hook`: its params' fields `[B, ...]`), or None.
      offset: `[B or 1, T, len(joints)]` added to the encoder's input of the tuned joints at each
        control step (the realistic plant only: a log's own noise, replayed), or None.
      gate: the goal time (s) of the gate's settle window: also return the gate's figures
        (`RolloutResult.figures`, `pidtune.sim.feasibility`), or None.

    Returns:
      A `RolloutResult` of numpy arrays. Work goes in chunks of `self.chunk_size` rollouts.

    Raises:
      ValueError: bad gains (shape, NaN, out of range), joints, plant parameters, or a
        batch-size mismatch.
    """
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
        params = plant.to_welded(params, self.full_arm.model, self.arm.model, self._cols)
      keys = self._keys(key, B)
      payload = plant.has_payload(params)
      self._build_perturbed(payload)
      noise = bool(np.any(params.q_noise_std > 0))
      lines = (int(params.sensor_delay.max()) + 1, int(params.actuator_delay.max()) + 1)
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
    put = lambda x, dtype=jnp.float32: jax.device_put(np.asarray(x, dtype), self._batch_sharding)
    parts = []
    for start in range(0, B, chunk):
      rows = np.arange(start, start + chunk).clip(max=B - 1)  # pad the last chunk by repetition
      t, c = sel[rows], self._cols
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
      res = self._jit(put(g[rows]), put(traj.q_cmd[t][..., c]), put(traj.v_cmd[t][..., c]),
                      put(w[t]), put(traj.mask[t], bool), *extra,
                      tuned=tuned, traces=traces, noise=noise, payload=payload, lines=lines, metrics=metrics)
      n = min(chunk, B - start)
      parts.append(jax.tree.map(lambda x: np.asarray(x)[:n], res))
    return jax.tree.map(lambda *xs: np.concatenate(xs), *parts)

  # ---- inside other jitted code (training) ---------------------------------------------------

  def traj_data(self, traj: Trajectories) -> dict:
    """The device arrays `reward_fn` gathers from: commands, trapezoid weights, masks and grasp
    steps `[N, ...]`."""
    w = trapezoid_weights(traj.mask, traj.dt)
    c = self._cols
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

  def reward_fn(self, joints, perturb: S.Perturbations | None = None, samples: int = 1,
                objective: str = "mean", remat: bool = False, gate=None):
    """A pure `(data, gains [B, J, 3], idx [B], key) -> (reward [B], crashed [B])` for use under
    jit. `key` (a `jax.random.key`) seeds the realistic plant's sensor noise and, with `perturb`,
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

    A batch larger than `self.chunk_size` is simulated `chunk_size` rollouts at a time
    (`lax.map` over chunks, the last padded by repetition), so the update's memory is bounded by
    the chunk, not by B, as in `rollout`. B <= chunk_size runs as one vmapped batch.
    `remat`: a function to differentiate (`jax.grad` with respect to the gains, `--tuner grad`):
    the control loop runs under `jax.checkpoint` in segments (`_scan`), so the backward pass's
    memory grows as sqrt(T), not T. A crashed rollout's reward (the constant crash reward) has a
    zero gradient.

    No host-side validation happens here: the caller produces gains inside their ranges.
    """
    S.check_scoring(perturb is not None, samples, objective)
    constrained = objective == "constrained"
    if constrained != (gate is not None):
      raise ValueError("the constrained objective needs the gate's (tolerances, limits), and only it takes them")
    tuned = tuple(self.arm.index(j) for j in G.check_joints(joints, self.arm))
    if constrained:
      from pidtune.sim.feasibility import torque_rating

      tol, limits = gate
      rating = jnp.asarray(torque_rating(self, joints), jnp.float32)
    n_dev = len(self.devices)
    chunk = self.chunk_size
    plant_path = self.realistic or perturb is not None or bool(self.sim.payload)
    if plant_path:
      nominal = self.nominal_params()
      payload = float(nominal.payload) > 0 if perturb is None else self.payload_range(perturb)[1] > 0
      noise = bool(np.any(nominal.q_noise_std > 0))
      lines = (int(nominal.sensor_delay) + 1 + (perturb.latency if perturb is not None and self.realistic else 0),
               int(nominal.actuator_delay) + 1)
      self._build_perturbed(payload)

    def params_of(key, n):
      if perturb is None:
        p = jax.tree.map(lambda a: jnp.broadcast_to(jnp.asarray(a), (n,) + np.shape(a)), nominal)
      else:
        p = self.sample_plants(key, n, perturb)
      return plant.to_welded(p, self.full_arm.model, self.arm.model, self._cols) if self.weld else p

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
      if n_dev > 1 and gains.shape[0] % n_dev == 0:
        batch = jax.lax.with_sharding_constraint(batch, self._batch_sharding)
      res = self._rollout(*batch, tuned=tuned, traces=False, remat=remat, **extra)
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

    return fn
