"""`pidtune export` and `pidtune render`: flags, checks before any work, and the two jobs."""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import sys
import numpy as np

from pidtune import settings as S

EXIT_REFUSED = 1  # the gate refused the gains (usage errors exit 2)


def _source_flags(p, gains_file: bool) -> None:
  g = p.add_argument_group("where the gains come from (exactly one)")
  g.add_argument("--run", metavar="DIR", help="a finished run directory (its result.json, settings.json)")
  g.add_argument("--which", default="policy", choices=["policy", "best_sample"],
                 help="with --run: the recommendation (policy, default) or the best sample")
  g.add_argument("--sweep-best", metavar="OUT.best.json", help="a sweep's best-gains file")
  g.add_argument("--entry", type=int, default=0, help="with --sweep-best: which apple's entry (default 0)")
  g.add_argument("--gains", action="append", default=[], metavar="JOINT=KP,KI,KD",
                 help="gains on the command line, a joint per flag (the robot's joint names)")
  p.add_argument("--robot", metavar="ROBOT.toml", default=None,
                 help="with --gains: the robot (default the thesis arm); a run, sweep or file names its own")
  p.add_argument("--task", metavar="TASK.toml", default=None,
                 help="with --gains: the task the gains are for (needed with --robot)")
  if gains_file:
    g.add_argument("--gains-file", metavar="FILE", help="an exported file (any format pidtune export writes)")
  p.add_argument("--plant", choices=list(S.PLANTS), default=None,
                 help="simulate this plant (default: the source's: the run's, the sweep's; realistic for --gains)")
  from pidtune import flags as F

  F.controller_flags(p)
  p.add_argument("--motion", choices=list(S.MOTIONS), default=None,
                 help="motion preset (default: the source's; slow for --gains)")


def add_parsers(sub) -> None:
  from pidtune import flags as F
  from pidtune.export import FORMATS, ros2_control

  e = sub.add_parser("export", help="write tuned gains for a robot's controller, after a safety gate")
  _source_flags(e, gains_file=False)
  e.add_argument("--format", required=True, choices=list(FORMATS),
                 help="ros2: ros2_control joint_trajectory_controller parameters; hebi: HEBI gains XML; "
                      "json / yaml: pidtune's plain gain file")
  e.add_argument("--out", required=True, help="the file to write (checked before any work)")
  e.add_argument("--ros-distro", default="jazzy", choices=list(ros2_control.DISTROS),
                 help="with --format ros2: the release whose parameter keys to write (default jazzy)")
  e.add_argument("--controller-name", default=ros2_control.DEFAULT_CONTROLLER,
                 help="with --format ros2: the controller's name in the file")
  e.add_argument("--report", help="the gate's report (JSON; default OUT.gate.json), written pass or fail")
  import argparse

  e.add_argument("--origin", default=None, help=argparse.SUPPRESS)  # the command that chose the gains (tune's)
  e.add_argument("--schedule", action="store_true",
                 help="with --run of a conditioned tuner (a2c, ccmaes): also write OUT.schedule.yaml, a gain table "
                      "(one row per grid point or task target, the nearest row for a goal), each row through the gate; "
                      "OUT holds the startup row (--format ros2)")
  e.add_argument("--schedule-grid", default="5,3", metavar="NX,NY",
                 help="with --schedule on the thesis arm: the rows' grid over the apple workspace (default 5,3)")
  e.add_argument("--force", action="store_true",
                 help="write the file even if the gate fails (its header then says so)")
  e.add_argument("--overwrite", action="store_true", help="replace an existing file and report")
  e.add_argument("--gate-targets", type=int, default=100, help="held-out motions on the nominal plant (default 100)")
  e.add_argument("--gate-task", metavar="TASK.toml", default=None,
                 help="a task run's held-out motions: this task file (default: targets drawn near the task's, "
                      "which the tuner never saw)")
  e.add_argument("--gate-plants", type=int, default=64, help="perturbed plants (default 64; 0: none)")
  e.add_argument("--seed", type=int, default=0, help="seed of the perturbed plants and the sensor noise")
  e.add_argument("--gate-settle", type=float, default=S.GATE_SETTLE,
                 help="s the gate's motions hold at home after the return: the goal must be met within --goal-time "
                      "and held for the rest (must exceed --goal-time) "
                      "(default 0.5 s: the thesis' hold at its target, the apple)")
  e.add_argument("--gate-seeds", type=int, default=2,
                 help="gate seeds (default 2: each its own perturbed plants and noise; every check must pass on all)")
  limit_flags(e)
  e.add_argument("--joint-tolerance", action="append", default=[], metavar="JOINT=PATH,GOAL,GRASP",
                 help="a tuned joint's path, goal and grasp tolerances (rad or m) in place of the site's "
                      "(--site-path, --site-goal, --site-grasp over its lever); a joint per flag")
  F.perturb_flags(e)

  r = sub.add_parser("render", help="video (MP4 / GIF) of one motion: baseline and tuned gains side by side")
  _source_flags(r, gains_file=True)
  r.add_argument("--apple", type=F.apple, default=None,
                 help="X,Y,Z of the apple (thesis arm; default the run's first apple, else the thesis apple)")
  r.add_argument("--target", type=int, default=None, metavar="N",
                 help="a task's target N (0-based; default 0): the motion to render")
  r.add_argument("--out", default=None, help="MP4 file")
  r.add_argument("--gif", default=None, help="GIF file (for a README)")
  r.add_argument("--width", type=int, default=320, help="pixels of each panel (a multiple of 16)")
  r.add_argument("--height", type=int, default=240, help="pixels of each panel (a multiple of 16)")
  r.add_argument("--fps", type=float, default=25.0, help="frames per second of the video")
  r.add_argument("--speed", type=float, default=1.0, help="motion seconds per video second")
  r.add_argument("--gif-every", type=int, default=2, help="GIF: keep every N-th frame (default 2)")
  r.add_argument("--overwrite", action="store_true", help="replace existing files")


