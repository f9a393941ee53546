"""Gain sets: validation, baselines and the `J1=Kp,Ki,Kd` notation, against a robot's description
(default: the thesis arm). No JAX and no MuJoCo here: entry points check gains before either."""

from __future__ import annotations

import numpy as np

from pidtune import settings as S


def _robot(robot):
  if robot is None:
    from pidtune.robots import apple_arm

    return apple_arm.robot()
  return getattr(robot, "robot", robot)  # an Arm carries its Robot


def check_joints(joints, robot=None) -> tuple[str, ...]:
  """Tuned joint names, validated (names of the robot's tunable joints, unique, non-empty)."""
  robot = _robot(robot)
  joints = tuple(joints)
  if not joints:
    raise ValueError("at least one tuned joint is needed")
  for j in joints:
    if j not in robot.names:
      raise ValueError(f"unknown joint {j!r}; known joints: {', '.join(robot.names)}")
    if j not in robot.tuned:
      raise ValueError(f"joint {j!r} of {robot.name} is not tunable (tuned = false in its robot "
                       f"file); tunable: {', '.join(robot.tuned)}")
  if len(set(joints)) != len(joints):
    raise ValueError(f"joints repeat: {joints}")
  return joints


def bounds(joints, robot=None, columns=()) -> tuple[np.ndarray, np.ndarray]:
  """`(low [J, G], high [J, G])` the gain ranges of `joints`: Kp, Ki, Kd and the controller's term
  `columns` (`pidtune.settings.term_columns`; G = 3 + their number)."""
  robot = _robot(robot)
  js = [robot.joint(j) for j in check_joints(joints, robot)]
  low = [list(j.gain_low) + [j.term_bounds(c)[0] for c in columns] for j in js]
  high = [list(j.gain_high) + [j.term_bounds(c)[1] for c in columns] for j in js]
  return np.array(low, np.float64).reshape(len(js), -1), np.array(high, np.float64).reshape(len(js), -1)


def check_gains(gains, joints, robot=None, columns=()) -> np.ndarray:
  """Returns `gains` as `[B, J, G]` float64 (Kp, Ki, Kd, then the term `columns`) or raises
  ValueError naming the bad value and range."""
  robot = _robot(robot)
  joints = check_joints(joints, robot)
  names = S.GAIN_NAMES + tuple(columns)
  g = np.asarray(gains, dtype=np.float64)
  if g.ndim == 2:
    g = g[None]
  if g.ndim != 3 or g.shape[1:] != (len(joints), len(names)) or g.shape[0] == 0:
    raise ValueError(f"gains must have shape [B, {len(joints)}, {len(names)}] (B >= 1; joints "
                     f"{', '.join(joints)}; {', '.join(names)}), got {np.shape(gains)}")
  low, high = bounds(joints, robot, columns)
  # a tuner's float32 answer at a bound rounds to the bound's float32 (0.01 -> 0.0099999998)
  lo_ok = np.minimum(low, low.astype(np.float32).astype(np.float64))
  hi_ok = np.maximum(high, high.astype(np.float32).astype(np.float64))
  bad = ~np.isfinite(g) | (g < lo_ok) | (g > hi_ok)
  if bad.any():
    b, j, k = np.argwhere(bad)[0]
    raise ValueError(f"gain {joints[j]}.{names[k]} of set {b} is {float(g[b, j, k])!r}; allowed "
                     f"range [{low[j, k]:g}, {high[j, k]:g}]")
  return g


def baseline(joints=("J1", "J2"), pid: S.PIDDefaults | None = None, robot=None, columns=()) -> np.ndarray:
  """`[J, G]` the robot's default gains (for the thesis arm, the thesis baseline for J1/J2),
  with `pid`'s overrides, and each term column's baseline (`robot.TERM_BASELINE`: the
  feed-forward its controller runs, the lightest filter)."""
  robot = _robot(robot)
  over = dict(pid.gains) if pid is not None else {}
  joints = check_joints(joints, robot)
  terms = robot.term_baselines(joints, columns)
  return np.array([list(over.get(j, robot.joint(j).gains)) + t for j, t in zip(joints, terms)],
                  dtype=np.float64).reshape(len(joints), -1)


def check_controller(joints, antiwindup: str, terms, robot=None) -> None:
  """ValueError when a tuned joint's robot file does not allow the chosen anti-windup strategy."""
  robot = _robot(robot)
  loops = [t for t in terms if t in S.LOOP_COLUMNS]
  if loops:  # a drive's own inner loops: only where the joint's loop runs on its drive
    on = robot.load_drives().on_drive if robot.drives is not None else None
    off = [j for j in check_joints(joints, robot) if on is None or not on[robot.names.index(j)]]
    if off:
      raise ValueError(f"--loops {' '.join(t.split('_')[0] for t in loops)} tunes a drive's own loops: "
                       f"{', '.join(off)} {'has' if len(off) == 1 else 'have'} no [drive.hebi] table in the robot's "
                       f"drives file (the host PID has only the position loop)")
  ff = [j.name for j in robot.joints if j.ff_velocity_scale != 0.0]
  if ff and "ff_velocity_scale" not in terms:  # the loop that runs has the feed-forward: simulate it
    raise ValueError(f"{', '.join(ff)}: the controller runs a velocity feed-forward (the robot file's "
                     f"ff_velocity_scale, e.g. {robot.joint(ff[0]).ff_velocity_scale:g}); give --terms "
                     f"ff_velocity_scale to simulate the loop that runs")
  for j in check_joints(joints, robot):
    spec = robot.joint(j)
    if antiwindup not in spec.antiwindup:
      raise ValueError(f"joint {j} may use the anti-windup strategies {', '.join(spec.antiwindup)} (its robot "
                       f"file's terms.antiwindup), not {antiwindup!r}")


def parse_gain_spec(spec: str, robot=None) -> tuple[str, tuple[float, ...]]:
  """`"J1=15,0,1"` -> `("J1", (15.0, 0.0, 1.0))`; the controller's term columns follow Kd
  (`J1=15,0,1,0.5` with `--terms ff_velocity_scale`; their number is checked with the problem's)."""
  name, sep, rest = spec.partition("=")
  parts = rest.split(",")
  if not sep or len(parts) < 3:
    raise ValueError(f"gains {spec!r} must read JOINT=KP,KI,KD with the robot's joint name (then any --terms' or "
                     f"--loops' numbers), e.g. J1=15,0,1 on the thesis arm")
  try:
    values = tuple(float(p) for p in parts)
  except ValueError:
    raise ValueError(f"gains {spec!r}: Kp, Ki, Kd must be numbers") from None
  return check_joints([name.strip()], robot)[0], values


def as_dict(gains: np.ndarray, joints) -> dict[str, list[float]]:
  """`[J, 3]` -> `{"J1": [Kp, Ki, Kd], ...}`."""
  return {j: [float(x) for x in g] for j, g in zip(joints, np.asarray(gains))}


def defaults_all(arm, sim: S.SimSettings) -> np.ndarray:
  """`[J, G]` every controlled joint of `arm` at its default gains: Kp, Ki, Kd (with `sim.pid`'s
  overrides) and the term columns' baselines (`pidtune.robots.robot.TERM_BASELINE`; of a held
  joint's terms the law runs only its feed-forward, its controller's own)."""
  cols = sim.term_columns
  terms = np.array(arm.robot.term_baselines(arm.names, cols)).reshape(len(arm.names), len(cols))
  return np.concatenate([sim.pid.gain_array(arm), terms], axis=1)

