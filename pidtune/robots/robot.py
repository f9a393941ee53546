"""A robot is data: an MJCF file plus a small TOML description of the joints pidtune controls.

    name = "my_arm"
    mjcf = "my_arm.xml"          # relative to this file
    home = "home"                # keyframe the motions start and end at
    site = "tool"                # optional: the site Cartesian targets refer to
    drives = "drives.toml"       # optional: the drives the realistic plant models
                                 # (pidtune/robots/drives.py); without it only --plant ideal runs
    contacts = "auto"            # optional: "auto" (default): contacts and the constraint solver
                                 # off in pidtune's copy when the motions cannot make contact;
                                 # true: keep the MJCF's; false: off

    [defaults]                   # any joint field, for every joint that does not set it
    gain_low = [0, 0, 0]
    gain_high = [1000, 1, 100]

    [[joint]]
    name = "J1"                  # the name used on the command line (default: the MJCF name)
    mjcf = "shoulder"            # the MJCF joint
    tuned = true                 # may be tuned (false: held by its default gains)
    gains = [15, 0, 1]           # default Kp, Ki, Kd
    i_clamp = 2.0                # bound on the integral term (Nm or N)
    torque_limit = 16.0          # optional (see the rule below)
    max_velocity = 0.8           # Ruckig limits of the planned motions
    max_acceleration = 1.5
    max_jerk = 6.0
    [joint.terms]                # optional: the controller terms this joint may use (defaults:
    ff_velocity_scale = [0, 100] #   TERM_DEFAULTS), as the ranges a tuner searches
    tracking_time_constant = [0.01, 10]
    derivative_cutoff = [1, 250]
    antiwindup = ["legacy", "none", "back_calculation", "conditional_integration"]
    gravity = true

Every controlled joint is driven by pidtune's own torque PID through the actuator that acts on it
(looked up by the joint's name). The torque limit, in this order: the description's
`torque_limit`; a `motor`'s `ctrlrange` (x gear); an actuator's `forcerange`; the joint's
`actuatorfrcrange`. A joint with none of them is refused, naming it. Published models usually
come with `position` or `velocity` actuators: those are turned into plain motors (gain 1, no bias,
gear 1, `ctrlrange` = the torque limit) in pidtune's copy of the model, so that their own
servo loop does not add to pidtune's PID. The MJCF on disk is never changed.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from pidtune.files import InputError, read_toml
from pidtune.settings import ANTIWINDUP, GAIN_NAMES, LOOP_FIELDS, TERM_COLUMNS, is_number

_JOINT_FIELDS = {"name", "mjcf", "tuned", "gains", "gain_low", "gain_high", "i_clamp", "torque_limit",
                 "max_velocity", "max_acceleration", "max_jerk", "terms", "tolerance", "ff_velocity_scale"}
_TERM_FIELDS = set(TERM_COLUMNS) | {"antiwindup", "gravity"}

#: A joint's controller-term ranges when its robot file gives none (`[joint.terms]`), each with its
#: reason. `None`: derived from the joint's own gain range.
#:
#: * `ff_velocity_scale` [0, Kd's upper bound] (Nm s/rad or N s/m on the effort interface): the
#:   same units as Kd, acting on the same reference velocity (u = k_ff v* + Kd (v* - v) + ...); a
#:   feed-forward above the largest damping gain would out-push the loop meant to correct it.
#: * `tracking_time_constant` [0.01, 10] s: back-calculation moves the integral by dt / T_t of the
#:   clipped excess each period, so T_t = 0.01 s is 5 periods of a 2 ms loop (dt / T_t = 0.2, well
#:   inside the discrete update's non-oscillating dt / T_t < 1); 10 s is a whole motion, beyond
#:   which the correction does nothing within one.
#: * `derivative_cutoff` [1, 250] Hz: 250 Hz is the Nyquist frequency of a 2 ms loop, above which
#:   the first-order filter passes everything; 1 Hz is below the motions' own content (Ruckig
#:   profiles of ~1 s ramps), where the derivative would see a lagging velocity.
#: * `antiwindup`: every strategy of `pidtune.settings.ANTIWINDUP`; `gravity`: true.
#: * `velocity_kp` [0, 0.3] PWM/(rad/s), `effort_kp` [0, 0.3] PWM/Nm, `effort_kd` [0, 0.001] PWM/(Nm/tick)
#:   (a `[drive.hebi]` module's inner loops, `--loops`): from zero to the largest value HEBI's own 21
#:   kit gains files set (hebi-python-examples kits/arms/config/gains, commit 27449543: velocity kp
#:   0.03-0.3, effort kp 0.1-0.3, effort kd 1e-4-1e-3). Their baseline is the drives file's value.
TERM_DEFAULTS = {"ff_velocity_scale": None, "tracking_time_constant": (0.01, 10.0), "derivative_cutoff": (1.0, 250.0),
                 "velocity_kp": (0.0, 0.3), "effort_kp": (0.0, 0.3), "effort_kd": (0.0, 0.001)}
#: The term columns whose range may start at 0 (a gain; the others are a time constant and a cutoff).
_FROM_ZERO = ("ff_velocity_scale", "velocity_kp", "effort_kp", "effort_kd")
#: The value of a term's column in a joint's default gains (the robot's baseline, the gate's
#: fallback), of the joint and its column's range: the feed-forward its controller runs
#: (`JointSpec.ff_velocity_scale`, 0 unless set), T_t = 1 s, the derivative filter at its range's
#: top (lightest).
TERM_BASELINE = {"ff_velocity_scale": lambda j, lo, hi: j.ff_velocity_scale,
                 "tracking_time_constant": lambda j, lo, hi: min(max(1.0, lo), hi),
                 "derivative_cutoff": lambda j, lo, hi: hi}
_TOP_FIELDS = {"name", "mjcf", "home", "site", "defaults", "joint", "description", "drives", "contacts",
               "ros2_controller", "control_rate", "goal_time", "stopped_velocity_tolerance"}


@dataclasses.dataclass(frozen=True)
class JointSpec:
  """One PID-controlled joint. Gains `(Kp, Ki, Kd)` in SI units (Nm/rad ... or N/m ...)."""

  name: str
  mjcf: str
  tuned: bool
  gains: tuple[float, float, float]
  gain_low: tuple[float, float, float]
  gain_high: tuple[float, float, float]
  i_clamp: float
  max_velocity: float
  max_acceleration: float
  max_jerk: float
  torque_limit: float | None = None
  #: the controller terms' ranges `{column: (low, high)}` (`TERM_COLUMNS`), the anti-windup
  #: strategies it may use and whether it takes gravity compensation (`[joint.terms]`)
  term_range: tuple[tuple[str, tuple[float, float]], ...] = ()
  antiwindup: tuple[str, ...] = ANTIWINDUP
  gravity: bool = True
  #: the gate's tolerances of this joint `(path, goal, grasp)` (rad or m), the controller's own
  #: (`tolerance = [path, goal]` or with the grasp's: a ros2 controllers.yaml's `constraints`,
  #: `pidtune import`), in place of the site's; `--joint-tolerance` beats it. None: the site's
  tolerance: tuple[float, float, float] | None = None
  #: the velocity feed-forward its controller runs (a controllers.yaml's `gains.<joint>.ff_velocity_scale`,
  #: the JTC's k_ff, default 0: `pidtune import`): the baseline of the `ff_velocity_scale` term. Not
  #: 0: the loop is simulated with the term on (`pidtune.gains.check_controller` refuses it off)
  ff_velocity_scale: float = 0.0

  def term_bounds(self, column: str) -> tuple[float, float]:
    """`(low, high)` of a term column of this joint's gain row."""
    return dict(self.term_range)[column]

  def term_baseline(self, column: str) -> float:
    return TERM_BASELINE[column](self, *self.term_bounds(column))