#: the gate limits whose default is the robot file's (its controller's constraints), else pidtune's
FROM_ROBOT = {"goal_time": f"the robot file's goal_time (its controller's), else {S.GOAL_TIME:g} s",
              "site_stopped_velocity": "the robot file's stopped_velocity_tolerance (its controller's, in joint "
                                       "units), else 0: not checked"}


def limit_flags(p) -> None:
  """The gate limits' flags (`pidtune export`, `pidtune tune`), one per `GateLimits` field."""
  lim = S.GateLimits()
  for f in dataclasses.fields(lim):
    if f.name == "joint_tolerances":
      continue
    v = getattr(lim, f.name)
    default = FROM_ROBOT[f.name] if v is None else f"{v:g}"
    p.add_argument("--" + f.name.replace("_", "-"), type=float, default=v,
                   help=f"gate limit (default {default}; pidtune.settings.GateLimits)")


def _resolve(args, gains_file: bool = False):
  """The `Source` of the flags, exactly one of them, read and checked (no JAX)."""
  from pidtune import flags as F
  from pidtune.export import source

  given = [n for n, v in (("--run", args.run), ("--sweep-best", args.sweep_best), ("--gains", args.gains),
                          ("--gains-file", getattr(args, "gains_file", None))) if v]
  if len(given) != 1:
    raise ValueError(f"give exactly one of --run, --sweep-best, --gains{', --gains-file' if gains_file else ''} "
                     f"(given: {', '.join(given) or 'none'})")
  if args.run:
    src = source.from_run(args.run, args.which)
  elif args.sweep_best:
    src = source.from_sweep(args.sweep_best, args.entry)
  elif args.gains:
    robot = F.robot_of(args)
    if args.robot is not None and args.task is None:
      raise ValueError(f"--gains for robot {robot.name!r} need the task they are for: --task FILE")
    src = source.from_cli(F.gains_by_joint(args.gains, robot), "realistic", "slow", args.robot, args.task)
    aw, terms = F.law_of(args)
    src = dataclasses.replace(src, sim=S.SimSettings(antiwindup=aw, terms=terms))
  else:
    src = source.from_file(args.gains_file)
  if not args.gains:  # a run's, a sweep's or a file's own controller; the flags may only repeat it
    ss = src.sim or S.SimSettings()
    F.law_of(args, (ss.antiwindup, tuple(ss.terms)))
  if not args.gains and (args.robot is not None or args.task is not None):
    raise ValueError("--robot and --task go with --gains; a run, a sweep and a gain file name their own")
  return dataclasses.replace(src, plant=args.plant or src.plant, motion=args.motion or src.motion)


