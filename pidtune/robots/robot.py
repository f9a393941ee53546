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
from pidtune.settings import GAIN_NAMES

_JOINT_FIELDS = {"name", "mjcf", "tuned", "gains", "gain_low", "gain_high", "i_clamp", "torque_limit",
                 "max_velocity", "max_acceleration", "max_jerk"}
_TOP_FIELDS = {"name", "mjcf", "home", "site", "defaults", "joint", "description", "drives", "contacts"}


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

  def load_drives(self):
    """The robot's `Drives` (`pidtune.robots.drives`), in its joint order; ValueError when it has
    no drives file (then only the ideal plant can run it)."""
    from pidtune.robots.drives import load_drives

    if self.drives is None:
      raise ValueError(f"robot {self.name!r} has no drives file (drives = \"drives.toml\" in its robot "
                       f"file: encoder, latency, torque lag, speed-torque line), so the realistic plant "
                       f"cannot model it; use --plant ideal or add one (see pidtune/robots/apple_arm/drives.toml)")
    return load_drives(self.drives, self.names)

  @property
  def names(self) -> tuple[str, ...]:
    return tuple(j.name for j in self.joints)

  @property
  def tuned(self) -> tuple[str, ...]:
    return tuple(j.name for j in self.joints if j.tuned)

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
    joints.append(JointSpec(name=str(name), mjcf=j["mjcf"], tuned=j.get("tuned", True),
                            gains=tuple(gains.tolist()), gain_low=tuple(low.tolist()),
                            gain_high=tuple(high.tolist()), torque_limit=tl, **lim))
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
  return Robot(name=raw["name"], mjcf=mjcf, joints=tuple(joints), home=raw.get("home", "home"),
               site=raw.get("site"), source=path, drives=drives, contacts=contacts)
