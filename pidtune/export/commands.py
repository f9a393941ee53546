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
  lim = S.GateLimits()
  for f in dataclasses.fields(lim):
    if f.name == "joint_tolerances":
      continue
    e.add_argument("--" + f.name.replace("_", "-"), type=float, default=getattr(lim, f.name),
                   help=f"gate limit (default {getattr(lim, f.name):g}; see pidtune.settings.GateLimits)")
  e.add_argument("--joint-tolerance", action="append", default=[], metavar="JOINT=PATH,GOAL,GRASP",
                 help="a tuned joint's path, goal and grasp tolerances (rad or m) in place of the site's "
                      "(--site-path, --site-goal, --site-grasp over its lever); a joint per flag")
  F.perturb_flags(e)

  r = sub.add_parser("render", help="video (MP4 / GIF) of one motion: baseline and tuned gains side by side")
  _source_flags(r, gains_file=True)
  r.add_argument("--apple", type=F.apple, default=None,
                 help="X,Y,Z of the apple (thesis arm; default the run's first apple, else the thesis apple)")
  r.add_argument("--out", default=None, help="MP4 file")
  r.add_argument("--gif", default=None, help="GIF file (for a README)")
  r.add_argument("--width", type=int, default=320, help="pixels of each panel (a multiple of 16)")
  r.add_argument("--height", type=int, default=240, help="pixels of each panel (a multiple of 16)")
  r.add_argument("--fps", type=float, default=25.0, help="frames per second of the video")
  r.add_argument("--speed", type=float, default=1.0, help="motion seconds per video second")
  r.add_argument("--gif-every", type=int, default=2, help="GIF: keep every N-th frame (default 2)")
  r.add_argument("--overwrite", action="store_true", help="replace existing files")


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


