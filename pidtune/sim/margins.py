"""Stability margins of the tuned loop: pidtune's own control step (`pidtune.sim.step.control`)
linearised, closed on a linear model of each joint's link at a pose, and its loop gain's frequency
response per joint — phase, gain and delay margin, crossover and closed-loop bandwidth — for a
batch of gain sets, worst over the poses and plants given.

What is linearised is the loop as pidtune simulates it, so every controller kind the simulator has
gets its margins from one place: the host PID (ideal or realistic plant, effort or velocity
interface, the controller's terms), a series-elastic drive's torque loop, a HEBI module's cascade.

    controller   (s_k, q_k, v_k, n_k) -> (s_k+1, tau_k)   `step.control` at rest at the pose with
                 each spring deflected to hold the link's gravity torque (`Loops`), its Jacobians
                 by forward-mode AD in float64; `n_k` the encoder's input (the noise input), its
                 rounding passed straight through (`law.quantize`'s `through`) and its step made
                 negligible (`FINE_LSB`), the Coulomb friction left out (docs/margins.md: its
                 smoothing is a simulation constant, and a loop must not count on it), tau_k the
                 torque on the link held over the period (ctrl x gear + the drive's spring torque)
    link         per joint, the others held: inertia I = M[j, j] at the pose (armature included),
                 damping b, stiffness k = the joint's spring + d(qfrc_bias)/dq (gravity's slope),
                 stepped `substeps` times per period as MuJoCo's Euler integrator does (damping
                 implicit: a = (tau - b v - k q) / (I + h b), v += h a, q += h v)

The loop is broken where its one signal is (`BREAK`): on the realistic plant at the joint's
encoder (the reading replaced by an outside signal; every loop that reads that encoder — the host
PID, a drive's velocity loop, a HEBI module's position and velocity loops — is open there, the
drive's effort sensing on its spring stays closed); on the ideal plant, which reads position and
velocity apart, at the torque into the link. L(z) is the return ratio there (L > 0 for the usual
negative feedback); the margins are python-control's definitions (`stability_margins`, tested
against it): the phase margin 180 deg + angle L at |L| = 1, the gain margin 1 / |L| where the phase
crosses -180 deg (of several crossings the one nearest 0 each), the delay margin PM / w_c (s), the
closed-loop bandwidth the first frequency where |L / (1 + L)| falls below -3 dB. `stable`: every
eigenvalue of the closed loop inside the unit circle (the truth where a margin reads ambiguously:
an open loop with its own unstable poles, several crossings).

Not in the model: the other joints' motion (their coupling through the mass matrix), the payload
unless the plant carries it, and anything that only exists at large signals (saturation, the
encoder's steps, the friction's relay): margins speak of small motions about the pose.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from pidtune import settings as S
from pidtune.sim import law, step

#: Where the loop is broken, by plant (see the module docstring).
BREAK = {"realistic": "encoder", "ideal": "torque"}
#: The State fields that carry the loop's dynamics (the others count or flag).
DYNAMIC = ("i_term", "q_s", "v_s", "hq", "hv", "hu", "tau", "theta_m", "omega_m", "v_d", "drive", "hc", "vi")
#: The control step's inputs the loop is linearised in, in `Loops`' order: the link's position and
#: velocity (about rest at the pose), the encoder's input, the position and velocity commands.
INPUTS = ("q", "v", "n", "r", "rv")
#: Frequencies of the response: log-spaced from `F_LOW` (Hz) to the Nyquist frequency.
N_FREQ, F_LOW = 400, 0.05


@dataclasses.dataclass(frozen=True)
class Linear:
  """One joint's loop, linear, for a batch of gain sets: the controller `(S_s [B, n, n], S_u [B, n,
  3], T_s [B, n], T_u [B, 3])` with inputs (encoder input, link position, link velocity) — the
  link position's own column holds only its mechanical paths (a spring's), the reading's in the
  first — and the link `(Phi [P, 2, 2], Gam [P, 2])` per pose; `dt` the control period."""

  S_s: np.ndarray
  S_u: np.ndarray
  T_s: np.ndarray
  T_u: np.ndarray
  Phi: np.ndarray
  Gam: np.ndarray
  dt: float
  where: str
  #: the position command's input (its offset from the pose): `S_r [B, n]`, `T_r [B]` (the step
  #: response's; None where not linearised)
  S_r: np.ndarray | None = None
  T_r: np.ndarray | None = None
  #: the velocity command's input, alike (a planned motion's feed-forward; 0 in a set-point step)
  S_rv: np.ndarray | None = None
  T_rv: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class Margins:
  """Per gain set and tuned joint `[B, J]`, worst over the poses (and plants): phase margin (deg),
  gain margin (dB; inf where the phase never crosses -180 deg), delay margin (s), gain crossover
  and closed-loop bandwidth (Hz), closed-loop stability; `where` the loop's break."""

  phase: np.ndarray
  gain_db: np.ndarray
  delay: np.ndarray
  crossover_hz: np.ndarray
  bandwidth_hz: np.ndarray
  stable: np.ndarray
  joints: tuple
  where: str
  #: `[B]`: every pose's operating point under gravity found (else linearised at rest, unloaded)
  loaded: np.ndarray | None = None
  #: `[B, J]`, with the curves only (`margins(response=True)`): the set-point step's overshoot (a
  #: share of the step) and 2 % settling time (s), worst over the poses and plants (nan: unstable,
  #: or not settled within `STEP_TIME`)
  overshoot: np.ndarray | None = None
  settle: np.ndarray | None = None

  def row(self, b: int) -> dict:
    """Gain set `b`'s figures per joint, JSON-ready (inf and nan as None)."""
    f = lambda x: None if not np.isfinite(x) else round(float(x), 4)
    out = {j: {"phase_margin_deg": f(self.phase[b, i]), "gain_margin_db": f(self.gain_db[b, i]),
               "delay_margin_ms": f(1e3 * self.delay[b, i]), "crossover_hz": f(self.crossover_hz[b, i]),
               "bandwidth_hz": f(self.bandwidth_hz[b, i]), "stable": bool(self.stable[b, i])}
           for i, j in enumerate(self.joints)}
    if self.overshoot is not None:
      for i, j in enumerate(self.joints):
        out[j].update(step_overshoot=f(self.overshoot[b, i]), step_settle_s=f(self.settle[b, i]))
    return out


def link_constants(arm, model: mujoco.MjModel, pose: np.ndarray) -> dict:
  """Each joint's link at `pose` `[J_all]` (the arm's joints; the rest of the model at home), at
  rest, the other joints held: `inertia` M[j, j] (armature included), `damping`, `stiffness` (the
  joint's spring + d(qfrc_bias)/dq, gravity's slope, by a central difference of 1e-6 rad) and
  `bias` (qfrc_bias: the torque that holds the link against gravity), each `[J_all]`."""
  d = mujoco.MjData(model)
  mujoco.mj_resetDataKeyframe(model, d, model.key(arm.robot.home).id)
  d.qpos[arm.qpos_adr], d.qvel[:] = pose, 0.0
  mujoco.mj_forward(model, d)
  from pidtune.robots.arm import inertia_diagonal

  dofs = np.asarray(arm.dof_adr, int)
  bias = d.qfrc_bias[dofs].copy()
  inertia = inertia_diagonal(model, d, dofs)
  slope = np.empty(len(dofs))
  eps = 1e-6
  for i, (dof, qadr) in enumerate(zip(dofs, arm.qpos_adr)):
    f = []
    for sgn in (1, -1):
      d.qpos[arm.qpos_adr] = pose
      d.qpos[qadr] += sgn * eps
      mujoco.mj_forward(model, d)
      f.append(d.qfrc_bias[dof])
    slope[i] = (f[0] - f[1]) / (2 * eps)
  springs = model.jnt_stiffness[model.dof_jntid[dofs]]
  return dict(inertia=inertia, damping=model.dof_damping[dofs].copy(), stiffness=springs + slope, bias=bias)


def _euler(xp, q, v, tau, lc: dict, h: float, substeps: int):
  """The link over one period under the held torque `tau` (MuJoCo's Euler: damping implicit),
  about the pose (q, v its deviation), gravity's torque and slope included."""
  m_eff = lc["inertia"] + h * lc["damping"]
  for _ in range(substeps):
    a = (tau - lc["bias"] - lc["stiffness"] * q - lc["damping"] * v) / m_eff
    v = v + h * a
    q = q + h * v
  return q, v


def link(lc: dict, j: int, h: float, substeps: int) -> tuple[np.ndarray, np.ndarray]:
  """`(Phi [2, 2], Gam [2])`: joint `j`'s link (`link_constants`) over one control period,
  torque held: the linear map of `_euler`."""
  one = {k: v[j] for k, v in lc.items()}
  one["bias"] = 0.0
  cols = [_euler(np, *x0, 0.0, one, h, substeps) for x0 in ((1.0, 0.0), (0.0, 1.0))]
  Phi = np.array(cols).T
  Gam = np.array(_euler(np, 0.0, 0.0, 1.0, one, h, substeps))
  return Phi, Gam


#: The encoder's step while linearising (rad): its rounding made negligible, so the law is
#: linearised on its continuous values (the derivative passes straight through in any case).
FINE_LSB = 1e-12


def _plant(arm, sim, params, tuned):
  from pidtune.sim.reference import plant_setup

  m, _, pl, lines = plant_setup(arm, sim, params, tuned)
  J = len(arm.names)
  pl = pl._replace(friction=np.zeros(J))
  if pl.realistic:
    pl = pl._replace(through=np.ones(J, bool), lsb=np.full(J, FINE_LSB))
    if pl.hebi is not None:
      pl = pl._replace(hebi=pl.hebi._replace(lsb=np.full(len(pl.on_drive), FINE_LSB)))
  # copies of their own: the plant shares numpy arrays with the robot (read-only, cached), which a
  # float32 program traced in this process may have made constants of, and JAX keeps a converted
  # constant per array: reused in this float64 program it fails to lower (measured: `pidtune
  # export`'s gate after its rollouts)
  import jax

  pl = jax.tree.map(lambda a: np.array(a) if isinstance(a, np.ndarray) and a.dtype.kind == "f" else a, pl)
  return m, pl, lines