@dataclasses.dataclass(frozen=True)
class Robot:
  name: str
  mjcf: Path
  joints: tuple[JointSpec, ...]
  home: str = "home"
  site: str | None = None
  source: Path | None = None  # the TOML it was read from
  drives: Path | None = None  # its drives file (the realistic plant's numbers), if it has one
  contacts: str | bool = "auto"  # "auto", True (keep the MJCF's) or False (off); see `pidtune.problem`
  ros2_controller: str | None = None  # its controllers.yaml's JTC name: the ros2 export's default
  #: Hz, the rate its controller runs at (a controller_manager's `update_rate`): the control and
  #: physics period pidtune simulates it at where the command line keeps the default 500 Hz
  #: (`pidtune.problem.load_problem`). None: 500 Hz
  control_rate: float | None = None
  #: s, its controller's `constraints.goal_time` (a controllers.yaml's JTC: a goal not met this long
  #: after the trajectory's end is aborted): the gate's goal time where `--goal-time` is not given.
  #: None: pidtune's (`pidtune.settings.GOAL_TIME`; the JTC's 0 waits without limit)
  goal_time: float | None = None
  #: its controller's `constraints.stopped_velocity_tolerance` (rad/s or m/s, every joint alike, as
  #: the JTC checks it): the gate's stopped velocity where `--site-stopped-velocity` is not given.
  #: None: the site's rule (`pidtune.settings.GateLimits`); 0: not checked
  stopped_velocity: float | None = None

  def load_drives(self):
    """The robot's `Drives` (`pidtune.robots.drives`, frozen), in its joint order, read once;
    ValueError when it has no drives file (then only the ideal plant can run it)."""
    from pidtune.robots.drives import load_drives

    if self.drives is None:
      raise ValueError(f"robot {self.name!r} has no drives file (drives = \"drives.toml\" in its robot "
                       f"file: encoder, latency, torque lag, speed-torque line), so the realistic plant "
                       f"cannot model it; use --plant ideal or add one (see pidtune/robots/apple_arm/drives.toml)")
    # parsed once per Robot (a Problem holds one): every reader of the plant shares this `Drives`
    if "_drives" not in self.__dict__:
      object.__setattr__(self, "_drives", load_drives(self.drives, self.names))
    return self.__dict__["_drives"]

  def with_drives(self, drives) -> "Robot":
    """A copy of this robot whose `load_drives` gives `drives` (a `Drives` of its joints: a
    structure `pidtune calibrate` tries, `pidtune.robots.drives.with_structure`)."""
    out = dataclasses.replace(self)
    object.__setattr__(out, "_drives", drives)
    return out

  @property
  def names(self) -> tuple[str, ...]:
    return tuple(j.name for j in self.joints)

  @property
  def tuned(self) -> tuple[str, ...]:
    return tuple(j.name for j in self.joints if j.tuned)

  def term_baselines(self, names, columns) -> list[list[float]]:
    """`[J][C]` each joint's baseline of each term column: `TERM_BASELINE`'s, and for a drive's own
    loop (`pidtune.settings.LOOP_FIELDS`) the value its drives file's `[drive.hebi]` table runs (0 on a joint
    without one: the law ignores it there)."""
    hebi = ()
    if any(c in LOOP_FIELDS for c in columns) and self.drives is not None:
      hebi = self.load_drives().hebi
    out = []
    for n in names:
      row = []
      for c in columns:
        if c in LOOP_FIELDS:
          h = hebi[self.names.index(n)] if hebi else None
          loop, field = LOOP_FIELDS[c]
          row.append(float(h["loops"][loop][field]) if h else 0.0)
        else:
          row.append(self.joint(n).term_baseline(c))
      out.append(row)
    return out

  def joint(self, name: str) -> JointSpec:
    for j in self.joints:
      if j.name == name:
        return j
    raise ValueError(f"unknown joint {name!r}; {self.name} has {', '.join(self.names)}")

  def load(self, sim_dt: float | None = None):
    """The compiled model with pidtune's torque drive, as an `Arm` (see the module docstring)."""
    from pidtune.robots.arm import build_arm

    return build_arm(self, sim_dt)


