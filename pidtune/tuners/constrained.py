"""Constrained robust tuning (`pidtune tune`): CMA-ES over the gain box whose objective is the
expected tracking error over perturbed plants, subject to the safety gate's figures
(`pidtune.export.gate`: the controller's path, grasp and settled-goal tolerances, the torque
bound, the peak torque, overshoot, no crash) as constraints.

Each generation draws `plants` perturbed plants (`Simulator.sample_plants`: the drives file's
intervals where it has them, a calibrated one's) and as many noise keys, and scores every
candidate on all of them (common random numbers: one candidate's advantage over another is not a
luckier plant). A candidate's score is its mean reward over the plants; its violation the sum
over the gate's figures of max(0, worst figure over the plants / its limit - 1), a crash counting
as `CRASH_VIOLATION` (`pidtune.sim.feasibility`, the rule every tuner's constrained objective
shares). CMA-ES (evosax's, its ask and tell jitted, the rollouts outside with their traces, which
the controller's figures need) minimises

    fitness = -score                    (feasible: violation 0)
            = INFEASIBLE + violation    (infeasible)

`INFEASIBLE` (10) exceeds any feasible fitness, so every feasible candidate ranks before every
infeasible one, and among infeasible ones the smaller violation ranks first (Deb's rule in one
number). CMA-ES uses only the ranks, so the scale of the violation does not matter beyond its
order. The in-scan version, for every tuner, is `pidtune train --objective constrained`
(`pidtune.problem.reward_fn`): the same figures as running maxima in the rollout's carry.

The recommendation: the finalists (the best feasible candidate of the whole run, of each of the
last `FINAL_GENERATIONS` generations, and the distribution's mean) are re-scored on `score_plants`
fresh plants and keys, all finalists on the same ones (paired), with the robot's own gains (the
baseline); the one with the best mean among those feasible on all of them wins, else (none
feasible) the one that crashed on the fewest of the plants, then the least violating (`pick_of`).
The baseline is one of them: a search that found nothing the rule
ranks before the gains the robot runs recommends those, and says so.

Host-side: the figures come from per-step traces (`Simulator.rollout(traces=True)`), so a
finalist's report can name the figure and the plant.
"""

from __future__ import annotations

import dataclasses
import json
import time

import numpy as np

from pidtune import settings as S
from pidtune.sim.feasibility import (INFEASIBLE, MARGIN_VIOLATION, ROLLED_MARGIN_VIOLATION, margin_violation,
                                    score as deb_score, violation as violation_of)
from pidtune.sim.reward import ci95

FINAL_GENERATIONS = 3
#: The noise stream of the finalists' re-score (generation g's is g).
FINAL_STREAM = 10_000
#: Plants per generation: the search's constraint is the worst figure over them, and the gate's the
#: worst over 64 per seed, so too few let the search settle where the gate's draw fails. Measured on
#: the thesis arm's realistic plant (README, "Tune"): 4 plants passed the gate on one seed of two
#: (seed 0's 4 finalists all infeasible on 64 fresh plants), 8 on one of two, 16 on each of seeds 0-3.
PLANTS = 16
#: Fresh plants the finalists are re-scored on: the gate's number (`pidtune tune --gate-plants`).
SCORE_PLANTS = 64
#: `scale="log"`: the decades of each gain the normalised coordinate spans below the box's top; a
#: coordinate at or below 0 is the box's bottom itself (0 for the thesis box: the term off).
LOG_DECADES = 4.0
#: The default phase-margin floor (deg) of the search: what MATLAB's `pidtune` designs for is 60;
#: 45 is the common textbook floor for a loop with unmodelled lag, and it leaves the thesis arm's
#: baseline (80.7 / 52.1 deg on the realistic plant) inside (docs/margins.md).
MIN_PHASE_MARGIN = 45.0
#: The stable box's grid: values per gain, geometric from the baseline (or 1e-3 of the box's top)
#: to the top.
BOX_GRID = 24


