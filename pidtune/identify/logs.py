"""Logs of a robot's joints as pidtune reads and writes them, checked before any work.

CSV: a header row; `time` in seconds, increasing; per joint `NAME.position` and `NAME.reference`
(the commanded position) required, `NAME.reference_velocity`, `NAME.velocity` and `NAME.effort`
(the command sent to the drive) optional; `NAME` the robot file's joint name or the MJCF's.
Radians and metres. `read_log` checks it against the robot (one `InputError` line naming the
file, the column and the row); `resample` puts it on the PID period.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path

import numpy as np

from pidtune.files import InputError, write_atomic
from pidtune.identify import bags

REQUIRED = ("position", "reference")
OPTIONAL = ("reference_velocity", "velocity", "effort")
#: A gap between samples longer than this many PID periods is refused (a dropped stretch of log).
MAX_GAP_PERIODS = 5
#: The shortest log anything can be identified from (s): a few of the slowest loop's periods.
MIN_SECONDS = 2.0
#: Refused when the effort sits at the drive's limit for more than this share of the samples.
MAX_SATURATED = 0.2


@dataclasses.dataclass(frozen=True)
class Log:
  """One log: `time [T]` s; per joint (the robot's names, `joints`) `[T, J]` arrays; the optional
  ones None where the log has none; `source` the file it came from."""

  time: np.ndarray
  joints: tuple[str, ...]
  position: np.ndarray
  reference: np.ndarray
  reference_velocity: np.ndarray | None = None
  velocity: np.ndarray | None = None
  effort: np.ndarray | None = None
  source: str = ""

  @property
  def duration(self) -> float:
    return float(self.time[-1] - self.time[0])

  def column(self, j: str) -> int:
    return self.joints.index(j)


def _err(path, msg) -> InputError:
  return InputError(f"log {str(path)!r}: {msg}")


def read_log(path: str | Path, arm, dt: float) -> Log:
  """Reads a CSV log or a ROS 2 bag (a directory, or its `.mcap` / `.db3`: `pidtune.identify.bags`)
  of the joints of `arm` (`pidtune.robots.arm.Arm`) and checks it (module docstring) for a PID
  period `dt`. Raises one `InputError`."""
  robot = arm.robot
  path = Path(path)
  if not path.exists():
    raise _err(path, "no such file")
  log = Log(**bags.read_bag(path, robot)) if bags.is_bag(path) else _read_csv(path, robot)
  check_log(log, arm, dt)
  return log


def _read_csv(path: Path, robot) -> Log:
  try:
    text = path.read_text()
  except (OSError, UnicodeDecodeError) as e:
    raise _err(path, f"cannot be read as text ({e})") from None
  rows = list(csv.reader(io.StringIO(text)))
  if not rows or not rows[0]:
    raise _err(path, "is empty; a header row (time, NAME.position, NAME.reference, ...) is required")
  header = [h.strip() for h in rows[0]]
  if "time" not in header:
    raise _err(path, "has no 'time' column")
  by_mjcf = {j.mjcf: j.name for j in robot.joints}
  cols: dict[str, dict[str, int]] = {}
  for i, h in enumerate(header):
    if h == "time":
      continue
    name, _, field = h.rpartition(".")
    if field not in REQUIRED + OPTIONAL or not name:
      raise _err(path, f"column {h!r} is not NAME.FIELD with FIELD one of {', '.join(REQUIRED + OPTIONAL)}")
    joint = name if name in robot.names else by_mjcf.get(name)
    if joint is None:
      raise _err(path, f"column {h!r}: {name!r} is not a joint of robot {robot.name!r} "
                       f"({', '.join(robot.names)}, or their MJCF names)")
    if field in cols.setdefault(joint, {}):
      raise _err(path, f"column {h!r}: joint {joint} has two {field} columns")
    cols[joint][field] = i
  if not cols:
    raise _err(path, "names no joint (columns NAME.position and NAME.reference)")
  for j, f in cols.items():
    missing = [r for r in REQUIRED if r not in f]
    if missing:
      raise _err(path, f"joint {j} has no {' or '.join(f'{j}.{m}' for m in missing)} column")
  body = rows[1:]
  data = np.empty((len(body), len(header)))
  for r, row in enumerate(body):
    if len(row) != len(header):
      raise _err(path, f"row {r + 2} has {len(row)} fields, the header {len(header)}")
    for c, v in enumerate(row):
      try:
        data[r, c] = float(v)
      except ValueError:
        raise _err(path, f"row {r + 2}, column {header[c]!r}: {v!r} is not a number") from None
  bad = ~np.isfinite(data)
  if bad.any():
    r, c = np.argwhere(bad)[0]
    raise _err(path, f"row {r + 2}, column {header[c]!r}: {body[r][c]!r} (NaN or infinite)")
  joints = tuple(j for j in robot.names if j in cols)
  field = lambda f: (np.stack([data[:, cols[j][f]] for j in joints], 1)
                     if all(f in cols[j] for j in joints) else None)
  return Log(time=data[:, header.index("time")], joints=joints, position=field("position"),
             reference=field("reference"), reference_velocity=field("reference_velocity"),
             velocity=field("velocity"), effort=field("effort"), source=str(path))


def check_log(log: Log, arm, dt: float) -> None:
  """The checks of the module docstring on a read log of `arm`'s joints; raises one `InputError`."""
  p, t = log.source, log.time
  if t.size < 2:
    raise _err(p, f"has {t.size} sample(s); at least {MIN_SECONDS:g} s at the PID period are needed")
  step = np.diff(t)
  if np.any(step <= 0):
    i = int(np.argmax(step <= 0))
    raise _err(p, f"time does not increase at sample {i + 2} ({t[i]!r} then {t[i + 1]!r})")
  if np.max(step) > MAX_GAP_PERIODS * dt:
    i = int(np.argmax(step))
    raise _err(p, f"a gap of {step[i]:.4g} s after t = {t[i]:.4g} s (more than {MAX_GAP_PERIODS} PID periods "
                  f"of {dt:g} s): a dropped stretch of log; cut the log there or record it again")
  if log.duration < MIN_SECONDS:
    raise _err(p, f"lasts {log.duration:.3g} s; at least {MIN_SECONDS:g} s are needed to identify anything")
  for j in log.joints:
    lo, hi = arm.joint_range[arm.index(j)]
    for what, a in (("position", log.position), ("reference", log.reference)):
      x = a[:, log.column(j)]
      if np.any(x < lo - 1e-6) or np.any(x > hi + 1e-6):
        deg = " (degrees? pidtune reads radians and metres)" if np.max(np.abs(x)) > 2 * np.pi else ""
        raise _err(p, f"{j}.{what} reaches {x[np.argmax(np.abs(x))]:.4g}, outside the joint's range "
                      f"[{lo:g}, {hi:g}]{deg}")


def saturated(log: Log, arm) -> dict[str, float]:
  """`{joint: share}` of the logged joints whose effort sits at the drive's limit for more than
  `MAX_SATURATED` of the log (a gripper holding its grip, a loop saturated: its plant cannot be
  seen through it)."""
  out = {}
  if log.effort is not None:
    for c, j in enumerate(log.joints):
      lim = float(arm.torque_limit[arm.index(j)])
      share = float(np.mean(np.abs(log.effort[:, c]) >= 0.99 * lim))
      if share > MAX_SATURATED:
        out[j] = share
  return out


def saturated_error(log: Log, arm, j: str, share: float) -> InputError:
  lim = float(arm.torque_limit[arm.index(j)])
  return _err(log.source, f"{j}.effort sits at the drive's limit ({lim:g}) for {100 * share:.0f} % of the log: the "
                          f"loop was saturated, its plant cannot be seen through it; log a gentler motion "
                          f"(or leave {j} out of --joints)")


def select(log: Log, joints) -> Log:
  """`log` of `joints` only (a subset of its own, in the order given)."""
  c = [log.column(j) for j in joints]
  pick = lambda a: None if a is None else a[:, c]
  return dataclasses.replace(log, joints=tuple(joints), position=pick(log.position), reference=pick(log.reference),
                             reference_velocity=pick(log.reference_velocity), velocity=pick(log.velocity),
                             effort=pick(log.effort))


def resample(log: Log, dt: float) -> Log:
  """The log on a uniform grid of period `dt` from its first sample (linear interpolation)."""
  t = log.time[0] + dt * np.arange(int(np.floor(log.duration / dt + 1e-9)) + 1)
  interp = lambda a: None if a is None else np.stack(
      [np.interp(t, log.time, a[:, c]) for c in range(a.shape[1])], 1)
  return dataclasses.replace(log, time=t, position=interp(log.position), reference=interp(log.reference),
                             reference_velocity=interp(log.reference_velocity), velocity=interp(log.velocity),
                             effort=interp(log.effort))


def write_log(path: str | Path, log: Log) -> Path:
  """Writes `log` as CSV (the module docstring's format), atomically."""
  fields = [f for f in REQUIRED + OPTIONAL if getattr(log, f) is not None]
  header = ["time"] + [f"{j}.{f}" for j in log.joints for f in fields]
  cols = [log.time] + [getattr(log, f)[:, c] for c in range(len(log.joints)) for f in fields]
  out = io.StringIO()
  w = csv.writer(out, lineterminator="\n")
  w.writerow(header)
  for row in np.stack(cols, 1):
    w.writerow([repr(float(x)) for x in row])
  return write_atomic(path, out.getvalue())
