"""The thesis' figures (chapter 6) from a run's samples, as PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pidtune import settings as S

# matplotlib's object API (a `Figure` and its own canvas): no pyplot, no backend switch, no global
# state touched by importing this module or drawing a figure.


def reward_over_steps(path: Path, step, reward, crashed, baseline: float, title: str):
  """Fig. 6.1 / 6.5 / 6.9, as the error: every sampled -reward (the integral of |e| dt) per update
  on a log scale (crashes left out), the batch mean, the best so far and the baseline. On a linear
  reward axis the baseline sets the range and squeezes the learning into its top few percent."""
  fig = Figure(figsize=(8, 4.5))
  ax = fig.subplots()
  ok = ~crashed
  err = np.maximum(-np.asarray(reward, np.float64), 1e-12)
  ax.scatter(step[ok], err[ok], s=3, alpha=0.3, label="samples (crashes excluded)")
  steps = np.unique(step)
  per_step = [err[(step == s) & ok] for s in steps]
  means = [e.mean() if e.size else np.nan for e in per_step]
  best = np.fmin.accumulate([e.min() if e.size else np.nan for e in per_step])
  ax.plot(steps, means, color="k", lw=1, label="batch mean")
  ax.plot(steps, best, color="g", lw=1.2, label=f"best so far ({best[-1]:.4g})")
  ax.axhline(-baseline, color="r", lw=1.5, label=f"baseline {-baseline:.4g}")
  ax.set_yscale("log")
  ax.set(xlabel="update", ylabel="-reward = integral |e| dt (rad s), log scale", title=title)
  ax.legend(loc="upper right", fontsize=8)
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  return fig


def gains_over_steps(path: Path, step, gains, crashed, joint: str, low, high):
  """Fig. 6.2 / 6.3 / 6.6 / 6.7 / 6.11 / 6.12: each gain sampled per update, one joint; the axes
  span the joint's gain range `low`, `high` `[3]`."""
  fig = Figure(figsize=(13, 4))
  axes = fig.subplots(1, 3)
  for k, ax in enumerate(axes):
    ax.scatter(step[~crashed], gains[~crashed, k], s=3, alpha=0.3)
    ax.set(xlabel="update", ylabel=S.GAIN_NAMES[k], ylim=(low[k], high[k]),
           title=f"{joint} {S.GAIN_NAMES[k]}")
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  return fig


def robust_limits(values, lo: float = 5, hi: float = 95) -> tuple[float, float]:
  """Colour limits from the `lo`-th and `hi`-th percentiles: a few outliers do not stretch the
  scale (values beyond it take the end colours)."""
  v = np.asarray(values, np.float64)
  v = v[np.isfinite(v)]
  if v.size == 0:
    return 0.0, 1.0
  a, b = np.percentile(v, [lo, hi])
  return (float(a), float(b)) if b > a else (float(a) - 0.5, float(a) + 0.5)


def gains_vs_reward(path: Path, gains, reward, crashed, joint: str):
  """Fig. 6.4 / 6.8 / 6.13 as three 2-D panels (Kp-Kd, Kp-Ki, Kd-Ki) of every sample, coloured by
  its error (-reward, log scale) within its 5-95 % range; crashes left out. The thesis' 3-D scatter
  hid one axis behind the others and let a few outliers set the colour scale."""
  from matplotlib.colors import LogNorm

  ok = ~crashed
  err = np.maximum(-np.asarray(reward, np.float64)[ok], 1e-12)
  g = np.asarray(gains)[ok]
  lo, hi = robust_limits(np.log10(err))
  norm = LogNorm(10 ** lo, 10 ** hi)
  fig = Figure(figsize=(13, 4.2), layout="constrained")
  axes = fig.subplots(1, 3)
  order = np.argsort(-err)  # the best samples drawn last, on top
  sc = None
  for ax, (x, y) in zip(axes, ((0, 2), (0, 1), (2, 1))):
    sc = ax.scatter(g[order, x], g[order, y], c=err[order], cmap="viridis_r", norm=norm, s=5)
    ax.set(xlabel=S.GAIN_NAMES[x], ylabel=S.GAIN_NAMES[y], title=f"{joint}: {S.GAIN_NAMES[x]} vs {S.GAIN_NAMES[y]}")
  if sc is not None:
    fig.colorbar(sc, ax=list(axes), label="-reward = integral |e| dt, lower is better\n(5-95 % colour range)",
                 extend="both")
  fig.savefig(path, dpi=110)
  return fig