def _problem(src, joints, apples=None, **traj_changes):
  """The source's `Problem` (its robot, task or the thesis arm's apple, plant, periods, motion),
  host side: every file read and checked, no JAX."""
  from pidtune.export import source
  from pidtune.flags import announce
  from pidtune.problem import load_problem

  if src.task_file is not None:
    apples = None
  return announce(load_problem(robot=src.robot_file, task=src.task_file, apples=apples, joints=joints,
                               sim=source.sim_settings(src), traj=source.traj_settings(src, **traj_changes)))


def _finite(x):
  """JSON-safe: non-finite floats (an unmeasurable figure) as None."""
  if isinstance(x, float):
    return x if math.isfinite(x) else None
  if isinstance(x, dict):
    return {k: _finite(v) for k, v in x.items()}
  if isinstance(x, list):
    return [_finite(v) for v in x]
  return x


def gate_settings(args) -> S.GateSettings:
  """The gate's settings of `pidtune export`'s or `pidtune tune`'s flags (checked)."""
  from pidtune import flags as F

  limits = S.GateLimits(**{f.name: getattr(args, f.name) for f in dataclasses.fields(S.GateLimits)
                           if f.name != "joint_tolerances"}, joint_tolerances=_joint_tolerances(args.joint_tolerance))
  g = S.GateSettings(targets=args.gate_targets, plants=args.gate_plants, seeds=args.gate_seeds, seed=args.seed,
                     settle=getattr(args, "gate_settle", S.GATE_SETTLE), task=getattr(args, "gate_task", None),
                     limits=limits, perturb=F.perturb(args))
  g.validate()
  return g


def export(args) -> int:
  """`pidtune export`: the flags' source and settings, then `write`; the gate's table printed."""
  src = _resolve(args)
  st = S.ExportSettings(format=args.format, out=args.out, ros_distro=args.ros_distro,
                        controller=args.controller_name, report=args.report, force=args.force,
                        overwrite=args.overwrite, origin=args.origin, schedule=args.schedule,
                        schedule_grid=args.schedule_grid)
  res = write(src, st, gate_settings(args), log=lambda s: print(s, file=sys.stderr))
  return report_result(res)


@dataclasses.dataclass(frozen=True)
class ExportResult:
  """What `write` did: `passed` the gate's verdict (every schedule row's, with `schedule`),
  `written` whether `out` was written (passed, or `force`), `report` the gate's report file and
  `gate` its content (a dict, as written)."""

  passed: bool
  written: bool
  out: str
  report: str
  gate: dict
  schedule: str | None = None


def report_result(res: ExportResult) -> int:
  """The gate's verdict and files for a person; the exit code (0 written, `EXIT_REFUSED` not)."""
  from pidtune import cliargs

  rows = res.gate.get("rows")
  if rows is None:
    _print_checks(res.gate)
  if not res.written:
    if rows is None:
      cliargs.error(f"export refused: the safety gate failed: {res.gate['failed'][0]}")
      for line in res.gate["failed"][1:]:
        print(f"pidtune: also failed: {line}", file=sys.stderr)
      print(f"report   {res.report}\nnothing written to {res.out} (--force writes it anyway, and says so in it)",
            file=sys.stderr)
    else:
      failed = [r["row"] for r in rows if not r["passed"]]
      cliargs.error(f"export refused: the safety gate failed on schedule row(s) {', '.join(map(str, failed))}: "
                    f"row {failed[0]}: {rows[failed[0]]['failed'][0]}")
      print(f"report   {res.report}\nnothing written to {res.out} or {res.schedule} (--force writes them anyway, "
            f"and says so)", file=sys.stderr)
    return EXIT_REFUSED
  if rows is None:
    verdict = "PASSED" if res.passed else "FAILED, written because of --force"
    print(f"gate     {verdict}\nreport   {res.report}\nwritten  {res.out} ({res.gate['format']})")
  else:
    failed = [r["row"] for r in rows if not r["passed"]]
    verdict = "PASSED on every row" if not failed else f"FAILED on rows {failed}, written because of --force"
    print(f"gate     {verdict}\nreport   {res.report}\nwritten  {res.out} (row {res.gate['startup_row']}) and "
          f"{res.schedule} ({len(rows)} rows)")
  return 0


