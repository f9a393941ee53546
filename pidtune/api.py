"""pidtune as a library: the functions under the command line, typed settings in, result objects
out (the layer under `cli.py`); every command of the CLI parses its flags into these settings
and calls one. `pidtune tune` (`add_parser`, `command`) and `tune`, `evaluate` live here;
`export` is `pidtune.export.commands.write`, `calibrate` `pidtune.identify.commands.calibrate_plant`.

    from pidtune import api

    problem = api.load_problem(robot="arm.toml", task="task.toml")            # host side, checked
    print(api.evaluate(problem, {"shoulder": (60, 0.5, 5)}).reward)           # one rollout per motion
    res = api.tune(api.TuneSettings(robot="arm.toml", task="task.toml"),      # search, gate, file
                   api.ExportSettings(format="ros2", out="gains.yaml"))
    print(res.passed, res.gains)

Every function checks its inputs before any simulation and raises `ValueError` (an `InputError`)
or `FileExistsError` with the line the CLI would print; progress goes to `log(line)` when given."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from pidtune import settings as S
from pidtune.export.commands import ExportResult, limit_flags, write as export
from pidtune.export.source import Source, from_cli, from_file, from_run, from_sweep
from pidtune.identify.commands import CalibrateSettings, CalibrationResult, calibrate_plant as calibrate
from pidtune.problem import load_problem
from pidtune.settings import (ExportSettings, GateLimits, GateSettings, Perturbations, SimSettings,
                              TrajectorySettings)

# ---- evaluate ------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class EvaluateResult:
  """`reward` the mean over the motions (each: minus the tracked joints' integral |e| dt; a crash
  the crash reward), `crashed` whether any crashed, `joint_error` each joint's mean integral, `gains`
  the set that ran ({joint: row}), `evaluations` each motion's `pidtune.sim.evaluate.Evaluation`
  (its traces with `traces=True`)."""

  reward: float
  crashed: bool
  joint_error: dict
  gains: dict
  evaluations: list

  def summary(self, problem) -> dict:
    """`pidtune evaluate --json`'s object: one motion's summary, or the task's with each target's."""
    evs = self.evaluations
    if len(evs) == 1 and problem.task.kind == "apples":
      return evs[0].summary()
    per = [e.summary() for e in evs]
    return {"robot": problem.robot.name, "task": problem.task.name, "reward": self.reward, "crashed": self.crashed,
            "joint_error": self.joint_error, "gains": self.gains,
            "per_target": [{"target": problem.task.targets[i].tolist(), "point": e["apple"], "reward": e["reward"],
                            "crashed": e["crashed"], "joint_error": e["joint_error"]} for i, e in enumerate(per)]}


def evaluate(problem, gains: dict | None = None, traces: bool = False) -> EvaluateResult:
  """`gains` ({joint: (Kp, Ki, Kd, terms...)}; the joints not named at the robot's defaults, a named
  joint the problem does not track added to its reward) rolled out on each of `problem`'s motions
  (`pidtune.problem.load_problem`). Checked (ValueError) before any simulation."""
  from pidtune.sim.evaluate import Evaluation

  given = dict(gains or {})
  if not set(given) <= set(problem.joints):
    problem = problem.with_joints(tuple(dict.fromkeys(problem.joints + tuple(given))))
  g = problem.gains_with(given)
  evs = [Evaluation(joints=problem.joints, gains=g[None], traj=problem.traj.take([i]),
                    result=problem.rollout(g[None], motions=[i], record=S.Record(traces=traces)))
         for i in range(len(problem))]
  per = [e.summary() for e in evs]
  return EvaluateResult(reward=float(np.mean([e["reward"] for e in per])), crashed=any(e["crashed"] for e in per),
                        joint_error={j: float(np.mean([e["joint_error"][j] for e in per])) for j in problem.joints},
                        gains=per[0]["gains"], evaluations=evs)


# ---- tune (`pidtune tune`) -------------------------------------------------------------------------


def add_parser(sub) -> None:
  from pidtune import flags as F
  from pidtune.export import FORMATS, ros2_control

  t = sub.add_parser("tune", help="constrained robust tuning to a gated gain file (robot + task -> OUT)")
  F.problem_flags(t)
  F.plant_flags(t)
  F.controller_flags(t)
  t.add_argument("--out", required=True, help="the gain file to write (checked before any work)")
  t.add_argument("--format", default="ros2", choices=list(FORMATS), help="the file's format (default ros2)")
  t.add_argument("--ros-distro", default="jazzy", choices=list(ros2_control.DISTROS))
  t.add_argument("--generations", type=int, default=30, help="CMA-ES generations (default 30)")
  t.add_argument("--popsize", type=int, default=16, help="candidates per generation (default 16)")
  from pidtune.tuners.constrained import PLANTS

  t.add_argument("--plants", type=int, default=PLANTS,
                 help=f"perturbed plants (and noise keys) every candidate of a generation is scored on (default {PLANTS}: "
                      f"the worst over them predicts the gate's worst over its 64; pidtune.tuners.constrained.PLANTS)")
  t.add_argument("--score-plants", type=int, default=None,
                 help="fresh plants the finalists are re-scored on, paired (default: --gate-plants, the gate's number)")
  t.add_argument("--unconstrained", action="store_true",
                 help="the same search on the mean reward alone (the price of the constraints)")
  t.add_argument("--start", choices=("baseline", "centre"), default="baseline",
                 help="where CMA-ES starts: the robot's default gains (default; the thesis arm's HEBI defaults) or the "
                      "gain box's centre")
  t.add_argument("--scale", choices=("log", "linear"), default="log",
                 help="the search's coordinates over the gain box: log (default; a step is a factor, 4 decades "
                      "below the box's top, then 0) or linear")
  t.add_argument("--min-phase-margin", type=float, default=45.0, metavar="DEG",
                 help="a candidate whose phase margin (pidtune margins, the nominal plant) is under DEG, or whose "
                      "loop is unstable, is scored by its deficit without a rollout; where each gain alone loses "
                      "the margin is reported (--box stable cuts the box there) (default 45; 0: off)")
  t.add_argument("--box", choices=("robot", "stable"), default="robot",
                 help="robot: the robot file's box searched whole, the margin a constraint only (the margin's cut "
                      "reported); stable: the box's tops cut where --min-phase-margin ends, each gain alone from the "
                      "baseline (default robot)")
  t.add_argument("--margins-over", choices=("nominal", "plants"), default="nominal",
                 help="where --min-phase-margin is taken: the nominal plant (default) or the worst over it and each "
                      "generation's perturbed plants (as the gate takes its margin over its plants)")
  t.add_argument("--seed", type=int, default=0, help="the tuner's, the plants' and the gate's seed")
  t.add_argument("--overwrite", action="store_true", help="replace existing outputs")
  t.add_argument("--gate-targets", type=int, default=100, help="the gate's held-out motions (default 100)")
  t.add_argument("--gate-plants", type=int, default=64, help="the gate's perturbed plants (default 64)")
  t.add_argument("--gate-seeds", type=int, default=2, help="the gate's seeds (default 2)")
  limit_flags(t)
  t.add_argument("--joint-tolerance", action="append", default=[], metavar="JOINT=PATH,GOAL,GRASP",
                 help="a tuned joint's tolerances (rad or m) in place of the site's")
  F.perturb_flags(t)


@dataclasses.dataclass(frozen=True)
class TuneSettings:
  """What `tune` searches: the robot (`robot` a robot TOML, None the thesis arm) on its `task`
  (a task TOML; the thesis arm: `apple`, X,Y,Z, default the thesis apple), `sim`'s plant and
  controller (its anti-windup, terms and loops), the `motion` preset; CMA-ES `generations` x
  `popsize` candidates, each scored on `plants` perturbed plants (and noise keys), the finalists
  re-scored on `score_plants` fresh ones (None: the gate's number); `constrained` False: the mean
  reward alone; `start` "baseline" (the robot's default gains) or "centre"; `scale` "log" or
  "linear"; `seed` the search's and the plants'; `min_phase_margin` (deg, 0 off) and `box` as
  `pidtune.tuners.constrained.Search` has them."""

  robot: str | None = None
  task: str | None = None
  apple: tuple | None = None
  sim: S.SimSettings = dataclasses.field(default_factory=lambda: S.SimSettings(plant="realistic"))
  motion: str = "slow"
  generations: int = 30
  popsize: int = 16
  plants: int = 16
  score_plants: int | None = None
  constrained: bool = True
  start: str = "baseline"
  scale: str = "log"
  seed: int = 0
  min_phase_margin: float = 45.0
  box: str = "robot"
  margins_over: str = "nominal"

  def validate(self) -> None:
    self.sim.validate()
    if not 0 <= self.min_phase_margin < 90:
      raise ValueError(f"--min-phase-margin must be in [0, 90) deg, got {self.min_phase_margin:g}")
    for n in ("generations", "plants", "score_plants"):
      v = getattr(self, n)
      if v is not None and (not S.is_int(v) or v < 1):
        raise ValueError(f"--{n.replace('_', '-')} must be >= 1, got {v}")
    if not S.is_int(self.popsize) or self.popsize < 2:
      raise ValueError(f"--popsize must be >= 2, got {self.popsize}")
    if self.start not in ("baseline", "centre") or self.scale not in ("log", "linear"):
      raise ValueError(f"start must be baseline or centre and scale log or linear, got {self.start!r}, {self.scale!r}")


@dataclasses.dataclass(frozen=True)
class TuneResult:
  """What `tune` found and wrote: the recommendation `gains` ({joint: [Kp, Ki, Kd, terms...]}), its
  `reward` over the fresh plants, `passed` the gate's verdict, `written` whether the file was
  written, `export` the export's result, `report` the search's whole record (OUT.tune.json's)."""

  gains: dict
  reward: float
  passed: bool
  written: bool
  export: object
  report: dict


def tune(settings: TuneSettings, export: S.ExportSettings, gate: S.GateSettings = S.GateSettings(),
         log=None) -> TuneResult:
  """Search `settings`' gain box for the best reward the gate's checks allow (against the gate's
  own tolerances, from its held-out motions), then gate and write the recommendation as `export`
  says (`export`, `pidtune.export.commands.write`), with `gate`'s held-out motions, plants and limits (its `perturb`
  the search's perturbations too); `OUT.tune.json` / `.tune.md` beside the file. Every input and
  output is checked before any simulation; a killed tune goes on from `OUT.tune.journal.jsonl`.
  `log(line)`: progress lines (default silent)."""
  from pidtune import flags as F
  from pidtune.export import commands, gate as G, source
  from pidtune.files import check_new_file, write_atomic, write_json
  from pidtune.problem import load_problem

  log = log or (lambda line: None)
  st = settings
  st.validate()
  gate.validate()
  if st.score_plants is None:  # the finalists checked on as many fresh plants as the gate draws
    st = dataclasses.replace(st, score_plants=max(gate.plants, 1))
  problem = F.announce(load_problem(robot=st.robot, task=st.task, apples=None if st.apple is None else [st.apple],
                                    sim=st.sim, traj=S.TrajectorySettings(motion=st.motion, settle_time=gate.settle)))
  gate = gate.on_robot(problem.robot)  # the robot file's goal time where no flag gave one
  commands.check_joint_tolerances(gate.limits.joint_tolerances, problem.joints)
  out = Path(export.out)
  reports = [check_new_file(f"{out}.tune.{ext}", export.overwrite, "--overwrite") for ext in ("json", "md", "png")]
  src = source.from_cli({}, st.sim.plant, st.motion, st.robot, st.task)
  src = dataclasses.replace(src, sim=st.sim, gains={j: [0.0] * len(problem.gain_names) for j in problem.joints})
  commands.check_export(src, export, problem)  # the export's own checks (format, outputs), before the search
  heldout, what = source.heldout(src, problem, gate.targets, gate.seed)  # host: IK, Ruckig
  F.start_jax()
  tol = G.tolerances(problem.arm, problem.joints, gate.limits, G.configurations(heldout))
  from pidtune.tuners import constrained

  log(f"tune: constrained robust CMA-ES, {st.generations} x {st.popsize} candidates x {st.plants} plants "
      f"({st.sim.plant} plant, {st.motion} motion); tolerances from the gate's {what}")
  journal = Path(f"{out}.tune.journal.jsonl")  # a killed tune goes on from its last generation
  search = constrained.Search(generations=st.generations, popsize=st.popsize, plants=st.plants,
                              score_plants=st.score_plants, seed=st.seed, constrained=st.constrained,
                              start=st.start, scale=st.scale, min_phase_margin=st.min_phase_margin,
                              box=st.box, margins_over=st.margins_over)
  r = constrained.tune(problem, gate.limits, gate.perturb, search, tol=tol, progress=lambda s: log(f"tune: {s}"),
                       journal=journal)
  gains = {j: [float(x) for x in g] for j, g in zip(problem.joints, r["gains"])}
  log(f"tune: recommendation {json.dumps(gains)}: reward {r['reward']:.6g} over {st.score_plants} fresh "
      f"plants (95 % {r['reward_ci95'][0]:.6g} .. {r['reward_ci95'][1]:.6g}), "
      f"{'feasible' if r['feasible'] else 'NOT feasible'} on them; {r['wall_s']:.0f} s")
  if "baseline" in r:
    d = r["vs_baseline"]
    log(f"tune: the baseline {r['baseline']['reward']:.6g} on the same plants and keys; recommendation - baseline "
        f"{d['mean']:+.6g} (paired 95 % {d['ci95'][0]:+.6g} .. {d['ci95'][1]:+.6g})")
  if r["pick"] == "baseline":
    log(f"tune: {BASELINE_PICKED}")
  r.update(_bode(problem, r["gains"], reports[2]))
  src = dataclasses.replace(src, gains=gains)
  export = dataclasses.replace(export, origin=f"pidtune tune (seed {st.seed}; the search's report {out}.tune.md)")
  res = commands.write(src, export, gate, log=log)
  rep = res.gate
  r.update(gains=gains, gate={"passed": rep["passed"], "failed": rep["failed"], "report": res.report,
                              "seeds": rep["seeds"]},
           written=res.written, export=commands.export_command(src, export, gate))
  write_json(reports[0], r)
  write_atomic(reports[1], _markdown(r, rep, problem))
  journal.unlink(missing_ok=True)  # the report holds the search's record now
  return TuneResult(gains=gains, reward=float(r["reward"]), passed=bool(rep["passed"]), written=res.written,
                    export=res, report=r)


#: what `pidtune tune` says where the search's pick is the robot's own gains: why, then what
BASELINE_RULE = ("no finalist ranks before the baseline by the search's rule (feasible on every plant first, "
                 "then the reward; none feasible, the fewest plants crashed, then the least violation)")
BASELINE_PICKED = f"{BASELINE_RULE}: the recommendation is the baseline, the gains the robot runs"


def command(args) -> int:
  """`pidtune tune`'s flags to `tune`; the gate's table and the ending lines."""
  from pidtune import flags as F
  from pidtune.export import commands

  F.robot_of(args)  # resolves --plant
  aw, terms = F.law_of(args)
  st = TuneSettings(robot=args.robot, task=args.task, apple=None if args.apple is None else tuple(args.apple),
                    sim=S.SimSettings(plant=args.plant, antiwindup=aw, terms=terms), motion=args.motion,
                    generations=args.generations, popsize=args.popsize, plants=args.plants,
                    score_plants=args.score_plants, constrained=not args.unconstrained, start=args.start,
                    scale=args.scale, seed=args.seed, min_phase_margin=args.min_phase_margin, box=args.box,
                    margins_over=args.margins_over)
  st.validate()
  ex = S.ExportSettings(format=args.format, out=args.out, ros_distro=args.ros_distro, overwrite=args.overwrite)
  res = tune(st, ex, commands.gate_settings(args), log=lambda s: print(s, file=sys.stderr))
  code = commands.report_result(res.export)
  r = res.report
  line = f"tune: reward {res.reward:.5g}"
  if "baseline" in r:
    d = r["vs_baseline"]
    line += (f" against the baseline's {r['baseline']['reward']:.5g} (paired 95 % {d['ci95'][0]:+.4g} .. "
             f"{d['ci95'][1]:+.4g})")
  print(line + f"; the gate {'PASSED' if res.passed else 'REFUSED'}"
        + ("; the search found nothing better than the baseline" if r["pick"] == "baseline" else ""))
  mg = r.get("margins", {})
  if mg:
    from pidtune.sim.margins import phase_line

    print(f"margins  {phase_line(mg)} (phase; the search's floor {r['min_phase_margin']:g} deg)")
  from pidtune.tuners.constrained import edge_line

  for e in r.get("edges", []):
    print(f"edge     {edge_line(e, r['min_phase_margin'])}")
  print(f"report   {args.out}.tune.md")
  print(f"bode     {r['plot']} (the loop gain and the step response, tuned and baseline)")
  if not res.written:
    print(f"next     the report's figures say which check failed; pidtune tune --generations N widens the search")
  return code


def _bode(problem, gains, path) -> dict:
  """The recommendation's margins and set-point step figures beside the baseline's (the nominal
  plant; `pidtune margins`), and their Bode plot with the step responses at `path` (PNG): the
  report's `margins`, `margins_baseline` and `plot`."""
  from pidtune.sim import margins as MG

  m, resp = problem.margins(np.stack([np.asarray(gains, np.float64), problem.baseline()]), response=True)
  MG.bode_beside(path, m, resp, ("tuned", "baseline"), f"pidtune tune: {problem.robot.name}, {problem.sim.plant} "
                 f"plant, the loop broken at the {m.where}")
  return {"margins": m.row(0), "margins_baseline": m.row(1), "plot": str(path)}


def _markdown(r: dict, rep: dict, problem) -> str:
  g = ", ".join(f"{j} ({', '.join(f'{x:.4g}' for x in v)})" for j, v in r["gains"].items())
  lo, hi = r["reward_ci95"]
  s = r["settings"]
  lines = [f"# pidtune tune: {problem.robot.name}, {problem.task.name}", "",
           f"Gains ({', '.join(problem.gain_names)}): {g}"
           + ("." if problem.sim.antiwindup == "legacy" and not problem.sim.terms else
              f"; controller: anti-windup {problem.sim.antiwindup}, terms {', '.join(problem.sim.terms) or 'none'}."), "",
           f"Search: CMA-ES, {s['generations']} generations x {s['popsize']} candidates x {s['plants']} plants "
           f"({'constrained' if s['constrained'] else 'UNCONSTRAINED'}), {r['rollouts']} rollouts, {r['wall_s']:.0f} s.",
           f"Reward over {s['score_plants']} fresh plants: {r['reward']:.5g} (95 % {lo:.5g} .. {hi:.5g}); "
           f"{'feasible' if r['feasible'] else 'not feasible'} on all of them."
           + (f" The recommendation is the baseline: {BASELINE_RULE}." if r["pick"] == "baseline" else "")
           + (f" The baseline (the robot's default gains) on the same plants and keys: {r['baseline']['reward']:.5g}; "
              f"recommendation - baseline {r['vs_baseline']['mean']:+.5g} (paired 95 % "
              f"{r['vs_baseline']['ci95'][0]:+.5g} .. {r['vs_baseline']['ci95'][1]:+.5g})." if "baseline" in r else "")
           + f" Search coordinates: {r.get('scale', 'linear')}, from the {r.get('start', 'centre')}.", "",
           f"Gate ({len(rep['seeds'])} seeds, {rep['targets']} held-out motions, {rep['plants']} plants each): "
           f"**{'PASSED' if rep['passed'] else 'REFUSED'}**" + ("" if r["written"] else " - nothing written"), "",
           "| figure | tuned | baseline | limit | margin | per seed |", "|---|---|---|---|---|---|"]
  for c in rep["checks"]:
    f = (lambda v: f"{100 * v:.2f} %") if c["unit"] in ("", "of the motion") else (lambda v: f"{v:.4g}")
    fv = lambda v: "inf" if v is None else f(v)
    lines.append(f"| {c['figure']} | {fv(c['value'])} | {fv(c['baseline'])} | {f(c['limit'])} | "
                 f"{fv(c['margin'])} | {' / '.join(fv(v) for v in c['values'])} |")
  t = r["tolerances"]
  lines += ["", f"Tolerances (the ros2 file's `constraints`): goal_time {t['goal_time']} s, stopped velocity "
            f"{t['stopped_velocity_tolerance']:g} (0: not checked); "
            + "; ".join(f"{j}: path {v['trajectory']:.4g}, goal {v['goal']:.4g}, grasp {v['grasp']:.4g} "
                        f"(lever {v['lever_m']:.3g} m, from the {v['from']})" for j, v in t["joints"].items()), "",
            "Finalists (re-scored on the same fresh plants):", "", "| gains | reward | feasible | violation |",
            "|---|---|---|---|"]
  for row in r["finalists"]:
    lines.append(f"| {json.dumps(row['gains'])} | {row['reward']:.5g} | {row['feasible']} | {row['violation']:.3g} |")
  if r.get("margins"):
    lines += ["", f"Stability margins (the nominal plant, `pidtune margins`; the search's floor "
                  f"{r['min_phase_margin']:g} deg; the step: the linear loop's set-point step at the worst pose):",
              "", "| joint | gains | phase | gain | delay | crossover | step overshoot | settles (2 %) | closed loop |",
              "|---|---|---|---|---|---|---|---|---|"]
    fmt = lambda x, u: "-" if x is None else f"{x:.3g} {u}"
    for label, rows in (("tuned", r["margins"]), ("baseline", r.get("margins_baseline", {}))):
      for j, v in rows.items():
        ov = v.get("step_overshoot")
        lines.append(f"| {j} | {label} | {fmt(v['phase_margin_deg'], 'deg')} | {fmt(v['gain_margin_db'], 'dB')} | "
                     f"{fmt(v['delay_margin_ms'], 'ms')} | {fmt(v['crossover_hz'], 'Hz')} | "
                     f"{'-' if ov is None else f'{100 * ov:.0f} %'} | {fmt(v.get('step_settle_s'), 's')} | "
                     f"{'stable' if v['stable'] else 'UNSTABLE'} |")
    if r.get("plot"):
      lines += ["", f"![The loop gain and the step response, tuned and baseline]({Path(r['plot']).name})"]
  stable = r.get("box", {}).get("stable")
  if stable:
    cut = [f"{b['joint']} {b['gain']} {b['top']:.4g} (the box's {b['box']:.4g})" for b in stable["gains"] if b["cut"]]
    lines += ["", f"Search box: the tops cut where the {stable['floor']:g} deg margin ends, each gain alone from the "
                  f"baseline: " + (", ".join(cut) if cut else "none cut")
              + ("." if stable["baseline_ok"] else f"; the baseline itself is under {stable['floor']:g} deg, the box kept.")]
  for e in r.get("edges", []):
    lines.append(f"- {e['joint']} {e['gain']} = {e['value']:.4g} sits at the {e['side']} of its search box "
                 f"({'the margin' if e['from'] == 'margin' else 'the robot file'}'s bound {e['bound']:.4g}).")
  lines += ["", f"Reproduce the export: `pidtune {r['export']}`"]
  return "\n".join(lines) + "\n"
