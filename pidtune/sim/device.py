"""The device side of a rollout: one rollout's control loop, on the ideal plant's nominal model
(`_one`) or on a perturbed or realistic plant (`_one_plant`), vmapped over a batch (`rollout`) and,
with the chain step, run in tiles (`batched`). The host side, which builds the models and feeds
the batch in chunks, is `pidtune.sim.rollout.Simulator`; these functions read its fields."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import sys
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

# mujoco-mjx prints "Failed to import warp" to *stdout* when the optional Warp backend is absent;
# that would corrupt `pidtune evaluate --json`. Swallow exactly those lines, pass anything else on.
with contextlib.redirect_stdout(io.StringIO()) as _out:
  from mujoco import mjx
for _line in _out.getvalue().splitlines():
  if not _line.startswith(("Failed to import warp", "Failed to import mujoco_warp")):
    print(_line, file=sys.stderr)

from pidtune.sim import chain as chain_step, law, plant, step

#: Rollouts per device that pidtune's chain step (`pidtune.sim.chain`) advances together: a larger
#: batch per device runs as `lax.map` over tiles of this size (the largest divisor of the batch up to
#: it). Every step's intermediates of a tile stay in the core's cache; measured on the thesis arm
#: (one device, 1024 rollouts in one call, 500 steps, the whole rollout, best of 3 alternating
#: rounds): tiles of 16 / 32 / 64 / 128 / 256 / 1024 ran 0.97 / 1.20 / 1.28 / 1.31 / 1.31 / 0.72x
#: `mjx.step` untiled (the bare step: 64 the best, 1.62x), which tiling does not speed up
#: (0.86-0.94x). `XLA_FLAGS="--xla_force_host_platform_device_count=1
#: --xla_cpu_use_fusion_emitters=false" python -m pidtune.studies.bench tiles 500 1024` measures it.
TILE = 64


class Static(NamedTuple):
  """A rollout's compile-time switches (`rollout`'s static argument): the tuned joints' indices,
  whether to keep per-step traces, draw encoder noise, carry a payload, the delay lines' lengths
  (the batch's largest delay + 1), the torque metrics, and a rematerialised (gradient) loop."""

  tuned: tuple
  traces: bool = False
  noise: bool = False
  payload: bool = False
  lines: tuple = (1, 1)
  metrics: bool = False
  remat: bool = False


class Inputs(NamedTuple):
  """A batch's arrays, each `[B, ...]`, None where not given: the gains, commands, trapezoid
  weights and mask; on a plant its grasp steps, `PlantParams` and noise key data; a law `Hook`,
  reading offsets `[T, J]` and the gate's per-step masks (`feasibility.windows`)."""

  gains: object
  q_cmd: object
  v_cmd: object
  w: object
  mask: object
  grasp: object = None
  params: object = None
  keys: object = None
  hook: object = None
  offset: object = None
  win: object = None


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
  throughout — the home state broadcast to the batch before the vmap (`rollout`), the
  law's state (and the gate's maxima) marked with this — it takes one. Measured (thesis arm,
  100 control steps, B 8, one device, a second simulator of the same settings, two alternating
  runs each): the trace of a rollout 2.1 -> 1.3 s (realistic) and 1.9 -> 1.2 s (ideal); its
  rewards equal to the bit and its speed inside the noise (ideal, B 256, 500 steps, 10
  alternating pairs: 229 k vs 229 k env-steps/s)."""
  return jax.tree.map(lambda x: jnp.where(batched, x, x), tree)


def _scatters(arm):
  """`(ctrl_of, qfrc_of)`: the controlled joints' torques `[J]` into `ctrl [nu]` and forces into
  `qfrc_applied [nv]`; the scatter is skipped when the joints already are in model order."""
  nu, nv = arm.model.nu, arm.model.nv
  aid, dadr = arm.act_id, arm.dof_adr
  ctrl_of = (lambda u: u) if np.array_equal(aid, np.arange(nu)) else (lambda u: jnp.zeros(nu).at[aid].set(u))
  qfrc_of = (lambda f: f) if np.array_equal(dadr, np.arange(nv)) else (lambda f: jnp.zeros(nv).at[dadr].set(f))
  return ctrl_of, qfrc_of

def _scan(unroll: int, control_step, carry0, xs, remat: bool):
  """The control loop over `xs = (q_cmd, v_cmd, w, mask, ...)`: one `lax.scan`, or with `remat`
  (a gradient through the rollout) a scan of ~sqrt(T) segments, each under `jax.checkpoint`, so
  the backward pass keeps ~2 sqrt(T) carries instead of T steps' intermediates. The padding up to
  whole segments holds the last command outside the motion (mask False, weight 0: nothing added)."""
  if not remat:
    return jax.lax.scan(control_step, carry0, xs, unroll=unroll)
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

def _plant(simulator, params=None, tuned=(), **drive) -> step.Plant:
  """The control step's constants of this simulator's arm (`step.constants`), as device arrays;
  `params` (`PlantParams`): the rollout's friction scale and delays; `tuned`: the tuned joints'
  indices, which the controller's terms apply to (`step.controller_terms`)."""
  terms = step.controller_terms(simulator.sim, simulator.arm, tuned)
  if params is None:
    return step.constants(jnp, simulator.arm, simulator.sim, terms=terms, **drive)
  return step.constants(jnp, simulator.arm, simulator.sim, jnp.asarray(simulator.arm.friction) * params.friction_scale,
                        sensor_delay=params.sensor_delay, actuator_delay=params.actuator_delay, terms=terms, **drive)