#: The plant's delays (control periods): arguments of a linearisation, not part of its structure
#: (a delay reads its line's entry that many steps back, however long the line: `SPARE_LINES`).
DELAYS = ("sensor_delay", "actuator_delay")
#: Periods of delay a `Loops`' lines hold beyond its own plant's: the gate's and the search's
#: perturbed latency (+-1 period about the nominal) then linearise on the nominal's compiled program.
SPARE_LINES = 1


def _split(pl):
  """`(floats, rebuild, structure, delays)` of a plant: its float arrays (what a perturbed plant
  changes: masses, armatures, springs, gains of the drives), a function `rebuild(floats, delays)`
  of the plant, the rest (index arrays, flags: what a compiled program keeps) as a hashable key,
  and its delays `[2]` (`DELAYS`: arguments too)."""
  import jax

  delays = np.array([int(getattr(pl, f)) for f in DELAYS], np.int32)
  leaves, treedef = jax.tree.flatten(pl._replace(**{f: 0 for f in DELAYS}))
  is_f = [isinstance(a, np.ndarray) and a.dtype.kind == "f" for a in leaves]
  floats = [a for a, f in zip(leaves, is_f) if f]

  def rebuild(fl, dl):
    it = iter(fl)
    return treedef.unflatten([next(it) if f else a for a, f in zip(leaves, is_f)])._replace(
        **{f: dl[i] for i, f in enumerate(DELAYS)})

  key = (treedef, tuple((np.asarray(a).dtype.str, np.asarray(a).shape, np.asarray(a).tobytes()) if not f else
                        (a.dtype.str, a.shape) for a, f in zip(leaves, is_f)))
  return floats, rebuild, key, delays


