"""Which joints a tuning run may weld in place (`Simulator(weld=...)`), decided by C MuJoCo.

A joint is a candidate when it is not tuned and its command never leaves home over the task's
motions (`Trajectories.constant_joints`). Welding removes its dynamics, and whether that matters
depends on the joint: on the thesis arm the rail (when the apple is at the home height) and the
gripper roll change the reward by under 1e-5 relative, while the two light, lightly damped
fingers swing under the arm's accelerations and welding them changes it by up to 1.3e-3 (README,
"Speed"). So each candidate is probed: the reward of a few gain sets across the gain box on a few
of the task's motions, on the full model and with the joint welded, in float64 C MuJoCo
(`batch_closed_loop`, about a second in all, no compilation). A joint is welded only if every
probe's reward moves by at most `MAX_RELATIVE_ERROR`, and the chosen set is checked together.

The target is 1e-4 relative for any gain set a tuner may try; the probes see four. With the probe
bound at 1e-4 a gain set the probes never tried was measured at 1.37e-4 (a one-joint run on a
fast motion, in tests/run), so the probe bound is ten times tighter than the target.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pidtune import gains as G
from pidtune import settings as S
from pidtune.robots.arm import Arm, build_arm
from pidtune.sim.reference import batch_closed_loop
from pidtune.sim.reward import ci95, trapezoid_weights
from pidtune.sim.trajectory import Trajectories

#: The largest relative reward change a weld may cause on any probe (a tenth of the 1e-4 target).
MAX_RELATIVE_ERROR = 1e-5


def probe_gains(arm: Arm, joints, pid: S.PIDDefaults = S.PIDDefaults()) -> np.ndarray:
  """`[P, J, 3]`: the baseline, the middle of the box, and high Kp and Ki with Kd at a quarter and
  at 45 % of its range: across the box, but short of the top of Kd, where on the thesis arm J2's
  500 Hz velocity loop chatters (README) and any change of the plant, welded or not, moves the
  reward by 1e-3: a probe there would measure the chatter, not the weld."""
  low, high = G.bounds(joints, arm.robot)
  at = lambda kp, ki, kd: low + (high - low) * np.array([kp, ki, kd])
  return np.stack([G.baseline(joints, pid, arm.robot), at(0.5, 0.5, 0.5), at(1.0, 1.0, 0.25), at(1.0, 1.0, 0.45)])


def _rewards(arm: Arm, full: Arm, sim: S.SimSettings, traj: Trajectories, joints, gains) -> np.ndarray:
  """Rewards `[P, N]` (NaN where a probe crashes) of gains `[P, J, 3]` on every motion of `traj`,
  accounted as every rollout is (`pidtune.sim.step`: a crash on any controlled joint)."""
  P, N = len(gains), len(traj)
  cols = [full.index(n) for n in arm.names]
  g = np.repeat(sim.pid.gain_array(arm)[None], P * N, axis=0)
  g[:, [arm.index(j) for j in joints]] = np.repeat(gains, N, axis=0)
  idx = np.tile(np.arange(N), P)
  q_cmd, v_cmd = traj.q_cmd[idx][..., cols], traj.v_cmd[idx][..., cols]
  w = trapezoid_weights(traj.mask, traj.dt)[idx]
  _, crashed, err = batch_closed_loop(arm, sim, g, q_cmd, v_cmd, w=w, mask=traj.mask[idx])
  r = -err[:, [arm.index(j) for j in joints]].sum(-1)
  return np.where(crashed, np.nan, r).reshape(P, N)


def choose_welds(full: Arm, sim: S.SimSettings, traj: Trajectories, joints,
                 max_error: float = MAX_RELATIVE_ERROR, probes: int = 4) -> tuple[tuple, dict]:
  """`(weld, report)`: the `(name, position)` pairs to weld, and each candidate's measured largest
  relative reward change (`report["candidates"]`) and the chosen set's (`report["chosen"]`).
  `probes`: how many of the task's motions to probe (evenly spaced over them)."""
  candidates = traj.constant_joints(full, joints)
  report = {"max_relative_error": max_error, "candidates": {}, "chosen": 0.0}
  if not candidates:
    return (), report
  sub = traj.take(np.unique(np.linspace(0, len(traj) - 1, min(probes, len(traj))).round().astype(int)))
  gains = probe_gains(full, joints, sim.pid)
  ref = _rewards(full, full, sim, sub, joints, gains)

  def error(weld) -> float:
    arm = build_arm(full.robot, sim.sim_dt, weld=weld)
    r = _rewards(arm, full, sim, sub, joints, gains)
    if (np.isnan(r) != np.isnan(ref)).any():
      return float("inf")  # a weld that changes whether a probe crashes
    ok = ~np.isnan(ref)
    return float(np.max(np.abs(r[ok] - ref[ok]) / np.abs(ref[ok]), initial=0.0))

  for c in candidates:
    report["candidates"][c[0]] = error((c,))
  weld = [c for c in candidates if report["candidates"][c[0]] <= max_error]
  while weld:
    report["chosen"] = error(tuple(weld)) if len(weld) > 1 else report["candidates"][weld[0][0]]
    if report["chosen"] <= max_error:
      break
    weld.remove(max(weld, key=lambda c: report["candidates"][c[0]]))  # drop the worst, try again
  if not weld:
    report["chosen"] = 0.0
  return tuple(weld), report


