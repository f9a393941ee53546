"""Tuners side by side at equal budgets (`experiments/leaderboard.py`; README, "Leaderboard").

Every tuner (a2c, random, sobol, cmaes, grad) runs as a `pidtune train` run directory per plant,
task and seed, stopped at each budget in rollouts to score its recommendation; relay is run once
per rule (it is deterministic). Tasks: `thesis` (both joints at the thesis apple; the score is the
recommendation's reward there) and `multi` (train on the multi-apple task's training apples,
score the recommendation on its held-out apples: a fixed-gain tuner's one set on every apple,
the actor-critic's policy per apple; the score is the mean reward). Every score is one
evaluation rollout per motion on the nominal plant with noise seed 0 (paired: every tuner sees
the same noise), as `pidtune evaluate` measures.

The budget of `grad` is in rollout-equivalents: one gradient evaluation of B chains counts as
`cost` x B rollouts, with `cost` the time of the jitted value-and-gradient over the time of the
jitted forward reward on the same B gain sets (best of 3 each, measured once per plant and task
before the first grad run; `grad_cost.json`).

Everything streams to `--out-dir`: `runs/` (the run directories, resumed), `leaderboard.csv` (one
row per plant, task, tuner, seed and budget, appended as measured), `heldout.jsonl` (per-apple
held-out rewards at each run's final budget), `oracle.json` (per-apple CMA-ES optima on the
first held-out apples); a re-run skips what is there and resumes the rest. The summary:
`leaderboard.md`, `leaderboard.json`, `leaderboard.png`.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import shutil
import time
from pathlib import Path

import numpy as np

from pidtune.files import complete_lines, locked, write_atomic, write_json
from pidtune.problem import reward_fn as objective_of
from pidtune.sim.reward import ci95
from pidtune.tuners import registry

ITERATIVE = registry.ITERATIVE
RELAY_RULES = ("zn", "tl")
FIELDS = ("plant", "task", "tuner", "seed", "budget", "updates", "rollouts", "reward", "reward_lo", "reward_hi",
          "best_sample", "best_rescored", "gate", "crash_rate", "wall_s", "rollouts_per_s")
#: A tuner's label with the constrained objective (`--objective constrained`): "cmaes+c".
CONSTRAINED = "+c"
#: A tuner label's controller (`TUNER@NAME`; none: the legacy PID, "pid"): the anti-windup
#: strategy and terms (`SimSettings.antiwindup`, `.terms`) it tunes with (issue 24's "which terms pay").
CONTROLLERS = {"pid": ("legacy", ()), "ff": ("legacy", ("ff_velocity_scale",)), "none": ("none", ()),
               "bc": ("back_calculation", ()), "ci": ("conditional_integration", ()),
               "df": ("legacy", ("derivative_cutoff",)), "grav": ("legacy", ("gravity",)),
               "all": ("back_calculation", ("ff_velocity_scale", "derivative_cutoff", "gravity"))}
AT = "@"


def split_label(label: str) -> tuple[str, bool, str]:
  """`(tuner, constrained, controller)` of a label `TUNER[+c][@CONTROLLER]`."""
  base, _, ctrl = label.partition(AT)
  return base.removesuffix(CONSTRAINED), base.endswith(CONSTRAINED), ctrl or "pid"


@dataclasses.dataclass(frozen=True)
class Plan:
  """What the leaderboard runs. Defaults: sized for about 2 h on 2 cores (measured: README,
  "Leaderboard"): the issue's 5 seeds did not fit, so the ideal plant was cut first (3 seeds,
  budgets up to 4,096), then the realistic plant's seeds (3; `--seeds 5` for all five)."""

  plants: tuple[str, ...] = ("realistic", "ideal")
  tasks: tuple[str, ...] = ("thesis", "multi")
  tuners: tuple[str, ...] = ITERATIVE
  relay_rules: tuple[str, ...] = RELAY_RULES
  seeds: dict = dataclasses.field(default_factory=lambda: {"realistic": 3, "ideal": 3})
  budgets: dict = dataclasses.field(default_factory=lambda: {"realistic": (256, 1024, 4096, 16384),
                                                             "ideal": (256, 1024, 4096)})
  batch: int = 64  # rollouts per update, every tuner
  grad_chains: int = 16  # grad's chains on the thesis task (x per_candidate on multi)
  per_candidate: int = 4  # multi task: apples each black-box / grad candidate is scored on
  n_train: int = 100
  n_test: int = 100
  oracle_apples: int = 20
  oracle_budget: int = 1024  # per-apple CMA-ES rollouts (population 32)
  #: multi task: noise keys per held-out apple (the same keys for every tuner); > 1 records each
  #: key's reward, so the verdict can set a per-apple difference against the noise's spread
  heldout_keys: int = 1
  log_every: int = 16
  #: thesis task: the recommendation re-scored on this many noise keys (the same for every tuner)
  score_keys: int = 16
  #: tuners also run with the constrained objective (the gate's figures as constraints, 4 common
  #: plants per candidate; label "TUNER+c"): the fair question for a user is the best set the gate takes
  constrained: tuple[str, ...] = ("cmaes", "random", "a2c")
  #: the safety gate on every thesis-task recommendation (`pidtune export`'s defaults); 0 targets: none
  gate_targets: int = 100
  gate_plants: int = 64
  gate_seeds: int = 2
  #: the controllers every tuner label runs with (`CONTROLLERS`); "pid" keeps the plain label
  controllers: tuple[str, ...] = ("pid",)

  @classmethod
  def quick(cls) -> "Plan":
    return cls(plants=("ideal",), seeds={"ideal": 2}, budgets={"ideal": (16, 32)}, batch=8,
               grad_chains=2, per_candidate=2, n_train=4, n_test=4, oracle_apples=2,
               oracle_budget=32, log_every=2, score_keys=4, constrained=("cmaes",), gate_targets=2,
               gate_plants=2, gate_seeds=1)

  @property
  def labels(self) -> tuple[str, ...]:
    """Every tuner's label: the tuners, then the constrained ones, each per controller
    (`TUNER@CONTROLLER`; the legacy PID's label is the tuner's alone)."""
    base = self.tuners + tuple(t + CONSTRAINED for t in self.constrained)
    return tuple(b if c == "pid" else f"{b}{AT}{c}" for c in self.controllers for b in base)


def _read_rows(path: Path) -> list[dict]:
  if not path.is_file():
    return []
  raw = path.read_bytes()
  keep = complete_lines(raw)[0]
  if keep != raw:  # a kill mid-row: drop the torn line (atomically; the file's line endings kept)
    write_atomic(path, keep)
  return list(csv.DictReader(io.StringIO(keep.decode(), newline="")))


