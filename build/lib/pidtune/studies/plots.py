"""The thesis' figures (chapter 6) from a run's samples, as PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pidtune import settings as S

# matplotlib's object API (a `Figure` and its own canvas): no pyplot, no backend switch, no global
# state touched by importing this module or drawing a figure.


def reward_over_steps(path: Path, step, reward, crashed, baseline: float, title: str):
  """Fig. 6.1 / 6.5 / 6.9: every sampled reward per update (crashes left out), the batch mean and
  the baseline as a red line."""
  fig = Figure(figsize=(8, 4.5))
  ax = fig.subplots()
  ok = ~crashed
  ax.scatter(step[ok], reward[ok], s=3, alpha=0.3, label="samples (crashes excluded)")
  steps = np.unique(step)
  means = [reward[(step == s) & ok].mean() if np.any((step == s) & ok) else np.nan for s in steps]
  ax.plot(steps, means, color="k", lw=1, label="batch mean")
  ax.axhline(baseline, color="r", lw=1.5, label=f"baseline {baseline:.4f}")
  ax.set(xlabel="update", ylabel="reward (-integral |e| dt)", title=title)
  ax.legend(loc="lower right")
  fig.tight_layout()
  fig.savefig(path, dpi=110)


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


def gains_vs_reward(path: Path, gains, reward, crashed, joint: str):
  """Fig. 6.4 / 6.8 / 6.13: (Kp, Ki, Kd) of every sample, coloured by its reward."""
  fig = Figure(figsize=(7, 6))
  ax = fig.add_subplot(projection="3d")
  ok = ~crashed
  sc = ax.scatter(gains[ok, 0], gains[ok, 1], gains[ok, 2], c=reward[ok], cmap="coolwarm", s=4)
  ax.set(xlabel="Kp", ylabel="Ki", zlabel="Kd", title=f"{joint}: gains coloured by reward")
  fig.colorbar(sc, ax=ax, shrink=0.6, label="reward")
  fig.tight_layout()
  fig.savefig(path, dpi=110)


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


def _axis(values: np.ndarray, bins: int = 25):
  """Cell centres and the cell of each value: the grid's own points when there are few."""
  u = np.unique(values)
  if u.size <= 60:
    return u, np.searchsorted(u, values)
  edges = np.linspace(values.min(), values.max(), bins + 1)
  return 0.5 * (edges[1:] + edges[:-1]), np.clip(np.digitize(values, edges) - 1, 0, bins - 1)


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