def reward_over_apples(path: Path, apples, baseline, policy, title: str):
  """Fig. 6.10 / 6.14: reward per apple (x, y) for the baseline and for the model."""
  fig = Figure(figsize=(12, 4.5))
  axes = fig.subplots(1, 2, sharey=True)
  lo, hi = min(baseline.min(), policy.min()), max(baseline.max(), policy.max())
  for ax, r, name in zip(axes, (baseline, policy), ("baseline gains", "model gains")):
    sc = ax.scatter(apples[:, 0], apples[:, 1], c=r, cmap="coolwarm", vmin=lo, vmax=hi, s=25)
    ax.set(xlabel="x (m)", ylabel="y (m)", title=f"{title}: {name}, mean {r.mean():.4f}")
  fig.colorbar(sc, ax=axes, label="reward")
  fig.savefig(path, dpi=110)
  return fig


def _axis(values: np.ndarray, bins: int = 25):
  """Cell centres and the cell of each value: the grid's own points when there are few."""
  u = np.unique(values)
  if u.size <= 60:
    return u, np.searchsorted(u, values)
  edges = np.linspace(values.min(), values.max(), bins + 1)
  return 0.5 * (edges[1:] + edges[:-1]), np.clip(np.digitize(values, edges) - 1, 0, bins - 1)


def informative_pair(gains, reward, crashed, swept) -> tuple[int, int]:
  """The two swept gain columns that explain most of the reward's variance one at a time
  (correlation ratio eta^2 over 10 bins of each gain; crashes left out): the heat map's default
  pair. On the thesis arm Ki's range does little, so Kp x Ki, the first pair, shows least."""
  X = gains.reshape(len(gains), -1)
  ok = ~crashed
  r = np.asarray(reward, np.float64)[ok]
  if r.size < 2:
    return tuple(swept[:2])
  total = r.var()
  score = {}
  for i in swept:
    _, bins = _axis(X[ok, i], 10)
    counts = np.bincount(bins)
    filled = counts > 0
    means = np.bincount(bins, weights=r)[filled] / counts[filled]
    score[i] = float(np.sum(counts[filled] * (means - r.mean()) ** 2) / (len(r) * total)) if total > 0 else 0.0
  a, b = sorted(swept, key=lambda i: -score[i])[:2]
  return (a, b) if a < b else (b, a)


def sweep_heatmap(path: Path, gains, reward, crashed, names, ix, iy, title: str):
  """Reward over two gains, each cell the best over the other gains (the others at their best);
  cells where every sample crashed are hatched black."""
  X = gains.reshape(len(gains), -1)
  cx, bx = _axis(X[:, ix])
  cy, by = _axis(X[:, iy])
  best = np.full((cy.size, cx.size), np.nan)
  any_ok = np.zeros_like(best, dtype=bool)
  seen = np.zeros_like(any_ok)
  for r, c, v, bad in zip(by, bx, reward, crashed):
    seen[r, c] = True
    if not bad:
      any_ok[r, c] = True
      best[r, c] = v if np.isnan(best[r, c]) else max(best[r, c], v)
  fig = Figure(figsize=(7, 5.5))
  ax = fig.subplots()
  im = ax.pcolormesh(cx, cy, np.ma.masked_invalid(best), cmap="viridis", shading="nearest")
  crash = seen & ~any_ok
  if crash.any():
    ax.pcolormesh(cx, cy, np.ma.masked_where(~crash, np.ones_like(best)), cmap="gray_r",
                  shading="nearest", hatch="xx", alpha=0.9)
  fig.colorbar(im, ax=ax, label="best reward (crashed cells black)")
  ax.set(xlabel=names[ix], ylabel=names[iy], title=title)
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  return fig


def sweep_reward_vs_gain(path: Path, gains, reward, crashed, names, title: str):
  """Reward against each swept gain; crashed rows as red crosses at the crash reward."""
  X = gains.reshape(len(gains), -1)
  swept = [i for i in range(X.shape[1]) if np.ptp(X[:, i]) > 0]
  fig = Figure(figsize=(4 * len(swept), 3.6))
  axes = fig.subplots(1, len(swept), squeeze=False)
  for ax, i in zip(axes[0], swept):
    ax.scatter(X[~crashed, i], reward[~crashed], s=4, alpha=0.4)
    if crashed.any():
      ax.scatter(X[crashed, i], reward[crashed], s=8, c="r", marker="x", label="crashed")
      ax.legend(loc="lower right")
    ax.set(xlabel=names[i], ylabel="reward")
  fig.suptitle(title)
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  return fig
