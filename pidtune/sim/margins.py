"""Stability margins of the tuned loop: pidtune's own control step (`pidtune.sim.step.control`)
linearised, closed on a linear model of each joint's link at a pose, and its loop gain's frequency
response per joint — phase, gain and delay margin, crossover and closed-loop bandwidth — for a
batch of gain sets, worst over the poses and plants given.

What is linearised is the loop as pidtune simulates it, so every controller kind the simulator has
gets its margins from one place: the host PID (ideal or realistic plant, effort or velocity
interface, the controller's terms), a series-elastic drive's torque loop, a HEBI module's cascade.

    controller   (s_k, q_k, v_k, n_k) -> (s_k+1, tau_k)   `step.control` at rest at the pose, its
                 Jacobians by forward-mode AD in float64; `n_k` the encoder's input (the noise
                 input), its rounding passed straight through (`law.quantize`'s `through`), the
                 Coulomb friction left out (no small-signal gain while the joint moves), tau_k the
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

Not in the model: the other joints' motion (their coupling through the mass matrix), a hardening
spring's stiffening under load (the tangent at rest, the softest), the payload unless the plant
carries it, and anything that only exists at large signals (saturation, the encoder's steps):
margins speak of small motions about the pose.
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

  def row(self, b: int) -> dict:
    """Gain set `b`'s figures per joint, JSON-ready (inf as None)."""
    f = lambda x: None if not np.isfinite(x) else round(float(x), 4)
    return {j: {"phase_margin_deg": f(self.phase[b, i]), "gain_margin_db": f(self.gain_db[b, i]),
                "delay_margin_ms": f(1e3 * self.delay[b, i]), "crossover_hz": f(self.crossover_hz[b, i]),
                "bandwidth_hz": f(self.bandwidth_hz[b, i]), "stable": bool(self.stable[b, i])}
            for i, j in enumerate(self.joints)}


def link(arm, model: mujoco.MjModel, poses: np.ndarray, j: int, substeps: int) -> tuple[np.ndarray, np.ndarray]:
  """`(Phi [P, 2, 2], Gam [P, 2])`: joint `j`'s link over one control period at each pose `[P,
  J_all]` (the arm's joints; the others at home), torque held (see the module docstring)."""
  d = mujoco.MjData(model)
  mujoco.mj_resetDataKeyframe(model, d, model.key(arm.robot.home).id)
  dof, qadr = int(arm.dof_adr[j]), int(arm.qpos_adr[j])
  h, b = model.opt.timestep, float(model.dof_damping[dof])
  k_spring = float(model.jnt_stiffness[model.dof_jntid[dof]])
  unit, col = np.zeros(model.nv), np.zeros(model.nv)
  unit[dof] = 1.0
  Phi, Gam = [], []
  for q in np.atleast_2d(poses):
    d.qpos[arm.qpos_adr], d.qvel[:] = q, 0.0
    mujoco.mj_forward(model, d)
    mujoco.mj_mulM(model, d, col, unit)  # M e_j (one signature across MuJoCo 3 and 4)
    inertia = col[dof]
    eps = 1e-6
    bias = []
    for s in (1, -1):
      d.qpos[qadr] = q[j] + s * eps
      mujoco.mj_forward(model, d)
      bias.append(d.qfrc_bias[dof])
    d.qpos[qadr] = q[j]
    k = k_spring + (bias[0] - bias[1]) / (2 * eps)
    m_eff = inertia + h * b
    one = np.array([[1.0 - h * h * k / m_eff, h * (1.0 - h * b / m_eff)], [-h * k / m_eff, 1.0 - h * b / m_eff]])
    g1 = np.array([h * h / m_eff, h / m_eff])
    F, G_ = np.eye(2), np.zeros(2)
    for _ in range(substeps):
      F, G_ = one @ F, one @ G_ + g1
    Phi.append(F)
    Gam.append(G_)
  return np.array(Phi), np.array(Gam)


