"""Identifies a robot's realistic plant from a log (`pidtune calibrate`): the log is replayed in
closed loop (the log's reference under the gains that ran on the robot) on a batch of candidate
plants, and the simulated reading of each logged joint (what the controller saw: `Traces.q`, the
delayed encoder) is compared with the logged position.

Parameters, per logged joint, inside box bounds (`BOUNDS`): Coulomb friction, viscous damping,
armature (the reflected rotor inertia: the motor side of a series-elastic drive), spring stiffness
(series-elastic drives), torque bandwidth; for the plant, the loop's round-trip delay in control
periods. The encoder noise is read off the log itself (second differences), not fitted.

The replay is the whole arm (the joints the log does not name hold home under their gains, with
their drives file's noise, one draw shared by every candidate) and the log's own encoder noise is
fed back into the logged joints' encoders (`log_noise`, `Replay`): the PID turns noise into motion,
so a noise-free replay of the true plant misses its own log by several noise floors.

Optimiser: Levenberg-Marquardt in log-parameter space on a finite-difference Jacobian computed as
one batch (the 2P + 1 plants of a central stencil in one jitted rollout: pidtune's batch is the
Jacobian), damping factors x the delay's neighbours tried as a second batch; the delay first by
a scan over its integers. After each round, slices: every parameter alone over its box and every
other delay, one batch; one that beats the fit starts another round from it (ROUNDS). Compared
with `mujoco.sysid.optimize` on the same residual in the recovery study (`pidtune.identify.sysid`,
README "Calibrate").

Intervals (95 %): the cost's band is the chi-square one, 3.84 s^2, with s^2 from the residuals
inflated by (1 + rho) / (1 - rho) for their lag-1 autocorrelation rho, or twice the cost's
measured roughness (its spread over copies of the fit nudged by NUDGE), whichever is wider; a
parameter's interval holds the values whose cost stays inside the band on the local quadratic
model, widened to every slice point inside it. A parameter whose interval is wider than a factor
EXCITED_FACTOR either way, or that sits on its bound, is reported as not excited by the log.

A host-side log sees the command go out and the reading come back: only the round-trip delay is
identifiable; it is split as the drives file splits it (the actuator's share first).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from pidtune import settings as S
from pidtune.identify.logs import Log
from pidtune.sim.plant import PlantParams
from pidtune.sim.trajectory import Trajectories

#: Box bounds of each parameter: ("x", lo, hi) a factor of the nominal value, so every box is
#: centred (in log) on the drives file's nominal. Friction and damping: a factor of 4 either way
#: (gear trains and lubricants vary by that much with temperature and wear; reasoning); armature
#: x [0.5, 2] (the rotor's inertia is known to within that from its size; reasoning); stiffness
#: x [1/20, 20]: the X-Series' 30 to 1000 Nm/rad (HEBI forum [HEBI-K] in drives.toml) reaches x 20
#: above the thesis arm's 50, kept as wide on both sides (2.5 .. 1000 there); torque bandwidth
#: x [1/6, 6]: tens of Hz for a series-elastic torque loop, 5 Hz (x 1/6) below the assumed 30 Hz
#: (drives.toml), kept as wide on both sides (a 100 Hz stiff drive: 16.7 .. 600). These two were
#: absolute boxes (30..1000 Nm/rad, 5..60 Hz) until a drive's nominal 100 Hz came back pinned at
#: 60 (issue 39). A drives file's own box (`[drive] calibrate = {kind = [lo, hi]}`) must hold its
#: nominal (`parameters` refuses it in one line otherwise).
#: Bodies (`calibrate(bodies=...)`, `--bodies`): a mass scale x [0.5, 2] of the MJCF's (a CAD or
#: datasheet mass with an unmodelled cable, bracket or tool; reasoning); the payload at the robot's
#: site (`payload=True`, `--payload`) x [0.25, 4] of the drives file's.
BOUNDS = {"friction": ("x", 0.25, 4.0), "damping": ("x", 0.25, 4.0), "armature": ("x", 0.5, 2.0),
          "stiffness": ("x", 1 / 20, 20.0), "torque_bandwidth": ("x", 1 / 6, 6.0),
          "mass_scale": ("x", 0.5, 2.0), "payload": ("x", 0.25, 4.0)}
JOINT_KINDS = ("friction", "damping", "armature", "stiffness", "torque_bandwidth")
UNITS = {"friction": "Nm", "damping": "Nm s/rad", "armature": "kg m^2", "stiffness": "Nm/rad", "torque_bandwidth": "Hz",
         "mass_scale": "x", "payload": "kg"}
#: Finite-difference step in log-parameter space (5 %): large against an encoder count's jump of
#: the residual, small against the bounds.
FD_STEP = 0.05
MAX_DELAY = 4
#: `log_noise`'s first step (Hz): the log's slow motion taken out (less its zero-phase low-pass) before
#: its spectrum is taken, so that the motion's power (radians against a noise of counts) does not
#: leak across the spectrum; far below any drive's bandwidth, it decides nothing about the split.
NOISE_PREFILTER = 5.0
#: Welch's segment for the reading's power spectrum (`log_noise`): 1,024 periods, 0.5 Hz apart on
#: a 2 ms log, 28 segments (half-overlapping) on a 30 s one.
NOISE_SEGMENT = 1024
EXCITED_FACTOR = 1.5
#: Kinds the recovery study (experiments/calibration_study.py, 20 hidden plants) finds unreliable:
#: median errors of 22-41 % with intervals holding the truth on 0-10 % of the plants. Every fit
#: of one says so (`Fit.warnings`) until the study says otherwise.
UNRELIABLE = ("stiffness", "torque_bandwidth")
#: What the recovery study says of the delay where a torque loop's lag is fitted beside it
#: (`Fit.warnings`; docs/plant.md, "What decides the gate is recovered where the delay is not").
DELAY_TRADE = ("the recovery study found it exact on 7 of 20 hidden plants (8 of 20 with today's stages), but the "
               "phase margin the gate reads, on the calibrated plant, a median 0.35 / 1.4 deg (J1 / J2) from the "
               "truth's on 20 (up to 10 deg where a drive's structure came back wrong; a gain margin only to a few dB; "
               "README 'Calibrate')")
#: Points per parameter of the slices over the box after each Levenberg-Marquardt round, and the
#: most rounds (a slice that beats the fit starts the next round from it).
SLICE_POINTS = 5
ROUNDS = 2
#: Levenberg-Marquardt's round ends after this many iterations in a row whose trials all cost more
#: than the point they left (its damping grows x 100 each): the rough cost's fit is a point whose
#: neighbours all cost more, and more damping only tries them again (measured on the recovery
#: study's host plant 0, 2026-12-25: iterations 8-12 of 12 each tried the same best trial, 3,946
#: against the fit's 3,812); the slices then say whether another round starts.
LM_FAILS = 2
#: Relative nudge of the parameters (in log space) that measures the cost's roughness.
NUDGE = 1e-4


@dataclasses.dataclass(frozen=True)
class Parameter:
  joint: str  # the joint's name; a body's for kind "mass_scale", "plant" for "payload"
  kind: str
  nominal: float
  low: float
  high: float

  @property
  def name(self) -> str:
    return f"{self.joint}.{self.kind}"


def parameters(arm, drives, joints, bodies=(), payload: bool = False, kinds=JOINT_KINDS) -> list[Parameter]:
  """The identifiable parameters of `joints` (their nominal: the MJCF's, or the drives file's
  override), skipping any whose nominal is 0 (a factor of 0 identifies nothing); of `kinds` only;
  then the mass scale of each of `bodies` (nominal: the drives file's `[[body]]`, else 1) and,
  where `payload`, the payload (the drives file's, which must be > 0). Raises InputError for a
  body the MJCF lacks or a payload of 0."""
  import mujoco

  from pidtune.files import InputError

  unknown = set(kinds) - set(JOINT_KINDS)
  if unknown:
    raise ValueError(f"unknown parameter kind(s) {sorted(unknown)}; known: {', '.join(JOINT_KINDS)}")
  out = []
  for j in joints:
    i = arm.index(j)
    dof = int(arm.dof_adr[i])
    nominal = {"friction": float(arm.friction[i]), "damping": float(arm.model.dof_damping[dof]),
               "armature": float(arm.model.dof_armature[dof])}
    if not drives.on_drive[i]:  # a drive's own cascade has no torque bandwidth (`pidtune.sim.hebi`)
      nominal["torque_bandwidth"] = float(drives.torque_bandwidth[i])
    for f in ("friction", "damping", "armature"):
      v = getattr(drives, f)
      if v is not None and np.isfinite(v[i]):
        nominal[f] = float(v[i])
    if drives.series_elastic[i]:
      nominal["stiffness"] = float(drives.spring_stiffness[i])
    for kind in kinds:
      if kind in nominal and nominal[kind] > 0:
        out.append(_bounded(j, kind, nominal[kind], drives.calibrate_bounds.get((j, kind))))
  scaled = dict(drives.body_mass_scale)
  for b in bodies:
    if mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_BODY, b) < 0:
      raise InputError(f"--bodies: {b!r} is not a body of {arm.robot.name}'s MJCF")
    out.append(_bounded(b, "mass_scale", float(scaled.get(b, 1.0))))
  if payload:
    if not drives.payload > 0:
      raise InputError(f"--payload: the drives file {str(drives.source)!r} has payload = {drives.payload:g} kg; "
                       f"set it to your guess of what the arm carried in the log (calibrate fits a factor of it)")
    out.append(_bounded("plant", "payload", float(drives.payload)))
  return out


def _bounded(name: str, kind: str, nominal: float, box=None) -> Parameter:
  """The parameter inside `box` `(low, high)` (the drives file's) or its kind's default box
  (centred on the nominal). InputError where the drives file's box does not hold the nominal."""
  how, lo, hi = BOUNDS[kind]
  if box is not None and not box[0] <= nominal <= box[1]:
    from pidtune.files import InputError

    raise InputError(f"the drives file's calibrate box for {name}.{kind}, {box[0]:g} .. {box[1]:g} "
                     f"{UNITS[kind]}, does not hold its nominal {nominal:g}: widen it to hold the nominal, "
                     f"or drop it for the default box (x {lo:g} .. {hi:g} of the nominal)")
  lo, hi = box if box is not None else ((lo * nominal, hi * nominal) if how == "x" else (lo, hi))
  return Parameter(name, kind, nominal, lo, hi)


def split_delay(total: int, drives) -> tuple[int, int]:
  """`(sensor, actuator)` periods of a round-trip delay, the actuator's share as the drives file's."""
  act = min(int(total), int(drives.actuator_delay))
  return int(total) - act, act


def noise_of(log: Log, lsb) -> np.ndarray:
  """`[J]` the encoder noise std (rad or m) read off the logged positions: the variance of the
  second difference is 6 s^2 for white noise s, plus the rounding's lsb^2 / 12 x 6 (the motion's
  own second difference, ~a dt^2, is far below a count)."""
  d2 = np.diff(log.position, 2, axis=0)
  return np.sqrt(np.maximum(d2.var(0) / 6.0 - lsb**2 / 12.0, 0.0))


def log_noise(log: Log, dt: float, sigma) -> np.ndarray:
  """`[T, J]` the log's own encoder noise, as well as it can be told from the motion: Wiener's
  smoother (N. Wiener, *Extrapolation, Interpolation, and Smoothing of Stationary Time Series*,
  1949). The reading is motion plus white noise of std `sigma` `[J]` (the encoder's noise and its
  rounding, `noise_of`); at each frequency the noise's share of the reading's power spectrum is
  `min(1, 2 sigma^2 dt / PSD)`, and that share of the reading's spectrum is the noise's estimate,
  segment by segment (NOISE_SEGMENT periods, Hann windows overlapping by half: a slow motion's
  leakage stays in its own bins, where a spectrum of the whole log would spread its ends' jump over
  every frequency). The reading is first taken less its zero-phase low-pass at NOISE_PREFILTER (a
  fourth-order Butterworth run forward and back, padded by odd extension over three of its
  periods: unpadded, its edge transients were read as noise, 7 sigma of error on a log that does
  not start or end at rest). The order is reasoning, not measurement: a 0.5 rad motion at 0.3 Hz
  leaves (0.3 / 5)^4 of itself, 6e-6 rad, where a second order leaves 2e-3 rad for the gain to
  sort out; the test passes with either. The PSD is Welch's over the same segments.

  It replaced a fixed 40 Hz high-pass (2026-12-25), which took a fast drive's motion for noise
  (tests/identify/test_noise.py: within 5 % of Wiener's least error, where the high-pass was up
  to twice it). Measured on replays at the truth, each log's exact noise known from the rollout
  that wrote it: the UR5e's own excitation log on its nominal plant (100 Hz drives, encoder
  6e-6 rad) costs 44,040 against the high-pass's 310,075 (47,422 readings, two host devices); docs/plant.md, "The
  log's noise", has the thesis arm's."""
  from scipy.signal import butter, istft, sosfiltfilt, stft, welch

  y = np.asarray(log.position, float)
  pad = min(y.shape[0] - 1, int(round(3.0 / (NOISE_PREFILTER * dt))))
  hp = y - sosfiltfilt(butter(4, NOISE_PREFILTER * 2 * dt, output="sos"), y, axis=0, padlen=pad)
  T, n = y.shape[0], min(NOISE_SEGMENT, y.shape[0])
  out = np.empty_like(y)
  for j in range(y.shape[1]):  # Hann segments overlapping by half: the gain applied segment by segment
    _, P = welch(hp[:, j], fs=1.0 / dt, nperseg=n)  # one-sided density, the white noise's 2 sigma^2 dt
    share = np.clip(2.0 * float(sigma[j]) ** 2 * dt / np.maximum(P, np.finfo(float).tiny), 0.0, 1.0)
    _, _, Z = stft(hp[:, j], fs=1.0 / dt, nperseg=n, boundary="even")
    out[:, j] = istft(share[:, None] * Z, fs=1.0 / dt, nperseg=n)[1][:T]
  return out


class Replay:
  """The log's motion on a simulator of `arm` (every joint: the ones the log does not name hold
  home under their default gains, as on the robot, with their drives file's encoder noise),
  under the gains that ran, the log's own noise replayed into the logged joints' encoders
  (`log_noise`, shifted by each candidate's sensor delay); `__call__(values [B, P], delays [B])`
  -> the simulated readings of the logged joints `[B, T, J]`.

  Why the noise is replayed and nothing welded (measured, hidden plant of the recovery study, its
  true parameters replayed): the PID turns encoder noise into motion (Kd x a count's velocity is
  newtons), so a noise-free replay of the true plant misses the log by 1.8e-3 / 2.4e-3 rad RMS
  (J1 / J2), 4.5 / 6x the encoder's floor, and so does the replay with the other joints welded
  (their noise shakes the arm); with both, 5.0e-4 / 7.4e-4 rad (with the 40 Hz high-pass that
  `log_noise` then was)."""

  def __init__(self, arm, sim: S.SimSettings, log: Log, gains, pars: list[Parameter], held: Log | None = None):
    from pidtune.sim.rollout import Simulator

    self.arm, self.log, self.pars = arm, log, pars
    # the delay lines as long as the longest round trip a fit scans (`calibrate`'s delay scan, the
    # structure stage's neighbours): every delay runs the one compiled program (measured: a
    # calibrate traced the replay three times, once per line length, 6 s a trace here)
    drives = arm.robot.load_drives()
    longest = max(MAX_DELAY, int(drives.sensor_delay + drives.actuator_delay))
    self.sim = Simulator(sim, arm, lines=tuple(d + 1 for d in split_delay(longest, drives)))
    self.drives = self.sim.drives
    dt = sim.ctrl_dt
    lsb = self.drives.lsb()[[arm.index(j) for j in log.joints]]
    self.noise_std = noise_of(log, lsb)  # [J] the encoder noise read off the log
    self.scale = np.sqrt(self.noise_std**2 + lsb**2 / 12.0)  # the reading's error floor per joint
    self.noise = log_noise(log, dt, self.scale)
    self.width = 2 * len(pars) + 1  # the stencil's batch: every call is cut to it (one compiled batch size)
    T = log.time.size
    q_cmd, v_cmd = np.repeat(arm.home[None], T, 0), np.zeros((T, len(arm.names)))
    # the fitted joints' logged references, and those of the logged joints not fitted (`held`: not
    # tunable, saturated), which drive their replay
    for lg in (log,) if held is None else (log, held):
      ref_v = lg.reference_velocity if lg.reference_velocity is not None else np.gradient(lg.reference, dt, axis=0)
      for c, j in enumerate(lg.joints):
        q_cmd[:, arm.index(j)], v_cmd[:, arm.index(j)] = lg.reference[:, c], ref_v[:, c]
    # grasp at step 0: a fitted payload is what the arm carried through the log
    self.traj = Trajectories(t=dt * np.arange(T), q_cmd=q_cmd[None], v_cmd=v_cmd[None], mask=np.ones((1, T), bool),
                             duration=np.array([dt * (T - 1)]), apples=np.zeros((1, 3)), targets=q_cmd[None, -1],
                             grasp=np.zeros(1, np.int32))
    self.gains = np.asarray(gains, float)  # [J_log, 3]
    self.nominal = self.sim.nominal_params()
    self.cols = [self.sim.arm.index(j) for j in log.joints]
    import mujoco

    # the fitted bodies' ids, looked up once (`plants` runs every residual batch)
    self.body_id = {p.joint: mujoco.mj_name2id(self.sim.arm.model, mujoco.mjtObj.mjOBJ_BODY, p.joint)
                    for p in pars if p.kind == "mass_scale"}
    self.rollouts = 0  # simulated, the padding included

  def plants(self, values, delays) -> PlantParams:
    B = values.shape[0]
    from pidtune.sim.plant import drive_field

    nom = self.nominal
    tile = lambda a: np.repeat(np.asarray(a, float)[None], B, 0)
    f = {k: tile(getattr(nom, k)) for k in ("friction_scale", "damping_scale", "armature_scale", "stiffness",
                                            "torque_bandwidth", "mass_scale")}
    pl = np.zeros(B)
    for p, par in enumerate(self.pars):
      v = values[:, p]
      if par.kind == "mass_scale":
        f["mass_scale"][:, self.body_id[par.joint]] = v
      elif par.kind == "payload":
        pl = v
      else:
        field, i, base = drive_field(self.arm, par.joint, par.kind)
        f[field][:, i] = v / base  # exact for stiffness and bandwidth (base 1)
    sd = np.array([split_delay(d, self.drives) for d in delays], np.int32)
    q_noise = tile(nom.q_noise_std)
    q_noise[:, self.cols] = 0.0  # the logged joints' noise is the log's own (`offsets`)
    return PlantParams(payload=pl, q_noise_std=q_noise, sensor_delay=sd[:, 0], actuator_delay=sd[:, 1], **f)

  def __call__(self, values, delays) -> np.ndarray:
    import jax

    values, delays = np.atleast_2d(values), np.asarray(delays, int).reshape(-1)
    B = values.shape[0]
    # every call at one batch size (the stencil's, padded by repetition): one compile per fit
    n = max(B, self.width)
    rows = np.minimum(np.arange(n), B - 1)
    self.rollouts += n
    params = self.plants(values[rows], delays[rows])
    # one noise key for every row (common random numbers): the other joints' encoder noise, which
    # the log does not hold, is the same draw for every candidate, so a candidate's cost does not
    # depend on its row (measured: one candidate 1.09e5 in one row, 1.23e5 in another)
    keys = jax.random.wrap_key_data(np.repeat(np.asarray(jax.random.key_data(jax.random.key(0)))[None], n, 0))
    res = self.sim.rollout(np.broadcast_to(self.gains, (n,) + self.gains.shape), self.traj, joints=self.log.joints,
                           params=params, key=keys, offset=self.offsets(params.sensor_delay),
                           record=S.Record(traces=True))
    return np.asarray(res.traces.q_read)[:B, :, self.cols]

  def residuals(self, X, delays) -> tuple[np.ndarray, np.ndarray]:
    """`(R [B, T * J], q [B, T, J])`: the readings of candidates `X` `[B, P]` (log-parameters) at
    `delays` `[B]`, in calls of `width`, and their residuals against the log over the floor."""
    X, delays = np.atleast_2d(X), np.asarray(delays, int).reshape(-1)
    w = self.width
    q = np.concatenate([self(np.exp(X[i:i + w]), delays[i:i + w]) for i in range(0, X.shape[0], w)])
    return ((q - self.log.position) / self.scale).reshape(q.shape[0], -1), q

  def offsets(self, sensor_delay) -> np.ndarray:
    """`[B, T, J]` the log's noise at the encoder: a reading logged at step k left the encoder
    `sensor_delay` steps before (the tail, past the log, 0)."""
    T = self.noise.shape[0]
    out = np.zeros((len(sensor_delay), T, self.noise.shape[1]))
    for b, d in enumerate(np.asarray(sensor_delay, int)):
      out[b, :T - d] = self.noise[d:]
    return out


@dataclasses.dataclass
class Fit:
  """What `calibrate` found: per parameter its value and 95 % interval, whether the log excites
  it; the round-trip delay and its split; the encoder noise per joint; the RMS position error
  (rad or m) of the replay on the nominal and on the calibrated plant; the optimiser's record."""

  pars: list[Parameter]
  joints: tuple[str, ...]  # the log's, the order of the per-joint arrays below
  values: np.ndarray
  low: np.ndarray
  high: np.ndarray
  excited: np.ndarray
  delay: int
  sensor_delay: int
  actuator_delay: int
  nominal_delay: int
  noise_std: np.ndarray
  rms_nominal: np.ndarray
  rms_fit: np.ndarray
  floor: np.ndarray
  wall_s: float
  rollouts: int
  history: list = dataclasses.field(default_factory=list)
  source: str = ""
  cost: float = float("nan")  # the fit's sum of squared scaled residuals
  q_nominal: np.ndarray | None = None  # [T, J] the replay's readings on the nominal plant
  q_fit: np.ndarray | None = None  # [T, J] and on the calibrated one
  roughness: float = float("nan")  # the cost's spread over nudged copies of the fit (NUDGE)
  #: the structure the fit chose where the drives file's differs (`{joint: spring fields, or None
  #: for stiff}`; empty: the file's) and every candidate's row (`select_structure`)
  structure: dict = dataclasses.field(default_factory=dict)
  structures: list = dataclasses.field(default_factory=list)

  def warnings(self) -> list[str]:
    out = [f"{p.name}: the log does not excite it (95 % interval {lo:.4g} .. {hi:.4g} {UNITS[p.kind]}"
           f"{', on its bound' if (v <= p.low * 1.001 or v >= p.high * 0.999) else ''}); its value is the fit's "
           f"guess, not a measurement" for p, v, lo, hi, ok in zip(self.pars, self.values, self.low, self.high, self.excited)
           if not ok]
    out += [f"{', '.join(p.name for p in self.pars if p.kind == k)}: calibrate does not identify a {k.replace('_', ' ')} "
            f"reliably yet (its recovery study, README 'Calibrate': intervals that miss the truth on most hidden "
            f"plants); treat the value as a guess" for k in UNRELIABLE if any(p.kind == k for p in self.pars)]
    if any(p.kind == "torque_bandwidth" for p in self.pars):  # DELAY_TRADE
      out.append(f"the delay ({self.delay} period{'' if self.delay == 1 else 's'}) trades against the torque loops' lag on such a log: {DELAY_TRADE}")
    return out


def _rms(q, log: Log) -> np.ndarray:
  return np.sqrt(np.mean((q - log.position) ** 2, axis=-2))


@dataclasses.dataclass(frozen=True)
class Scope:
  """What `calibrate` fits besides the delay (`parameters`): each logged joint's `kinds`, the mass
  scale of MJCF `bodies`, and with `payload` the load carried through the log."""

  kinds: tuple = JOINT_KINDS
  bodies: tuple = ()
  payload: bool = False
  #: the log's joints to fit (default: all of them); the others are replayed on their logged
  #: references (`pidtune calibrate` leaves out the joints it cannot fit: not tuned, saturated)
  joints: tuple = ()
  #: "auto": each host-loop drive's structure chosen first (`pidtune.identify.structure`); "file":
  #: the drives file's structure kept
  structure: str = "auto"


@dataclasses.dataclass(frozen=True)
class Journal:
  """Where `calibrate` keeps its state (`path`, a JSON file) and what else its residuals depend on
  (`tag`, JSON-ready: the log's and robot's files, the gains; a journal of another tag is not
  resumed)."""

  path: Path
  tag: dict


#: The journal's format (`calibrate(journal=...)`): a journal of another version is not resumed.
JOURNAL_VERSION = 1


def _resume(journal, tag, pars=None) -> dict | None:
  """The state a killed `calibrate` left in `journal` (None: none, start afresh). InputError where
  the journal is of other settings (`tag`) or garbled: one line, before any simulation."""
  from pidtune.files import InputError, read_json

  if journal is None or not Path(journal).exists():
    return None
  st = read_json(journal, "calibrate's journal")
  if not isinstance(st, dict) or st.get("version") != JOURNAL_VERSION or "state" not in st:
    raise InputError(f"calibrate's journal {str(journal)!r} is not one this pidtune writes; delete it to start afresh")
  # the parameters' names: those of the drives file's structure, unless calibrate chose another
  named = pars is not None and not st["state"].get("structure")
  if st.get("tag") != tag or (named and st["state"].get("names") != [q.name for q in pars]):
    raise _other_settings(journal)
  return st["state"]


def _other_settings(journal):
  """The one-line InputError for a journal left by a calibrate of other settings."""
  from pidtune.files import InputError

  return InputError(f"{str(Path(journal).parent)!r} holds a killed calibrate of other settings (its journal "
                    f"{Path(journal).name}); rerun with the same log, robot and flags to finish it, or give a new --out")


def split(log: Log, joints) -> tuple[Log, Log | None]:
  """`(the log of joints, the log of its other joints or None)` (`joints` empty: all fitted)."""
  from pidtune.identify.logs import select

  joints = tuple(joints) or log.joints
  rest = [j for j in log.joints if j not in joints]
  return select(log, joints), (select(log, rest) if rest else None)


def central_stencil(residuals, P: int, width: int):
  """`stencil(x, delay)` -> `(r0, Jacobian [P, N], q0)`: the residuals at `x` `[P]` and their
  central differences (FD_STEP in log space), the 2P + 1 plants in one `width` batch. Forward
  differences (P + 1 plants) were tried and dropped: on the bodies test's log (thesis arm, 5 s,
  the forearm's mass x 1.5) they lowered the cost by only ~30 % an iteration and ended 4.8 % off
  the mass after 6 iterations, where the central stencil is inside 5 % after 4 (measured)."""

  def stencil(x, delay):
    R, q = residuals(np.concatenate([x[None], x + FD_STEP * np.eye(P), x - FD_STEP * np.eye(P)]), np.full(width, delay))
    return R[0], (R[1:P + 1] - R[P + 1:]) / (2 * FD_STEP), q[0]

  return stencil


def lm_iteration(residuals, stencil, at, box, width: int, free_delay: bool = True):
  """One Levenberg-Marquardt iteration in log-parameter space: `(cost at x, the trials' costs,
  (x, delay, lam, stop))` from `at` = `(x [P], delay, lam)` inside `box` = `(lo [P], hi [P])`.
  `stencil(x, delay)` -> `(r0, Jacobian [P, N], q)`; `residuals(X [B, P], delays [B])` -> `(R, q)`.
  The trials: damping factors around `lam`, as many as fill one `width` batch with the delay and
  its two neighbours (`free_delay` False: the delay alone, at most 9 factors, 1e-4 .. 1e4 x `lam`);
  the best trial is taken where it lowers the cost, else `lam` grows x 100.
  `stop`: the cost's drop under 1e-4 of it, a step under 1e-3 in log, or `lam` past 1e6."""
  x, delay, lam = at
  lo, hi = box
  P = x.size
  r0, Jac, _ = stencil(x, delay)
  cost0 = float(r0 @ r0)
  A, g = Jac @ Jac.T, Jac @ r0
  ds = np.array([d for d in ((delay - 1, delay, delay + 1) if free_delay else (delay,)) if 0 <= d <= MAX_DELAY])
  n_lam = max(3, width // 3) if free_delay else max(3, min(9, width))
  lams = lam * 10.0 ** (np.arange(n_lam) - n_lam // 2)
  steps = np.stack([np.clip(x - np.linalg.solve(A + l * np.diag(np.diag(A)) + 1e-9 * np.eye(P), g), lo, hi)
                    for l in lams])
  trials, tl, td = np.repeat(steps, ds.size, 0), np.repeat(lams, ds.size), np.tile(ds, n_lam)
  costs = (residuals(trials, td)[0] ** 2).sum(1)
  k = int(np.argmin(costs))
  if costs[k] < cost0:
    stop = (cost0 - costs[k]) < 1e-4 * cost0 or np.max(np.abs(trials[k] - x)) < 1e-3
    return cost0, costs, (trials[k], int(td[k]), float(tl[k]), bool(stop))
  return cost0, costs, (x, delay, lam * 100, lam * 100 > 1e6)


def select_structure(arm, sim, log, gains, scope, held=None, progress=None) -> tuple[dict, list[dict], dict, object]:
  """`(changes, table, start, replay)`: the chosen candidate's `changes` (`{joint: spring fields or
  None}`), one row per candidate (`label`, `parameters`, `delay`, `cost_fit`, `cost_held`,
  `criterion`, `chosen`), the chosen one's start for the full fit (`{"x": {name: value}, "delay":
  int}`) and its `Replay` (compiled: the full fit goes on on it); `({}, [], None, None)` where the
  drives file leaves no choice. The stage, its candidates and its criterion:
  `pidtune.identify.structure` (which does not import this module)."""
  from pidtune.identify import structure as ST

  drives = arm.robot.load_drives()
  cands = ST.candidates(arm, drives, log.joints)
  if len(cands) < 2:
    return {}, [], None, None
  T, J = log.time.size, len(log.joints)
  fit_cols = ST.blocks(T, sim.ctrl_dt, J)
  rows, starts, replays = [], [], []
  shared = {}  # the common stage's values of the parameters every candidate has (ST.SHARED kinds)
  for n, changes in enumerate(cands):
    arm_c, dr_c = ST.arm_with(arm, drives, changes)
    pars = parameters(arm_c, dr_c, log.joints, scope.bodies, scope.payload, scope.kinds)
    rep = Replay(arm_c, sim, log, gains, pars, held)
    P, width = len(pars), rep.width
    lo, hi = np.log([p.low for p in pars]), np.log([p.high for p in pars])
    start_at = lambda: np.clip(np.log([shared.get(p.name, p.nominal) for p in pars]), lo, hi)
    x0 = start_at()

    def fitting(X, delays, rep=rep):
      R, q = rep.residuals(X, delays)
      return R[:, fit_cols], q

    stencil = central_stencil(fitting, P, width)
    scan = np.arange(MAX_DELAY + 1)
    delay = int(scan[np.argmin((fitting(np.repeat(x0[None], scan.size, 0), scan)[0] ** 2).sum(1))])
    if n == 0:  # the common stage, on the drives file's own structure (ST.COMMON_ITERATIONS)
      x, lam = x0, 1e-2
      for it in range(ST.COMMON_ITERATIONS):
        c0, costs, (x, delay, lam, stop) = lm_iteration(fitting, stencil, (x, delay, lam), (lo, hi), width)
        if progress:
          progress(f"common stage {it + 1}/{ST.COMMON_ITERATIONS}: cost {c0:.6g} -> {min(c0, costs.min()):.6g} "
                   f"(delay {delay})")
        if stop:
          break
      shared = {p.name: float(np.exp(v)) for p, v in zip(pars, x) if p.kind in ST.SHARED}
      x0 = start_at()
    grid = [x0]
    for p, par in enumerate(pars):
      values = (ST.SPRING_GRID if par.kind == "stiffness" else
                [par.nominal * f for f in ST.BANDWIDTH_GRID] if par.kind == "torque_bandwidth" else ())
      for v in values:
        g = x0.copy()
        g[p] = np.clip(np.log(v), lo[p], hi[p])
        grid.append(g)
    grid = np.unique(np.array(grid), axis=0)
    x_grid = grid[int(np.argmin((fitting(grid, np.full(len(grid), delay))[0] ** 2).sum(1)))]
    # every delay refitted from the grid's best: at the nominal the scan can prefer a wrong delay
    # (the hidden log: delay 0 at the nominal, the truth 3 after two iterations at each)
    at_delay = {}
    for d in range(MAX_DELAY + 1):
      x, lam, cost = x_grid, 1e-2, None
      for _ in range(ST.LOCAL_ITERATIONS):
        c0, costs, (x, _, lam, stop) = lm_iteration(fitting, stencil, (x, d, lam), (lo, hi), width, free_delay=False)
        cost = min(c0, float(costs.min()))
        if stop:
          break
      at_delay[d] = (cost, x)
    delay = min(at_delay, key=lambda d: at_delay[d][0])
    x = at_delay[delay][1]
    R = rep.residuals(x[None], [delay])[0][0]
    cost_fit, cost_held = float(R[fit_cols] @ R[fit_cols]), float(R[~fit_cols] @ R[~fit_cols])
    rows.append({"label": ST.label(drives, arm, log.joints, changes), "parameters": P + 1, "delay": delay,  # + the delay
                 "cost_fit": cost_fit, "cost_held": cost_held, "rho": ST.lag1(R[fit_cols], J), "chosen": False,
                 "rollouts": rep.rollouts, "delay_costs": {d: c for d, (c, _) in at_delay.items()}})
    starts.append({"x": {q.name: float(v) for q, v in zip(pars, np.exp(x))}, "delay": delay})
    replays.append(rep)
    if progress:
      progress(f"structure {n + 1}/{len(cands)} {rows[-1]['label']}: delay {delay}, held-out cost {cost_held:.6g}")
  # one autocorrelation for every candidate (their median): the log's information is the log's; a
  # candidate's own would discount a worse fit whose misfit is smoother (measured: the hidden log's
  # true structure ranked third on its own rho with the lowest held-out cost)
  rho = float(np.median([r["rho"] for r in rows]))
  for r in rows:
    r["criterion"] = ST.criterion(r["cost_held"], rho, r["parameters"], int(fit_cols.sum()))
  best = int(np.argmin([r["criterion"] for r in rows]))
  rows[best]["chosen"] = True
  return cands[best], rows, starts[best], replays[best]


def calibrate(arm, sim: S.SimSettings, log: Log, gains, scope: Scope = Scope(), max_iter: int = 12,
              progress=None, journal: Journal | None = None) -> Fit:
  """Fits the plant of `arm` to `log` (resampled to `sim.ctrl_dt`) under `gains` `[J_log, 3]`
  (module docstring): `scope`'s parameters of its joints (the log's others replayed on their
  logged references; `gains` are the fitted joints') and the delay. `max_iter`: the Levenberg-Marquardt
  iterations in all (over every round); `progress(text)`: called once per iteration, with the time
  spent and an estimate of the time left. `journal`: the file the fit's state is written to
  (atomically) after every iteration and every round's slices, with the best parameters so far by
  name; a fit killed and run again with the same `journal.tag` goes on from it, to the same result
  as an unbroken fit (its iterations are deterministic). With `scope.structure` "auto" each
  host-loop drive's structure is chosen first (`select_structure`; a fit killed
  inside that stage runs it again), the fit then goes on from the chosen candidate's best point."""
  from pidtune.files import write_json
  from pidtune.identify import structure as ST

  t0 = time.perf_counter()
  log, held = split(log, scope.joints)
  path, tag = (None, None) if journal is None else (journal.path, journal.tag)
  state = _resume(path, tag)
  # the structure first (`pidtune.identify.structure`), where the file leaves a choice: the
  # chosen candidate's drives and its start; a resumed fit takes them from its journal
  changes, table, start, rep = {}, [], None, None
  if state is not None:
    changes, table = ST.from_json(state.get("structure", {})), state.get("structures", [])
  elif scope.structure == "auto":
    changes, table, start, rep = select_structure(arm, sim, log, gains, scope, held, progress)
  if rep is None:
    arm, drives = ST.arm_with(arm, arm.robot.load_drives(), changes)
    rep = Replay(arm, sim, log, gains, parameters(arm, drives, log.joints, scope.bodies, scope.payload, scope.kinds),
                 held)
  pars, dr, residuals, width = rep.pars, rep.drives, rep.residuals, rep.width
  lo, hi = np.log([p.low for p in pars]), np.log([p.high for p in pars])
  P = len(pars)
  if state is not None and state.get("names") != [q.name for q in pars]:
    raise _other_settings(path)

  stencil = central_stencil(residuals, P, width)

  def save():
    if path is not None:
      st = dict(state, values={q.name: float(v) for q, v in zip(pars, np.exp(state["x"]))})
      write_json(path, {"version": JOURNAL_VERSION, "tag": tag, "state": st})

  # the delay: a scan over its integers on the nominal plant (which gives the nominal's RMS too)
  x0 = np.clip(np.log([p.nominal for p in pars]), lo, hi)
  nominal_delay = int(dr.sensor_delay + dr.actuator_delay)
  scan = np.arange(max(MAX_DELAY, nominal_delay) + 1)
  R, q = residuals(np.repeat(x0[None], scan.size, 0), scan)
  q_nominal = q[nominal_delay]
  if state is None:
    x_start, d_start = x0, int(scan[np.argmin((R**2).sum(1))])
    if start is not None:  # the structure stage's best point of the chosen candidate
      x_start, d_start = np.clip(np.log([start["x"][q_.name] for q_ in pars]), lo, hi), int(start["delay"])
    state = {"names": [q_.name for q_ in pars], "x": x_start.tolist(), "delay": d_start,
             "lam": 1e-2, "it": 0, "rnd": 0, "lm_done": False, "final": False, "slices": None, "history": [],
             "structure": ST.to_json(changes), "structures": table}
    save()
  elif progress:
    progress(f"resumed from {Path(path).name}: {state['it']} of {max_iter} iterations done, round {state['rnd'] + 1}")
  history = state["history"]
  x, delay, lam = np.asarray(state["x"], float), int(state["delay"]), float(state["lam"])
  spent = []
  grid = np.linspace(0.0, 1.0, SLICE_POINTS)
  others = lambda d: np.array([k for k in range(MAX_DELAY + 1) if k != d])

  def slice_points(x):
    S_x = np.repeat(x[None], P * SLICE_POINTS, 0)
    for p in range(P):
      S_x[p * SLICE_POINTS:(p + 1) * SLICE_POINTS, p] = lo[p] + grid * (hi[p] - lo[p])
    return S_x

  while not state["final"]:
    rnd = state["rnd"]
    while not state["lm_done"] and state["it"] < max_iter:
      t_it = time.perf_counter()
      d0 = delay
      cost0, costs, (x, delay, lam, stop) = lm_iteration(residuals, stencil, (x, delay, lam), (lo, hi), width)
      state["it"] += 1
      state["fails"] = state.get("fails", 0) + 1 if costs.min() >= cost0 else 0
      stop = stop or state["fails"] >= LM_FAILS
      history.append({"iteration": state["it"], "round": rnd, "cost": cost0, "delay": d0,
                      "trial_costs": costs.tolist()})
      state.update(x=x.tolist(), lam=lam, delay=delay, lm_done=bool(stop))
      save()
      spent.append(time.perf_counter() - t_it)
      if progress:
        left = (max_iter - state["it"] + 2) * float(np.mean(spent))  # the iterations left and the slices
        progress(f"iteration {state['it']}/{max_iter}: cost {cost0:.6g} -> {costs.min():.6g} (delay {delay}); "
                 f"{time.perf_counter() - t0:.0f} s, at most ~{left:.0f} s left")
    # slices: each parameter alone over its box (the others at the fit), one batch. Gauss-Newton
    # only sees its valley; a slice that beats the fit restarts it there, and the slices' costs
    # widen an interval that the local curvature makes too narrow.
    S_x = slice_points(x)
    # and the fit at every other delay (the delay's own slice: LM only tries its neighbours)
    oth = others(delay)
    costs = (residuals(np.concatenate([x[None], S_x, np.repeat(x[None], oth.size, 0)]),
                       np.concatenate([[delay], np.full(S_x.shape[0], delay), oth]))[0] ** 2).sum(1)
    cost_x, slice_costs, delay_costs = float(costs[0]), costs[1:1 + S_x.shape[0]], costs[1 + S_x.shape[0]:]
    k = int(np.argmin(slice_costs))
    history.append({"round": rnd, "slice_costs": slice_costs.tolist(), "cost": cost_x,
                    "delay_costs": dict(zip(oth.tolist(), delay_costs.tolist()))})
    if progress:
      progress(f"slices: best {slice_costs[k]:.6g} ({pars[k // SLICE_POINTS].name} = "
               f"{np.exp(S_x[k, k // SLICE_POINTS]):.4g}), best other delay {oth[np.argmin(delay_costs)]} "
               f"{delay_costs.min():.6g}, against the fit's {cost_x:.6g}")
    if (min(slice_costs[k], delay_costs.min()) >= cost_x * (1 - 1e-3) or rnd == ROUNDS - 1
        or state["it"] >= max_iter):
      state.update(final=True, slices=slice_costs.tolist())
    else:
      if delay_costs.min() < slice_costs[k]:
        delay = int(oth[np.argmin(delay_costs)])
      else:
        x = S_x[k]
      lam = 1e-2
      state.update(x=x.tolist(), delay=delay, lam=lam, rnd=rnd + 1, lm_done=False, fails=0)
    save()
  S_x, slice_costs = slice_points(x), np.asarray(state["slices"], float)
  # the covariance at the optimum: one more stencil there
  r0, Jac, q_fit = stencil(x, delay)
  N = r0.size
  rho = ST.lag1(r0, len(log.joints))  # [T * J] residuals, time-major
  s2 = float(r0 @ r0) / max(N - P, 1) * (1 + rho) / (1 - rho)
  # The cost's roughness: the closed loop (friction's stick-slip, the encoders' counts) makes the
  # cost jump by percents for a parameter change of 1e-4 (measured on the recovery study's
  # hidden plants: a std of 1 to 7 % of it over 20 fits of 30 s logs), far beyond what s^2 says; its
  # spread over nudged copies of the fit.
  nudges = x + NUDGE * np.random.default_rng(0).standard_normal((width, P))
  nudged = (residuals(nudges, np.full(width, delay))[0] ** 2).sum(1)
  roughness = float(np.std(nudged))
  # The 95 % band of the cost: the chi-square(1) one (3.84 s^2) or twice the roughness, whichever
  # is wider; an interval holds the parameter values whose cost stays inside it: on the local
  # quadratic model sqrt(band x diag((J J^T)^-1)) either way of the fit, widened to every slice
  # point inside it (or below the fit: the log cannot tell those values from the fit).
  cost_fit = float(r0 @ r0)
  band = max(3.84 * s2, 2 * roughness)
  half = np.sqrt(np.maximum(band * np.diag(np.linalg.pinv(Jac @ Jac.T)), 0.0))
  low, high = np.maximum(x - half, lo), np.minimum(x + half, hi)
  for p in range(P):
    c = slice_costs[p * SLICE_POINTS:(p + 1) * SLICE_POINTS]
    near = S_x[p * SLICE_POINTS:(p + 1) * SLICE_POINTS, p][c <= cost_fit + band]
    if near.size:
      low[p], high[p] = min(low[p], near.min()), max(high[p], near.max())
  on_bound = (x <= lo + 1e-3) | (x >= hi - 1e-3)
  excited = ((high - low) / 2 < np.log(EXCITED_FACTOR)) & ~on_bound
  sens, act = split_delay(delay, dr)
  return Fit(pars=pars, joints=log.joints, values=np.exp(x), low=np.exp(low), high=np.exp(high), excited=excited,
             delay=delay, sensor_delay=sens, actuator_delay=act, nominal_delay=nominal_delay, noise_std=rep.noise_std,
             rms_nominal=_rms(q_nominal, log), rms_fit=_rms(q_fit, log), floor=rep.scale,
             wall_s=time.perf_counter() - t0, history=history, source=log.source,
             rollouts=rep.rollouts + sum(r["rollouts"] for r in table if not r["chosen"]),
             cost=cost_fit, roughness=roughness, q_nominal=q_nominal, q_fit=q_fit, structure=changes,
             structures=list(state.get("structures", [])))


def score(arm, sim: S.SimSettings, log: Log, gains, fit: Fit) -> tuple[np.ndarray, np.ndarray]:
  """`([J], [J])` the RMS position error (rad or m) of `log`'s replay on the nominal and on the
  calibrated plant (`fit`; the log's joints the fit did not fit replayed on their references): a
  held-out log's check, one batch."""
  log, held = split(log, fit.joints)
  from pidtune.identify.structure import arm_with

  arm = arm_with(arm, arm.robot.load_drives(), fit.structure)[0]  # the structure the fit chose
  rep = Replay(arm, sim, log, gains, fit.pars, held)
  dr = rep.drives
  q = rep(np.stack([[p.nominal for p in fit.pars], fit.values]), [dr.sensor_delay + dr.actuator_delay, fit.delay])
  return _rms(q[0], log), _rms(q[1], log)


def simulate_log(arm, sim: S.SimSettings, traj: Trajectories, joints, gains, params: PlantParams | None = None,
                 key=0, source: str = "simulated") -> Log:
  """The log a host would record running `traj` (one motion) under `gains` `[J, 3]` of `joints`
  on `arm`'s plant `params` (default the nominal): per joint the reading the controller saw, the
  reference, its velocity, the velocity estimate and the effort commanded (the PID's output,
  replayed from the readings by the same law). The tests' hidden plants and the format's example."""
  from pidtune.sim import law
  from pidtune.sim.rollout import Simulator

  simulator = Simulator(sim, arm)
  res = simulator.rollout(np.asarray(gains)[None], traj, joints=tuple(joints), params=params, key=key,
                          record=S.Record(traces=True))
  cols = [arm.index(j) for j in joints]
  q, v = np.asarray(res.traces.q_read[0], float), np.asarray(res.traces.v_read[0], float)
  qc, vc = traj.q_cmd[0], traj.v_cmd[0]
  g_all = np.array(simulator.default_gains, float)
  g_all[cols] = gains
  i_term, u = np.zeros(len(arm.names)), np.empty_like(q)
  clamp, u_max = sim.pid.clamp_array(arm), arm.torque_limit
  for k in range(q.shape[0]):
    u[k], i_term = law.pid(np, g_all, law.Bounds(clamp, u_max), i_term, law.Track(q[k], v[k], qc[k], vc[k]),
                           sim.ctrl_dt)
  return Log(time=traj.t.copy(), joints=tuple(joints), position=q[:, cols], reference=qc[:, cols],
             reference_velocity=vc[:, cols], velocity=v[:, cols], effort=u[:, cols], source=source)