def box_map(low, high, scale: str = "linear"):
  """`(to_gains, to_x)`: the normalised coordinates x in [0, 1] of the search and the gains of the
  box [low, high]. "linear": g = low + (high - low) x. "log": g = low + (high - low) 10^(-D (1 - x))
  for 0 < x <= 1 (D = LOG_DECADES), and low at x <= 0: PID gains are scale parameters (the module's
  stable gains span decades: Kp 15-100, Ki 0-0.01 per tick, Kd 0-3 inside the thesis' box
  [0, 1000] x [0, 1] x [0, 100]), so a step of the search is a factor, not an amount."""
  low, high = (np.asarray(b, np.float64) for b in (low, high))
  span = np.where(high > low, high - low, 1.0)
  if scale == "linear":
    return (lambda x: low + (high - low) * np.clip(x, 0.0, 1.0)), (lambda g: np.clip((g - low) / span, 0.0, 1.0))
  if scale != "log":
    raise ValueError(f"scale must be 'linear' or 'log', got {scale!r}")

  def to_gains(x):
    x = np.clip(x, None, 1.0)
    return np.where(x > 0, low + (high - low) * 10.0 ** (-LOG_DECADES * (1.0 - np.maximum(x, 0.0))), low)

  def to_x(g):
    f = (np.asarray(g, np.float64) - low) / span
    return np.where(f > 0, np.clip(1.0 + np.log10(np.maximum(f, 1e-300)) / LOG_DECADES, 0.0, 1.0), 0.0)

  return to_gains, to_x


@dataclasses.dataclass
class Scored:
  """Candidates `[P, J, 3]` scored on one set of plants: mean reward `[P]`, per-plant rewards
  `[P, m]`, violation `[P]` (0: feasible), the worst figure over the plants per constraint
  `{name: [P]}` (as a fraction of its limit), crashes `[P]` (on any plant) and the fraction of the
  plants each crashed on `[P]` (None: 1 where it crashed)."""

  gains: np.ndarray
  reward: np.ndarray
  rewards: np.ndarray
  violation: np.ndarray
  ratios: dict
  crashed: np.ndarray
  crash_rate: np.ndarray | None = None

  @property
  def crash_fraction(self) -> np.ndarray:
    return np.asarray(self.crashed, float) if self.crash_rate is None else np.asarray(self.crash_rate, float)

  @property
  def feasible(self) -> np.ndarray:
    return self.violation <= 0


def constraint_ratios(sim, res, traj, joints, tol, limits: S.GateLimits) -> dict:
  """`{constraint: [B]}` each rollout's worst figure over its tuned joints as a fraction of its
  limit (1: at the limit), from a traced rollout with metrics (`res`): the gate's figures
  (`feasibility.rollout_figures`) through the rule the in-scan objective uses (`feasibility.ratios`)."""
  from pidtune.sim import feasibility

  f, _ = feasibility.rollout_figures(sim, res, traj, joints, tol)
  fig = {"path": f["path_error"], "grasp": f["grasp_error"], "held": f["held_error"], "held_v": f["held_velocity"],
         "over": f["overshoot"]}
  return feasibility.ratios(np, fig, np.zeros(len(traj), bool), f["peak_torque"], f["saturation"], tol, limits)


def score(sim, joints, gains, traj, params, keys, tol, limits: S.GateLimits) -> Scored:
  """Every candidate of `gains` `[P, J, 3]` on every plant of `params` (`[m, ...]`) with its noise
  key of `keys` (`[m]`), plant i on motion i mod len(traj): `P * m` rollouts in one call."""
  import jax

  P, m = len(gains), len(keys)
  motions = traj.take(np.tile(np.arange(m) % len(traj), P))
  g = np.repeat(np.asarray(gains, np.float64), m, axis=0)
  p = jax.tree.map(lambda a: np.tile(np.asarray(a), (P,) + (1,) * (np.ndim(a) - 1)), params)
  k = jax.random.wrap_key_data(np.tile(np.asarray(jax.random.key_data(keys)), (P, 1)))
  res = sim.rollout(g, motions, joints, params=p, key=k, record=S.Record(traces=True, metrics=True))
  ratios = {n: v.reshape(P, m) for n, v in constraint_ratios(sim, res, motions, joints, tol, limits).items()}
  crashed = np.asarray(res.crashed).reshape(P, m)
  rewards = np.asarray(res.reward, np.float64).reshape(P, m)
  worst = {n: v.max(axis=1) for n, v in ratios.items()}
  violation = violation_of(np, worst, crashed.any(1))
  return Scored(gains=np.asarray(gains, np.float64), reward=rewards.mean(1), rewards=rewards, violation=violation,
                ratios=worst, crashed=crashed.any(1), crash_rate=crashed.mean(1))