def gravity(simulator):
  """`g(q* [J]) -> [J]`: the gravity torque at a commanded pose (the other joints at home), zero
  velocity, on this simulator's nominal model (no payload, no perturbation: the controller's
  model of its arm) — MJX's recursive Newton-Euler (`mjx.rne`), as `mj_rne` gives it in C."""
  m, d0 = simulator.mjx_model, simulator.mjx_data0
  qadr, dadr = simulator.arm.qpos_adr, simulator.arm.dof_adr

  def g(qc):
    d = d0.replace(qpos=d0.qpos.at[qadr].set(qc), qvel=jnp.zeros_like(d0.qvel))
    d = mjx.com_pos(m, mjx.kinematics(m, d))
    d = d.replace(cvel=jnp.zeros_like(d.cvel), cdof_dot=jnp.zeros_like(d.cdof_dot))
    return mjx.rne(m, d).qfrc_bias[dadr]

  return g


def _one(simulator, m, x0, inp: "Inputs", st: "Static"):
  """One rollout of the ideal plant's nominal model (a compile-time constant): the fastest
  path, and the one the thesis reproduction's pinned rewards come from."""
  gains_all, q_cmd, v_cmd, w, mask = inp[:5]
  qadr, dadr = simulator.arm.qpos_adr, simulator.arm.dof_adr
  pl = _plant(simulator, tuned=st.tuned)
  grav = gravity(simulator) if pl.terms is not None and pl.terms.gravity is not None else None
  phys = simulator.physics
  ctrl_of, qfrc_of = _scatters(simulator.arm)

  def control_step(carry, x):
    state, s = carry
    qc, vc, wk, mk = x[:4]
    qpos, qvel = phys.qv(state)
    q, v = qpos[qadr], qvel[dadr]
    tau, f, _, s = step.control(jnp, pl, gains_all, s, law.Track(q, v, qc, vc), u_ff=None if grav is None else grav(qc))
    ctrl, qfrc = ctrl_of(tau), qfrc_of(f)
    state = phys.advance(m, state, ctrl, qfrc)
    # Outside the motion (mk False, w = 0) nothing is added, even if the padded tail went NaN.
    s = step.account(jnp, pl, s, q, qc, mk, wk)
    out = (q, v, qc, vc, ctrl, qfrc, phys.qv(state)[0], q, v) if st.traces else None
    return (state, s), out

  carry0 = (x0, _per_rollout(step.init(jnp, pl, phys.qv(x0)[0][qadr]), mask[0]))
  xs = (q_cmd, v_cmd, w, mask)
  (_, s), out = _scan(simulator.sim.unroll, control_step, carry0, xs, st.remat)
  return s.crashed, s.err, out