class Loops:
  """The linearisation of one plant structure's loops, compiled once (`pidtune.sim.step.control`
  at each pose's loaded operating point, its Jacobians): `jacobians(gains_all, poses, params)` for
  any gain sets of one batch size and any plant of this structure (`structure`: the same drives;
  a perturbed plant's masses, armatures, springs and delays are arguments, up to `SPARE_LINES`
  periods more delay than its own plant's) reuses the compiled program (a tuner asks it once a
  generation).

  The operating point: at rest at the pose, each spring deflected to hold the link's gravity
  torque (`deflection`). The law is linear in every other state while no clamp or limit is
  reached (the PID and a module's loops, the delays, the filters, the torque loop, the motor's
  PWM law), so its Jacobians there are those at the loop's loaded equilibrium: only the hardening
  spring's tangent k0 + 3 c d^2 depends on where the loop sits."""

  def __init__(self, arm, sim: S.SimSettings, tuned, params=None):
    import jax
    import jax.numpy as jnp
    from jax.flatten_util import ravel_pytree

    self.arm, self.sim, self.tuned = arm, sim, tuple(tuned)
    #: built on the nominal plant (`jacobians(params=None)` is the nominal's)
    self.nominal = params is None
    m, pl, lines = _plant(arm, sim, params, tuned)
    lines = tuple(n + SPARE_LINES for n in lines)
    self.model, self._pl, self._lines = m, pl, lines
    floats, rebuild, self.structure, _ = _split(pl)
    J = len(arm.names)
    gear = np.array(m.actuator_gear[arm.act_id, 0])
    self.h, n_sub = float(m.opt.timestep), sim.substeps
    feed = pl.terms is not None and pl.terms.gravity is not None  # the gravity feed-forward at the command
    with jax.enable_x64(True):
      s_init = lambda plx, pose: step.init(jnp, plx, pose, lines)
      dyn = lambda s: {f: getattr(s, f) for f in DYNAMIC if getattr(s, f) is not None}
      flat0, unravel = ravel_pytree(dyn(s_init(pl, jnp.zeros(J))))

    def ctrl(plx, g, pose, lc, x, u):
      """The control step from state `x` with the inputs `u [5, J]` (INPUTS: link position and
      velocity about rest at the pose, encoder input, position and velocity command)."""
      q, v, n, r, rv = u
      s = s_init(plx, pose)._replace(**unravel(x))
      u_ff = lc["bias"] if feed else None
      tau, f, _, s2 = step.control(jnp, plx, g, s, law.Track(pose + q, v, pose + r, rv), n, None, u_ff)
      return ravel_pytree(dyn(s2))[0], gear * tau + f

    def at(fl, dl, g, pose, lc, delta):
      plx = rebuild(fl, dl)
      s = s_init(plx, pose)
      if s.theta_m is not None:  # the spring holding the link against gravity
        s = s._replace(theta_m=s.theta_m + delta[pl.spring])
      if s.drive is not None:
        s = s._replace(drive=s.drive._replace(theta=s.drive.theta + delta[pl.on_drive]))
      x = ravel_pytree(dyn(s))[0]
      return jax.jacfwd(lambda *a: ctrl(plx, g, pose, lc, *a), argnums=(0, 1))(x, jnp.zeros((len(INPUTS), J)))

    self._run = jax.jit(jax.vmap(jax.vmap(at, in_axes=(None, None, 0, None, None, None)),
                                 in_axes=(None, None, None, 0, 0, 0)))

  @staticmethod
  def _peak(pl) -> np.ndarray:
    """Each joint's torque limit (a HEBI module's: its motor's stall torque)."""
    peak = np.asarray(pl.u_max, np.float64).copy()
    if pl.on_drive is not None:
      from pidtune.sim import hebi

      peak[pl.on_drive] = np.asarray(hebi.stall_torque(pl.hebi.motor))
    return peak

  def deflection(self, bias: np.ndarray, pl=None) -> tuple[np.ndarray, np.ndarray]:
    """`(delta [J], held [J])`: each spring's deflection whose torque k0 d + c d^3 holds the link's
    gravity torque `bias` (0 where a joint has no spring), and whether it can (the torque within
    the drive's peak; else the spring is left at rest, unloaded); `pl` the plant (default this
    one's nominal)."""
    pl = self._pl if pl is None else pl
    top = self._peak(pl)
    delta, held = np.zeros(len(bias)), np.ones(len(bias), bool)
    for idx, k0, c, peak in ((pl.spring, pl.k0, pl.c, pl.u_peak),
                             (pl.on_drive, None if pl.hebi is None else pl.hebi.k0,
                              None if pl.hebi is None else pl.hebi.c, None)):
      if idx is None:
        continue
      for i, j in enumerate(idx):
        t, k, cc = float(bias[j]), float(np.asarray(k0)[i]), float(np.asarray(c)[i])
        lim = float(top[j]) if peak is None else float(np.asarray(peak)[i])
        if abs(t) > lim:
          held[j] = False
          continue
        d = t / k
        for _ in range(50):  # Newton on k d + c d^3 = t (monotone: k, c >= 0)
          d -= (k * d + cc * d**3 - t) / (k + 3 * cc * d * d)
        delta[j] = d
    return delta, held

  def plant(self, params):
    """`(model, plant)` of the plant `params` (None: this one's nominal; a `PlantParams`, or the
    `(model, plant, lines)` `_plant` built of one), checked to be of this `structure` (ValueError
    naming what differs: a delay past these loops' lines, say, needs `Loops` of its own)."""
    if params is None:
      return self.model, self._pl
    m, pl, lines = params if isinstance(params, tuple) else _plant(self.arm, self.sim, params, self.tuned)
    if _split(pl)[2] != self.structure or not self.holds(lines):
      raise ValueError(f"a plant of another structure (delay lines {lines}, these loops' {self._lines}): "
                       f"its own Loops (margins.margins groups plants by structure)")
    return m, pl

  def holds(self, lines) -> bool:
    """Whether a plant whose delays need `lines` fits these loops' delay lines."""
    return all(n <= mine for n, mine in zip(lines, self._lines))

  def jacobians(self, gains_all: np.ndarray, poses: np.ndarray, params=None) -> dict:
    """The controller's Jacobians at each pose's loaded operating point for gain sets `gains_all
    [B, J_all, G]` on the plant `params` (one of this structure, as `plant` takes it; None: the nominal):
    `{"S_s", "S_n", "S_q", "S_v", "S_r", "S_rv" [P, B, N, ...], "T_s", "T_n", "T_q", "T_v", "T_r",
    "T_rv" [P, B, J_all, ...]}` (`r` the position command's offset from the pose, `rv` the velocity
    command) over the flat dynamic state
    (`DYNAMIC`); `"loaded" [P, B]` whether every tuned joint's spring can hold the pose against
    gravity (else that spring is left at rest, unloaded); `"links"` each pose's `link_constants`;
    `"h"` the physics step."""
    import jax
    import jax.numpy as jnp

    m, pl = self.plant(params)
    poses = np.atleast_2d(poses)
    links = [link_constants(self.arm, m, np.asarray(p, np.float64)) for p in poses]
    held = [self.deflection(lc["bias"], pl) for lc in links]
    # the gain sets and the poses padded (by repetition) to a few sizes (`padded`): a tuner's
    # generation, the gate's pair, a report's one set then share one compiled program
    B, P = len(gains_all), len(poses)
    rows, at = np.minimum(np.arange(padded(B)), B - 1), np.minimum(np.arange(padded(P)), P - 1)
    with jax.enable_x64(True):
      floats, _, _, delays = _split(pl)
      fl = [jnp.asarray(a, jnp.float64) for a in floats]
      lc = {k: jnp.asarray(np.stack([x[k] for x in links])[at]) for k in links[0]}
      jx, jt = jax.tree.map(lambda a: np.asarray(a)[:P, :B],
                            self._run(fl, jnp.asarray(delays), jnp.asarray(np.asarray(gains_all)[rows], jnp.float64),
                                      jnp.asarray(poses[at], jnp.float64), lc,
                                      jnp.asarray(np.stack([d for d, _ in held])[at])))
    ok = np.stack([np.broadcast_to(h[list(self.tuned)].all(), (len(gains_all),)) for _, h in held])
    (S_s, S_u), (T_s, T_u) = jx, jt  # d/du [P, B, N | J, 5, J]: split by input
    out = dict(S_s=S_s, T_s=T_s, loaded=ok, links=links, h=self.h)
    for i, name in enumerate(INPUTS):
      out[f"S_{name}"], out[f"T_{name}"] = S_u[..., i, :], T_u[..., i, :]
    return out


