"""A robot's drives as the realistic plant models them: encoder, velocity estimate, bus latency,
torque lag, speed-torque line, payload and the `fast` motion preset, read from the TOML file the
robot description names (`drives = "drives.toml"`, beside its MJCF). Every number there comes with
its source; the file's header says what each one means (the thesis arm:
`pidtune/robots/apple_arm/drives.toml`). No JAX here: entry points check it before any work.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from pidtune.files import read_toml

DRIVE_FIELDS = ("counts_per_unit", "noise_counts", "velocity_cutoff", "torque_bandwidth", "no_load_speed",
                "fast_max_velocity", "fast_max_acceleration", "fast_max_jerk")
#: A series-elastic drive's fields: all or none per drive (`pidtune.sim.law`, "series-elastic").
SPRING_FIELDS = ("spring_stiffness", "spring_stiffness_full", "spring_damping", "peak_torque", "torque_loop_damping")
#: Optional per drive: the joint's Coulomb friction (Nm or N), viscous damping (Nm s/rad or N s/m)
#: and armature (kg m^2 or kg) on the realistic plant in place of the MJCF's (`pidtune calibrate`
#: writes them; the ideal plant keeps the MJCF's).
OVERRIDE_FIELDS = ("friction", "damping", "armature")
#: Optional per drive: `calibrate = {KIND = [low, high], ...}`, the box `pidtune calibrate` fits
#: KIND inside (absolute, in KIND's unit) in place of its default (`pidtune.identify.fit.BOUNDS`);
#: and `interval = {KIND = [low, high], ...}`, what is known of KIND (`pidtune calibrate` writes its
#: 95 % intervals there): perturbed plants (training with --randomize, robustness, the gate) draw
#: KIND log-uniform over it (`pidtune.sim.plant.sample`). A `[[body]]` may have an `interval` too.
CALIBRATE_KINDS = ("friction", "damping", "armature", "stiffness", "torque_bandwidth")
PLANT_FIELDS = ("sensor_delay", "actuator_delay", "payload", "payload_range")
#: Optional `[[body]]` tables: `name` (a body of the MJCF) and `mass_scale`, its mass and rotational
#: inertia x that factor on the realistic plant (`pidtune calibrate --bodies` writes them).
BODY_FIELDS = ("name", "mass_scale")
#: Optional per series-elastic drive: a `[drive.hebi]` table, the drive's own controller (a HEBI
#: X-Series module's cascade, `pidtune.sim.hebi`), fed the position and velocity set-points through
#: the bus; the robot's gains for the joint are then the module's position gains. Its fields (all
#: required): `model` (X5-1 ... X8-16, a name), `strategy` (1-4), `rate` (Hz, the cascade's tick),
#: the motor's `gear_ratio`, `voltage` (V), `speed_constant` (RPM/V), `terminal_resistance` (ohm),
#: `torque_constant` (Nm/A), `efficiency`; and sub-tables `position`, `velocity`, `effort` with any
#: of HEBI_LOOP_DEFAULTS' fields (absent: kp, ki, kd, feed_forward 0; outputs unbounded;
#: output_lowpass 1; d_on_error 1). The position table's kp, ki, kd are the robot file's gains.
#: Optional per stiff drive: a `[drive.velocity]` table, the drive's velocity loop behind a host PID on
#: a `velocity` command interface (ros2_control's JTC with `command_interfaces: [velocity]`: the PID's
#: output is the velocity command, the robot's gains for the joint are in (rad/s)/rad). The drive runs
#: a PI on its own velocity estimate (no bus) once per control period, its output the torque command of
#: the drive's lag and speed-torque line (`pidtune.sim.step.control`). Fields (all required): `kp` (Nm
#: s/rad or N s/m), `ki` (Nm/rad or N/m: the integral of the velocity error), `limit` (rad/s or m/s, the
#: velocity command's bound: the hardware's joint limit, URDF `<limit velocity>`; the PID clamps there).
VELOCITY_FIELDS = ("kp", "ki", "limit")
HEBI_FIELDS = ("model", "strategy", "rate", "gear_ratio", "voltage", "speed_constant", "terminal_resistance",
               "torque_constant", "efficiency")
#: HEBI's control strategies (the gains XML's `control_strategy`; HebiRobotics/HEBI-ROS-DEPRECATED
#: `sim/joint.h` `ControlStrategy`): 0 off, 1 direct PWM, 2, 3, 4; and its three loops, in order.
HEBI_STRATEGIES = (0, 1, 2, 3, 4)
HEBI_LOOPS = ("position", "velocity", "effort")
#: A loop's fields as the gains XML names them (those `pidtune.sim.hebi` computes), with the
#: value a drives file's loop table defaults to.
HEBI_LOOP_DEFAULTS = {"kp": 0.0, "ki": 0.0, "kd": 0.0, "feed_forward": 0.0, "min_output": -float("inf"),
                      "max_output": float("inf"), "output_lowpass": 1.0, "d_on_error": 1.0}


def hebi_row(el, tag: str, where: str, n: int | None = None) -> list[float]:
  """The numbers of one row of a HEBI gains file (`<group_gains>`: a field's value per module,
  space-separated; `el` None: no row), read alike by `pidtune import` and `pidtune export`'s
  read-back. One line (`InputError`, naming `where` and `tag`) for a non-number, or for other than
  `n` values where `n` is given."""
  from pidtune.files import InputError

  text = "" if el is None else (el.text or "")
  try:
    vals = [float(x) for x in text.split()]
  except ValueError:
    raise InputError(f"{where}: <{tag}> holds a non-number: {text.strip()!r}") from None
  if n is not None and len(vals) != n:
    raise InputError(f"{where}: <{tag}> has {len(vals)} value(s) for {n} module(s)")
  return vals


@dataclasses.dataclass(frozen=True)
class Drives:
  """Per controlled joint (the robot's joint order), `[J_all]` float arrays named as the file's
  fields; the plant-wide `sensor_delay`, `actuator_delay` (control periods), `payload` (kg) and
  `payload_range` (kg, the range randomised plants draw from)."""

  counts_per_unit: np.ndarray
  noise_counts: np.ndarray
  velocity_cutoff: np.ndarray
  torque_bandwidth: np.ndarray
  no_load_speed: np.ndarray
  fast_max_velocity: np.ndarray
  fast_max_acceleration: np.ndarray
  fast_max_jerk: np.ndarray
  sensor_delay: int
  actuator_delay: int
  payload: float
  payload_range: tuple[float, float]
  source: Path | None = None
  #: `[J_all]` bool: the drive has a spring (its SPRING_FIELDS given); those fields `[J_all]`,
  #: 0 where it has none.
  series_elastic: np.ndarray | None = None
  spring_stiffness: np.ndarray | None = None
  spring_stiffness_full: np.ndarray | None = None
  spring_damping: np.ndarray | None = None
  peak_torque: np.ndarray | None = None
  torque_loop_damping: np.ndarray | None = None
  #: `[J_all]` OVERRIDE_FIELDS, NaN where the file gives none (the MJCF's then)
  friction: np.ndarray | None = None
  damping: np.ndarray | None = None
  armature: np.ndarray | None = None
  #: `((body name, mass scale), ...)` from the `[[body]]` tables (checked against the MJCF where
  #: the plant is built: `PlantParams.nominal_realistic`)
  body_mass_scale: tuple = ()
  #: `{(joint, kind): (low, high)}` from the drives' `calibrate` tables
  calibrate_bounds: dict = dataclasses.field(default_factory=dict)
  #: `{(joint or body, kind): (low, high)}` from the drives' and bodies' `interval` tables (a
  #: body's kind: "mass_scale")
  intervals: dict = dataclasses.field(default_factory=dict)
  #: per joint, the `[drive.hebi]` table as a dict (loops as `{loop: {field: float}}`), or None
  hebi: tuple = ()
  #: per joint, the `[drive.velocity]` table as a dict (`VELOCITY_FIELDS`), or None
  velocity: tuple = ()

  @property
  def on_drive(self) -> np.ndarray:
    """`[J_all]` bool: the joint's loop runs on its drive (a `[drive.hebi]` table), not the host."""
    return np.array([h is not None for h in self.hebi]) if self.hebi else np.zeros(len(self.counts_per_unit), bool)

  @property
  def on_velocity(self) -> np.ndarray:
    """`[J_all]` bool: the host PID commands the joint's velocity (a `[drive.velocity]` table)."""
    return (np.array([t is not None for t in self.velocity]) if self.velocity
            else np.zeros(len(self.counts_per_unit), bool))

  def kind(self, i: int) -> str:
    """Where joint `i`'s loop runs and what it commands: "drive" (its module's cascade), "velocity"
    (the host PID on a velocity interface) or "effort" (the host PID on the effort interface)."""
    return "drive" if self.on_drive[i] else "velocity" if self.on_velocity[i] else "effort"

  def lsb(self) -> np.ndarray:
    """`[J_all]` the quantisation step (rad or m)."""
    return 1.0 / self.counts_per_unit

  def noise_std(self) -> np.ndarray:
    """`[J_all]` the encoder noise std (rad or m)."""
    return self.noise_counts / self.counts_per_unit


def _err(path, msg) -> ValueError:
  return ValueError(f"drives file {str(path)!r}: {msg}")


def _number(path, where, v, low=0.0, strict=True, integer=False) -> float:
  if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
    raise _err(path, f"{where} must be a finite number, got {v!r}")
  if integer and not isinstance(v, int):
    raise _err(path, f"{where} must be an integer, got {v!r}")
  if v < low or (strict and v == low):
    raise _err(path, f"{where} must be {'>' if strict else '>='} {low:g}, got {v!r}")
  return v


def load_drives(path: str | Path, joint_names) -> Drives:
  """Reads and checks a drives file for the joints `joint_names` (every one must have a
  `[[drive]]`); raises ValueError / FileNotFoundError naming the file and the field."""
  path = Path(path)
  raw = read_toml(path, "drives file")
  if set(raw) - {"plant", "drive", "body"}:
    raise _err(path, f"unknown section(s) {', '.join(sorted(set(raw) - {'plant', 'drive', 'body'}))}; "
                     f"allowed: plant, drive, body")
  plant = raw.get("plant", {})
  if set(plant) != set(PLANT_FIELDS):
    missing, extra = set(PLANT_FIELDS) - set(plant), set(plant) - set(PLANT_FIELDS)
    raise _err(path, "[plant] " + (f"lacks {', '.join(sorted(missing))}" if missing else
                                    f"has unknown {', '.join(sorted(extra))}"))
  delays = {k: int(_number(path, f"plant.{k}", plant[k], strict=False, integer=True))
            for k in ("sensor_delay", "actuator_delay")}
  payload = float(_number(path, "plant.payload", plant["payload"], strict=False))
  pr = plant["payload_range"]
  if not (isinstance(pr, list) and len(pr) == 2):
    raise _err(path, f"plant.payload_range must be [low, high] in kg, got {pr!r}")
  pr = tuple(float(_number(path, "plant.payload_range", v, strict=False)) for v in pr)
  if pr[0] > pr[1]:
    raise _err(path, f"plant.payload_range must have low <= high, got {list(pr)}")
  by_name, bounds, intervals, hebi_of, vel_of = {}, {}, {}, {}, {}
  for i, d in enumerate(raw.get("drive", [])):
    name = d.get("name")
    where = f"drive {i + 1} ({name or '?'})"
    if not isinstance(name, str):
      raise _err(path, f"{where}: 'name' (the robot's joint name) is required")
    known = {"name", "calibrate", "interval", "hebi", "velocity", *DRIVE_FIELDS, *SPRING_FIELDS, *OVERRIDE_FIELDS}
    if set(d) - known:
      raise _err(path, f"{where}: unknown field(s) {', '.join(sorted(set(d) - known))}")
    missing = [f for f in DRIVE_FIELDS if f not in d]
    if missing:
      raise _err(path, f"{where}: {', '.join(missing)} required")
    spring = [f for f in SPRING_FIELDS if f in d]
    if spring and len(spring) < len(SPRING_FIELDS):
      raise _err(path, f"{where}: a series-elastic drive needs all of {', '.join(SPRING_FIELDS)}; "
                       f"missing {', '.join(f for f in SPRING_FIELDS if f not in d)}")
    if name in by_name:
      raise _err(path, f"{where}: joint {name!r} has two drives")
    for table, into, strict in (("calibrate", bounds, True), ("interval", intervals, False)):
      for kind, box in _boxes(path, f"{where}.{table}", d.get(table, {}), CALIBRATE_KINDS, strict).items():
        into[(name, kind)] = box
    by_name[name] = {f: float(_number(path, f"{where}.{f}", d[f], strict=f not in ("noise_counts", "spring_damping")))
                     for f in (*DRIVE_FIELDS, *spring)}
    by_name[name].update({f: float(_number(path, f"{where}.{f}", d[f], strict=False)) for f in OVERRIDE_FIELDS if f in d})
    if "hebi" in d:
      if not spring:
        raise _err(path, f"{where}: a [drive.hebi] table needs a series-elastic drive ({', '.join(SPRING_FIELDS)}): "
                         f"HEBI's modules measure effort at their spring")
      hebi_of[name] = _hebi(path, f"{where}.hebi", d["hebi"])
    if "velocity" in d:
      if spring:
        raise _err(path, f"{where}: a [drive.velocity] table is for a stiff drive (its velocity loop drives the "
                         f"torque lag); a series-elastic drive runs [drive.hebi] or the host's torque loop")
      t = d["velocity"]
      if not isinstance(t, dict) or set(t) != set(VELOCITY_FIELDS):
        raise _err(path, f"{where}.velocity must be a table of exactly {', '.join(VELOCITY_FIELDS)}, got {t!r}")
      vel_of[name] = {f: float(_number(path, f"{where}.velocity.{f}", t[f], strict=f != "ki")) for f in VELOCITY_FIELDS}
    if spring and by_name[name]["spring_stiffness_full"] < by_name[name]["spring_stiffness"]:
      raise _err(path, f"{where}: spring_stiffness_full must be >= spring_stiffness (a hardening spring)")
  unknown = set(by_name) - set(joint_names)
  if unknown:
    raise _err(path, f"drives for unknown joint(s) {', '.join(sorted(unknown))}; the robot has {', '.join(joint_names)}")
  missing = [n for n in joint_names if n not in by_name]
  if missing:
    raise _err(path, f"no [[drive]] for joint(s) {', '.join(missing)}")
  cols = {f: np.array([by_name[n].get(f, 0.0) for n in joint_names]) for f in (*DRIVE_FIELDS, *SPRING_FIELDS)}
  sea = np.array([SPRING_FIELDS[0] in by_name[n] for n in joint_names])
  over = {f: np.array([by_name[n].get(f, np.nan) for n in joint_names]) for f in OVERRIDE_FIELDS}
  bodies = []
  for i, b in enumerate(raw.get("body", [])):
    where = f"body {i + 1} ({b.get('name', '?')})"
    if set(b) - {"interval"} != set(BODY_FIELDS) or not isinstance(b["name"], str):
      raise _err(path, f"{where}: a [[body]] has exactly name (an MJCF body) and mass_scale (and an optional interval)")
    if b["name"] in dict(bodies):
      raise _err(path, f"{where}: body {b['name']!r} is scaled twice")
    bodies.append((b["name"], float(_number(path, f"{where}.mass_scale", b["mass_scale"]))))
    if "interval" in b:
      intervals[(b["name"], "mass_scale")] = _boxes(path, where, {"interval": b["interval"]}, ("interval",), False)["interval"]
  d = Drives(**cols, **delays, **over, payload=payload, payload_range=pr, source=path, series_elastic=sea,
             body_mass_scale=tuple(bodies), calibrate_bounds=bounds, intervals=intervals,
             hebi=tuple(hebi_of.get(n) for n in joint_names), velocity=tuple(vel_of.get(n) for n in joint_names))
  for v in vars(d).values():  # read once and shared (`Robot.load_drives`): no reader may change it
    if isinstance(v, np.ndarray):
      v.setflags(write=False)
  return d


def _hebi(path, where, t) -> dict:
  """A `[drive.hebi]` table, checked: `{field: value, "loops": {loop: {field: float}}}`."""
  if not isinstance(t, dict):
    raise _err(path, f"{where} must be a table")
  unknown = set(t) - set(HEBI_FIELDS) - set(HEBI_LOOPS)
  if unknown:
    raise _err(path, f"{where}: unknown field(s) {', '.join(sorted(unknown))}; allowed: "
                     f"{', '.join(HEBI_FIELDS + HEBI_LOOPS)}")
  missing = [f for f in HEBI_FIELDS if f not in t]
  if missing:
    raise _err(path, f"{where}: {', '.join(missing)} required")
  if not isinstance(t["model"], str):
    raise _err(path, f"{where}.model must be a module name such as \"X8-16\", got {t['model']!r}")
  if t["strategy"] not in HEBI_STRATEGIES[1:] or isinstance(t["strategy"], bool):
    raise _err(path, f"{where}.strategy must be one of 1, 2, 3, 4 (HEBI's control strategies), got {t['strategy']!r}")
  out = {"model": t["model"], "strategy": int(t["strategy"])}
  out.update({f: float(_number(path, f"{where}.{f}", t[f])) for f in HEBI_FIELDS[2:]})
  if out["efficiency"] > 1:
    raise _err(path, f"{where}.efficiency must be in (0, 1], got {out['efficiency']!r}")
  loops = {}
  for loop in HEBI_LOOPS:
    lt = t.get(loop, {})
    if not isinstance(lt, dict) or set(lt) - set(HEBI_LOOP_DEFAULTS):
      raise _err(path, f"{where}.{loop} must be a table of {', '.join(HEBI_LOOP_DEFAULTS)}, got {lt!r}")
    vals = dict(HEBI_LOOP_DEFAULTS)
    for f, v in lt.items():
      if isinstance(v, bool) or not isinstance(v, (int, float)) or np.isnan(v):
        raise _err(path, f"{where}.{loop}.{f} must be a number, got {v!r}")
      vals[f] = float(v)
    if vals["min_output"] > vals["max_output"]:
      raise _err(path, f"{where}.{loop}: min_output must be <= max_output")
    if not 0 < vals["output_lowpass"] <= 1:
      raise _err(path, f"{where}.{loop}.output_lowpass must be in (0, 1], got {vals['output_lowpass']!r}")
    loops[loop] = vals
  out["loops"] = loops
  return out


def _boxes(path, where, table, kinds, strict: bool) -> dict:
  """`{kind: (low, high)}` of a `{kind = [low, high]}` table, every one checked (0 < low, and
  low < high where `strict`, else low <= high)."""
  if not isinstance(table, dict) or set(table) - set(kinds):
    raise _err(path, f"{where} must be a table of [low, high] for {', '.join(kinds)}, got {table!r}")
  out = {}
  for kind, b in table.items():
    if not (isinstance(b, list) and len(b) == 2):
      raise _err(path, f"{where}.{kind} must be [low, high], got {b!r}")
    lo, hi = (float(_number(path, f"{where}.{kind}", v)) for v in b)
    if not (lo < hi if strict else lo <= hi):
      raise _err(path, f"{where}.{kind} must have low {'<' if strict else '<='} high, got {b!r}")
    out[kind] = (lo, hi)
  return out


def without_modules(text: str) -> str:
  """A drives file's text without its `[drive.hebi]` tables: those series-elastic drives then run
  the host's PID into their own torque loop (`pidtune.sim.law.series_elastic`): the plant before
  issue 36, which the torque-loop oracles and the hidden-log study (experiments/hidden_log.py) run."""
  import re

  return re.sub(r"\n\[drive\.hebi\]\n.*?(?=\n\[\[drive\]\]|\Z)", "\n", text, flags=re.S)


def structure(drives: Drives, i: int) -> str:
  """Joint `i`'s drive structure: "drive" (its module's own cascade, `[drive.hebi]`: HEBI's modules
  have their spring), "velocity" (a stiff drive's velocity loop), "series-elastic" (the host's PID
  into the drive's torque loop against a spring) or "stiff" (the host's PID into a torque lag)."""
  return ("drive" if drives.on_drive[i] else "velocity" if drives.on_velocity[i]
          else "series-elastic" if drives.series_elastic[i] else "stiff")


def with_structure(drives: Drives, springs: dict) -> Drives:
  """A copy of `drives` with joint `i`'s drive (`springs[i]`) made stiff (None: no spring, its
  spring fields 0) or series-elastic (`{field: value}` for every SPRING_FIELDS), for the host-loop
  drives only ("stiff" or "series-elastic": `structure`); ValueError for any other. The structures
  `pidtune calibrate --structure auto` compares (`pidtune.identify.structure`)."""
  sea = np.array(drives.series_elastic)
  cols = {f: np.array(getattr(drives, f), float) for f in SPRING_FIELDS}
  for i, spring in springs.items():
    if structure(drives, i) not in ("stiff", "series-elastic"):
      raise ValueError(f"joint {i}'s drive is {structure(drives, i)!r}: only a host-loop drive's structure changes")
    sea[i] = spring is not None
    for f in SPRING_FIELDS:
      cols[f][i] = 0.0 if spring is None else float(spring[f])
  for v in (sea, *cols.values()):
    v.setflags(write=False)
  return dataclasses.replace(drives, series_elastic=sea, **cols)


def body_ids(drives: Drives, model) -> list[tuple[int, float]]:
  """`[(body id, mass scale)]` of the drives file's `[[body]]` tables in `model`; ValueError
  naming the file for a body the MJCF lacks."""
  import mujoco

  out = []
  for name, scale in drives.body_mass_scale:
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if b < 0:
      raise _err(drives.source, f"[[body]] {name!r} is not a body of the MJCF")
    out.append((b, scale))
  return out

