"""The thesis reward (4.1): minus the time integral of |q_cmd - q| over the whole motion."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import UnivariateSpline


def trapezoid_weights(mask: np.ndarray, dt: float) -> np.ndarray:
  """`[N, T]` weights w with sum_k w_k f_k = trapezoid integral of f over the masked samples.

  `mask` must be True on a leading run of samples (the motion) and False after (padding).
  """
  mask = np.asarray(mask, dtype=bool)
  n = mask.sum(axis=1)
  if np.any(n < 2):
    raise ValueError("every motion needs at least two samples")
  w = mask * dt
  rows = np.arange(mask.shape[0])
  w[:, 0] = dt / 2
  w[rows, n - 1] = dt / 2
  return w


def spline_integral(t: np.ndarray, abs_error: np.ndarray) -> float:
  """The thesis' own integral: an interpolating cubic spline of |e| integrated over [t0, tN].

  `s=0` makes the spline interpolate; scipy's default smoothing is ~1 % off at 100 Hz.
  """
  return float(UnivariateSpline(t, abs_error, k=3, s=0).integral(t[0], t[-1]))


def ci95(x) -> tuple[float, float]:
  """`(low, high)`: the 95 % interval of the mean of rewards `x` (normal approximation, 1.96
  standard errors; an infinite interval for one value). The leaderboard's, `pidtune tune`'s and
  the weld study's."""
  x = np.asarray(x, np.float64)
  h = 1.96 * x.std(ddof=1) / np.sqrt(x.size) if x.size > 1 else np.inf
  return float(x.mean() - h), float(x.mean() + h)