def controller(arm, sim: S.SimSettings, gains_all: np.ndarray, tuned, pose: np.ndarray, params=None) -> dict:
  """The controller's Jacobians at rest at `pose` `[J_all]` for gain sets `gains_all [B, J_all,
  G]`: `{"S_s", "S_n", "S_q", "S_v" [B, N, ...], "T_s", "T_n", "T_q", "T_v" [B, J_all, ...]}` over the
  flat dynamic state (`DYNAMIC`), and `"model"`, the MuJoCo model of this plant."""
  import jax
  import jax.numpy as jnp
  from jax.flatten_util import ravel_pytree

  from pidtune.sim.reference import plant_setup

  m, _, pl, lines = plant_setup(arm, sim, params, tuned)
  J = len(arm.names)
  pl = pl._replace(friction=np.zeros(J))
  if pl.realistic:
    pl = pl._replace(through=np.ones(J, bool))
  gear = m.actuator_gear[arm.act_id, 0]
  pose = np.asarray(pose, np.float64)
  with jax.enable_x64(True):
    s0 = step.init(jnp, pl, jnp.asarray(pose), lines)
    dyn0 = {f: getattr(s0, f) for f in DYNAMIC if getattr(s0, f) is not None}
    flat0, unravel = ravel_pytree(dyn0)

    def period(g, x, q, v, n):
      s = s0._replace(**unravel(x))
      tau, f, _, s2 = step.control(jnp, pl, g, s, law.Track(pose + q, v, jnp.asarray(pose), jnp.zeros(J)), n)
      x2, _ = ravel_pytree({k: getattr(s2, k) for k in dyn0})
      return x2, gear * tau + f

    def jac(g):
      z = jnp.zeros(J)
      args = (flat0, z, z, z)
      return jax.jacfwd(lambda *a: period(g, *a), argnums=(0, 1, 2, 3))(*args)

    (S_s, S_q, S_v, S_n), (T_s, T_q, T_v, T_n) = jax.tree.map(
        np.asarray, jax.jit(jax.vmap(jac))(jnp.asarray(gains_all, jnp.float64)))
  return dict(S_s=S_s, S_q=S_q, S_v=S_v, S_n=S_n, T_s=T_s, T_q=T_q, T_v=T_v, T_n=T_n, model=m)


def _states_of(c: dict, j: int) -> np.ndarray:
  """The flat state's indices in joint `j`'s loop: reached from its inputs and reaching its
  torque (the union over the batch of the Jacobians' nonzeros)."""
  nz = lambda a: np.any(np.abs(a) > 0, axis=0)
  A = nz(c["S_s"])
  inputs = nz(c["S_q"][..., j]) | nz(c["S_v"][..., j]) | nz(c["S_n"][..., j])
  output = nz(c["T_s"][:, j, :])
  fwd, back = inputs.copy(), output.copy()
  for _ in range(A.shape[0]):
    fwd, back = fwd | np.any(A[:, fwd], axis=1), back | np.any(A[back, :], axis=0)
  return np.flatnonzero(fwd & back)


def linear(arm, sim: S.SimSettings, gains_all, tuned, poses, params=None) -> dict[int, Linear]:
  """Each tuned joint's `Linear` loop (`tuned`: indices into `arm.names`)."""
  c = controller(arm, sim, gains_all, tuned, poses[0], params)
  out = {}
  for j in tuned:
    idx = _states_of(c, j)
    S_s = c["S_s"][:, idx][:, :, idx]
    cols = lambda a: a[:, idx, j]
    S_n, S_q, S_v = cols(c["S_n"]), cols(c["S_q"]), cols(c["S_v"])
    T_s = c["T_s"][:, j, idx]
    T_n, T_q, T_v = c["T_n"][:, j, j], c["T_q"][:, j, j], c["T_v"][:, j, j]
    # the reading's path apart from the position's mechanical ones: reading = q + n
    S_u = np.stack([S_n, S_q - S_n, S_v], axis=-1)
    T_u = np.stack([T_n, T_q - T_n, T_v], axis=-1)
    Phi, Gam = link(arm, c["model"], poses, j, sim.substeps)
    out[j] = Linear(S_s, S_u, T_s, T_u, Phi, Gam, sim.ctrl_dt, BREAK[sim.plant])
  return out