def padded(n: int) -> int:
  """The batch size `n` gain sets or poses are linearised at: the least of 4, 6, 8, 12, 16, 24, ...
  (2^k and 3 x 2^k) not below `n` (above 4, at most half as much work again; each size its own
  compile)."""
  size = 4
  while size < n:
    size = size * 3 // 2 if size & (size - 1) == 0 else size * 4 // 3
  return size


def loops_for(holder, arm, sim: S.SimSettings, tuned) -> dict:
  """The `Loops` cache of the joints `tuned` (indices into `arm.names`) for `margins`: `{structure:
  Loops}`, the nominal plant's built at once, others as `margins` meets them; one per `holder` (a
  `Problem`, a `Simulator`: the object whose arm and settings these are), kept in its
  `__dict__`."""
  cache = holder.__dict__.setdefault("_margin_loops", {})
  key = tuple(int(j) for j in tuned)
  if key not in cache:
    lp = Loops(arm, sim, key)
    cache[key] = {(lp.structure, lp._lines): lp}
  return cache[key]


def _loops_of(cache: dict, arm, sim, tuned, params, built=None) -> Loops:
  """The `Loops` in `cache` whose structure is `params`' plant's (`built`: that plant as `_plant`
  built it; built and kept where none is)."""
  if params is None:
    for lp in cache.values():
      if lp.nominal:
        return lp
  _, pl, lines = built if built is not None else _plant(arm, sim, params, tuned)
  structure = _split(pl)[2]
  for lp in cache.values():  # a plant of this structure whose delays fit an existing Loops' lines
    if lp.structure == structure and lp.holds(lines):
      return lp
  lp = Loops(arm, sim, tuned, params)
  cache[structure, lp._lines] = lp
  return lp


#: The most poses the margins are taken at (`sample_poses`): their cost grows with the poses, a
#: tuner asks every generation, and a task's many motions pass through nearby poses.
MAX_POSES = 20


def sample_poses(traj, per_motion: int = 5, limit: int = MAX_POSES) -> np.ndarray:
  """`[P, J_all]`: `per_motion` commanded poses of each of `traj`'s motions, evenly spaced from its
  start to its end (the margins' linearisation points); of more than `limit`, `limit` evenly
  spaced."""
  out = []
  for i in range(len(traj)):
    steps = np.flatnonzero(traj.mask[i])
    out.append(traj.q_cmd[i, steps[np.linspace(0, len(steps) - 1, max(1, per_motion)).round().astype(int)]])
  poses = np.concatenate(out)
  return poses if len(poses) <= limit else poses[np.linspace(0, len(poses) - 1, limit).round().astype(int)]


def full_gains(defaults, cols, gains) -> np.ndarray:
  """`[B, J_all, G]`: gain sets `gains [B, J, G]` of the joints at `cols` among every controlled
  joint's `defaults [J_all, G]`."""
  g = np.asarray(gains, np.float64)
  full = np.repeat(np.asarray(defaults, np.float64)[None], len(g), 0)
  full[:, list(cols)] = g
  return full


def _pattern(c: dict) -> dict:
  """The Jacobians' nonzeros, the union over the poses and the batch, once for every joint: the
  state's `A [N, N]`, each input's `[N, J_all]` (the encoder, the link, the commands) and the
  torque's `out [J_all, N]`."""
  nz = lambda a: np.any(a > 0, axis=(0, 1)) | np.any(a < 0, axis=(0, 1))  # a NaN is no path
  inputs = nz(c["S_q"]) | nz(c["S_v"]) | nz(c["S_n"]) | nz(c["S_r"]) | nz(c["S_rv"])
  return dict(A=nz(c["S_s"]), inputs=inputs, out=nz(c["T_s"]))