def fitness(s: Scored, constrained: bool = True) -> np.ndarray:
  """What CMA-ES minimises (module docstring); not `constrained`: -score, a crash INFEASIBLE
  (the unconstrained problem at the same budget, plants and keys: the price of the constraints)."""
  if not constrained:
    return np.where(s.crashed, INFEASIBLE, -s.reward)
  return -deb_score(np, s.reward, s.violation)


def draw(sim, n: int, perturb: S.Perturbations, seed: int, stream: int):
  """`(params [n, ...], keys [n])`: n perturbed plants and noise keys of (`seed`, `stream`)."""
  import jax

  key = jax.random.fold_in(jax.random.key(seed), stream)
  k_plant, k_noise = jax.random.split(key)
  params = jax.tree.map(np.asarray, sim.sample_plants(k_plant, n, perturb))
  return params, jax.random.split(k_noise, n)


@dataclasses.dataclass(frozen=True)
class Search:
  """The search's settings: CMA-ES `generations` x `popsize` candidates, each scored on `plants`
  perturbed plants (and noise keys) of its generation's stream, the finalists re-scored on
  `score_plants` fresh ones; `seed` the search's and the plants'; `constrained` False: the score
  alone; `start` "baseline" (the robot's default gains of the tuned joints, the design a control
  engineer starts from: the thesis arm's are HEBI's defaults) or "centre" (the box's centre: on
  HEBI's module Ki 0.5 per tick, Kd 50, where every candidate saturates the PWM); `scale` the
  coordinates, "log" or "linear" (`box_map`)."""

  generations: int = 30
  popsize: int = 16
  plants: int = PLANTS
  score_plants: int = SCORE_PLANTS
  seed: int = 0
  constrained: bool = True
  start: str = "baseline"
  scale: str = "log"
  #: deg: a candidate whose worst phase margin (`Problem.margins`, the nominal plant) is under it,
  #: or whose closed loop is unstable, is scored by its deficit without a rollout
  #: (`feasibility.margin_violation`; the finalists are rolled out all the same), and where each
  #: gain alone loses it is found (`stable_box`: the box cut there with `box` "stable"); 0: neither
  min_phase_margin: float = MIN_PHASE_MARGIN
  #: "robot": the robot file's box searched whole, the margin a constraint only (the cut of
  #: `stable_box` reported, not applied); "stable": the box's tops cut where the margin ends, each
  #: gain alone from the baseline. "robot" by default: the cut stops a set that raises Kp and Kd
  #: together short of its margin (measured: the thesis arm's search ended at the cut, -0.149,
  #: against -0.135 past it; the three-link tune of the README was refused at the cut, passed
  #: without it; docs/tune.md)
  box: str = "robot"
  #: where the margin is taken: "nominal" (the nominal plant alone) or "plants" (worst over the
  #: nominal and the generation's own perturbed plants, as the gate takes its margin over its
  #: plants and the search its other figures over the generation's)
  margins_over: str = "nominal"

  def validate(self) -> None:
    if self.margins_over not in ("nominal", "plants"):
      raise ValueError(f"margins_over must be 'nominal' or 'plants', got {self.margins_over!r}")
    if self.generations < 1 or self.popsize < 2 or self.plants < 1 or self.score_plants < 1:
      raise ValueError("tune needs generations >= 1, popsize >= 2, plants >= 1, score_plants >= 1")
    if self.box not in ("stable", "robot"):
      raise ValueError(f"box must be 'stable' or 'robot', got {self.box!r}")
    if not 0 <= self.min_phase_margin < 90:
      raise ValueError(f"--min-phase-margin must be in [0, 90) deg, got {self.min_phase_margin:g}")
    if self.start not in ("baseline", "centre"):
      raise ValueError(f"start must be 'baseline' or 'centre', got {self.start!r}")
    if self.scale not in ("linear", "log"):
      raise ValueError(f"scale must be 'linear' or 'log', got {self.scale!r}")