def frequencies(dt: float, n: int = N_FREQ) -> np.ndarray:
  """The response's frequencies (rad/s): log-spaced from F_LOW Hz to just below Nyquist."""
  return 2 * np.pi * np.logspace(np.log10(F_LOW), np.log10(0.999 / (2 * dt)), n)


def loop_gain(lin: Linear, w: np.ndarray, chunk: int = 64) -> np.ndarray:
  """L(e^{j w dt}) `[B, P, W]`, the return ratio at the break (see the module docstring)."""
  z = np.exp(1j * w * lin.dt)
  B, n = lin.S_s.shape[:2]
  K = np.empty((B, len(w), 3), complex)  # the controller: inputs (reading, q mech, v) -> tau
  eye = np.eye(n)
  for a in range(0, B, chunk):
    S, U = lin.S_s[a:a + chunk], lin.S_u[a:a + chunk]
    M = z[None, :, None, None] * eye - S[:, None]
    X = np.linalg.solve(M, np.broadcast_to(U[:, None], M.shape[:2] + U.shape[1:])) if n else np.zeros(
        (len(S), len(w), 0, 3))
    K[a:a + chunk] = np.einsum("bn,bwnk->bwk", lin.T_s[a:a + chunk], X) + lin.T_u[a:a + chunk, None, :]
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


def closed_loop_stable(lin: Linear) -> np.ndarray:
  """`[B, P]` True where every eigenvalue of the closed loop (the controller on the link) lies
  inside the unit circle (or on it, within `STABLE_TOL`)."""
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
  return np.max(np.abs(np.linalg.eigvals(A)), axis=-1) < 1.0 + STABLE_TOL


def margins(arm, sim: S.SimSettings, gains_all, joints, poses, params=None) -> Margins:
  """The `Margins` of gain sets `gains_all [B, J_all, G]` (every controlled joint's: the tuned
  joints' candidates beside the others' defaults) for the tuned `joints` (names), worst over the
  `poses [P, J_all]`, on the plant `params` (one `PlantParams`, None: the nominal)."""
  tuned = [arm.index(j) for j in joints]
  lin = linear(arm, sim, np.asarray(gains_all, np.float64), tuned, np.atleast_2d(poses), params)
  w = frequencies(sim.ctrl_dt)
  cols = {k: [] for k in ("phase", "gain_db", "delay", "crossover", "bandwidth", "stable")}
  for j in tuned:
    r = from_response(loop_gain(lin[j], w), w)
    worst = np.argmin(r["phase"], axis=1)[:, None]
    pick = lambda a: np.take_along_axis(a, worst, 1)[:, 0]
    cols["phase"].append(r["phase"].min(1))
    cols["gain_db"].append(r["gain_db"].min(1))
    cols["delay"].append(r["delay"].min(1))
    cols["crossover"].append(pick(r["crossover"]))
    cols["bandwidth"].append(np.nanmin(np.where(np.isnan(r["bandwidth"]), np.inf, r["bandwidth"]), 1))
    cols["stable"].append(closed_loop_stable(lin[j]).all(1))
  st = lambda k: np.stack(cols[k], axis=1)
  bw = st("bandwidth")
  return Margins(phase=st("phase"), gain_db=st("gain_db"), delay=st("delay"), crossover_hz=st("crossover") / (2 * np.pi),
                 bandwidth_hz=np.where(np.isfinite(bw), bw, np.nan) / (2 * np.pi), stable=st("stable"),
                 joints=tuple(joints), where=BREAK[sim.plant])