@dataclasses.dataclass(frozen=True)
class _Job:
  """One export's checked inputs, shared by the single set's and the schedule's gates."""

  src: object
  st: S.ExportSettings
  gs: S.GateSettings
  problem: object
  joints: tuple
  base: np.ndarray
  meta: dict
  out: object
  report: object


def write(src, settings: S.ExportSettings, gate_settings: S.GateSettings = S.GateSettings(), log=None) -> ExportResult:
  """Gate the gains of `src` (`pidtune.export.source`: a run, a sweep's best, given gains, a file)
  on the held-out motions and perturbed plants of `gate_settings`, then write them as `settings`
  says, with the gate's record in the file; the gate's report is written pass or fail. Every input
  and output is checked before any simulation (a `ValueError` / `FileExistsError` names it).
  `log(line)`: progress lines (default silent)."""
  from pidtune import gains as G
  from pidtune.version import __version__
  from pidtune import flags as F
  from pidtune.export import gainset, gate, source
  from pidtune.files import write_atomic, write_json

  log = log or (lambda line: None)
  st, gs = settings, gate_settings
  gs.validate()
  robot = source.load_robot(src)
  gs = gs.on_robot(robot)  # the robot file's goal time where no flag gave one
  joints, gains = source.check(src, robot)
  check_joint_tolerances(gs.limits.joint_tolerances, joints)
  out, report, sched_out = check_export(src, st)
  if st.schedule:
    from pidtune.export import schedule

    grid = schedule.parse_grid(st.schedule_grid)
  from pidtune.problem import at_robots_rate

  ss = at_robots_rate(source.sim_settings(src), robot)  # the period the gate's problem runs at
  # the fallback: the robot's default gains in the same controller (its term columns at their baselines)
  base = G.baseline(joints, ss.pid, robot, ss.term_columns)
  meta = {"pidtune": __version__, "written": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
          "robot_file": src.robot_file, "plant": src.plant, "motion": src.motion, "ctrl_dt": ss.ctrl_dt,
          "source": src.record(), "fallback": G.as_dict(base, joints)}
  if st.origin:
    meta["origin"] = st.origin
  if src.plant == "realistic" and robot.drives is not None:  # joints whose loop runs on their drive
    meta.update(gainset.drive_meta(robot))
  if src.task_file is not None:  # what `pidtune evaluate / render --gains-file` rebuild the problem from
    from pathlib import Path

    meta["robot_file"] = str(Path(src.robot_file).resolve()) if src.robot_file else None
    meta["task_file"] = str(Path(src.task_file).resolve())
  if gs.task is not None and src.task_file is None:
    raise ValueError("--gate-task is for the gains of a task (a task run, or --gains with --task)")
  problem = _problem(src, joints, settle_time=gs.settle)
  job = _Job(src, st, gs, problem, joints, base, meta, out, report)
  _text(job, problem.arm)  # the format's own checks, before the gate's work
  htask, what = source.heldout_task(src, problem, gs.targets, gs.seed, gs.task)  # host: IK
  if st.schedule:  # the rows' own motions planned with the held-out ones: one length for every row's gate
    from pidtune.run.config import load_settings

    rtask, space = schedule.row_task(problem, load_settings(src.path).train_apples, grid)
    traj = problem.with_task(schedule.concat(htask, rtask)).traj  # host: Ruckig
  else:
    traj = problem.with_task(htask).traj  # host: Ruckig

  F.start_jax()
  if st.schedule:
    return _export_schedule(job, htask, rtask, space, traj, what, sched_out, log)
  sim = problem.simulator
  log(f"export: gate on {what} and {gs.plants} perturbed plants ({src.plant} plant, {src.motion} motion)")
  rep = gate.run(sim, gains, base, joints, traj, gs)
  rep.update(source=src.record(), heldout=what, motion=src.motion, settle_s=gs.settle, format=st.format,
             out=str(out), forced=bool(st.force and not rep["passed"]))
  rep = _finite(rep)
  write_json(report, rep)
  written = bool(rep["passed"] or st.force)
  if written:
    meta.update(task={"name": src.task, "heldout": what},
                gate=_finite(gate.summary(rep)), forced=rep["forced"], report=str(report),
                constraints=rep["tolerances"])
    write_atomic(out, _text(job, sim.arm, dict(zip(joints, gains))))
  return ExportResult(passed=bool(rep["passed"]), written=written, out=str(out), report=str(report), gate=rep)