def tune(problem, limits: S.GateLimits = S.GateLimits(), perturb: S.Perturbations = S.Perturbations(),
         search_settings: Search = Search(), *, tol=None, progress=None, journal=None) -> dict:
  """Constrained robust CMA-ES on `problem` (its motions, joints, plant and gain box; module
  docstring) as `search_settings` say. `tol`: the gate's tolerances (`gate.Tolerances`; default:
  from `limits` over the problem's own motions; `pidtune tune` passes the gate's, from its held-out
  motions). Returns the recommendation, its re-scored figures, the finalists and the record of
  every generation (JSON-ready)."""
  st = search_settings
  st.validate()
  from pidtune.sim import feasibility

  sim, joints, traj = problem.simulator, problem.joints, problem.traj
  tol = tol or feasibility.tolerances(sim.arm, joints, limits, feasibility.configurations(traj))

  floor = st.min_phase_margin

  def rolled(gains, drawn) -> Scored:
    return score(sim, joints, gains, traj, *drawn, tol, limits)

  def score_fn(gains, stream: int, n: int) -> Scored:
    drawn = draw(sim, n, perturb, st.seed, stream)
    if floor <= 0:
      return rolled(gains, drawn)
    from pidtune.sim.plant import unstack

    over = [None, *unstack(drawn[0], n)] if st.margins_over == "plants" else None
    # the finalists (and the baseline) are rolled out whatever their margins: the report's figures
    # are measured, and a pick under the floor says how it fails besides
    return margin_first(problem, gains, floor, lambda g: rolled(g, drawn), every=stream == FINAL_STREAM, params=over)

  low, high = problem.bounds()
  cols = [problem.simulator.arm.index(j) for j in joints]
  baseline = np.asarray(problem.simulator.default_gains, np.float64)[cols, :np.shape(low)[-1]]
  box = None
  if floor > 0:
    cut, box = stable_box(problem, baseline, low, high, floor)
    box["applied"] = st.box == "stable"
    if box["applied"]:
      high = cut
    if progress:
      cut = [f"{b['joint']} {b['gain']} {b['top']:.4g} (was {b['box']:.4g})" for b in box["gains"] if b["cut"]]
      progress(f"the {floor:g} deg margin's box{'' if box['applied'] else ' (reported, not applied: --box robot)'}: "
               + (", ".join(cut) if cut else "no top cut")
               + ("" if box["baseline_ok"] else f"; the baseline itself is under {floor:g} deg, the box kept"))
  # what the scores depend on beyond the search's settings: the plant, the motions, the limits
  tag = {"plant": problem.sim.plant, "task": problem.task.name, "joints": list(joints),
         **({"min_phase_margin": floor} if floor > 0 else {}),
         **({"margins_over": st.margins_over} if floor > 0 and st.margins_over != "nominal" else {}),
         "tolerances": tol.record(), "limits": dataclasses.asdict(limits), "perturb": dataclasses.asdict(perturb),
         "motions": float(np.asarray(traj.q_cmd, np.float64).sum()), **({"start": st.start} if st.start == "baseline" else {})}
  r = search(score_fn, low, high, st, progress=progress, journal=journal, tag=tag, baseline=baseline)
  r.update(start=st.start, scale=st.scale, joints=list(joints), tolerances=tol.record(),
           finalists=[dict(row, gains={j: g for j, g in zip(joints, row["gains"])}) for row in r["finalists"]],
           min_phase_margin=floor, box={"low": np.asarray(low).tolist(), "high": np.asarray(high).tolist(),
                                        **({"stable": box} if box is not None else {})},
           edges=edges(problem, r["gains"], low, high, box))
  r["margins"] = problem.margins(np.asarray(r["gains"])[None]).row(0)
  return r


