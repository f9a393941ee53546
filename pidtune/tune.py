"""`pidtune tune`: one command from a robot and a task to a gated gain file. Constrained robust
CMA-ES (`pidtune.tuners.constrained`) against the gate's own tolerances (from its held-out
motions), then `pidtune export`'s gate and writer on the recommendation, and a one-page report
(`OUT.tune.md`, `OUT.tune.json`). Every input and output path is checked before any work."""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
from pathlib import Path

from pidtune import settings as S

#: s the tuned and the gated motions hold at home after the return
SETTLE = S.GATE_SETTLE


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
  t.add_argument("--seed", type=int, default=0, help="the tuner's, the plants' and the gate's seed")
  t.add_argument("--overwrite", action="store_true", help="replace existing outputs")
  t.add_argument("--gate-targets", type=int, default=100, help="the gate's held-out motions (default 100)")
  t.add_argument("--gate-plants", type=int, default=64, help="the gate's perturbed plants (default 64)")
  t.add_argument("--gate-seeds", type=int, default=2, help="the gate's seeds (default 2)")
  lim = S.GateLimits()
  for f in dataclasses.fields(lim):
    if f.name != "joint_tolerances":
      t.add_argument("--" + f.name.replace("_", "-"), type=float, default=getattr(lim, f.name),
                     help=f"gate limit (default {getattr(lim, f.name):g}; pidtune.settings.GateLimits)")
  t.add_argument("--joint-tolerance", action="append", default=[], metavar="JOINT=PATH,GOAL,GRASP",
                 help="a tuned joint's tolerances (rad or m) in place of the site's")
  F.perturb_flags(t)


def _export_argv(args, gains: dict) -> list[str]:
  """The `pidtune export` command that gates and writes `gains` with this run's settings."""
  argv = ["export", "--format", args.format, "--out", args.out, "--ros-distro", args.ros_distro,
          "--gate-targets", str(args.gate_targets), "--gate-plants", str(args.gate_plants),
          "--gate-seeds", str(args.gate_seeds), "--seed", str(args.seed), "--plant", args.plant,
          "--motion", args.motion]
  from pidtune import flags as F

  aw, terms = F.law_of(args)
  if aw != "legacy":
    argv += ["--antiwindup", aw]
  host_terms = [t for t in terms if t not in S.LOOP_COLUMNS]
  if host_terms:
    argv += ["--terms", *host_terms]
  if len(host_terms) < len(terms):  # a module's inner loops: export's own flag
    argv += ["--loops", *(t.split("_")[0] for t in terms if t in S.LOOP_COLUMNS)]
  argv += [x for j, g in gains.items() for x in ("--gains", f"{j}=" + ",".join(repr(float(v)) for v in g))]
  argv += ["--origin", f"pidtune tune (seed {args.seed}; the search's report {args.out}.tune.md)"]
  for k in ("robot", "task"):
    if getattr(args, k):
      argv += [f"--{k}", str(getattr(args, k))]
  for f in dataclasses.fields(S.GateLimits):
    if f.name != "joint_tolerances":
      argv += ["--" + f.name.replace("_", "-"), repr(float(getattr(args, f.name)))]
  for jt in args.joint_tolerance:
    argv += ["--joint-tolerance", jt]
  argv += ["--mass", repr(args.mass), "--friction", *map(repr, args.friction), "--latency", str(args.latency)]
  if args.payload is not None:
    argv += ["--payload", *map(repr, args.payload)]
  if args.overwrite:
    argv.append("--overwrite")
  return argv