def _states_of(pat: dict, j: int) -> np.ndarray:
  """The flat state's indices in joint `j`'s loop (`_pattern`'s nonzeros): reached from its inputs
  (the encoder, the link, the position command: the step response's) and reaching its torque."""
  A = pat["A"]
  fwd, back = pat["inputs"][:, j].copy(), pat["out"][j].copy()
  for _ in range(A.shape[0]):
    fwd, back = fwd | np.any(A[:, fwd], axis=1), back | np.any(A[back, :], axis=0)
  return np.flatnonzero(fwd & back)


def linear(loops: Loops, gains_all, poses, params=None) -> tuple[dict[int, list[Linear]], np.ndarray]:
  """`({joint: [Linear per pose]}, loaded [P, B])`: each of `loops`' tuned joints' loop at each
  pose's operating point (`Loops.jacobians`) on the plant `params` (None: the loops' own)."""
  c = loops.jacobians(gains_all, poses, params)
  sim = loops.sim
  out, pat = {}, _pattern(c)
  for j in loops.tuned:
    idx = _states_of(pat, j)
    out[j] = []
    for p, lc in enumerate(c["links"]):
      S_s = c["S_s"][p][:, idx][:, :, idx]
      cols = lambda a: a[p][:, idx, j]
      S_n, S_q, S_v = cols(c["S_n"]), cols(c["S_q"]), cols(c["S_v"])
      T_s = c["T_s"][p][:, j, idx]
      T_n, T_q, T_v = c["T_n"][p][:, j, j], c["T_q"][p][:, j, j], c["T_v"][p][:, j, j]
      # the reading's path apart from the position's mechanical ones: reading = q + n
      S_u = np.stack([S_n, S_q - S_n, S_v], axis=-1)
      T_u = np.stack([T_n, T_q - T_n, T_v], axis=-1)
      Phi, Gam = link(lc, j, c["h"], sim.substeps)
      out[j].append(Linear(S_s, S_u, T_s, T_u, Phi[None], Gam[None], sim.ctrl_dt, BREAK[sim.plant],
                           S_r=cols(c["S_r"]), T_r=c["T_r"][p][:, j, j], S_rv=cols(c["S_rv"]),
                           T_rv=c["T_rv"][p][:, j, j]))
  return out, c["loaded"]


def frequencies(dt: float, n: int = N_FREQ) -> np.ndarray:
  """The response's frequencies (rad/s): log-spaced from F_LOW Hz to just below Nyquist."""
  return 2 * np.pi * np.logspace(np.log10(F_LOW), np.log10(0.999 / (2 * dt)), n)


def controller_response(S: np.ndarray, U: np.ndarray, T: np.ndarray, D: np.ndarray, z: np.ndarray) -> np.ndarray:
  """K(z) = T (z I - S)^-1 U + D `[B, W, k]` of a batch of discrete systems `S [B, n, n]`, `U [B,
  n, k]`, `T [B, n]`, `D [B, k]` at the points `z [W]`. Each S is brought to its complex Schur
  form S = Q R Q^H once (scipy's LAPACK `gees`; unlike an eigenbasis it is well conditioned for the
  defective S a delay line makes: a Jordan block at 0), then every point's system (z I - R) x =
  Q^H U is back-substituted, n vector steps over the batch and the points together: per point
  O(n^2) where a dense solve is O(n^3) (the 7-state HEBI loop: 8.1 s -> see docs/margins.md). A
  system met again in the batch is computed once, equal to the bit (`_controller_response`)."""
  B, n = S.shape[:2]
  if n == 0:
    return np.broadcast_to(D[:, None, :], (B, len(z), D.shape[-1])).astype(complex)
  # a system met again (the batch's candidates that differ only in another joint's gains, a pose
  # this loop does not depend on) is computed once: equal to the bit, as every row is computed alone
  rows = np.ascontiguousarray(np.concatenate([a.reshape(B, -1) for a in (S, U, T, D)], axis=1))
  _, first, back = np.unique(rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1])))[:, 0],
                             return_index=True, return_inverse=True)
  if len(first) < B:
    return _controller_response(S[first], U[first], T[first], D[first], z)[back.reshape(-1)]
  return _controller_response(S, U, T, D, z)


def _controller_response(S, U, T, D, z):
  """`controller_response` of every row as given (no row deduplicated)."""
  from scipy.linalg import schur

  B, n = S.shape[:2]
  R = np.empty((B, n, n), complex)
  Q = np.empty((B, n, n), complex)
  for b in range(B):
    R[b], Q[b] = schur(S[b], output="complex")
  rhs = np.einsum("bnm,bnk->bmk", Q.conj(), U)  # Q^H U   [B, n, k]
  c = np.einsum("bn,bnm->bm", T, Q)  # T Q              [B, n]
  # the row y = c (z I - R)^-1, forward: y_i (z - R_ii) = c_i + sum_{m<i} y_m R_mi
  y = np.empty((B, len(z), n), complex)
  for i in range(n):
    acc = c[:, None, i] + (y[:, :, :i] @ R[:, :i, i, None])[..., 0]  # [B, W]
    y[:, :, i] = acc / (z[None, :] - R[:, None, i, i])
  return y @ rhs + D[:, None, :]


def loop_gains(lins: list[Linear], w: np.ndarray) -> list[np.ndarray]:
  """`loop_gain` of each of `lins` (one joint's loop at each pose and plant, one batch of gain sets),
  their controllers' responses in one batch per state size (`controller_response`: a controller
  met at several poses or in several candidates is computed once)."""
  B = lins[0].S_s.shape[0]
  z = np.exp(1j * w * lins[0].dt)
  groups = {}
  for i, lin in enumerate(lins):
    groups.setdefault(lin.S_s.shape[1:], []).append(i)
  Ks = [None] * len(lins)
  for ids in groups.values():
    cat = lambda f: np.concatenate([getattr(lins[i], f) for i in ids])
    K = controller_response(cat("S_s"), cat("S_u"), cat("T_s"), cat("T_u"), z)
    for k, i in enumerate(ids):
      Ks[i] = K[k * B:(k + 1) * B]
  return [loop_gain(lin, w, K) for lin, K in zip(lins, Ks)]