def margin_first(problem, gains, floor: float, rolled, every: bool = False, params=None) -> Scored:
  """`gains [P, J, G]` scored as `rolled` scores them where their phase margins meet `floor`
  (`feasibility.margin_violation`), the others by their deficit alone, not rolled out: reward the
  crash reward, figures 0, `ratios["phase_margin"]` every candidate's 1 + (floor - worst margin) /
  floor. The rolled-out batch keeps its size (the passing candidates repeated): its compiled
  program is reused; a batch with no passing candidate runs no rollout. `every`: all rolled out,
  the margin's violation added to the figures' where it is short (the finalists' re-score).
  `params`: the plants the margin is the worst over (`Problem.margins`; None: the nominal)."""
  g = np.asarray(gains, np.float64)
  m = problem.margins(g, params=params)
  # rolled out (`every`), a set under the floor ranks before a crash; not rolled out, after it
  v_m = margin_violation(np, m.phase, m.stable, floor, ROLLED_MARGIN_VIOLATION if every else MARGIN_VIOLATION)
  worst = np.where(m.stable.all(1), np.min(np.where(np.isfinite(m.phase), m.phase, 180.0), axis=1), -180.0)
  ratio = 1.0 + (floor - worst) / floor
  if every:
    s = rolled(g)
    return Scored(gains=g, reward=s.reward, rewards=s.rewards, violation=s.violation + v_m,
                  ratios={**s.ratios, "phase_margin": ratio}, crashed=s.crashed, crash_rate=s.crash_rate)
  ok = v_m <= 0
  P = len(g)
  crash = float(problem.sim.crash_reward)
  if ok.any():
    idx = np.flatnonzero(ok)
    s = rolled(g[np.resize(idx, P)])
    n = s.rewards.shape[1]
    rewards = np.full((P, n), crash)
    rewards[idx] = s.rewards[:len(idx)]
    violation = v_m.copy()
    violation[idx] = s.violation[:len(idx)]
    ratios = {k: np.zeros(P) for k in s.ratios}
    for k, v in s.ratios.items():
      ratios[k][idx] = v[:len(idx)]
    crashed = np.zeros(P, bool)
    crashed[idx] = s.crashed[:len(idx)]
  else:
    rewards, violation, ratios, crashed = np.full((P, 1), crash), v_m, {}, np.zeros(P, bool)
  ratios["phase_margin"] = ratio
  return Scored(gains=g, reward=rewards.mean(1), rewards=rewards, violation=violation, ratios=ratios, crashed=crashed)


def stable_box(problem, baseline, low, high, floor: float, n: int = BOX_GRID) -> tuple[np.ndarray, dict]:
  """`(high', record)`: the box's tops of Kp, Ki, Kd cut, each with the other gains at the
  baseline, at the largest value of a geometric grid (`n` values from the baseline to the top)
  below which every grid value keeps the worst phase margin at `floor` and the loop stable on the
  nominal plant (`Problem.margins`). Where the baseline itself is under the floor, the box is kept
  and the record says so."""
  base = np.asarray(baseline, np.float64)
  low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
  J = base.shape[0]
  cands, grids = [base], {}
  for j in range(J):
    for c in range(min(3, base.shape[1])):
      start = max(base[j, c], high[j, c] * 1e-3, low[j, c])
      grid = np.unique(np.concatenate([np.geomspace(start, high[j, c], n), [base[j, c]]])) if high[j, c] > 0 else np.array([0.0])
      grid = grid[grid >= base[j, c]]
      grids[j, c] = grid
      for v in grid:
        g = base.copy()
        g[j, c] = v
        cands.append(g)
  m = problem.margins(np.stack(cands))
  ok = (np.min(m.phase, axis=1) >= floor) & m.stable.all(1)
  new, rows = high.copy(), []
  k = 1
  base_ok = bool(ok[0])
  for j in range(J):
    for c in range(min(3, base.shape[1])):
      grid = grids[j, c]
      passed = ok[k:k + len(grid)]
      k += len(grid)
      top = high[j, c]
      if base_ok and not passed.all():
        first_bad = int(np.argmin(passed))
        top = float(grid[max(first_bad - 1, 0)]) if first_bad > 0 else float(base[j, c])
      new[j, c] = max(top, low[j, c])
      rows.append({"joint": problem.joints[j], "gain": S.GAIN_NAMES[c], "box": float(high[j, c]), "top": float(new[j, c]),
                   "cut": bool(new[j, c] < high[j, c])})
  return new, {"floor": floor, "baseline_ok": base_ok, "gains": rows}