def _err(path, msg) -> InputError:
  return InputError(f"robot file {str(path)!r}: {msg}")


def _floats(path, where, v, n=None):
  try:
    a = np.asarray(v, dtype=np.float64)
  except (TypeError, ValueError):
    raise _err(path, f"{where} must be a number{' list' if n else ''}, got {v!r}") from None
  if (n is None and a.ndim != 0) or (n is not None and a.shape != (n,)):
    raise _err(path, f"{where} must be {'a number' if n is None else f'{n} numbers'}, got {v!r}")
  if not np.all(np.isfinite(a)):
    raise _err(path, f"{where} must be finite, got {v!r}")
  return a


def _terms(path, where, raw, gain_high) -> dict:
  """A joint's `[joint.terms]` (with `[defaults.terms]`) as `JointSpec` fields, checked."""
  if not isinstance(raw, dict):
    raise _err(path, f"{where}: terms must be a table ([joint.terms]), got {raw!r}")
  if set(raw) - _TERM_FIELDS:
    raise _err(path, f"{where}.terms: unknown field(s) {', '.join(sorted(set(raw) - _TERM_FIELDS))}; allowed: "
                     f"{', '.join(sorted(_TERM_FIELDS))}")
  rng = []
  for c in TERM_COLUMNS:
    d = TERM_DEFAULTS[c] or (0.0, float(gain_high[GAIN_NAMES.index("Kd")]))
    lo, hi = _floats(path, f"{where}.terms.{c}", raw.get(c, list(d)), 2)
    if not 0 <= lo <= hi or (c not in _FROM_ZERO and lo <= 0):
      raise _err(path, f"{where}.terms.{c} range [{lo:g}, {hi:g}] must satisfy {'0 <= low' if c in _FROM_ZERO else '0 < low'} "
                       f"<= high")
    rng.append((c, (float(lo), float(hi))))
  aw = raw.get("antiwindup", list(ANTIWINDUP))
  if not (isinstance(aw, list) and aw and all(a in ANTIWINDUP for a in aw)):
    raise _err(path, f"{where}.terms.antiwindup must be a list of {', '.join(ANTIWINDUP)}, got {aw!r}")
  grav = raw.get("gravity", True)
  if not isinstance(grav, bool):
    raise _err(path, f"{where}.terms.gravity must be true or false, got {grav!r}")
  return dict(term_range=tuple(rng), antiwindup=tuple(aw), gravity=grav)