def tune(args, parser_of) -> int:
  """`parser_of(argv)`: the pidtune parser's namespace of an argv (for the export it runs)."""
  from pidtune import flags as F
  from pidtune.export import commands, gate, source
  from pidtune.files import check_new_file, write_atomic, write_json
  from pidtune.problem import load_problem

  robot = F.robot_of(args)
  if args.apple is not None and args.robot is not None:
    raise ValueError("--apple is for the thesis arm; give another robot a --task FILE")
  if args.score_plants is None:  # the finalists checked on as many fresh plants as the gate draws
    args.score_plants = max(args.gate_plants, 1)
  for n in ("generations", "plants", "score_plants", "gate_targets", "gate_seeds"):
    if getattr(args, n) < 1:
      raise ValueError(f"--{n.replace('_', '-')} must be >= 1, got {getattr(args, n)}")
  if args.popsize < 2:
    raise ValueError(f"--popsize must be >= 2, got {args.popsize}")
  perturb = F.perturb(args)
  limits = S.GateLimits(**{f.name: getattr(args, f.name) for f in dataclasses.fields(S.GateLimits)
                           if f.name != "joint_tolerances"})
  limits.validate()
  if not limits.goal_time < SETTLE:
    raise ValueError(f"--goal-time must be below the gate's {SETTLE:g} s hold at home (its settle window), "
                     f"got {limits.goal_time:g}")
  aw, terms = F.law_of(args)
  sim = S.SimSettings(plant=args.plant, antiwindup=aw, terms=terms)
  problem = F.announce(load_problem(robot=args.robot, task=args.task, apples=None if args.apple is None else [args.apple],
                                    sim=sim, traj=S.TrajectorySettings(motion=args.motion, settle_time=SETTLE)))
  limits = dataclasses.replace(limits, joint_tolerances=commands._joint_tolerances(args.joint_tolerance, problem.joints))
  limits.validate()
  parser_of(_export_argv(args, {j: [0.0] * len(problem.gain_names) for j in problem.joints}))  # the export's flags parse, now
  out = Path(args.out)
  reports = [check_new_file(f"{out}.tune.{ext}", args.overwrite, "--overwrite") for ext in ("json", "md")]
  check_new_file(args.out, args.overwrite)
  check_new_file(f"{args.out}.gate.json", args.overwrite, "--overwrite")
  src = source.from_cli({}, args.plant, args.motion, args.robot, args.task)
  heldout, what = source.heldout(src, problem, args.gate_targets, args.seed)  # host: IK, Ruckig
  F.start_jax()
  tol = gate.tolerances(problem.arm, problem.joints, limits, gate.configurations(heldout))
  from pidtune.tuners import constrained

  print(f"tune: constrained robust CMA-ES, {args.generations} x {args.popsize} candidates x {args.plants} plants "
        f"({args.plant} plant, {args.motion} motion); tolerances from the gate's {what}", file=sys.stderr)
  journal = Path(f"{out}.tune.journal.jsonl")  # a killed tune goes on from its last generation
  r = constrained.tune(problem, limits, perturb, start=args.start, scale=args.scale, generations=args.generations, popsize=args.popsize,
                       plants=args.plants, score_plants=args.score_plants, seed=args.seed, tol=tol,
                       constrained=not args.unconstrained, progress=lambda s: print(f"tune: {s}", file=sys.stderr),
                       journal=journal)
  gains = {j: [float(x) for x in g] for j, g in zip(problem.joints, r["gains"])}
  print(f"tune: recommendation {json.dumps(gains)}: reward {r['reward']:.6g} over {args.score_plants} fresh "
        f"plants (95 % {r['reward_ci95'][0]:.6g} .. {r['reward_ci95'][1]:.6g}), "
        f"{'feasible' if r['feasible'] else 'NOT feasible'} on them; {r['wall_s']:.0f} s", file=sys.stderr)
  if "baseline" in r:
    d = r["vs_baseline"]
    print(f"tune: the baseline {r['baseline']['reward']:.6g} on the same plants and keys; recommendation - baseline "
          f"{d['mean']:+.6g} (paired 95 % {d['ci95'][0]:+.6g} .. {d['ci95'][1]:+.6g})", file=sys.stderr)
  code = commands.export(parser_of(_export_argv(args, gains)))
  rep = json.loads(Path(f"{args.out}.gate.json").read_text())
  r.update(gains=gains, gate={"passed": rep["passed"], "failed": rep["failed"], "report": f"{args.out}.gate.json",
                              "seeds": rep["seeds"]},
           written=code == 0, export=shlex.join(_export_argv(args, gains)))
  write_json(reports[0], r)
  write_atomic(reports[1], _markdown(r, rep, problem))
  journal.unlink(missing_ok=True)  # the report holds the search's record now
  print(f"tune: report {reports[1]}")
  return code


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
  lines += ["", f"Reproduce the export: `pidtune {r['export']}`"]
  return "\n".join(lines) + "\n"