def edges(problem, gains, low, high, box=None, rel: float = 1e-3) -> list[dict]:
  """The gains of the recommendation at their box's edge (within `rel` of its span): each with the
  bound and where it came from (the robot file's box, or the margin's cut of `stable_box`)."""
  g = np.asarray(gains, np.float64)
  out = []
  cut = {(b["joint"], b["gain"]): b for b in (box or {}).get("gains", [])} if (box or {}).get("applied", True) else {}
  for j, name in enumerate(problem.joints):
    for c in range(min(3, g.shape[1])):
      span = high[j, c] - low[j, c]
      if span <= 0:
        continue
      for side, bound in (("top", high[j, c]), ("bottom", low[j, c])):
        if abs(g[j, c] - bound) <= rel * span and not (side == "bottom" and bound == 0 and c > 0):
          b = cut.get((name, S.GAIN_NAMES[c]))
          out.append({"joint": name, "gain": S.GAIN_NAMES[c], "value": float(g[j, c]), "side": side,
                      "bound": float(bound), "from": "margin" if side == "top" and b and b["cut"] else "box"})
  return out


def box_edges(problem, gains, floor: float = MIN_PHASE_MARGIN, low=None, high=None) -> list[dict]:
  """`edges` of `gains [J, G]` against `low`, `high` (default the robot file's box: what `train`
  searched); where a gain sits at a top, the margin's bound for it too (`margin_top`: `stable_box`
  at `floor` on the nominal plant, each gain alone from the baseline; computed only then, as a
  top edge is where a user would widen the box, and it costs a margins batch)."""
  if low is None:
    low, high = problem.bounds()
  low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
  out = edges(problem, gains, low, high)
  if floor > 0 and any(e["side"] == "top" for e in out):
    _, box = stable_box(problem, problem.baseline()[:, :low.shape[-1]], low, high, floor)
    tops = {(b["joint"], b["gain"]): b["top"] for b in box["gains"]}
    for e in out:
      if e["side"] == "top" and box["baseline_ok"]:
        e.update(margin_top=float(tops[e["joint"], e["gain"]]), floor=float(floor))
  return out


def edge_line(e: dict, floor: float | None = None, box: str = "search box",
              widen: str = "the robot file's gain box; widen it there (gain_low / gain_high)") -> str:
  """One line naming a gain at its box's edge (`edges` / `box_edges`), what bounds it and how to
  widen it, and (where known) where the margin ends for it."""
  if e["from"] == "margin":
    why = f"the {floor:g} deg margin's cut; --min-phase-margin lower lifts it"
  else:
    why = widen
  line = f"{e['joint']} {e['gain']} {e['value']:.4g} sits at the {e['side']} of its {box} ({why})"
  if "margin_top" in e:
    line += (f"; the {e['floor']:g} deg phase margin holds to the box's top, each gain alone from the baseline"
             if e["margin_top"] >= e["bound"] else
             f"; the {e['floor']:g} deg phase margin ends at {e['margin_top']:.4g}, each gain alone from the baseline: "
             f"a wider box is unlikely to keep it")
  return line