def check_export(src, st: S.ExportSettings, problem=None):
  """`(out, report, schedule file or None)` of `st`, each a new file (or `st.overwrite`), the
  format and the schedule's conditions checked; with `problem`, the file of the source's gains
  in that format built (its own checks: a format the joints' controller does not take)."""
  from pidtune.export import FORMATS
  from pidtune.files import check_new_file

  if st.format not in FORMATS:
    raise ValueError(f"--format must be one of {', '.join(FORMATS)}, got {st.format!r}")
  out = check_new_file(st.out, st.overwrite)
  report = check_new_file(st.report or f"{st.out}.gate.json", st.overwrite, "--overwrite")
  sched_out = None
  if st.schedule:
    from pidtune.export import schedule

    if src.kind != "run":
      raise ValueError("--schedule needs --run DIR: a run whose tuner gives each target its own gains")
    if st.format != "ros2":
      raise ValueError("--schedule writes joint_trajectory_controller parameters per row: use --format ros2")
    if src.task_file is None and not src.test_apples:
      raise ValueError(f"--schedule: run {src.path!r} has one motion (a single apple): there is nothing to schedule")
    schedule.parse_grid(st.schedule_grid)
    sched_out = check_new_file(f"{st.out}{schedule.SUFFIX}", st.overwrite)
  if problem is not None:  # with the metadata the format reads (the plant, the joints on their drive)
    from pidtune.export import gainset

    meta = {"plant": src.plant}
    if src.plant == "realistic" and problem.robot.drives is not None:
      meta.update(gainset.drive_meta(problem.robot))
    _text(_Job(src, st, None, problem, problem.joints, None, meta, out, report), problem.arm)
  return out, report, sched_out


def export_command(src, st: S.ExportSettings, gs: S.GateSettings) -> str:
  """The `pidtune export` command line (shell-quoted, without the program's name) that gates and
  writes `src`'s given gains as `st` and `gs` say: what a report prints for a person to rerun."""
  import shlex

  ss = src.sim or S.SimSettings()
  argv = ["export", "--format", st.format, "--out", st.out, "--ros-distro", st.ros_distro,
          "--gate-targets", str(gs.targets), "--gate-plants", str(gs.plants), "--gate-seeds", str(gs.seeds),
          "--seed", str(gs.seed), "--plant", src.plant, "--motion", src.motion]
  if st.controller != S.ExportSettings.controller:
    argv += ["--controller-name", st.controller]
  if ss.antiwindup != "legacy":
    argv += ["--antiwindup", ss.antiwindup]
  host = [t for t in ss.terms if t not in S.LOOP_COLUMNS]
  if host:
    argv += ["--terms", *host]
  if len(host) < len(ss.terms):  # a module's inner loops: export's own flag
    argv += ["--loops", *(t.split("_")[0] for t in ss.terms if t in S.LOOP_COLUMNS)]
  argv += [x for j, g in src.gains.items() for x in ("--gains", f"{j}=" + ",".join(repr(float(v)) for v in g))]
  if st.origin:
    argv += ["--origin", st.origin]
  for k, v in (("robot", src.robot_file), ("task", src.task_file), ("gate-task", gs.task)):
    if v:
      argv += [f"--{k}", str(v)]
  if gs.settle != S.GATE_SETTLE:
    argv += ["--gate-settle", repr(float(gs.settle))]
  for f in dataclasses.fields(S.GateLimits):
    v = getattr(gs.limits, f.name)
    if f.name != "joint_tolerances" and v is not None:  # None: the robot file's, as the command reads it too
      argv += ["--" + f.name.replace("_", "-"), repr(float(v))]
  for j, *t in gs.limits.joint_tolerances:
    argv += ["--joint-tolerance", f"{j}=" + ",".join(repr(float(x)) for x in t)]
  p = gs.perturb
  argv += ["--mass", repr(p.mass), "--friction", *map(repr, p.friction), "--latency", str(p.latency)]
  if p.payload is not None:
    argv += ["--payload", *map(repr, p.payload)]
  if st.overwrite:
    argv.append("--overwrite")
  return shlex.join(argv)