def export(args) -> int:
  from pidtune import __version__, cliargs, flags as F, gains as G
  from pidtune.export import dumps, gainset, gate, source
  from pidtune.files import check_new_file, write_atomic, write_json

  src = _resolve(args)
  robot = source.load_robot(src)
  joints, gains = source.check(src, robot)
  limits = S.GateLimits(**{f.name: getattr(args, f.name) for f in dataclasses.fields(S.GateLimits)
                           if f.name != "joint_tolerances"}, joint_tolerances=_joint_tolerances(args.joint_tolerance, joints))
  limits.validate()
  if args.gate_seeds < 1:
    raise ValueError(f"--gate-seeds must be >= 1, got {args.gate_seeds}")
  perturb = F.perturb(args)
  if args.gate_targets < 1:
    raise ValueError(f"--gate-targets must be >= 1, got {args.gate_targets}")
  if args.gate_plants < 0:
    raise ValueError(f"--gate-plants must be >= 0, got {args.gate_plants}")
  if not (math.isfinite(args.gate_settle) and args.gate_settle > args.goal_time):
    raise ValueError(f"--gate-settle must exceed --goal-time ({args.goal_time:g} s): the goal is read on the "
                     f"hold's rest, got {args.gate_settle}")
  out = check_new_file(args.out, args.overwrite)
  report = check_new_file(args.report or f"{args.out}.gate.json", args.overwrite, "--overwrite")
  if args.schedule:
    from pidtune.export import schedule

    if src.kind != "run":
      raise ValueError("--schedule needs --run DIR: a run whose tuner gives each target its own gains")
    if args.format != "ros2":
      raise ValueError("--schedule writes joint_trajectory_controller parameters per row: use --format ros2")
    if src.task_file is None and not src.test_apples:
      raise ValueError(f"--schedule: run {src.path!r} has one motion (a single apple): there is nothing to schedule")
    grid = schedule.parse_grid(args.schedule_grid)
    sched_out = check_new_file(f"{args.out}{schedule.SUFFIX}", args.overwrite)
  ss = source.sim_settings(src)
  # the fallback: the robot's default gains in the same controller (its term columns at their baselines)
  base = G.baseline(joints, ss.pid, robot, ss.term_columns)
  meta = {"pidtune": __version__, "written": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
          "robot_file": src.robot_file, "plant": src.plant, "motion": src.motion, "ctrl_dt": ss.ctrl_dt,
          "source": src.record(), "fallback": G.as_dict(base, joints)}
  if getattr(args, "origin", None):
    meta["origin"] = args.origin
  if src.plant == "realistic" and robot.drives is not None:  # joints whose loop runs on their drive
    meta.update(gainset.drive_meta(robot))
  if src.task_file is not None:  # what `pidtune evaluate / render --gains-file` rebuild the problem from
    from pathlib import Path

    meta["robot_file"] = str(Path(src.robot_file).resolve()) if src.robot_file else None
    meta["task_file"] = str(Path(src.task_file).resolve())

  def text(arm, which=None) -> str:
    gf = gainset.from_arm(arm, which or dict(zip(joints, gains)), meta, ss.pid, ss.antiwindup, ss.terms)
    return dumps(gf, args.format, args.ros_distro, args.controller_name)

  if args.gate_task is not None and src.task_file is None:
    raise ValueError("--gate-task is for the gains of a task (a task run, or --gains with --task)")
  problem = _problem(src, joints, settle_time=args.gate_settle)
  text(problem.arm)  # the format's own checks, before the gate's work
  htask, what = source.heldout_task(src, problem, args.gate_targets, args.seed, args.gate_task)  # host: IK
  if args.schedule:  # the rows' own motions planned with the held-out ones: one length for every row's gate
    from pidtune.run.config import load_settings

    rtask, space = schedule.row_task(problem, load_settings(src.path).train_apples, grid)
    traj = problem.with_task(schedule.concat(htask, rtask)).traj  # host: Ruckig
  else:
    traj = problem.with_task(htask).traj  # host: Ruckig

  F.start_jax()
  if args.schedule:
    return _export_schedule(args, src, problem, joints, base, limits, perturb, htask, rtask, space, traj, what,
                            meta, text, out, report, sched_out)
  sim = problem.simulator
  print(f"export: gate on {what} and {args.gate_plants} perturbed plants ({src.plant} plant, {src.motion} motion)",
        file=sys.stderr)
  rep = gate.run(sim, gains, base, joints, traj, limits, args.gate_plants, perturb, args.seed, args.gate_seeds)
  rep.update(source=src.record(), heldout=what, motion=src.motion, settle_s=args.gate_settle, format=args.format,
             out=str(out), forced=bool(args.force and not rep["passed"]))
  write_json(report, _finite(rep))
  _print_checks(rep)
  if not rep["passed"] and not args.force:
    cliargs.error(f"export refused: the safety gate failed: {rep['failed'][0]}")
    for line in rep["failed"][1:]:
      print(f"pidtune: also failed: {line}", file=sys.stderr)
    print(f"report   {report}\nnothing written to {out} (--force writes it anyway, and says so in it)",
          file=sys.stderr)
    return EXIT_REFUSED
  meta.update(task={"name": src.task, "heldout": what},
              gate=_finite(gate.summary(rep)), forced=rep["forced"], report=str(report),
              constraints=rep["tolerances"])
  write_atomic(out, text(sim.arm))
  verdict = "PASSED" if rep["passed"] else "FAILED, written because of --force"
  print(f"gate     {verdict}\nreport   {report}\nwritten  {out} ({args.format})")
  return 0


def _export_schedule(args, src, problem, joints, base, limits, perturb, htask, rtask, space, both, what, meta,
                     text, out, report, sched_out) -> int:
  """`pidtune export --schedule`: the run's gains at each row's point (`rtask`), each row gated on
  the held-out motions (`htask`) the rule gives it and on its own point's motion (`both`: the two
  planned together, held-out first); the schedule file, the parameters file (the startup row: the
  row nearest the rows' centre) and one report of every row."""
  from pidtune import cliargs, gains as G
  from pidtune.export import gate, schedule
  from pidtune.files import write_atomic, write_json
  from pidtune.run.experiment import Run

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
    print(f"export: row {i} at {np.round(pts[i], 3).tolist()}: gate on its {len(ids) - 1} held-out motions and its own "
          f"({args.gate_plants} perturbed plants)", file=sys.stderr)
    rep = gate.run(sim, rec[i], base, joints, both.take(ids), limits, args.gate_plants, perturb, args.seed,
                   args.gate_seeds)
    reps.append(_finite({"row": i, **rep}))
    rows.append({"params": schedule.params(rec[i], joints, mjcf, rep["tolerances"], args.ros_distro),
                 "gate": {"passed": bool(rep["passed"]), "heldout_motions": int(len(ids) - 1),
                          "failed": list(rep["failed"])}})
  centre = int(sched.row_of(pts.mean(0, keepdims=True))[0])
  sched = dataclasses.replace(sched, startup_row=centre, rows_meta=tuple(rows))
  failed = [i for i, r in enumerate(rows) if not r["gate"]["passed"]]
  write_json(report, {"schedule": str(sched_out), "heldout": what, "source": src.record(), "rows": reps,
                      "forced": bool(args.force and failed)})
  if failed and not args.force:
    cliargs.error(f"export refused: the safety gate failed on schedule row(s) {', '.join(map(str, failed))}: "
                  f"row {failed[0]}: {rows[failed[0]]['gate']['failed'][0]}")
    print(f"report   {report}\nnothing written to {out} or {sched_out} (--force writes them anyway, and says so)",
          file=sys.stderr)
    return EXIT_REFUSED
  start = reps[centre]
  meta.update(task={"name": src.task, "heldout": what}, gate=_finite(gate.summary(start)), forced=bool(failed),
              report=str(report), constraints=start["tolerances"],
              schedule={"file": str(sched_out), "rows": len(pts), "startup_row": centre})
  from pathlib import Path

  gf_text = text(sim.arm, {j: g for j, g in zip(joints, rec[centre])})
  write_atomic(sched_out, schedule.dump(sched, {"controller": args.controller_name, "ros_distro": args.ros_distro,
                                                "file": Path(out).name, "source": src.record(),
                                                "heldout": what}).encode())
  write_atomic(out, gf_text)
  verdict = "PASSED on every row" if not failed else f"FAILED on rows {failed}, written because of --force"
  print(f"gate     {verdict}\nreport   {report}\nwritten  {out} (row {centre}) and {sched_out} ({len(pts)} rows)")
  return 0