def _one_plant(simulator, m, phys, x0, inp: "Inputs", st: "Static"):
  """One rollout on a perturbed or realistic plant (`pidtune.simulator.step`, both plants; the ideal
  plant's nominal rollout is `_one`), its arrays `inp`, its switches `st`. `params`: this
  rollout's `PlantParams` over this simulator's (possibly welded) model; `grasp`: the step the payload is picked up at; `lines`:
  the static lengths of the sensor and actuator delay lines (the batch's largest delay + 1);
  `remat`: a gradient rollout (`_scan`), `tuned`: its straight-through joints (`law.quantize`);
  `hook`: a law override (`Hook`), or None; `offset`: `[T, J]` added to the encoder's input at
  each step (a log's own noise, replayed: `pidtune.identify.fit`), or None; `win`: the gate's
  per-step masks of this motion (`feasibility.windows`: path, grasp, held `[T]`, sign `[T, J]`
  over the tuned joints), whose running maxima of the errors the carry keeps, or None."""
  gains_all, q_cmd, v_cmd, w, mask, grasp, params, key, hook, offset, win = inp
  tuned, traces, noise, payload, lines, metrics, remat = st
  arm, sim = simulator.arm, simulator.sim
  qadr, dadr = arm.qpos_adr, arm.dof_adr
  dt = sim.ctrl_dt
  cols, J_full = simulator.cols, len(simulator.full_arm.names)
  lay = simulator.perturbed[payload][2]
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
  if simulator.realistic:
    # a gradient's straight-through rounding on the tuned joints (`law.quantize`)
    through = None if not remat else jnp.zeros(len(cols), bool).at[np.asarray(tuned)].set(True)
    pl = _plant(simulator, params, tuned, through=through, **step.drive_fields(jnp, arm, simulator.drives, dt, cols, params))
  else:
    pl = _plant(simulator, params, tuned)
  grav = gravity(simulator) if pl.terms is not None and pl.terms.gravity is not None else None
  law_hook = None if hook is None else functools.partial(hook.fn, hook.params, grasp)
  ctrl_of, qfrc_of = _scatters(simulator.arm)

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
    hook_k = None if law_hook is None else (lambda e, u, h: law_hook(k, e, u, h))  # bound to its step
    tau, f, sat, s = step.control(jnp, pl, gains_all, s, law.Track(q, v, qc, vc), n_k, hook_k,
                                  None if grav is None else grav(qc))
    ctrl, qfrc = ctrl_of(tau), qfrc_of(f)
    mk_model = m_load.replace(**plant.carried(free, load, k >= grasp)) if payload else m_load
    state = phys.advance(mk_model, state, ctrl, qfrc)
    qpos_after = phys.qv(state)[0]
    s = step.account(jnp, pl, s, q, qc, mk, wk, (tau, sat) if metrics else None)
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
  (_, s, fig), out = _scan(simulator.sim.unroll, control_step, carry0, xs, remat)
  n = jnp.maximum(mask.sum(), 1)
  dsat = jnp.zeros(s.nsat.shape) if s.ndrive is None else s.ndrive / n
  return s.crashed, s.err, out, s.peak, s.nsat / n, fig, dsat

def _per_copy(simulator, nominal: bool, st: "Static"):
  """One rollout as a jitted function of `(home state, Inputs)`, made once per simulator, plant
  path (`nominal`: the ideal plant's `_one`, else `_one_plant`) and `st`, and kept on the
  simulator: `vmap` of it traces the Python of one rollout once, whatever the batch size, and a
  second batch size (a training update's batch and its validation's, a tuner's and the gate's)
  only batches the jaxpr again. XLA inlines the call: the program and its numbers are the same
  (checked bit for bit, traces and metrics included, both plants). Measured (thesis arm,
  realistic plant, the apple's motion, one process): a second batch size's trace 9.3 -> 5.6 s."""
  memo = simulator.__dict__.setdefault("_per_copy", {})
  if (nominal, st) not in memo:
    if nominal:
      one = lambda x0, i: _one(simulator, simulator.mjx_model, x0, i, st)
    else:
      m, _, _, phys = simulator.perturbed[st.payload]
      one = lambda x0, i: _one_plant(simulator, m, phys, x0, i, st)
    memo[nominal, st] = jax.jit(one)
  return memo[nominal, st]