def _text(job: _Job, arm, which=None) -> str:
  """The file's text of `which` ({joint: gains}; default the source's) in the job's format."""
  from pidtune.export import dumps, gainset, source

  ss = source.sim_settings(job.src)
  gf = gainset.from_arm(arm, which or {j: job.src.gains[j] for j in job.joints}, job.meta, ss.pid, ss.antiwindup,
                        ss.terms)
  return dumps(gf, job.st.format, job.st.ros_distro, job.st.controller)


def _export_schedule(job: _Job, htask, rtask, space, both, what, sched_out, log) -> ExportResult:
  """`pidtune export --schedule`: the run's gains at each row's point (`rtask`), each row gated on
  the held-out motions (`htask`) the rule gives it and on its own point's motion (`both`: the two
  planned together, held-out first); the schedule file, the parameters file (the startup row: the
  row nearest the rows' centre) and one report of every row."""
  from pidtune import gains as G
  from pidtune.export import gate, schedule
  from pidtune.files import write_atomic, write_json
  from pidtune.run.experiment import Run

  src, st, gs, problem, joints = job.src, job.st, job.gs, job.problem, job.joints
  run = Run.resume(src.path)
  arm, sim = problem.arm, problem.simulator
  pts = np.asarray(rtask.features(arm), np.float64)
  rec = np.asarray(run.tuner.recommend(run.state, pts), np.float64)[:, [run.joints.index(j) for j in joints]]
  if np.all(rec == rec[:1]):
    raise ValueError(f"--schedule: run {src.path!r}'s tuner ({run.cfg.tuner}) gives every target the same gains: "
                     f"export them without --schedule")
  if problem.sim.antiwindup != "legacy" or problem.sim.terms:
    raise ValueError(f"--schedule writes Kp, Ki, Kd per row; run {src.path!r} tunes the controller's terms too "
                     f"({problem.sim.antiwindup}; {', '.join(problem.sim.terms) or 'no terms'}): export its gains "
                     f"without --schedule")
  for r in rec:
    G.check_gains(r, joints, arm.robot)
  sched = schedule.Schedule(space=space, points=pts, joints=tuple(joints), gains=rec)
  assign = sched.row_of(htask.features(arm))
  n_held = len(htask)
  mjcf = dict(zip(arm.names, arm.joint_names))
  rows, reps = [], []
  for i in range(len(pts)):
    ids = np.concatenate([np.flatnonzero(assign == i), [n_held + i]])
    log(f"export: row {i} at {np.round(pts[i], 3).tolist()}: gate on its {len(ids) - 1} held-out motions and its "
        f"own ({gs.plants} perturbed plants)")
    rep = gate.run(sim, rec[i], job.base, joints, both.take(ids), gs)
    reps.append(_finite({"row": i, **rep}))
    rows.append({"params": schedule.params(rec[i], joints, mjcf, rep["tolerances"], st.ros_distro),
                 "gate": {"passed": bool(rep["passed"]), "heldout_motions": int(len(ids) - 1),
                          "failed": list(rep["failed"])}})
  centre = int(sched.row_of(pts.mean(0, keepdims=True))[0])
  sched = dataclasses.replace(sched, startup_row=centre, rows_meta=tuple(rows))
  failed = [i for i, r in enumerate(rows) if not r["gate"]["passed"]]
  rep = {"schedule": str(sched_out), "heldout": what, "source": src.record(), "rows": reps,
         "forced": bool(st.force and failed), "startup_row": centre}
  write_json(job.report, rep)
  written = not failed or st.force
  if written:
    start = reps[centre]
    job.meta.update(task={"name": src.task, "heldout": what}, gate=_finite(gate.summary(start)), forced=bool(failed),
                    report=str(job.report), constraints=start["tolerances"],
                    schedule={"file": str(sched_out), "rows": len(pts), "startup_row": centre})
    from pathlib import Path

    gf_text = _text(job, sim.arm, {j: g for j, g in zip(joints, rec[centre])})
    write_atomic(sched_out, schedule.dump(sched, {"controller": st.controller, "ros_distro": st.ros_distro,
                                                  "file": Path(job.out).name, "source": src.record(),
                                                  "heldout": what}).encode())
    write_atomic(job.out, gf_text)
  return ExportResult(passed=not failed, written=bool(written), out=str(job.out), report=str(job.report), gate=rep,
                      schedule=str(sched_out))


