"""Gain sets: validation, baselines and the `J1=Kp,Ki,Kd` notation."""

from __future__ import annotations

import numpy as np

from pidtune import settings as S


def check_joints(joints) -> tuple[str, ...]:
  """Tuned joint names, validated (thesis names such as `J1`, unique, non-empty)."""
  joints = tuple(joints)
  if not joints:
    raise ValueError("at least one tuned joint is needed")
  for j in joints:
    if j not in S.JOINTS:
      raise ValueError(f"unknown joint {j!r}; known joints: {', '.join(S.JOINTS)}")
  if len(set(joints)) != len(joints):
    raise ValueError(f"joints repeat: {joints}")
  return joints


def check_gains(gains, joints) -> np.ndarray:
  """Returns `gains` as `[B, J, 3]` float64 or raises ValueError naming the bad value and range."""
  joints = check_joints(joints)
  g = np.asarray(gains, dtype=np.float64)
  if g.ndim == 2:
    g = g[None]
  if g.ndim != 3 or g.shape[1:] != (len(joints), 3) or g.shape[0] == 0:
    raise ValueError(f"gains must have shape [B, {len(joints)}, 3] (B >= 1; joints "
                     f"{', '.join(joints)}; Kp, Ki, Kd), got {np.shape(gains)}")
  bad = ~np.isfinite(g) | (g < S.GAIN_LOW) | (g > S.GAIN_HIGH)
  if bad.any():
    b, j, k = np.argwhere(bad)[0]
    raise ValueError(f"gain {joints[j]}.{S.GAIN_NAMES[k]} of set {b} is {float(g[b, j, k])!r}; allowed "
                     f"range [{S.GAIN_LOW[k]:g}, {S.GAIN_HIGH[k]:g}]")
  return g


def baseline(joints=("J1", "J2"), pid: S.PIDDefaults = S.PIDDefaults()) -> np.ndarray:
  """`[J, 3]` the thesis baseline for J1/J2, the fixed defaults for other joints."""
  d = dict(pid.gains)
  return np.array([S.BASELINE_GAINS.get(j, d[j]) for j in check_joints(joints)])


def parse_gain_spec(spec: str) -> tuple[str, tuple[float, float, float]]:
  """`"J1=15,0,1"` -> `("J1", (15.0, 0.0, 1.0))`."""
  name, sep, rest = spec.partition("=")
  parts = rest.split(",")
  if not sep or len(parts) != 3:
    raise ValueError(f"gains {spec!r} must read JOINT=KP,KI,KD, e.g. J1=15,0,1")
  try:
    values = tuple(float(p) for p in parts)
  except ValueError:
    raise ValueError(f"gains {spec!r}: Kp, Ki, Kd must be numbers") from None
  return check_joints([name.strip()])[0], values


def as_dict(gains: np.ndarray, joints) -> dict[str, list[float]]:
  """`[J, 3]` -> `{"J1": [Kp, Ki, Kd], ...}`."""
  return {j: [float(x) for x in g] for j, g in zip(joints, np.asarray(gains))}