def _append(path: Path, row: dict) -> None:
  new = not path.is_file() or path.stat().st_size == 0
  with open(path, "a", newline="") as f:
    w = csv.DictWriter(f, fieldnames=FIELDS)
    if new:
      w.writeheader()
    w.writerow(row)


def _append_line(out: Path, name: str, rec: dict) -> None:
  """Appends one JSON line to a stream of `out` (`gate.jsonl`, `heldout.jsonl`) under its lock,
  in one write; a reader drops a torn last line and keeps a cell's last record (`_read_lines`)."""
  with locked(out), open(Path(out) / name, "a") as f:
    f.write(json.dumps(rec) + "\n")


def _read_lines(path: Path, key: tuple[str, ...]) -> list[dict]:
  """A stream of `_append_line`: its complete lines, one record per `key` (the last: a cell re-run
  after its worker died between its record and its row writes the same record again)."""
  recs = {}
  for line in complete_lines(Path(path).read_bytes())[0].decode().splitlines():
    if line.strip():
      r = json.loads(line)
      recs[tuple(str(r[k]) for k in key)] = r
  return list(recs.values())


def _grad_costs(out: Path) -> dict:
  """`grad_cost.json` of a leaderboard folder: `{"plant/task": {"cost", "batch", ...}}`, or {}."""
  path = Path(out) / "grad_cost.json"
  return json.loads(path.read_text()) if path.is_file() else {}


def _in_plan(r: dict, plan: "Plan") -> bool:
  """A row or record of one of the plan's seeds (a folder may hold more, from a larger plan)."""
  return r["plant"] in plan.seeds and int(r["seed"]) < plan.seeds[r["plant"]]


def _key(r) -> tuple:
  return (r["plant"], r["task"], r["tuner"], str(r["seed"]), str(r["budget"]))