def _joint_tolerances(flags) -> tuple:
  """`--joint-tolerance JOINT=PATH,GOAL,GRASP` flags as `GateLimits.joint_tolerances`."""
  out = []
  for f in flags:
    name, _, vals = f.partition("=")
    try:
      v = [float(x) for x in vals.split(",")]
    except ValueError:
      v = []
    if not name or len(v) != 3 or not all(math.isfinite(x) and x > 0 for x in v):
      raise ValueError(f"--joint-tolerance {f!r}: give JOINT=PATH,GOAL,GRASP, three numbers > 0 (rad or m)")
    if name in (t[0] for t in out):
      raise ValueError(f"--joint-tolerance names {name} twice")
    out.append((name, *v))
  return tuple(out)


def check_joint_tolerances(tols, joints) -> None:
  """Each joint tolerance is for one of the tuned `joints`."""
  unknown = {t[0] for t in tols} - set(joints)
  if unknown:
    raise ValueError(f"--joint-tolerance for {', '.join(sorted(unknown))}, not a tuned joint (tuned: {', '.join(joints)})")


def _print_checks(rep: dict) -> None:
  """The gate's table: each figure over all rollouts, over the nominal plant's alone, the
  baseline's (all rollouts) and the limit."""
  n = len(rep.get("seeds", [0]))
  print(f"{'figure':<34} {'tuned':>10} {'(nominal)':>10} {'baseline':>10} {'limit':>10}"
        + ("  per gate seed" if n > 1 else ""))
  for c in rep["checks"]:
    pct = c["unit"] in ("", "of the motion")
    f = _fmt(pct)
    print(f"{c['figure']:<34} {f(c['value']):>10} {f(c['nominal']):>10} {f(c['baseline']):>10} "
          f"{f(c['limit']):>10}  {'ok  ' if c['passed'] else 'FAIL'}"
          + (f"  {' / '.join(f(v) for v in c['values'])}" if n > 1 else ""))
  for c in rep.get("reported", []):  # beside the checks, not gated
    f = _fmt(True)
    print(f"{c['figure']:<34} {f(c['value']):>10} {f(c['nominal']):>10} {f(c['baseline']):>10} {'-':>10}  reported")


def _fmt(pct: bool):
  """A figure as the table prints it (a fraction as %); None (not measurable, as the JSON holds it) as nan."""
  return lambda v: "nan" if v is None else (f"{100 * v:.2f} %" if pct else f"{v:.4g}")