#: A model change on the realistic plant is judged by distributions (issue 23): paired over at
#: least this many perturbed plants and noise keys per gain set ...
DIST_SAMPLES = 64
#: ... its mean reward may shift by less than the shift's 95 % interval and by at most this much
#: relative to the full model's mean, for every gain set.
DIST_MAX_RELATIVE = 1e-3


#: The equivalence test's one-sided level: the change's mean shift and its 90 % interval (two
#: one-sided tests at 5 % each, TOST) must lie inside the margin.
EQUIVALENCE_Z = 1.645


def equivalent(d, d_control) -> dict:
  """Is a model change's paired shift `d` `[n]` (changed - full, per plant and noise key) no
  larger than rounding's? The margin is the rounding control's 95 % range at the same sample
  size: `d_control` `[n]`, the full model against itself with one float32 ulp on the readings on
  the same plants and keys, its 2.5th and 97.5th percentiles (the spread one rollout's reward has
  under rounding alone). Accepted when the 90 % interval of `d`'s mean lies inside that range
  (two one-sided tests, `EQUIVALENCE_Z`): an equivalence test, so a change is accepted on
  evidence that it is small, not for want of evidence that it is large. JSON-ready."""
  d, c = np.asarray(d, np.float64), np.asarray(d_control, np.float64)
  lo_m, hi_m = (float(x) for x in np.percentile(c, [2.5, 97.5]))
  h = EQUIVALENCE_Z * d.std(ddof=1) / np.sqrt(d.size)
  lo, hi = float(d.mean() - h), float(d.mean() + h)
  return {"shift": float(d.mean()), "ci90": [lo, hi], "margin": [lo_m, hi_m],
          "accepted": bool(lo_m <= lo and hi <= hi_m)}


@dataclasses.dataclass(frozen=True)
class Draw:
  """The plants a weld is judged on: `n` perturbed plants and noise keys, drawn from `perturb`'s
  ranges with `seed`."""

  n: int = DIST_SAMPLES
  perturb: S.Perturbations = S.Perturbations()
  seed: int = 0


def judge_by_distribution(full, welded, traj, joints, gains, labels=None, draw: Draw = Draw(),
                          control: bool = False) -> dict:
  """Whether the welded simulator `welded` may stand in for `full` (both `Simulator`s of one plant)
  on the realistic plant, where the encoder's rounding turns any change of the model into another
  draw of a chattering loop, so two single rollouts differ by the spread between noise keys: each
  gain set of `gains` `[P, J, 3]` on the same `draw.n` perturbed plants and noise keys on both models
  (plant i on motion i mod len(traj)), the paired differences' mean, its 95 % interval and its
  size relative to the full model's mean reward. Accepted where, for every gain set, the shift is
  inside its interval and at most `DIST_MAX_RELATIVE` relative. `control`: each gain set's
  rounding control beside it (`full` with one float32 ulp, 1e-7 rad, added to the tuned joints'
  readings at every step, the same plants and keys) and the change judged against it too
  (`equivalent`: `row["equivalence"]`, `"equivalent"` for all; `row["control"]` the relative
  bound's verdict on rounding alone). JSON-ready."""
  import jax

  n, perturb, seed = draw.n, draw.perturb, draw.seed
  key = jax.random.fold_in(jax.random.key(seed), 777)
  k_plant, k_noise = jax.random.split(key)
  params = jax.tree.map(np.asarray, full.sample_plants(k_plant, n, perturb))
  keys = jax.random.split(k_noise, n)
  motions = traj.take(np.arange(n) % len(traj))
  def bound(d, r_full) -> dict:
    """The relative bound's verdict on paired shifts `d`: inside their 95 % interval and at most
    DIST_MAX_RELATIVE of the full model's mean."""
    lo, hi = ci95(d)
    half = (hi - lo) / 2
    rel = abs(d.mean()) / max(abs(r_full.mean()), 1e-12)
    return {"shift": float(d.mean()), "ci95": float(half), "relative": float(rel),
            "accepted": bool(abs(d.mean()) <= half and rel <= DIST_MAX_RELATIVE)}

  rows = []
  for i, g in enumerate(np.asarray(gains, np.float64)):
    gg = np.repeat(g[None], n, axis=0)
    r_full = np.asarray(full.rollout(gg, motions, joints, params=params, key=keys).reward, np.float64)
    r_weld = np.asarray(welded.rollout(gg, motions, joints, params=params, key=keys).reward, np.float64)
    d = r_weld - r_full
    row = {"gains": labels[i] if labels else g.tolist(), "full_mean": float(r_full.mean()), **bound(d, r_full),
           "spread_between_plants": float(r_full.std(ddof=1))}
    if control:  # the rounding control on the same plants and keys, and the equivalence test against it
      r_ulp = np.asarray(full.rollout(gg, motions, joints, params=params, key=keys,
                                      offset=np.full((1, motions.q_cmd.shape[1], len(joints)), 1e-7)).reward, np.float64)
      c = r_ulp - r_full
      row["equivalence"] = equivalent(d, c)
      row["control"] = {k: v for k, v in bound(c, r_full).items() if k != "relative"}
    rows.append(row)
  out = {"weld": [list(w) for w in welded.weld], "samples": n, "max_relative": DIST_MAX_RELATIVE,
         "rows": rows, "accepted": all(r["accepted"] for r in rows)}
  if control:
    out["equivalent"] = all(r["equivalence"]["accepted"] for r in rows)
  return out