def loop_gain(lin: Linear, w: np.ndarray, K: np.ndarray | None = None) -> np.ndarray:
  """L(e^{j w dt}) `[B, P, W]`, the return ratio at the break (see the module docstring); `K` the
  controller's response at `w` where already computed (`loop_gains`)."""
  z = np.exp(1j * w * lin.dt)
  if K is None:  # inputs (reading, q mech, v) -> tau
    K = controller_response(lin.S_s, lin.S_u, lin.T_s, lin.T_u, z)
  # the link: tau -> (q, v) one period later, per pose
  Mi = z[None, :, None, None] * np.eye(2) - lin.Phi[:, None]
  Pl = np.linalg.solve(Mi, np.broadcast_to(lin.Gam[:, None, :, None], Mi.shape[:2] + (2, 1)))[..., 0]  # [P, W, 2]
  Pq, Pv = Pl[None, ..., 0], Pl[None, ..., 1]
  Kr, Kq, Kv = K[:, None, :, 0], K[:, None, :, 1], K[:, None, :, 2]
  if lin.where == "torque":  # tau_in -> link -> (reading = q, q, v) -> tau_out
    return -((Kr + Kq) * Pq + Kv * Pv)
  # encoder: m -> tau (the mechanical paths closed around the link) -> q
  return -Pq * Kr / (1.0 - Kq * Pq - Kv * Pv)


def from_response(L: np.ndarray, w: np.ndarray) -> dict:
  """Margins of responses `L [..., W]` at frequencies `w` (rad/s), the crossings found between
  grid points and placed by interpolation in log frequency, chosen as python-control's
  `stability_margins` chooses: of several gain crossovers the phase margin nearest 0, of several
  phase crossovers the gain margin nearest 0 dB. The delay margin is the least PM_i / w_i over the
  gain crossovers (negative where a crossing's margin is)."""
  mag = np.abs(L)
  ph = np.unwrap(np.angle(L), axis=-1)
  with np.errstate(divide="ignore"):  # a zero loop gain (no gain on this joint): log -inf, no crossing
    lw, lm = np.log(w), np.log(mag)
  shape = L.shape[:-1]
  pm, wc, gm = np.full(shape, np.inf), np.full(shape, np.nan), np.full(shape, np.inf)
  dm = np.full(shape, np.inf)
  at = lambda a, b, k, t: a[b + (k,)] + t * (a[b + (k + 1,)] - a[b + (k,)])
  for *b, k in zip(*np.nonzero(np.sign(lm[..., :-1]) * np.sign(lm[..., 1:]) <= 0)):  # |L| crosses 1
    b = tuple(b)
    d = lm[b + (k,)] - lm[b + (k + 1,)]
    t = lm[b + (k,)] / d if d != 0 else 0.0
    x = np.exp(at(lw, (), k, t))
    m = np.degrees(at(ph, b, k, t)) % 360.0 - 180.0
    if abs(m) < abs(pm[b]):
      pm[b], wc[b] = m, x
    dm[b] = min(dm[b], np.radians(m) / x)
  c = (ph + np.pi) / (2 * np.pi)  # an integer where the phase is an odd multiple of 180 deg
  for *b, k in zip(*np.nonzero(np.floor(c[..., :-1]) != np.floor(c[..., 1:]))):
    b = tuple(b)
    edge = np.ceil(min(c[b + (k,)], c[b + (k + 1,)]))
    t = (edge - c[b + (k,)]) / (c[b + (k + 1,)] - c[b + (k,)])
    g = -at(lm, b, k, t) * 20 / np.log(10)
    if abs(g) < abs(gm[b]):
      gm[b] = g
  below = mag / np.abs(1.0 + L) < 1 / np.sqrt(2)
  bw = np.where(np.any(below, axis=-1), w[np.argmax(below, axis=-1)], np.nan)
  return dict(phase=pm, crossover=wc, gain_db=gm, delay=dm, bandwidth=bw)


#: An eigenvalue within this of the unit circle counts as on it, not outside: a gain set's integral
#: state with Ki = 0 is a mode of its own at exactly 1 (the batch shares one state set), which no
#: signal reaches and which moves nothing.
STABLE_TOL = 1e-9


def closed_loop(lin: Linear) -> np.ndarray:
  """`A [B, P, n + 2, n + 2]`: the closed loop (the controller on the link, the reading = q) over
  the state (controller, link q, link v), one control period a step."""
  B, n = lin.S_s.shape[:2]
  P = lin.Phi.shape[0]
  A = np.zeros((B, P, n + 2, n + 2))
  A[:, :, :n, :n] = lin.S_s[:, None]
  # the reading is q (no outside signal): its column adds to q's
  Su_q = lin.S_u[..., 0] + lin.S_u[..., 1]
  A[:, :, :n, n] = Su_q[:, None]
  A[:, :, :n, n + 1] = lin.S_u[:, None, :, 2]
  Tq = lin.T_u[:, 0] + lin.T_u[:, 1]
  G_ = lin.Gam[None]  # [1, P, 2]
  A[:, :, n:, :n] = G_[..., :, None] * lin.T_s[:, None, None, :]
  A[:, :, n:, n:] = lin.Phi[None] + G_[..., :, None] * np.stack([Tq, lin.T_u[:, 2]], -1)[:, None, None, :]
  return A


def closed_loop_stable(lin: Linear) -> np.ndarray:
  """`[B, P]` True where every eigenvalue of the closed loop (the controller on the link) lies
  inside the unit circle (or on it, within `STABLE_TOL`)."""
  return np.max(np.abs(np.linalg.eigvals(closed_loop(lin))), axis=-1) < 1.0 + STABLE_TOL


#: The step response's length (s) and its settling band (a share of the step).
STEP_TIME, SETTLE_BAND = 2.0, 0.02


def _command_input(lin: Linear, A: np.ndarray, velocity: bool = False) -> np.ndarray:
  """`b [B, P, N]`: the closed loop's input column of the position command (`velocity`: of the
  velocity command) over `closed_loop`'s state."""
  B, P, N = A.shape[:3]
  n = N - 2
  S_, T_ = (lin.S_rv, lin.T_rv) if velocity else (lin.S_r, lin.T_r)
  b = np.zeros((B, P, N))
  b[:, :, :n] = S_[:, None]
  b[:, :, n:] = lin.Gam[None] * T_[:, None, None]
  return b