def render(args) -> int:
  from pidtune import flags as F, gains as G
  from pidtune.export import source, video
  from pidtune.files import atomic_paths, check_new_file

  src = _resolve(args, gains_file=True)
  robot = source.load_robot(src)
  joints, gains = source.check(src, robot)
  if not (args.out or args.gif):
    raise ValueError("give --out FILE.mp4 and/or --gif FILE.gif")
  for n in ("width", "height"):
    v = getattr(args, n)
    if v < 16 or v % 16:
      raise ValueError(f"--{n} must be a multiple of 16 (the video codec's block), got {v}")
  if not (args.fps > 0 and args.speed > 0 and args.gif_every >= 1):
    raise ValueError("--fps and --speed must be > 0, --gif-every >= 1")
  outs = [check_new_file(p, args.overwrite) for p in (args.out, args.gif) if p]
  apple = args.apple
  if apple is not None and src.robot_file is not None:
    raise ValueError("--apple is for the thesis arm; a task run renders its --target N (default 0)")
  video.choose_gl()
  gl = video.gl_problem()
  if gl:
    raise ValueError(gl)
  if src.task_file is None:
    from pidtune.robots.apple_arm import constants as AA

    if apple is None and src.kind == "run":
      from pidtune.run.config import load_settings

      apple = list(load_settings(src.path).train_apples[0])
    apple = apple or list(AA.THESIS_APPLE)
  problem = _problem(src, joints, apples=[apple] if apple is not None else None)
  if problem.task.kind != "apples":  # a task: its target N (default its first)
    n = 0 if args.target is None else args.target
    if not 0 <= n < len(problem.task):
      raise ValueError(f"--target {n}: task {problem.task.name!r} has targets 0..{len(problem.task) - 1}")
    problem = problem.with_task(problem.task.take([n]))
  elif args.target is not None:
    raise ValueError("--target is for a task's targets; the thesis arm's motion is --apple X,Y,Z")
  F.start_jax()
  sim, traj = problem.simulator, problem.traj
  base = G.baseline(joints, sim.sim.pid, robot=sim.arm)
  # one rollout per gain set, as `pidtune evaluate` runs it (B = 1: the same noise, the same reward)
  runs = [sim.rollout(g[None], traj, joints, record=S.Record(traces=True)) for g in (base, gains)]
  reward = [float(r.reward[0]) for r in runs]
  n = int(traj.mask[0].sum())
  arm, idx = sim.arm, [sim.arm.index(j) for j in joints]
  qpos = [r.traces.qpos[0, :n] for r in runs]
  q_cmd = runs[0].traces.q_cmd[0, :n]  # the same command for both
  ghost = np.repeat(arm.home_qpos[None], n, axis=0)
  ghost[:, arm.qpos_adr] = q_cmd
  err = [np.abs(q_cmd[:, idx] - q[:, arm.qpos_adr[idx]]) for q in qpos]
  fmt = lambda g: " ".join(f"{j} {g[a][0]:.0f}/{g[a][1]:.2f}/{g[a][2]:.1f}" for a, j in enumerate(joints))
  labels = ((f"baseline, reward {reward[0]:.4f}", fmt(base)), (f"tuned, reward {reward[1]:.4f}", fmt(gains)))
  point = np.round(traj.apples[0], 3).tolist()
  where = (f"apple {point}" if problem.task.kind == "apples" else
           f"task {problem.task.name!r}, target {args.target or 0}" + (f" {point}" if np.all(np.isfinite(traj.apples[0])) else ""))
  title = f"{src.plant} plant, {src.motion} motion, {where}; ghost = commanded pose"
  target = np.asarray(traj.apples[0], np.float64)  # the apple, or a site task's point
  focus = []
  if arm.robot.site is not None:  # the tool at home, and at a joint task's target (its marker)
    import mujoco

    d = mujoco.MjData(arm.model)
    for q in ([] if np.all(np.isfinite(target)) else [traj.targets[0]]) + [None]:
      d.qpos[:] = arm.home_qpos
      if q is not None:
        d.qpos[arm.qpos_adr] = q
      mujoco.mj_kinematics(arm.model, d)
      if q is not None:
        target = d.site(arm.robot.site).xpos.copy()
      else:
        focus.append(d.site(arm.robot.site).xpos.copy())
  if np.all(np.isfinite(target)):
    focus.insert(0, target)
  frames = video.frames(arm.model, video.Motion(traj.t[:n], qpos[0], qpos[1], ghost, err[0], err[1], joints, labels,
                                              title),
                        video.View(args.width, args.height, args.fps, args.speed, target, focus or None))
  with atomic_paths(*outs) as tmps:
    count = video.write(frames, mp4=str(tmps[0]) if args.out else None, gif=str(tmps[-1]) if args.gif else None,
                        fps=args.fps, gif_every=args.gif_every)
  print(json.dumps({"frames": count, "files": [str(p) for p in outs], "baseline_reward": reward[0],
                    "tuned_reward": reward[1], "crashed": [bool(r.crashed[0]) for r in runs]}))
  return 0