def rollout(simulator, inp: "Inputs", st: "Static") -> RolloutResult:
  """The batch `inp` (`[B, ...]` each, `inp.gains` the tuned joints' `[B, J, G]`) on `simulator`'s
  model (jit this with `st` static): the ideal plant's nominal rollout where `inp.params` is None,
  else the plant's (`inp.params`, `PlantParams` over the simulator's model)."""
  if st.remat and st.traces:
    raise ValueError("traces are not kept in a rematerialised (gradient) rollout")
  idx = np.asarray(st.tuned)
  gains = inp.gains
  gains_all = jnp.broadcast_to(jnp.asarray(simulator.default_gains, jnp.float32),
                               (gains.shape[0],) + simulator.default_gains.shape)
  inp = inp._replace(gains=gains_all.at[:, idx].set(gains))
  # The MJX model and home state enter as compile-time constants, not arguments: XLA then folds
  # the model-dependent arithmetic (tree indices, inertias, masks); measured 1.55x faster here
  # than passing the model as a traced argument. Gains, commands and the perturbed plant
  # fields (`PlantParams`, when given) stay arguments.
  # the home state broadcast to the batch before the vmap (still a constant): with the law's
  # state marked per rollout inside it (`_per_rollout`), the control loop's scan is batched in one pass
  B = gains.shape[0]
  home = lambda d0: jax.tree.map(lambda x: jnp.broadcast_to(x, (B,) + x.shape), d0)
  one = _per_copy(simulator, inp.params is None, st)
  # every input laid out the same way, whoever built it (a tuner's jitted objective, the host's
  # device_put): one rollout's arguments then have the same types, sharding included, and its
  # trace (`_per_copy`) is reused
  lay = simulator.batch_sharding if B % len(simulator.devices) == 0 else simulator.replicated
  if inp.params is None:
    phys, d0 = simulator.physics, simulator.mjx_data0
  else:
    _, d0, _, phys = simulator.perturbed[st.payload]
  # hook, offset and win: None (an empty pytree) or batched like the rest
  args = jax.lax.with_sharding_constraint((home(phys.start(d0)), inp), lay)
  if inp.params is None:
    crashed, err, out = batched(jax.vmap(one), phys, args, simulator.devices)
    peak = sat = fig = dsat = None
  else:
    crashed, err, out, peak, sat, fig, dsat = batched(jax.vmap(one), phys, args, simulator.devices)
    peak, sat, dsat = (peak[:, idx], sat[:, idx], dsat[:, idx]) if st.metrics else (None, None, None)
  joint_error = err[:, idx]
  reward = jnp.where(crashed, simulator.sim.crash_reward, -joint_error.sum(-1))
  tr = Traces(*out) if st.traces else None
  return RolloutResult(reward=reward, crashed=crashed, joint_error=joint_error, traces=tr,
                       peak_torque=peak, saturation=sat, figures=fig, drive_saturation=dsat)


def batched(f, phys: Physics, args, devices):
  """`f(*args)` (a vmapped rollout, every leaf of `args` `[B, ...]`): at once, or with the chain
  step in tiles of up to `TILE` rollouts per device (`lax.map`; the tiles keep the batch's
  sharding: tile i takes rows i of every device's share)."""
  if phys.chain is None:
    return f(*args)
  B = jax.tree.leaves(args)[0].shape[0]
  n_dev = len(devices) if B % len(devices) == 0 else 1
  per = B // n_dev
  t = max(d for d in range(1, min(TILE, per) + 1) if per % d == 0)
  if t == per or 2 * t < TILE:
    return f(*args)
  n = per // t
  tiles = lambda x: jnp.moveaxis(x.reshape((n_dev, n, t) + x.shape[1:]), 1, 0).reshape((n, n_dev * t) + x.shape[1:])
  back = lambda x: jnp.moveaxis(x.reshape((n, n_dev, t) + x.shape[2:]), 0, 1).reshape((B,) + x.shape[2:])
  return jax.tree.map(back, jax.lax.map(lambda a: f(*a), jax.tree.map(tiles, args)))