class Leaderboard:
  def __init__(self, plan: Plan, out: Path, progress=print):
    self.plan, self.out, self.say = plan, Path(out), progress
    self.out.mkdir(parents=True, exist_ok=True)
    self.csv = self.out / "leaderboard.csv"
    with locked(self.out):
      rows = _read_rows(self.csv)
    if rows and set(FIELDS) - set(rows[0]):
      from pidtune.files import InputError

      raise InputError(f"{str(self.csv)!r} was written by an earlier leaderboard (no "
                       f"{', '.join(sorted(set(FIELDS) - set(rows[0])))} columns): give a new --out-dir")
    self.done = {_key(r) for r in rows}
    self._test, self._gates = {}, {}

  # ---- settings of one run --------------------------------------------------------------------

  def config(self, plant: str, task: str, tuner: str, seed: int, updates: int):
    """The run of a tuner's label (`TUNER` or `TUNER+c`, the constrained objective)."""
    from pidtune.run import presets as P
    from pidtune import settings as S

    label = tuner
    tuner, constrained, ctrl = split_label(label)
    antiwindup, terms = CONTROLLERS[ctrl]
    p = self.plan
    batch = p.batch
    per = p.per_candidate if task == "multi" and tuner != "a2c" else 1
    if tuner == "grad":
      batch = p.grad_chains * per
    common = dict(tuner=tuner, plant=plant, batch=batch, updates=updates, log_every=p.log_every,
                  per_candidate=per, seed=0, antiwindup=antiwindup, terms=terms)
    if constrained:  # the update's rollouts as every tuner's: batch / 4 candidates on 4 common plants each
      common.update(randomize=True, plant_samples=S.MIN_CONSTRAINED_SAMPLES, objective="constrained",
                    batch=max(2, batch // S.MIN_CONSTRAINED_SAMPLES), per_candidate=1)
    if task == "thesis":
      cfg = P.single_config(P.SingleApple(**common))
    else:
      cfg = P.multi_config(P.MultiApple(n_train=p.n_train, n_test=p.n_test, **common))
    # the task's apples come from seed 0 for every run; the seed is the tuner's
    return dataclasses.replace(cfg, experiment=f"leaderboard-{plant}-{task}-{tuner}" + ("" if ctrl == "pid" else f"{AT}{ctrl}"),
                               agent=dataclasses.replace(cfg.agent, seed=seed))

  # ---- scoring --------------------------------------------------------------------------------

  def _score(self, run, gains_per_motion) -> np.ndarray:
    """The evaluation rewards of gains `[N, J, 3]` on the task's scoring motions, on the nominal
    plant, from noise seed 0 (one key per rollout; the same keys for every tuner: paired): the
    thesis apple on `score_keys` keys (gains `[1, J, 3]`), or every held-out apple on its own
    `heldout_keys` keys (`[N]`: the mean over them; `_score_keys` gives each, `[N, K]`)."""
    g = np.asarray(gains_per_motion, np.float64)
    if run.cfg.test_apples == ():
      traj = self._score_traj(run, run.cfg.train_apples[:1])
      traj, g = traj.take(np.zeros(self.plan.score_keys, int)), np.repeat(g[:1], self.plan.score_keys, 0)
      return np.asarray(run.sim.rollout(g, traj, run.joints, key=0).reward, np.float64)
    return self._score_keys(run, g).mean(1)

  def _scores(self, run, task: str, gains_per_motion):
    """`(scores, keyed)`: `_score`'s, and on the multi task each key's `[N, K]` (else None)."""
    if task != "multi":
      return self._score(run, gains_per_motion), None
    keyed = self._score_keys(run, gains_per_motion)
    return keyed.mean(1), keyed

  def _score_keys(self, run, gains_per_motion) -> np.ndarray:
    """`[N, K]`: every held-out apple on `heldout_keys` K keys, rollout n * K + k (one call, so
    the keys depend only on N and K: the same for every tuner)."""
    g = np.asarray(gains_per_motion, np.float64)
    traj, K = self._score_traj(run, run.cfg.test_apples), self.plan.heldout_keys
    n = len(traj)
    if K > 1:
      traj, g = traj.take(np.repeat(np.arange(n), K)), np.repeat(g, K, 0)
    res = run.sim.rollout(g, traj, run.joints, key=0)
    return np.asarray(res.reward, np.float64).reshape(n, K)

  def _gate(self, run, gains) -> dict:
    """The safety gate (`pidtune.export.gate.run`, the plan's targets, plants and seeds) on one
    gain set `[J, 3]` of a thesis-task run: the multi-apple test set's first apples as held-out
    motions, each held 0.5 s at home (the settle window), as `pidtune export` gates it."""
    from pidtune import gains as G, settings as S
    from pidtune.export import gate
    from pidtune.export.source import HELDOUT_APPLES, HELDOUT_SEED
    from pidtune.problem import load_problem
    from pidtune.robots.apple_arm.apples import apple_task
    from pidtune.run.presets import sample_apples

    k = (run.cfg.sim, run.cfg.traj, run.joints)
    if k not in self._gates:
      problem = load_problem(sim=run.cfg.sim, traj=dataclasses.replace(run.cfg.traj, settle_time=S.GATE_SETTLE),
                             joints=run.joints)
      apples = sample_apples(HELDOUT_APPLES, HELDOUT_SEED)[:self.plan.gate_targets]
      self._gates[k] = (problem.simulator, problem.with_task(apple_task(problem.arm, apples)).traj)
    sim, traj = self._gates[k]
    base = G.baseline(run.joints, run.cfg.sim.pid, sim.arm, run.cfg.sim.term_columns)
    rep = gate.run(sim, np.asarray(gains, np.float64), base, run.joints, traj,
                   S.GateSettings(plants=self.plan.gate_plants, seeds=self.plan.gate_seeds))
    return {"passed": rep["passed"], "failed": rep["failed"],
            "margins": {c["figure"]: c["margin"] for c in rep["checks"]}}

  def _score_traj(self, run, apples):
    """The scoring motions to `apples`, planned alike for every tuner: the run's trajectory
    settings without the constrained objective's settle window (a longer motion draws other
    noise, so a constrained run scored on its own training motion was not paired with the
    others; and this cache, keyed by the plant and apples alone, once handed a constrained run
    whichever motion the first run of the process had planned: found 2026-12-24, when the same
    cell on a fresh Ray worker scored −0.006422 against the in-process board's −0.006383)."""
    traj = dataclasses.replace(run.cfg.traj, settle_time=0.0)
    k = (run.cfg.sim.plant, tuple(map(tuple, apples)), traj, run.cfg.sim.ctrl_dt)
    if k not in self._test:
      from pidtune.sim.trajectory import plan

      self._test[k] = plan(run.sim.arm, np.array(apples), traj, run.cfg.sim.ctrl_dt)
    return self._test[k]

  def _recommendation(self, run, task: str) -> np.ndarray:
    states = np.array(run.cfg.train_apples[:1] if task == "thesis" else run.cfg.test_apples)
    return np.asarray(run.tuner.recommend(run.state, states))

  # ---- grad's cost in rollouts ---------------------------------------------------------------

  def _known_cost(self, plant: str, task: str) -> float | None:
    costs = _grad_costs(self.out)
    return float(costs[f"{plant}/{task}"]["cost"]) if f"{plant}/{task}" in costs else None

  def _cost(self, plant: str, task: str, label: str) -> float:
    """grad's cost on this plant and task: as recorded, else measured once on the set-up of the
    grad label `label` (no run directory)."""
    cost = self._known_cost(plant, task)
    if cost is None:
      from pidtune.run.training import prepare

      cost = self.grad_cost(prepare(self.config(plant, task, label, 0, 1)), plant, task)
    return cost

  def grad_cost(self, run, plant: str, task: str) -> float:
    """Measures grad's cost per gradient evaluation on `run` and records it in `grad_cost.json`."""
    costs = _grad_costs(self.out)
    name = f"{plant}/{task}"
    import jax
    import jax.numpy as jnp

    tuner = run.tuner
    fwd = objective_of(run.train_sim, run.joints)
    B = tuner.batch * tuner.per_candidate
    g = jnp.asarray(np.random.default_rng(0).uniform(tuner.low, tuner.high, (B,) + tuner.low.shape), jnp.float32)
    idx = jnp.asarray(np.arange(B) % len(run.train_traj))
    key = jax.random.key(0)
    f = jax.jit(lambda g: fwd(run.data, g, idx, key)[0])
    vg = jax.jit(jax.value_and_grad(lambda g: tuner.reward_fn(run.data, g, idx, key)[0].sum()))
    times = {}
    for name_f, fn in (("forward_s", f), ("value_and_grad_s", vg)):
      jax.block_until_ready(fn(g))  # compile
      best = np.inf
      for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(fn(g))
        best = min(best, time.perf_counter() - t)
      times[name_f] = best
    costs[name] = {**times, "batch": B, "cost": times["value_and_grad_s"] / times["forward_s"]}
    with locked(self.out):  # another worker's plant or task may have landed meanwhile
      write_json(self.out / "grad_cost.json", _grad_costs(self.out) | {name: costs[name]})
    self.say(f"grad cost {name}: {costs[name]['cost']:.2f} rollouts per gradient evaluation")
    return float(costs[name]["cost"])

  # ---- one run, stopped at every budget -------------------------------------------------------

  def run_cell(self, plant: str, task: str, tuner: str, seed: int) -> None:
    from pidtune.run.experiment import Run, has_checkpoint

    budgets = self.plan.budgets[plant]
    todo = [b for b in budgets if (plant, task, tuner, str(seed), str(b)) not in self.done]
    if not todo:
      return
    d = self.out / "runs" / f"{plant}-{task}-{tuner}-s{seed}"
    has_ckpt = has_checkpoint(d)
    if d.exists() and not has_ckpt:  # killed before its first checkpoint was whole: nothing to keep
      shutil.rmtree(d)
    # updates per budget: grad's from its measured cost per rollout
    probe = self.config(plant, task, tuner, seed, 1)
    B = probe.agent.batch * probe.plant_samples  # rollouts per update
    if split_label(tuner)[0] == "grad":
      cost = self._cost(plant, task, tuner)
      steps = [max(1, int(round(b / (cost * B)))) for b in budgets]
    else:
      cost = 1.0
      steps = [b // B for b in budgets]
      if any(b % B for b in budgets):
        raise ValueError(f"budgets {budgets} must be multiples of the batch {B}")
    run = Run.resume(d) if has_ckpt else Run(self.config(plant, task, tuner, seed, steps[-1]), d)
    for b, u in zip(budgets, steps):
      if (plant, task, tuner, str(seed), str(b)) in self.done:
        continue
      if int(run.state.step) > u:  # its row was deleted by hand: the run cannot go back
        from pidtune.files import InputError

        raise InputError(f"{str(self.csv)!r} lacks the row of budget {b} of {str(d)!r}, which is past it "
                         f"(update {int(run.state.step)}); delete that run directory to redo it")
      run.train(progress=False, until=u)
      smp = run.samples()
      upto = smp["step"] <= u
      ok = upto & ~smp["crashed"]
      best_sample = float(smp["reward"][ok].max()) if ok.any() and task == "thesis" else float("nan")
      rec = self._recommendation(run, task)
      scores, keyed = self._scores(run, task, rec)
      # the actor-critic is ranked by its policy and by its best sample, each re-scored alike; a
      # black-box tuner's recommendation is its best sample
      rescored = float("nan")
      if tuner.startswith("a2c") and ok.any():
        g_best = smp["gains"][np.flatnonzero(ok)[np.argmax(smp["reward"][ok])]]
        rescored = float(self._score(run, np.broadcast_to(g_best, rec.shape)).mean())
      verdict = ""
      if task == "thesis" and self.plan.gate_targets:
        g = self._gate(run, rec[0])
        verdict = "passed" if g["passed"] else "refused"
        _append_line(self.out, "gate.jsonl", {"plant": plant, "tuner": tuner, "seed": seed, "budget": b,
                                              "gains": np.asarray(rec[0]).tolist(), **g})
      rollouts = u * B * cost
      lo, hi = ci95(scores)
      row = dict(plant=plant, task=task, tuner=tuner, seed=seed, budget=b, updates=u,
                 rollouts=round(rollouts, 1), reward=float(scores.mean()), reward_lo=lo, reward_hi=hi,
                 best_sample=best_sample, best_rescored=rescored, gate=verdict,
                 crash_rate=float(smp["crashed"][upto].mean()), wall_s=round(run.wall_s, 2),
                 rollouts_per_s=round(rollouts / max(run.wall_s, 1e-9), 1))
      if task == "multi" and b == budgets[-1]:
        self._heldout(plant, tuner, seed, scores, rec, keyed)
      with locked(self.out):
        _append(self.csv, row)
      self.done.add(_key(row))
      self.say(f"{plant:9s} {task:6s} {tuner:6s} seed {seed} budget {b:6d}: reward {row['reward']:.6f} "
               f"({row['wall_s']:.0f} s)")

  def _heldout(self, plant, tuner, seed, scores, gains, keyed=None) -> None:
    rec = {"plant": plant, "tuner": tuner, "seed": seed, "reward": scores.tolist(), "gains": np.asarray(gains).tolist()}
    if keyed is not None and keyed.shape[1] > 1:
      rec["reward_keys"] = keyed.tolist()
    _append_line(self.out, "heldout.jsonl", rec)

  # ---- relay: deterministic, one experiment per rule ------------------------------------------

  def run_relay(self, plant: str, task: str, rule: str) -> None:
    name = f"relay-{rule}"
    if (plant, task, name, "0", "0") in self.done:
      return
    from pidtune.run.training import prepare

    d = self.out / "runs" / f"{plant}-{task}-{name}"
    if d.exists():
      shutil.rmtree(d)  # a leaderboard of an earlier version made one; nothing in it is needed
    cfg = dataclasses.replace(self.config(plant, task, "relay", 0, 1), relay_rule=rule)
    t0 = time.perf_counter()
    run = prepare(cfg)  # runs the experiment (relay.experiment) at the first training apple
    wall = time.perf_counter() - t0
    rep = run.tuner.report
    n = len(run.joints)
    gains = np.broadcast_to(np.array(rep["gains"]), (1 if task == "thesis" else len(run.cfg.test_apples), n, 3))
    scores, keyed = self._scores(run, task, gains)
    verdict = ""
    if task == "thesis" and self.plan.gate_targets:
      verdict = "passed" if self._gate(run, gains[0])["passed"] else "refused"
    lo, hi = ci95(scores)
    row = dict(plant=plant, task=task, tuner=name, seed=0, budget=0, updates=0, rollouts=rep["rollouts"],
               reward=float(scores.mean()), reward_lo=lo, reward_hi=hi, best_sample=float("nan"),
               best_rescored=float("nan"), gate=verdict, crash_rate=0.0, wall_s=round(wall, 2),
               rollouts_per_s=float("nan"))
    if task == "multi":
      self._heldout(plant, name, 0, scores, gains, keyed)
    write_json(self.out / f"relay-{plant}-{task}-{rule}.json", rep)
    with locked(self.out):
      _append(self.csv, row)
    self.done.add(_key(row))
    self.say(f"{plant:9s} {task:6s} {name}: reward {row['reward']:.6f}, gains {np.round(rep['gains'], 3).tolist()}")

  def run_all(self, pool=None) -> None:
    """Every cell of the plan (`stages`), in this process or on `pool` (`pidtune.studies.cells.Pool`)."""
    from pidtune.studies.cells import Pool

    pool = pool or Pool("off")
    for stage in stages(self):
      if pool.remote:
        for _ in pool.run(_board_cell, [(self.out, self.plan, *c) for c in stage]):
          pass
      else:
        for c in stage:
          run_one(self, *c)


# ---- the plan as cells ------------------------------------------------------------------------

def stages(board: Leaderboard) -> list[list[tuple]]:
  """The plan as stages of independent cells (`pidtune.studies.cells`), each stage done before
  the next: grad's cost per plant and task (its budgets in updates depend on it), then relay,
  one round per seed over every plant, task and tuner (the oracle's chunks after the first),
  then each plant's oracle re-scored. In this order the in-process loop runs them, so a
  leaderboard stopped early holds every tuner with fewer seeds, not some tuners."""
  p = board.plan
  costs = [("grad_cost", plant, task) for plant in p.plants for task in p.tasks
           if any(split_label(t)[0] == "grad" for t in p.labels) and board._known_cost(plant, task) is None]
  work = [("relay", plant, task, rule) for plant in p.plants for task in p.tasks for rule in p.relay_rules]
  oracle = "multi" in p.tasks and p.oracle_apples > 0
  for seed in range(max(p.seeds.values())):
    for plant in p.plants:
      if seed >= p.seeds[plant]:
        continue
      work += [("run", plant, task, tuner, seed) for task in p.tasks for tuner in p.labels]
      if seed == 0 and oracle:
        work += [("oracle", plant, c) for c in range(len(oracle_chunks(p)))]
  rescore = [("oracle_rescore", plant) for plant in p.plants] if oracle else []
  return [stage for stage in (costs, work, rescore) if stage]


def run_one(board: Leaderboard, kind: str, *args) -> None:
  """One cell of `stages(board)`."""
  if kind == "grad_cost":
    plant, task = args
    board._cost(plant, task, next(t for t in board.plan.labels if split_label(t)[0] == "grad"))
  elif kind == "relay":
    board.run_relay(*args)
  elif kind == "run":
    board.run_cell(*args)
  elif kind == "oracle":
    oracle_chunk(board, *args)
  elif kind == "oracle_rescore":
    oracle_rescore(board, *args)
  else:
    raise ValueError(f"no leaderboard cell {kind!r}")


def _board_cell(out: Path, plan: Plan, kind: str, *args) -> None:
  """A leaderboard cell on a Ray worker: the folder's board as this worker reads it now."""
  run_one(Leaderboard(plan, out, progress=lambda s: print(s, flush=True)), kind, *args)


# ---- the per-apple oracle -----------------------------------------------------------------------

def oracle_chunks(plan: Plan) -> list[list[int]]:
  """The oracle's apples in its chunks: fixed ranges of `ORACLE_ROLLOUTS_PER_CALL // population`
  apples (so an apple's optimum depends on its chunk, never on what a resumed run had left)."""
  n, pop = plan.oracle_apples, min(32, plan.batch)
  chunk = max(1, min(n, ORACLE_ROLLOUTS_PER_CALL // pop))
  return [list(range(c0, min(n, c0 + chunk))) for c0 in range(0, n, chunk)]


def _oracle_problem(board: Leaderboard, plant: str):
  """The oracle's run (a simulator, trajectories and reward for the held-out apples, the first
  `oracle_apples` as its training apples) and its config."""
  from pidtune.run.training import prepare

  n = board.plan.oracle_apples
  cfg = board.config(plant, "multi", "cmaes", 0, 1)
  cfg = dataclasses.replace(cfg, train_apples=cfg.test_apples[:n], test_apples=cfg.test_apples)
  return prepare(cfg), cfg


def _oracle_have(board: Leaderboard, plant: str) -> dict:
  path = board.out / "oracle.json"
  return (json.loads(path.read_text()) if path.is_file() else {}).get(plant, {})


def _update_oracle(board: Leaderboard, plant: str, update) -> None:
  """`update(apples)` on `plant`'s records of `oracle.json` (`{apple index: record}`), read and
  written back under the folder's lock, so the other plants' and chunks' records stay."""
  path = board.out / "oracle.json"
  with locked(board.out):
    allo = json.loads(path.read_text()) if path.is_file() else {}
    update(allo.setdefault(plant, {}))
    write_json(path, allo)


def oracle_chunk(board: Leaderboard, plant: str, c: int) -> None:
  """The per-apple CMA-ES of `oracle_chunks(plan)[c]`'s apples (one CMA-ES per apple,
  population min(32, batch), `oracle_budget` rollouts, as `--tuner cmaes` on that apple alone),
  side by side in one call (`oracle_cmaes`), merged into `oracle.json` under the folder's lock."""
  chunks = oracle_chunks(board.plan)
  ids = chunks[c]
  if all(str(i) in _oracle_have(board, plant) for i in ids):
    return
  from pidtune import gains as G

  run, _ = _oracle_problem(board, plant)
  pop = min(32, board.plan.batch)
  gens = max(1, board.plan.oracle_budget // pop)
  low, high = G.bounds(run.joints, run.sim.arm, run.cfg.sim.term_columns)
  search = oracle_cmaes(objective_of(run.train_sim, run.joints), low, high, pop, gens)
  pad = ids + [ids[-1]] * (len(chunks[0]) - len(ids))  # one compiled shape: the last chunk padded
  gains, reward = search(run.data, np.asarray(pad), np.asarray(pad))  # each apple's key: its index
  _update_oracle(board, plant, lambda have: have.update(
      {str(i): {"gains": np.asarray(gains[k]).tolist(), "sampled": float(reward[k])} for k, i in enumerate(ids)}))
  board.say(f"oracle {plant} apples {ids[0]}..{ids[-1]}: best sampled {np.asarray(reward[:len(ids)]).round(6).tolist()}")


def oracle_rescore(board: Leaderboard, plant: str) -> None:
  """Each oracle apple's optimum re-scored as every method is: the held-out apples in one batch,
  on the held-out keys (`reward`, and each key's where there are several)."""
  from pidtune import gains as G

  have, n = _oracle_have(board, plant), board.plan.oracle_apples
  if len(have) >= n and all("reward" in v for v in have.values()):
    return
  missing = [i for i in range(n) if str(i) not in have]
  if missing:
    raise RuntimeError(f"oracle {plant}: apples {missing} have no optimum (their chunks did not run)")
  run, cfg = _oracle_problem(board, plant)
  base = G.baseline(run.joints, run.cfg.sim.pid, run.sim.arm, run.cfg.sim.term_columns)
  g = np.broadcast_to(base, (len(cfg.test_apples),) + base.shape).copy()
  for i in range(n):
    g[i] = have[str(i)]["gains"]
  keyed = board._score_keys(run, g)

  def scored(have):
    for i in range(n):
      have[str(i)]["reward"] = float(keyed[i].mean())
      if keyed.shape[1] > 1:
        have[str(i)]["reward_keys"] = keyed[i].tolist()

  _update_oracle(board, plant, scored)


#: The oracle's rollouts per jitted call (apples x population): the MJX batch at which the CPU's
#: throughput levels off (bench.md: B 1024).
ORACLE_ROLLOUTS_PER_CALL = 1024


def oracle_cmaes(reward_fn, low, high, pop: int, gens: int):
  """One CMA-ES per motion, side by side: `search(data, motions [A], seeds [A]) -> (gains
  [A, J, 3], reward [A])`, the best non-crashed sample of each motion's own CMA-ES (evosax's, the
  settings of `--tuner cmaes`: the box's middle, step 0.3, the distance outside the box added to
  the fitness), `gens` generations of `pop` samples each, all A x pop rollouts of a generation in
  one call of `reward_fn`. Each motion's CMA-ES and plant keys come from its seed alone."""
  import jax
  import jax.numpy as jnp

  from pidtune.tuners.cmaes import BoxES

  low, high = jnp.asarray(low, jnp.float32), jnp.asarray(high, jnp.float32)
  dim = int(low.size)
  es = BoxES(pop, dim)

  @jax.jit
  def search(data, motions, seeds):
    keys = jax.vmap(lambda s: jax.random.key(s))(seeds)
    keys, k0 = jax.vmap(lambda k: tuple(jax.random.split(k)))(keys)
    state = jax.vmap(lambda k: es.init(k))(k0)
    A = motions.shape[0]
    idx = jnp.repeat(motions, pop)

    def generation(carry, t):
      state, keys, best_g, best_r = carry
      split = jax.vmap(lambda k: tuple(jax.random.split(k, 4)))(keys)
      keys, k_ask, k_tell, k_plant = split
      x, state = jax.vmap(es.ask)(k_ask, state)  # [A, pop, D]
      g = low + (high - low) * jnp.clip(x, 0.0, 1.0).reshape((A * pop,) + low.shape)
      # the plant key: one per generation (as AskTell folds the step), here from the first motion's
      reward, crashed = reward_fn(data, g, idx, k_plant[0])
      reward, crashed = reward.reshape(A, pop), crashed.reshape(A, pop)
      state = jax.vmap(es.tell)(k_tell, state, x, -reward)
      ok = jnp.where(crashed, -jnp.inf, reward)
      i = jnp.argmax(ok, axis=1)
      r_i = jnp.take_along_axis(ok, i[:, None], 1)[:, 0]
      g_i = g.reshape((A, pop) + low.shape)[jnp.arange(A), i]
      better = r_i > best_r
      best_g = jnp.where(better[:, None, None], g_i, best_g)
      return (state, keys, best_g, jnp.where(better, r_i, best_r)), None

    best0 = (jnp.broadcast_to((low + high) / 2, (A,) + low.shape), jnp.full(A, -jnp.inf, jnp.float32))
    (_, _, best_g, best_r), _ = jax.lax.scan(generation, (state, keys, *best0), jnp.arange(gens))
    return best_g, best_r

  return search


# ---- the summary ------------------------------------------------------------------------------

def _q(x, q):
  return float(np.percentile(x, q)) if len(x) else float("nan")


def summarize(out: Path, plan: Plan, command: str) -> dict:
  """`leaderboard.{json,md,png}` from what `out` holds (any part of the plan that is done)."""
  out = Path(out)
  rows = _read_rows(out / "leaderboard.csv")
  for r in rows:
    for k in ("budget", "updates", "seed"):
      r[k] = int(r[k])
    for k in ("rollouts", "reward", "reward_lo", "reward_hi", "best_sample", "best_rescored", "crash_rate",
              "wall_s", "rollouts_per_s"):
      r[k] = float(r[k])
  rows = [r for r in rows if _in_plan(r, plan)]
  table = []
  for plant in plan.plants:
    for task in plan.tasks:
      names = list(plan.labels) + [f"relay-{r}" for r in plan.relay_rules]
      for tuner in names:
        budgets = (0,) if tuner.startswith("relay") else plan.budgets[plant]
        for b in budgets:
          sel = [r for r in rows if (r["plant"], r["task"], r["tuner"], r["budget"]) == (plant, task, tuner, b)]
          if not sel:
            continue
          rew = np.array([r["reward"] for r in sel])
          gated = [r for r in sel if r["gate"]]
          passing = [r["reward"] for r in gated if r["gate"] == "passed"]
          resc = [r["best_rescored"] for r in sel if np.isfinite(r["best_rescored"])]
          table.append(dict(plant=plant, task=task, tuner=tuner, budget=b, seeds=len(sel),
                            rollouts=float(np.median([r["rollouts"] for r in sel])),
                            median=float(np.median(rew)), q25=_q(rew, 25), q75=_q(rew, 75),
                            best=float(rew.max()), worst=float(rew.min()),
                            ci_halfwidth=float(np.median([(r["reward_hi"] - r["reward_lo"]) / 2 for r in sel])),
                            passed=len(passing), gated=len(gated),
                            best_passing=float(max(passing)) if passing else float("nan"),
                            best_sample_median=float(np.median(resc)) if resc else float("nan"),
                            wall_s=float(np.median([r["wall_s"] for r in sel])),
                            rollouts_per_s=float(np.median([r["rollouts_per_s"] for r in sel]))))
  regret = _regret(out, plan)
  verdict = _verdict(out, plan)
  summary = {"command": command, "plan": dataclasses.asdict(plan), "table": table, "regret": regret,
             "verdict": verdict}
  costs = _grad_costs(out)
  if costs:
    summary["grad_cost"] = costs
  write_json(out / "leaderboard.json", summary)
  write_atomic(out / "leaderboard.md", _markdown(summary))
  if table:
    _figure(out / "leaderboard.png", rows, plan)
  if verdict:
    _regret_figure(out / "regret_workspace.png", out, plan, verdict)
  return summary


def _regret(out: Path, plan: Plan) -> list[dict]:
  """Held-out regret against the best gain set known per apple: the per-apple CMA-ES optimum, or
  any method's own set where it scored higher on that apple (so regret >= 0)."""
  recs, oracle = _heldout_and_best(out, plan)
  table = []
  for plant in plan.plants:
    if plant not in oracle:
      continue  # not done (yet)
    n = len(oracle[plant])
    mine = [r for r in recs if r["plant"] == plant]
    if not mine:
      continue
    best = _best_known(oracle[plant], mine)
    for tuner in sorted({r["tuner"] for r in mine}, key=lambda t: (t.startswith("relay"), t)):
      per_seed = [(best - np.array(r["reward"][:n])) / np.abs(best) for r in mine if r["tuner"] == tuner]
      med = [float(np.median(x)) for x in per_seed]
      table.append(dict(plant=plant, tuner=tuner, seeds=len(per_seed), apples=n,
                        median=float(np.median(med)), q25=_q(med, 25), q75=_q(med, 75),
                        worst_apple=float(np.max(per_seed))))
  return table


def _heldout_and_best(out: Path, plan: Plan):
  """The held-out records of the plan and, per plant, the oracle's per-apple rewards (`[n]`,
  the oracle's apples) and records, or {} where the oracle is not done."""
  path = out / "heldout.jsonl"
  if not path.is_file() or not (out / "oracle.json").is_file():
    return [], {}
  recs = [r for r in _read_lines(path, ("plant", "tuner", "seed")) if _in_plan(r, plan)]
  oracle = json.loads((out / "oracle.json").read_text())
  done = {k: v for k, v in oracle.items() if k in plan.plants and v and all("reward" in a for a in v.values())}
  return recs, done


def _best_known(orc: dict, recs: list[dict]) -> np.ndarray:
  """`[n]` the best reward known on each of the oracle's n apples: the oracle's, or any record's
  where it scored higher (so every regret against it is >= 0)."""
  n = len(orc)
  best = np.array([orc[str(i)]["reward"] for i in range(n)])
  return np.maximum(best, np.max([np.array(r["reward"][:n]) for r in recs], axis=0))


#: The tuners whose recommendation may differ per motion (a label's base name).
CONDITIONED = ("a2c", "ccmaes")


def _is_fixed(rec: dict) -> bool:
  """A fixed-gain tuner's record (its one set on every held-out apple)."""
  return split_label(rec["tuner"])[0] not in CONDITIONED


def _one_set(rec: dict) -> bool:
  """The record's gains are the same on every held-out apple."""
  g = np.asarray(rec["gains"])
  return bool(np.all(g == g[:1]))


def _verdict(out: Path, plan: Plan) -> list[dict]:
  """Issue 22's held-out verdict, per plant, seed and conditioned tuner (`CONDITIONED`; `one_set`
  says where its answer came out the same on every apple): against the best fixed gain set of the same seed and final budget (the
  fixed-gain tuner with the best held-out mean; relay, at a few rollouts, is not a same-budget
  set), on every held-out apple and the same noise keys: wins (with several keys per apple, "beyond
  noise": a per-apple difference over twice its standard error across the keys); and against the
  best set known per apple (the oracle, or any method that did better there) on the oracle's
  apples: median and worst regret, and the share of the oracle's median gain over the fixed set
  that the tuner recovers."""
  recs, oracle = _heldout_and_best(out, plan)
  table = []
  for plant, orc in oracle.items():
    n = len(orc)
    mine = [r for r in recs if r["plant"] == plant]
    if not mine:
      continue
    best = _best_known(orc, mine)
    for seed in sorted({int(r["seed"]) for r in mine}):
      here = [r for r in mine if int(r["seed"]) == seed and not r["tuner"].startswith("relay")]
      fixed = [r for r in here if _is_fixed(r)]
      if not fixed:
        continue
      ref = max(fixed, key=lambda r: np.mean(r["reward"]))
      f_all = np.array(ref["reward"])
      f = f_all[:n]
      gain_oracle = best - f
      for r in (r for r in here if not _is_fixed(r)):
        c_all = np.array(r["reward"])
        c = c_all[:n]
        d = c - f
        row = dict(plant=plant, seed=seed, tuner=r["tuner"], fixed=ref["tuner"], apples=len(c_all), oracle_apples=n,
                   one_set=_one_set(r), wins=int((c_all > f_all).sum()), mean=float(c_all.mean()),
                   fixed_mean=float(f_all.mean()),
                   median_regret=float(np.median((best - c) / np.abs(best))),
                   worst_regret=float(np.max((best - c) / np.abs(best))),
                   fixed_median_regret=float(np.median(gain_oracle / np.abs(best))),
                   oracle_median_gain=float(np.median(gain_oracle)), median_gain=float(np.median(d)),
                   share=float(np.median(d) / np.median(gain_oracle)) if np.median(gain_oracle) > 0 else float("nan"))
        if "reward_keys" in r and "reward_keys" in ref:
          dk = np.array(r["reward_keys"]) - np.array(ref["reward_keys"])  # paired per key, every apple
          se = dk.std(1, ddof=1) / np.sqrt(dk.shape[1])
          row.update(keys=int(dk.shape[1]), wins_beyond_noise=int((dk.mean(1) > 2 * se).sum()),
                     losses_beyond_noise=int((dk.mean(1) < -2 * se).sum()),
                     key_spread=float(np.median(np.array(ref["reward_keys"]).std(1, ddof=1))))
        table.append(row)
  return table


def _regret_figure(path: Path, out: Path, plan: Plan, verdict: list[dict]) -> None:
  """Regret over the workspace: the oracle's apples (x, y; z in the title) coloured by each
  tuner's regret against the best set known per apple, seed 0's conditioned tuners and their fixed set."""
  from matplotlib.figure import Figure
  from pidtune.run import presets as P

  recs, oracle = _heldout_and_best(out, plan)
  apples = P.sample_apples(plan.n_test, 1000)  # the multi task's held-out apples (seed 0's, as `config`)
  panels = []
  for plant in oracle:
    n = len(oracle[plant])
    mine = [r for r in recs if r["plant"] == plant]
    best = _best_known(oracle[plant], mine)
    rows = [v for v in verdict if v["plant"] == plant and v["seed"] == min(x["seed"] for x in verdict)]
    if not rows:
      continue
    names = [rows[0]["fixed"]] + [v["tuner"] for v in rows]
    for name in names:
      r = next(x for x in mine if x["tuner"] == name and int(x["seed"]) == rows[0]["seed"])
      panels.append((plant, name, (best - np.array(r["reward"][:n])) / np.abs(best), n))
  if not panels:
    return
  fig = Figure(figsize=(4.6 * len(panels), 2.8), layout="constrained")
  axes = fig.subplots(1, len(panels), squeeze=False)[0]
  top = max(float(np.percentile(p[2], 95)) for p in panels) or 1.0
  for ax, (plant, name, reg, n) in zip(axes, panels):
    sc = ax.scatter(apples[:n, 0], apples[:n, 1], c=np.clip(reg, 0, top), cmap="viridis", vmin=0, vmax=top, s=30)
    ax.set_title(f"{plant}: {name}, median regret {100 * np.median(reg):.1f} %", fontsize=9)
    ax.set_xlabel("apple x (m)")
    ax.set_ylabel("apple y (m)")
    ax.set_aspect("equal")
  fig.colorbar(sc, ax=list(axes), label="regret (of the best known)")
  fig.savefig(path, dpi=110)


def _pivot(summary: dict) -> list[str]:
  """One table per plant and task: tuners by budget, median [IQR] of the reward (x 1000)."""
  plan = summary["plan"]
  lines = []
  for plant in plan["plants"]:
    for task in plan["tasks"]:
      sel = [r for r in summary["table"] if (r["plant"], r["task"]) == (plant, task)]
      if not sel:
        continue
      budgets = list(plan["budgets"][plant])
      seeds = sorted({r["seeds"] for r in sel if not r["tuner"].startswith("relay")})
      lines += ["", f"**{plant} plant, {task}** (reward x 1000: median [IQR] over {'/'.join(map(str, seeds))} seeds)", "",
                "| tuner | " + " | ".join(str(b) for b in budgets) + " | wall s, largest budget |",
                "|---" * (len(budgets) + 2) + "|"]
      for tuner in dict.fromkeys(r["tuner"] for r in sel):
        rows = {r["budget"]: r for r in sel if r["tuner"] == tuner}
        if tuner.startswith("relay"):
          r = rows[0]
          cells = [f"{1000 * r['median']:.2f} ({r['rollouts']:.0f} rollouts)"] + [""] * (len(budgets) - 1)
          wall = r["wall_s"]
        else:
          cells = [f"{1000 * rows[b]['median']:.2f} [{1000 * rows[b]['q25']:.2f}, {1000 * rows[b]['q75']:.2f}]"
                   if b in rows else "" for b in budgets]
          wall = rows[max(rows)]["wall_s"]
        lines.append(f"| {tuner} | " + " | ".join(cells) + f" | {wall:.0f} |")
      gated = [r for r in sel if r["gated"]]
      if gated:
        lines += ["", f"*The gate* ({plant} plant, {task}): seeds whose recommendation the safety gate passed, and "
                  "the best passing reward x 1000", "",
                  "| tuner | " + " | ".join(str(b) for b in budgets) + " |", "|---" * (len(budgets) + 1) + "|"]
        for tuner in dict.fromkeys(r["tuner"] for r in gated):
          rows = {r["budget"]: r for r in gated if r["tuner"] == tuner}
          cell = lambda r: f"{r['passed']}/{r['gated']}" + (f", {1000 * r['best_passing']:.2f}" if r["passed"] else "")
          if tuner.startswith("relay"):
            cells = [cell(rows[0])] + [""] * (len(budgets) - 1)
          else:
            cells = [cell(rows[b]) if b in rows else "" for b in budgets]
          lines.append(f"| {tuner} | " + " | ".join(cells) + " |")
  return lines


def _markdown(summary: dict) -> str:
  lines = [f"# Leaderboard\n\n`{summary['command']}`\n",
           "Reward of each tuner's recommendation (higher is better; 0 is perfect tracking) on the nominal "
           "plant: the median over seeds and its interquartile range, at each budget in rollouts (grad: "
           "rollout-equivalents; TUNER+c: the constrained objective, 4 common plants per candidate, every "
           "rollout counted). thesis: the mean over `score_keys` noise keys at the thesis apple (the same keys "
           "for every tuner); multi: the mean over the held-out apples, each on its own key. ci: the median over "
           "seeds of the 95 % half-width of a recommendation's mean. a2c best sample: its best training sample "
           "re-scored alike (its policy is the row's reward).",
           *_pivot(summary), "", "Every row:", "",
           "| plant | task | tuner | budget | seeds | median reward | IQR | ci +- | a2c best sample | gate passed | "
           "wall s | rollouts/s |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
  for r in summary["table"]:
    b = f"{r['rollouts']:.0f}" if r["tuner"].startswith("relay") else str(r["budget"])
    g = f"{r['passed']}/{r['gated']}" if r["gated"] else ""
    bs = f"{r['best_sample_median']:.6f}" if np.isfinite(r["best_sample_median"]) else ""
    lines.append(f"| {r['plant']} | {r['task']} | {r['tuner']} | {b} | {r['seeds']} | {r['median']:.6f} | "
                 f"{r['q25']:.6f} .. {r['q75']:.6f} | {r['ci_halfwidth']:.6f} | {bs} | {g} | {r['wall_s']:.0f} | "
                 f"{r['rollouts_per_s']:.0f} |")
  if summary["regret"]:
    lines += ["", "Held-out regret at the final budget against the best gain set known per apple "
              "(median over apples, then the median and IQR over seeds; worst: the worst apple of any seed).", "",
              "| plant | tuner | seeds | apples | median regret | IQR | worst apple |", "|---|---|---|---|---|---|---|"]
    for r in summary["regret"]:
      lines.append(f"| {r['plant']} | {r['tuner']} | {r['seeds']} | {r['apples']} | {100 * r['median']:.1f} % | "
                   f"{100 * r['q25']:.1f} .. {100 * r['q75']:.1f} % | {100 * r['worst_apple']:.1f} % |")
  if summary.get("verdict"):
    lines += ["", "Held-out verdict (issue 22): each conditioned tuner against the best fixed gain set of its seed at "
              "the same budget, on every held-out apple and the same noise keys (regret and share on the oracle's "
              "apples). wins: apples where it scores higher "
              "(beyond noise: by more than twice the standard error over the keys, where recorded); share: its "
              "median gain over the fixed set / the oracle's median gain over it; (one set): its answer was the same "
              "gains on every apple. Figure: regret_workspace.png.", "",
              "| plant | seed | tuner | fixed set | apples | wins | beyond noise (wins / losses) | mean | fixed mean | "
              "oracle's apples | median regret | worst regret | fixed's median regret | share of the oracle's gain | "
              "key spread |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for v in summary["verdict"]:
      noise = f"{v['wins_beyond_noise']} / {v['losses_beyond_noise']} ({v['keys']} keys)" if "keys" in v else ""
      spread = f"{v['key_spread']:.2e}" if "key_spread" in v else ""
      name = v["tuner"] + (" (one set)" if v.get("one_set") else "")
      lines.append(f"| {v['plant']} | {v['seed']} | {name} | {v['fixed']} | {v['apples']} | {v['wins']} | {noise} | "
                   f"{v['mean']:.6f} | {v['fixed_mean']:.6f} | {v.get('oracle_apples', v['apples'])} | "
                   f"{100 * v['median_regret']:.1f} % | "
                   f"{100 * v['worst_regret']:.1f} % | {100 * v['fixed_median_regret']:.1f} % | {v['share']:.2f} | {spread} |")
  if "grad_cost" in summary:
    lines += ["", "grad's cost per gradient evaluation, in forward rollouts of the same batch: "
              + ", ".join(f"{k} {v['cost']:.2f} (B = {v['batch']})" for k, v in summary["grad_cost"].items())]
  return "\n".join(lines) + "\n"


def _figure(path: Path, rows: list[dict], plan: Plan) -> None:
  from matplotlib.figure import Figure  # the object API: no pyplot, no backend switch

  fig = Figure(figsize=(5.2 * len(plan.tasks), 3.8 * len(plan.plants)))
  axes = fig.subplots(len(plan.plants), len(plan.tasks), squeeze=False)
  for ax, (plant, task) in zip(axes.ravel(), [(p, t) for p in plan.plants for t in plan.tasks]):
    for tuner in plan.labels:
      sel = [r for r in rows if (r["plant"], r["task"], r["tuner"]) == (plant, task, tuner)]
      if not sel:
        continue
      bs = sorted({r["budget"] for r in sel})
      x = [np.median([r["rollouts"] for r in sel if r["budget"] == b]) for b in bs]
      err = [np.array([-r["reward"] for r in sel if r["budget"] == b]) for b in bs]
      line, = ax.plot(x, [np.median(e) for e in err], marker="o", label=tuner)
      ax.fill_between(x, [_q(e, 25) for e in err], [_q(e, 75) for e in err], color=line.get_color(), alpha=0.2)
    for rule, m in zip(plan.relay_rules, ("*", "X")):
      sel = [r for r in rows if (r["plant"], r["task"], r["tuner"]) == (plant, task, f"relay-{rule}")]
      if sel:
        ax.scatter([max(sel[0]["rollouts"], 1)], [-sel[0]["reward"]], marker=m, s=80, color="k", label=f"relay-{rule}", zorder=5)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("rollouts (grad: rollout-equivalents)")
    ax.set_ylabel("- reward (tracking error integral, rad s)")
    ax.set_title(f"{plant} plant, {task}: median, IQR over seeds")
    ax.grid(True, which="both", alpha=0.3)
  axes[0][0].legend(fontsize=7)
  fig.tight_layout()
  fig.savefig(path, dpi=110)