def pick_of(s: Scored, constrained: bool = True) -> int:
  """The index of the recommendation among the scored sets `s`: the feasible one with the best
  reward; none feasible, the one that crashed on the fewest plants, then the least violating (Deb's
  rule, `fitness`'s order, with the crashes graded: a crash's violation is one tier whatever its
  count, and a crashed rollout's figures, clipped, swamp the rest); `constrained` False, the best
  reward of those that did not crash."""
  if not constrained:
    return int(np.argmax(np.where(s.crashed, -np.inf, s.reward)))
  if s.feasible.any():
    return int(np.argmax(np.where(s.feasible, s.reward, -np.inf)))
  return int(np.lexsort((s.violation, s.crash_fraction))[0])


def search(score_fn, low, high, search_settings: Search, *, progress=None, journal=None, tag=None,
           baseline=None) -> dict:
  """The search of `tune` over the box [`low`, `high`] (`[J, 3]`) with any scorer:
  `score_fn(gains [P, J, 3], stream, n) -> Scored` on the n plants of `stream` (the same stream:
  the same plants and keys for every candidate), generation g's stream g, the finalists'
  10_000 (module docstring).

  `journal`: a JSON-lines file each generation's candidates and scores are appended to (flushed);
  a search killed and run again with the same settings (and `tag`: what else the scores depend
  on) replays the journal's generations through CMA-ES without a rollout (ask is deterministic in
  its key; each replayed generation's candidates are checked against the journal's) and goes on
  from there, to the same result as an unbroken run. `baseline`: gains `[J, 3]` re-scored with the
  finalists on the same plants and keys, reported beside the pick with the paired difference's
  95 % interval, and the pick where no finalist beats it by the pick's rule (`pick_of`; `pick`
  "baseline"), and with `start` "baseline" the point the distribution starts at (else the box's
  centre)."""
  import jax
  import jax.numpy as jnp

  from pidtune.tuners.cmaes import BoxES

  st = search_settings
  st.validate()
  generations, popsize, plants, score_plants, seed, constrained, scale = (
      st.generations, st.popsize, st.plants, st.score_plants, st.seed, st.constrained, st.scale)
  t0 = time.perf_counter()
  low, high = (np.asarray(b, np.float64) for b in (low, high))
  dim = low.size
  es = BoxES(popsize, dim)
  ask, tell = jax.jit(es.ask), jax.jit(es.tell)
  key = jax.random.key(seed)
  key, k = jax.random.split(key)
  x0 = box_map(low, high, scale)[1](np.asarray(baseline, np.float64)).ravel() \
      if st.start == "baseline" and baseline is not None else None
  state = es.init(k, x0)
  box = box_map(low, high, scale)[0]
  to_gains = lambda x: box(np.asarray(x, np.float64).reshape((-1,) + low.shape))
  history, best, last = [], None, []
  match = {"journal_of": {"generations": generations, "popsize": popsize, "plants": plants, "seed": seed,
                          "constrained": constrained, "low": low.tolist(), "high": high.tolist(), "tag": tag,
                          **({"scale": scale} if scale != "linear" else {})}}
  match = json.loads(json.dumps(match))  # as the journal's rows read back (tuples as lists)
  done = {}
  if journal is not None:
    from pidtune.files import append_jsonl, resume_jsonl

    done = resume_jsonl(journal, match, "generation")
  for gen in range(generations):
    key, k_ask, k_tell = jax.random.split(key, 3)
    x, state = ask(k_ask, state)
    row = done.get(gen)
    if row is not None:  # replayed: the same candidates, the journal's scores
      if not np.allclose(np.asarray(x, np.float64), row["x"], rtol=0, atol=1e-6):
        raise ValueError(f"journal {str(journal)!r}: generation {gen}'s candidates differ from this run's; "
                         f"delete it to start over")
      s = Scored(gains=np.asarray(row["gains"]), reward=np.asarray(row["reward"]),
                 rewards=np.asarray(row["rewards"]), violation=np.asarray(row["violation"]),
                 ratios={k: np.asarray(v) for k, v in row["ratios"].items()}, crashed=np.asarray(row["crashed"], bool))
    else:
      done = {}  # a gap: everything after it is recomputed
      s = score_fn(to_gains(x), gen, plants)
      if journal is not None:
        append_jsonl(journal, {**match, "generation": gen, "x": np.asarray(x, np.float64).tolist(),
                               "gains": s.gains.tolist(), "reward": s.reward.tolist(), "rewards": s.rewards.tolist(),
                               "violation": s.violation.tolist(), "crashed": s.crashed.tolist(),
                               "ratios": {k: np.asarray(v).tolist() for k, v in s.ratios.items()}})
    fit = fitness(s, constrained)
    state = tell(k_tell, state, x, jnp.asarray(fit, jnp.float32))
    i = int(np.argmin(fit))
    ok = s.feasible[i] if constrained else not s.crashed[i]
    if ok and (best is None or s.reward[i] > best[1]):
      best = (s.gains[i], float(s.reward[i]))
    last.append(s.gains[i])
    history.append({"generation": gen, "feasible": int(s.feasible.sum()), "best_fitness": float(fit[i]),
                    "best_reward": float(s.reward[i]), "best_feasible": bool(s.feasible[i]),
                    "mean_violation": float(np.mean(s.violation)), "wall_s": time.perf_counter() - t0})
    if progress:
      progress(f"generation {gen + 1}/{generations}{' (from the journal)' if row is not None else ''}: "
               f"{int(s.feasible.sum())}/{popsize} feasible, best "
               + (f"reward {s.reward[i]:.5g}" if s.feasible[i] else f"violation {s.violation[i]:.3g}"))
  finalists = ([best[0]] if best is not None else []) + last[-FINAL_GENERATIONS:] + [to_gains(state.mean)[0]]
  finalists = np.unique(np.round(np.stack(finalists), 12), axis=0)
  n_fin = len(finalists)
  batch = finalists if baseline is None else np.concatenate([finalists, np.asarray(baseline, np.float64)[None]])
  f = score_fn(batch, FINAL_STREAM, score_plants)  # fresh plants and keys: a stream no generation used
  # the pick: the search's own rule (`pick_of`) over the finalists and the baseline, all on the
  # same plants and keys. A search that found nothing better than the gains the robot runs
  # recommends those (issue 40: on the imported HEBI kit a least-violating finalist was picked that
  # tracked at 1.7x the error of the baseline, which violated less)
  pick = pick_of(f, constrained)
  rows = [{"gains": f.gains[a].tolist(), "reward": float(f.reward[a]), "reward_ci95": list(ci95(f.rewards[a])),
           "feasible": bool(f.feasible[a]), "violation": float(f.violation[a]),
           "crash_rate": float(f.crash_fraction[a]),
           "ratios": {n: float(v[a]) for n, v in f.ratios.items()}} for a in range(n_fin)]
  out_base = {}
  if baseline is not None:  # the baseline on the same plants and keys (paired), apart from the finalists
    b = n_fin
    diff = f.rewards[pick] - f.rewards[b]
    out_base = {"baseline": {"gains": f.gains[b].tolist(), "reward": float(f.reward[b]),
                             "reward_ci95": list(ci95(f.rewards[b])), "feasible": bool(f.feasible[b]),
                             "violation": float(f.violation[b]), "crash_rate": float(f.crash_fraction[b])},
                "vs_baseline": {"mean": float(diff.mean()), "ci95": list(ci95(diff))}}
  return {**out_base, "gains": f.gains[pick], "feasible": bool(f.feasible[pick]), "finalists": rows,
          "pick": "baseline" if pick == n_fin else pick,
          "reward": float(f.reward[pick]), "reward_ci95": list(ci95(f.rewards[pick])), "history": history,
          "rollouts": generations * popsize * plants + len(finalists) * score_plants,
          "wall_s": time.perf_counter() - t0,
          "settings": {"generations": generations, "popsize": popsize, "plants": plants,
                       "score_plants": score_plants, "seed": seed, "constrained": constrained}}