def reference_response(lin: Linear, w: np.ndarray, rate: np.ndarray | None = None) -> np.ndarray:
  """`T [B, P, W]`: the closed loop's response from the position command to the link's position,
  T(z) = e_q (z I - A)^-1 (b_r + rate b_v) at z = e^{j w dt}, `rate [W]` the velocity command's
  ratio to the position command at each frequency (None: 0, the step response's set-point; a
  planned motion's velocity, differenced centrally: (z - 1/z) / (2 dt)). A log's reading adds the
  sensor's delay to it. `pidtune.identify.frf`'s oracle."""
  if lin.S_r is None:
    raise ValueError("this Linear has no command input (built without it)")
  A = closed_loop(lin)
  b = _command_input(lin, A)[:, :, None, :]
  if rate is not None:
    b = b + np.asarray(rate)[None, None, :, None] * _command_input(lin, A, velocity=True)[:, :, None, :]
  N = A.shape[-1]
  z = np.exp(1j * w * lin.dt)
  M = z[None, None, :, None, None] * np.eye(N) - A[:, :, None]
  x = np.linalg.solve(M, np.broadcast_to(b[..., None], M.shape[:3] + (N, 1)))[..., 0]
  return x[..., N - 2]


def step_response(lin: Linear, duration: float = STEP_TIME) -> np.ndarray:
  """`[B, P, K + 1]`: the link's position (a share of the step) after a unit step of the position
  command at t = 0 (its velocity command 0: a set-point step, not a planned motion), the closed
  loop linear from rest at the pose's operating point, at each control period up to `duration`."""
  if lin.S_r is None:
    raise ValueError("this Linear has no command input (built without it)")
  A = closed_loop(lin)
  B, P, N = A.shape[:3]
  n = N - 2
  b = _command_input(lin, A)
  K = int(round(duration / lin.dt))
  x = np.zeros((B, P, N))
  out = np.empty((B, P, K + 1))
  out[..., 0] = 0.0
  for k in range(K):
    x = np.einsum("bpij,bpj->bpi", A, x) + b
    out[..., k + 1] = x[..., n]
  return out


def step_figures(y: np.ndarray, dt: float, band: float = SETTLE_BAND) -> dict:
  """Of step responses `y [..., K + 1]` (shares of a unit step, from t = 0): the overshoot (a share
  of the step, 0 where none), the 10-90 % rise time (s; nan where 90 % is never reached) and the
  settling time into +-`band` of the step (s; nan where it has not settled by the end)."""
  t = np.arange(y.shape[-1]) * dt
  finite = np.all(np.isfinite(y), axis=-1)
  yy = np.where(np.isfinite(y), y, 1e9)
  over = np.clip(yy.max(-1) - 1.0, 0.0, None)
  first = lambda m: np.where(m.any(-1), t[np.argmax(m, -1)], np.nan)
  rise = first(yy >= 0.9) - first(yy >= 0.1)
  out = np.abs(yy - 1.0) > band
  last = y.shape[-1] - 1 - np.argmax(out[..., ::-1], -1)  # the last sample outside the band
  settle = np.where(~out.any(-1), 0.0, np.where(last < y.shape[-1] - 1, t[np.minimum(last + 1, len(t) - 1)], np.nan))
  return dict(overshoot=np.where(finite, over, np.nan), rise=rise, settle=np.where(finite, settle, np.nan))


@dataclasses.dataclass(frozen=True)
class Response:
  """The curves behind `Margins` (the Bode plot's and the step response's data), per tuned joint
  over every (plant, pose) `[B, P]` the margins took the worst of: the loop gain `L [B, P, W]` at
  `w [W]` (rad/s), the set-point step response `step [B, P, K + 1]` at `t [K + 1]` (s), and
  `worst [B]`, the (plant, pose) of the least phase margin."""

  w: np.ndarray
  L: dict
  t: np.ndarray
  step: dict
  worst: dict


def margins(arm, sim: S.SimSettings, gains_all, joints, poses, params=None, loops=None, response: bool = False):
  """The `Margins` of gain sets `gains_all [B, J_all, G]` (every controlled joint's: the tuned
  joints' candidates beside the others' defaults) for the tuned `joints` (names), worst over the
  `poses [P, J_all]` and the plants `params` (one `PlantParams`, a list of them, or None: the
  nominal); `loops`: a `loops_for` cache of these (arm, sim, joints) to reuse
  their compiled programs (one per plant structure: the perturbed plants' delay lines). `response`:
  `(Margins, Response)`, the curves too."""
  tuned = [arm.index(j) for j in joints]
  cache = {} if loops is None else loops
  plants = list(params) if isinstance(params, (list, tuple)) else [params]
  gains_all = np.asarray(gains_all, np.float64)
  lins, loaded = {j: [] for j in tuned}, []
  for pp in plants:
    built = None if pp is None else _plant(arm, sim, pp, tuned)  # once: its structure and its Jacobians
    lp = _loops_of(cache, arm, sim, tuned, pp, built)
    if list(lp.tuned) != tuned:
      raise ValueError(f"margins of {list(joints)} asked of the loops of {[arm.names[j] for j in lp.tuned]}")
    li, ld = linear(lp, gains_all, np.atleast_2d(poses), built)
    for j in tuned:
      lins[j] += li[j]
    loaded.append(ld)
  loaded = np.concatenate(loaded)
  w = frequencies(sim.ctrl_dt)
  keys = ("phase", "gain_db", "delay", "crossover", "bandwidth")
  cols = {k: [] for k in keys + ("stable",)}
  curves, steps, worsts = {}, {}, {}
  for name, j in zip(joints, tuned):
    L = np.stack([L_[:, 0] for L_ in loop_gains(lins[j], w)], axis=1)  # [B, P, W]
    r = from_response(L, w)  # each [B, P]
    worst = np.argmin(r["phase"], axis=1)[:, None]
    cols["phase"].append(r["phase"].min(1))
    cols["gain_db"].append(r["gain_db"].min(1))
    cols["delay"].append(r["delay"].min(1))
    cols["crossover"].append(np.take_along_axis(r["crossover"], worst, 1)[:, 0])
    cols["bandwidth"].append(np.nanmin(np.where(np.isnan(r["bandwidth"]), np.inf, r["bandwidth"]), 1))
    cols["stable"].append(np.stack([closed_loop_stable(lin)[:, 0] for lin in lins[j]], axis=1).all(1))
    if response:
      curves[name], worsts[name] = L, worst[:, 0]
      with np.errstate(over="ignore", invalid="ignore"):  # an unstable loop's response grows past float range
        steps[name] = np.stack([step_response(lin)[:, 0] for lin in lins[j]], axis=1)
  st = lambda k: np.stack(cols[k], axis=1)
  bw = st("bandwidth")
  m = Margins(phase=st("phase"), gain_db=st("gain_db"), delay=st("delay"), crossover_hz=st("crossover") / (2 * np.pi),
              bandwidth_hz=np.where(np.isfinite(bw), bw, np.nan) / (2 * np.pi), stable=st("stable"),
              joints=tuple(joints), where=BREAK[sim.plant], loaded=loaded.all(0))
  if not response:
    return m
  t = np.arange(int(round(STEP_TIME / sim.ctrl_dt)) + 1) * sim.ctrl_dt
  figs = [step_figures(steps[name], sim.ctrl_dt) for name in joints]  # each [B, P]
  worst_of = lambda k: np.stack([np.max(f[k], 1) for f in figs], 1)  # nan (unsettled) anywhere: nan
  stable = m.stable
  m = dataclasses.replace(m, overshoot=np.where(stable, worst_of("overshoot"), np.nan),
                          settle=np.where(stable, worst_of("settle"), np.nan))
  return m, Response(w=w, L=curves, t=t, step=steps, worst=worsts)