def _joint_tolerances(flags, joints) -> tuple:
  """`--joint-tolerance JOINT=PATH,GOAL,GRASP` flags as `GateLimits.joint_tolerances`, each for
  one of the tuned `joints`."""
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
  unknown = {t[0] for t in out} - set(joints)
  if unknown:
    raise ValueError(f"--joint-tolerance for {', '.join(sorted(unknown))}, not a tuned joint (tuned: {', '.join(joints)})")
  return tuple(out)


def _print_checks(rep: dict) -> None:
  """The gate's table: each figure over all rollouts, over the nominal plant's alone, the
  baseline's (all rollouts) and the limit."""
  n = len(rep.get("seeds", [0]))
  print(f"{'figure':<34} {'tuned':>10} {'(nominal)':>10} {'baseline':>10} {'limit':>10}"
        + ("  per gate seed" if n > 1 else ""))
  for c in rep["checks"]:
    pct = c["unit"] in ("", "of the motion")
    f = (lambda v: f"{100 * v:.2f} %") if pct else (lambda v: f"{v:.4g}")
    print(f"{c['figure']:<34} {f(c['value']):>10} {f(c['nominal']):>10} {f(c['baseline']):>10} "
          f"{f(c['limit']):>10}  {'ok  ' if c['passed'] else 'FAIL'}"
          + (f"  {' / '.join(f(v) for v in c['values'])}" if n > 1 else ""))
  for c in rep.get("reported", []):  # beside the checks, not gated
    f = lambda v: f"{100 * v:.2f} %"
    print(f"{c['figure']:<34} {f(c['value']):>10} {f(c['nominal']):>10} {f(c['baseline']):>10} {'-':>10}  reported")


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
    raise ValueError("--apple is for the thesis arm; a task run renders its first target")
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
  if problem.task.kind != "apples":  # a task: its first target
    problem = problem.with_task(problem.task.take([0]))
  F.start_jax()
  sim, traj = problem.simulator, problem.traj
  base = G.baseline(joints, sim.sim.pid, robot=sim.arm)
  # one rollout per gain set, as `pidtune evaluate` runs it (B = 1: the same noise, the same reward)
  runs = [sim.rollout(g[None], traj, joints, traces=True) for g in (base, gains)]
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
           f"task {problem.task.name!r}, target 0" + (f" {point}" if np.all(np.isfinite(traj.apples[0])) else ""))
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
  frames = video.frames(arm.model, qpos[0], qpos[1], ghost, err[0], err[1], traj.t[:n], joints,
                        labels, apple=target, fps=args.fps, speed=args.speed,
                        width=args.width, height=args.height, title=title, focus=focus or None)
  with atomic_paths(*outs) as tmps:
    count = video.write(frames, mp4=str(tmps[0]) if args.out else None, gif=str(tmps[-1]) if args.gif else None,
                        fps=args.fps, gif_every=args.gif_every)
  print(json.dumps({"frames": count, "files": [str(p) for p in outs], "baseline_reward": reward[0],
                    "tuned_reward": reward[1], "crashed": [bool(r.crashed[0]) for r in runs]}))
  return 0