def load_robot(path: str | Path) -> Robot:
  """Reads and checks a robot description (TOML); raises ValueError / FileNotFoundError naming the
  file and the field. The MJCF is checked when the model is built (`Robot.load`)."""
  path = Path(path)
  raw = read_toml(path, "robot file")
  unknown = set(raw) - _TOP_FIELDS
  if unknown:
    raise _err(path, f"unknown field(s) {', '.join(sorted(unknown))}; allowed: {', '.join(sorted(_TOP_FIELDS))}")
  for key in ("name", "mjcf"):
    if not isinstance(raw.get(key), str) or not raw[key]:
      raise _err(path, f"{key!r} must be a non-empty string")
  mjcf = (path.parent / raw["mjcf"]).resolve()
  if not mjcf.is_file():
    raise _err(path, f"mjcf {raw['mjcf']!r} does not exist (looked for {str(mjcf)!r})")
  defaults = raw.get("defaults", {})
  if set(defaults) - _JOINT_FIELDS:
    raise _err(path, f"unknown default(s) {', '.join(sorted(set(defaults) - _JOINT_FIELDS))}")
  joints = []
  for i, j in enumerate(raw.get("joint", [])):
    j = {**defaults, **j}
    where = f"joint {i + 1} ({j.get('name', j.get('mjcf', '?'))})"
    if set(j) - _JOINT_FIELDS:
      raise _err(path, f"{where}: unknown field(s) {', '.join(sorted(set(j) - _JOINT_FIELDS))}")
    if not isinstance(j.get("mjcf"), str):
      raise _err(path, f"{where}: 'mjcf' (the MJCF joint name) is required")
    name = j.get("name", j["mjcf"])
    for need in ("gains", "i_clamp", "max_velocity", "max_acceleration", "max_jerk"):
      if need not in j:
        raise _err(path, f"{where}: {need!r} is required (or give it under [defaults])")
    low = _floats(path, f"{where}.gain_low", j.get("gain_low", [0.0, 0.0, 0.0]), 3)
    high = _floats(path, f"{where}.gain_high", j.get("gain_high", [1000.0, 1.0, 100.0]), 3)
    gains = _floats(path, f"{where}.gains", j["gains"], 3)
    for k, g in enumerate(GAIN_NAMES):
      if not 0 <= low[k] <= high[k]:
        raise _err(path, f"{where}: {g} range gain_low {low[k]:g} .. gain_high {high[k]:g} must satisfy "
                         f"0 <= gain_low <= gain_high")
    lim = {k: float(_floats(path, f"{where}.{k}", j[k])) for k in ("i_clamp", "max_velocity",
                                                                    "max_acceleration", "max_jerk")}
    if lim["i_clamp"] < 0 or min(lim["max_velocity"], lim["max_acceleration"], lim["max_jerk"]) <= 0:
      raise _err(path, f"{where}: i_clamp must be >= 0 and the trajectory limits > 0")
    tl = j.get("torque_limit")
    if tl is not None:
      tl = float(_floats(path, f"{where}.torque_limit", tl))
      if tl <= 0:
        raise _err(path, f"{where}: torque_limit must be > 0, got {tl:g}")
    if not isinstance(j.get("tuned", True), bool):
      raise _err(path, f"{where}: tuned must be true or false")
    terms = _terms(path, where, {**defaults.get("terms", {}), **j.get("terms", {})}, high)
    tol = j.get("tolerance")
    if tol is not None:
      ok = isinstance(tol, list) and len(tol) in (2, 3)
      tol = _floats(path, f"{where}.tolerance", tol, len(tol) if ok else 2)
      if np.any(tol <= 0):
        raise _err(path, f"{where}: tolerance is [path, goal] or [path, goal, grasp], each > 0 (rad or m)")
      terms["tolerance"] = tuple(float(x) for x in (*tol, tol[1])[:3])
    if "ff_velocity_scale" in j:
      ff = float(_floats(path, f"{where}.ff_velocity_scale", j["ff_velocity_scale"]))
      lo, hi = dict(terms["term_range"])["ff_velocity_scale"]
      if not lo <= ff <= hi:
        raise _err(path, f"{where}: ff_velocity_scale {ff:g} lies outside its term range [{lo:g}, {hi:g}] "
                         f"([joint.terms] ff_velocity_scale, default [0, gain_high's Kd])")
      terms["ff_velocity_scale"] = ff
    joints.append(JointSpec(name=str(name), mjcf=j["mjcf"], tuned=j.get("tuned", True),
                            gains=tuple(gains.tolist()), gain_low=tuple(low.tolist()),
                            gain_high=tuple(high.tolist()), torque_limit=tl, **terms, **lim))
  if not joints:
    raise _err(path, "no [[joint]] entries: give the joints pidtune controls")
  names = [j.name for j in joints]
  if len(set(names)) != len(names) or len({j.mjcf for j in joints}) != len(joints):
    raise _err(path, f"joint names repeat: {names}")
  for j in joints:
    bad = [g for g, v, lo, hi in zip(GAIN_NAMES, j.gains, j.gain_low, j.gain_high) if not lo <= v <= hi]
    if j.tuned and bad:
      raise _err(path, f"joint {j.name}: default {', '.join(bad)} outside its gain range")
  drives = raw.get("drives")
  if drives is not None:
    if not isinstance(drives, str) or not (path.parent / drives).is_file():
      raise _err(path, f"drives {drives!r} must name a file beside the robot file")
    drives = (path.parent / drives).resolve()
  contacts = raw.get("contacts", "auto")
  if contacts not in ("auto", True, False) or isinstance(contacts, int) and not isinstance(contacts, bool):
    raise _err(path, f"contacts must be \"auto\", true or false, got {contacts!r}")
  rate = raw.get("control_rate")
  if rate is not None and (isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 0 < rate <= 10_000):
    raise _err(path, f"control_rate must be a rate in Hz (0 .. 10000], got {rate!r}")
  rc = raw.get("ros2_controller")
  if rc is not None and (not isinstance(rc, str) or not rc):
    raise _err(path, f"ros2_controller must be a controller's name, got {rc!r}")
  goal_time = raw.get("goal_time")
  if goal_time is not None and not (is_number(goal_time) and goal_time > 0):
    raise _err(path, f"goal_time must be a time in s > 0, got {goal_time!r} (the JTC's 0 waits without limit: "
                     f"leave the key out for pidtune's)")
  stopped = raw.get("stopped_velocity_tolerance")
  if stopped is not None and not (is_number(stopped) and stopped >= 0):
    raise _err(path, f"stopped_velocity_tolerance must be a speed >= 0 (0: not checked), got {stopped!r}")
  return Robot(name=raw["name"], mjcf=mjcf, joints=tuple(joints), home=raw.get("home", "home"),
               site=raw.get("site"), source=path, drives=drives, contacts=contacts, ros2_controller=rc,
               control_rate=None if rate is None else float(rate),
               goal_time=None if goal_time is None else float(goal_time),
               stopped_velocity=None if stopped is None else float(stopped))