def bode(path, w: np.ndarray, curves: dict, m: Margins, title: str, t: np.ndarray | None = None,
         steps: dict | None = None) -> None:
  """A Bode plot of each joint's loop gain (`curves`: `{joint: [(label, L [W], style)]}`), the
  first curve's phase margin and gain crossover marked, and below it (with `t`, `steps`: `{joint:
  [(label, y [K + 1], style)]}`) the set-point step response, to `path` (PNG; matplotlib's object
  API, no global state)."""
  from matplotlib.backends.backend_agg import FigureCanvasAgg
  from matplotlib.figure import Figure

  joints = list(curves)
  rows = 3 if steps else 2
  fig = Figure(figsize=(4.2 * len(joints), 2.8 * rows), layout="constrained")
  FigureCanvasAgg(fig)
  axes = fig.subplots(rows, len(joints), squeeze=False)
  hz = w / (2 * np.pi)
  for c, j in enumerate(joints):
    am, ap = axes[0, c], axes[1, c]
    ap.sharex(am)
    for label, L, style in curves[j]:
      am.semilogx(hz, 20 * np.log10(np.abs(L)), style, label=label)
      ap.semilogx(hz, np.degrees(np.unwrap(np.angle(L))), style, label=label)
    am.axhline(0.0, color="0.5", lw=0.8)
    i = m.joints.index(j)
    pm, fc = m.phase[0, i], m.crossover_hz[0, i]
    if np.isfinite(fc):
      for ax in (am, ap):
        ax.axvline(fc, color="tab:red", lw=0.8, ls=":")
      ap.annotate(f"PM {pm:.1f} deg at {fc:.2g} Hz" + ("" if m.stable[0, i] else " (UNSTABLE)"),
                  (fc, 0.05), xycoords=("data", "axes fraction"), color="tab:red", fontsize=8)
    ylo, yhi = ap.get_ylim()
    for k in range(int(np.floor((ylo + 180) / 360)), int(np.ceil((yhi + 180) / 360)) + 1):
      if ylo <= -180.0 + 360.0 * k <= yhi:
        ap.axhline(-180.0 + 360.0 * k, color="0.5", lw=0.8)
    ap.set_ylim(ylo, yhi)
    am.set_title(f"{j}: loop gain at its worst pose", fontsize=9)
    am.set_ylabel("|L| (dB)")
    ap.set_ylabel("angle L (deg)")
    ap.set_xlabel("frequency (Hz)")
    am.legend(fontsize=7)
    if steps:
      ax = axes[2, c]
      for label, y, style in steps[j]:
        ax.plot(t, np.clip(y, -1.0, 3.0), style, label=label)  # an unstable loop's growth clipped
      ax.axhline(1.0, color="0.5", lw=0.8)
      for b in (1 - SETTLE_BAND, 1 + SETTLE_BAND):
        ax.axhline(b, color="0.5", lw=0.5, ls=":")
      ax.set_ylim(-0.2, 2.2)
      ax.set_xlabel("time (s)")
      ax.set_ylabel("position / step")
      ax.set_title(f"{j}: linear set-point step at that pose", fontsize=9)
      ax.legend(fontsize=7)
  fig.suptitle(title, fontsize=9)
  fig.savefig(path, dpi=110)


def bode_beside(path, m: Margins, resp: Response, labels: tuple[str, str], title: str) -> None:
  """`bode` of gain sets 0 and 1 of `margins(response=True)`'s `(m, resp)` (`labels`: theirs, the
  second dashed), each joint's loop gain and step at the (plant, pose) of set 0's least margin."""
  curves, steps = {}, {}
  for j in m.joints:
    w = int(resp.worst[j][0])
    curves[j] = [(labels[0], resp.L[j][0, w], "-"), (labels[1], resp.L[j][1, w], "--")]
    steps[j] = [(labels[0], resp.step[j][0, w], "-"), (labels[1], resp.step[j][1, w], "--")]
  bode(path, resp.w, curves, m, title, resp.t, steps)


def phase_line(rows: dict) -> str:
  """`Margins.row`'s phase margins in one line: "J1 12.3 deg; J2 -4.1 deg UNSTABLE" ("inf" where
  the loop gain never crosses 1, as `pidtune margins` prints it)."""
  return "; ".join(f"{j} {'inf' if v['phase_margin_deg'] is None else format(v['phase_margin_deg'], '.1f') + ' deg'}"
                   + ("" if v["stable"] else " UNSTABLE") for j, v in rows.items())
