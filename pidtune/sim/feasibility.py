"""The gate's figures as constraints of a tuning objective, inside the jitted rollout.

`pidtune.export.gate` judges a gain set on per-step traces, on the host. A tuner needs the same
figures on every candidate of every update, under jit, without keeping traces (B x T x J per
field): `windows` turns each motion's commands into per-step masks once, on the host (they depend
only on the motion, not on the rollout), and the rollout keeps running maxima of the masked
errors in its scan carry (`Simulator.rollout(gate=...)`, `reward_fn(objective="constrained")`).

The masks, in the gate's terms (`gate.controller_figures`, `gate.overshoot`; tested against them):

* `path` `[N, T]`: before the motion's last point (steps before `motion_end`);
* `grasp` `[N, T]`: the hold at the target, from the grasp while the command rests there (at
  least the grasp step);
* `held` `[N, T]`: the settle window, from `goal_time` after the end to the motion's last step;
  `no_window` `[N]`: a motion too short to settle (its held figures are inf: it fails);
* `sign` `[N, T, J]`: +-1 where joint j rests after a move in that direction (the overshoot is the
  largest `(q - q_cmd) * sign` there, at least 0), 0 elsewhere.

And the rule that turns figures into one number a tuner maximises (`score`), shared with
`pidtune tune` (`pidtune.tuners.constrained`): each figure as a fraction of its limit, worst over a
candidate's plants; the violation is the sum of max(0, ratio - 1) (a non-finite ratio counts 1e6),
plus `CRASH_VIOLATION` for a crash; a feasible candidate (violation 0) scores its mean reward, an
infeasible one `-(INFEASIBLE + violation)`. `INFEASIBLE` (10) exceeds any feasible |reward| (a
non-crashed motion's error integral is bounded by the crash error times the motion's length, under
3 on the thesis arm), so every feasible candidate ranks before every infeasible one, and among
infeasible ones the smaller violation ranks first (Deb's rule in one number).
"""

from __future__ import annotations

import numpy as np

INFEASIBLE = 10.0
CRASH_VIOLATION = 100.0
#: A non-finite figure's ratio (a motion too short to settle; NaN after a blow-up).
NONFINITE = 1e6
#: The constraints, in the order `ratios` returns them.
NAMES = ("saturation", "peak_torque", "overshoot", "path_error", "grasp_error", "held_error", "held_velocity")


def motion_end(v_cmd, mask) -> np.ndarray:
  """`[B]` the first step of each motion's final rest (its last step with a nonzero commanded
  velocity, plus one; 0 if it never moves): the controller's "last point" of the trajectory;
  `v_cmd` `[B, T, J]`, `mask` `[B, T]`."""
  moving = np.any(v_cmd != 0, axis=2) & mask
  return np.where(moving.any(1), mask.shape[1] - np.argmax(moving[:, ::-1], axis=1), 0)


def windows(q_cmd, v_cmd, mask, grasp, goal_time: float, dt: float) -> dict:
  """The per-step masks of the module docstring for motions `q_cmd`, `v_cmd` `[N, T, J]` (the
  tuned joints' columns), `mask` `[N, T]`, `grasp` `[N]`."""
  q_cmd, v_cmd, mask = np.asarray(q_cmd), np.asarray(v_cmd), np.asarray(mask, bool)
  N, T, J = q_cmd.shape
  n = mask.sum(axis=1).astype(int)
  end = motion_end(v_cmd, mask)
  k = np.arange(T)[None]
  grasp_w = np.zeros((N, T), bool)
  sign = np.zeros((N, T, J), np.float32)
  for b in range(N):
    g = int(grasp[b])
    if g < n[b]:
      rest = np.all(v_cmd[b, g:n[b]] == 0, axis=1) & np.all(q_cmd[b, g:n[b]] == q_cmd[b, g], axis=1)
      stop = g + (int(np.argmin(rest)) if not rest.all() else rest.size)
      grasp_w[b, g:max(stop, g + 1)] = True
    for a in range(J):
      still = v_cmd[b, :n[b], a] == 0
      edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(np.int8), [0]])))
      prev_end = 0
      for s, e in zip(edges[::2], edges[1::2]):  # rest stretches [s, e)
        if s > 0:
          d = q_cmd[b, s, a] - q_cmd[b, prev_end, a]
          if d != 0:
            sign[b, s:e, a] = np.sign(d)
        prev_end = e - 1
  held = (k >= end[:, None] + int(round(goal_time / dt))) & (k < n[:, None])
  return {"path": k < end[:, None], "grasp": grasp_w, "held": held, "no_window": ~held.any(1), "sign": sign}


def ratios(xp, fig: dict, no_window, peak_ratio, saturation, tol, limits) -> dict:
  """`{constraint: [B]}` each rollout's worst figure over its tuned joints as a fraction of its
  limit: `fig` the running maxima `[B, J]` (`path`, `grasp`, `held`, `held_v`, `over`),
  `peak_ratio` the peak torque over its rating and `saturation` `[B, J]`, `tol` the gate's
  `Tolerances`, `limits` its `GateLimits`. `held_velocity` only where the tolerance is checked."""
  f = lambda x: np.asarray(x, float) if xp is np else xp.asarray(np.asarray(x, np.float32))
  inf = xp.where(no_window[:, None], xp.inf, 0.0)
  out = {"saturation": saturation / max(limits.max_saturation, 1e-12),
         "peak_torque": peak_ratio / max(limits.max_peak_torque, 1e-12),
         "overshoot": fig["over"] / f(tol.goal), "path_error": fig["path"] / f(tol.path),
         "grasp_error": fig["grasp"] / f(tol.grasp), "held_error": fig["held"] / f(tol.goal) + inf}
  if tol.stopped_velocity > 0:
    out["held_velocity"] = fig["held_v"] / tol.stopped_velocity + inf
  return {k: xp.max(v, axis=-1) for k, v in out.items()}


def violation(xp, worst: dict, crashed):
  """The violation of candidates whose worst ratios over their plants are `worst` (`{name: [P]}`)
  and which crashed on any of them (`[P]`): module docstring."""
  v = sum(xp.maximum(0.0, xp.where(xp.isfinite(r), r, NONFINITE) - 1.0) for r in worst.values())
  return xp.where(crashed, CRASH_VIOLATION + v, v)


def score(xp, reward, viol):
  """One number a tuner maximises: the mean `reward` where feasible, else -(INFEASIBLE + violation)."""
  return xp.where(viol <= 0, reward, -(INFEASIBLE + viol))
