"""The `pidtune` command line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from pidtune import cliargs, settings as S
from pidtune.files import check_new_file


def _evaluate(args) -> int:
  from pidtune import flags as F

  # Everything is validated before JAX is imported and the simulator built: the robot, the MJCF,
  # the task or apple, the gains, the drives file.
  if args.gains_file:
    from pidtune.export import read

    gf = read(args.gains_file)
    if args.robot is None and gf.meta.get("robot_file"):  # the file's own robot and task, where recorded
      args.robot = gf.meta["robot_file"]
      if args.task is None and args.apple is None:
        args.task = gf.meta.get("task_file")
  robot = F.robot_of(args)
  law = F.law_of(args, gf.law if args.gains_file else None)  # a gain file's own controller, or the flags'
  if args.gains_file and args.gains and law != ("legacy", ()):
    raise ValueError("--gains with a --gains-file of the controller's terms: give the file's gains alone")
  sim_settings = S.SimSettings(sim_dt=args.sim_dt, ctrl_dt=args.ctrl_dt, plant=args.plant, payload=args.payload_kg,
                               antiwindup=law[0], terms=law[1])
  sim_settings.validate()
  given = F.gains_by_joint(args.gains, robot)
  problem = F.problem(args, sim=sim_settings, traj=S.TrajectorySettings(motion=args.motion))
  if args.gains_file:
    for j, g in F.gains_from_file(gf, args.gains_file, problem).items():
      if j in given:
        raise ValueError(f"--gains names {j}, which --gains-file {args.gains_file!r} sets too; give it once")
      given[j] = g
  problem = problem.with_joints(tuple(dict.fromkeys(problem.joints + tuple(given))))
  problem.gains_with(given)  # checked here, before JAX
  if args.trace:
    check_new_file(args.trace, args.overwrite)

  F.start_jax()
  from pidtune.api import evaluate
  from pidtune.sim.evaluate import save_trace

  res = evaluate(problem, given, traces=bool(args.trace))
  evs = res.evaluations
  if args.trace:
    save_trace(args.trace, problem.simulator, evs[0])
  out = res.summary(problem)
  if args.json:
    print(json.dumps(out))
  else:
    where = (f"apple    {out['apple']}" if "apple" in out
             else f"task     {problem.task.name} of {problem.robot.name}: {len(problem)} motion(s), mean reward")
    print(f"{where}   ({args.plant} plant, {args.motion} motion)")
    print(f"reward   {out['reward']:.6f}   (minus the sum of the integrals below; crash -> "
          f"{sim_settings.crash_reward})")
    print(f"crashed  {out['crashed']}")
    w = max(4, *(len(j) for j in problem.joints))
    for j in problem.joints:
      kp, ki, kd, *more = out["gains"][j]
      terms = "".join(f" {c}={x:g}" for c, x in zip(problem.columns, more))
      print(f"{j:<{w}} Kp={kp:<8g} Ki={ki:<6g} Kd={kd:<6g}{terms} integral |e| dt = {out['joint_error'][j]:.6f} rad s")
    if args.trace:
      print(f"trace    {args.trace}" + ("" if len(evs) == 1 else " (the first motion)"))
  return 0


def _margins(args) -> int:
  from pidtune import flags as F

  robot = F.robot_of(args)
  law = F.law_of(args, None)
  sim_settings = S.SimSettings(plant=args.plant, antiwindup=law[0], terms=law[1])
  sim_settings.validate()
  if args.poses < 1:
    raise ValueError(f"--poses {args.poses}: give 1 or more poses per motion")
  if args.plants < 0:
    raise ValueError(f"--plants {args.plants}: give 0 (the nominal plant) or more perturbed plants")
  given = F.gains_by_joint(args.gains, robot)
  problem = F.problem(args, sim=sim_settings, traj=S.TrajectorySettings(motion=args.motion))
  problem = problem.with_joints(tuple(dict.fromkeys(problem.joints + tuple(given))))
  gains = np.stack([problem.gains_with(given), problem.baseline()])  # checked here, before JAX
  if args.plot:
    check_new_file(args.plot, args.overwrite)
  F.start_jax()
  plants = None if not args.plants else [None] + problem.plants(args.plants, seed=args.seed)
  m, r = problem.margins(gains, per_motion=args.poses, params=plants, response=True)
  if args.plot:
    from pidtune.sim import margins as MG

    MG.bode_beside(args.plot, m, r, ("given", "baseline"),
                   f"{problem.robot.name}, {args.plant} plant: the loop broken at the {m.where}")
  over = f"{len(problem.poses(args.poses))} poses of {len(problem)} motion(s)" + (
      f" on the nominal plant and {args.plants} perturbed (seed {args.seed})" if args.plants else "")
  out = {"plant": args.plant, "break": m.where, "poses": len(problem.poses(args.poses)), "plants": 1 + args.plants,
         "gains": m.row(0), "baseline": m.row(1), "values": {j: gains[0, k].tolist() for k, j in enumerate(problem.joints)}}
  if args.plot:
    out["plot"] = args.plot
  if args.json:
    print(json.dumps(out))
    return 0
  print(f"margins of the loop broken at the {m.where} ({args.plant} plant), worst over {over}; the other joints "
        f"held (docs/margins.md)")
  w = max(5, *(len(j) for j in problem.joints))
  print(f"{'joint':<{w}}  {'gains':<22} {'phase':>8} {'gain':>9} {'delay':>9} {'crossover':>10} {'bandwidth':>10}  "
        f"{'step over':>9} {'settles':>8}  closed loop")
  fmt = lambda x, unit, d=1: "inf" if x is None else f"{x:.{d}f}{unit}"
  for label, row, g in (("given", out["gains"], gains[0]), ("baseline", out["baseline"], gains[1])):
    for k, j in enumerate(problem.joints):
      r_ = row[j]
      ov, st = r_["step_overshoot"], r_["step_settle_s"]
      print(f"{j:<{w}}  {label + ' ' + ','.join(f'{x:g}' for x in g[k]):<22} {fmt(r_['phase_margin_deg'], ' deg'):>8} "
            f"{fmt(r_['gain_margin_db'], ' dB'):>9} {fmt(r_['delay_margin_ms'], ' ms'):>9} "
            f"{fmt(r_['crossover_hz'], ' Hz'):>10} {fmt(r_['bandwidth_hz'], ' Hz'):>10}  "
            f"{'-' if ov is None else f'{100 * ov:.0f} %':>9} {'-' if st is None else f'{st:.2f} s':>8}  "
            f"{'stable' if r_['stable'] else 'UNSTABLE'}")
  if args.plot:
    print(f"bode     {args.plot}")
  return 0


def _sweep(args) -> int:
  from pidtune import flags as F
  from pidtune.studies import sweep as SW

  modes = [m for m in ("grid", "samples", "gains_csv") if getattr(args, m) is not None]
  if len(modes) != 1:
    given = ", ".join("--" + m.replace("_", "-") for m in modes) or "none"
    raise ValueError(f"give exactly one of --grid, --samples, --gains-csv (given: {given})")
  if args.chunk < 1:
    raise ValueError(f"--chunk must be an integer >= 1 (rollouts per call), got {args.chunk}")
  if args.num_processes < 1:
    raise ValueError(f"--num-processes must be >= 1, got {args.num_processes}")
  from pidtune.studies.cells import Pool, check

  check(args.ray, args.workers)
  if args.ray != "off" and args.num_processes > 1:
    raise ValueError("give --ray or --num-processes, not both (Ray spreads the chunks itself)")
  F.robot_of(args)  # resolves --plant
  problem = F.problem(args, sim=S.SimSettings(chunk_size=args.chunk, plant=args.plant))
  robot, joints = problem.robot, problem.joints
  if args.grid is not None:
    gains = SW.grid_design(args.grid, joints, robot)
  elif args.samples is not None:
    gains = SW.sobol_design(args.samples, joints, args.seed, robot)
  else:
    gains = SW.read_gains_csv(args.gains_csv, joints, robot)
  if args.heatmap:
    names = SW.gain_columns(joints)
    pair = args.heatmap.split(",")
    if len(pair) != 2 or not all(n in names for n in pair) or pair[0] == pair[1]:
      raise ValueError(f"--heatmap {args.heatmap!r} must name two different gains of {', '.join(names)}")
  total = len(problem) * len(gains)
  block = None
  if args.num_processes > 1:  # one process of a multi-host sweep: its block of rows, its own CSV
    block = SW.process_block(total, args.process_id, args.num_processes)
    args.out = f"{args.out}.part{args.process_id}of{args.num_processes}.csv"
  done = SW.check_sweep(problem, gains, args.out, block)  # before the simulator is built
  S.check_scoring(args.randomize, args.plant_samples, args.objective)
  perturb = F.perturb(args) if args.randomize else None
  record = {"plant": args.plant, "motion": args.motion, "randomize": args.randomize}
  if args.randomize:
    record.update(perturbations=dataclasses.asdict(perturb), plant_samples=args.plant_samples,
                  objective=args.objective)
  if args.randomize or args.plant == "realistic":
    record["seed"] = args.seed
  if args.robot is not None or args.task is not None:  # where the rows' motions come from
    record.update(robot=problem.robot_file, task=problem.task_file)
  record_path = SW.plant_record(args.out, record, done)
  what = "apple(s)" if problem.task.kind == "apples" else f"target(s) of task {problem.task.name!r}"
  print(f"sweep: {len(problem)} {what} x {len(gains)} gain sets = {total} rows"
        + (f", rows {block[0]}..{block[1] - 1} here" if block else "")
        + f", {done} already in {args.out}", file=sys.stderr)

  F.start_jax()
  if args.num_processes > 1:
    import jax

    # JAX's multi-controller runtime: every process joins the coordinator; each then works on
    # its own block with its local devices (jax.process_index() / process_count() agree with it).
    jax.distributed.initialize(coordinator_address=args.coordinator, num_processes=args.num_processes,
                               process_id=args.process_id)
    if (jax.process_index(), jax.process_count()) != (args.process_id, args.num_processes):
      raise ValueError(f"jax.distributed reports process {jax.process_index()} of {jax.process_count()}")

  SW.write_plant_record(record_path, record)
  import functools

  remake = functools.partial(F.problem, argparse.Namespace(**vars(args)),
                             sim=S.SimSettings(chunk_size=args.chunk, plant=args.plant))
  with Pool(args.ray, args.workers, say=lambda s: print(s, file=sys.stderr, flush=True)) as pool:
    stats = SW.run_sweep(problem, gains, args.out, progress=not args.no_progress, block=block,
                         scoring=SW.Scoring(perturb, args.plant_samples, args.objective, args.seed),
                         ray=(pool, remake) if pool.remote else None)
  data = SW.load(args.out, joints)  # read once for the best gains and the plots
  best = SW.write_best(args.out, data, joints)
  if not args.no_plots:
    _sweep_plots(args, problem, data)
  summary = {**stats, "best": str(best), "devices": len(problem.simulator.devices), "plant": args.plant}
  ok = ~data["crashed"]
  edges = []
  if ok.any():  # the best set's gains at the edge of the sweep's range, with the margin's bound for a top
    from pidtune.tuners.constrained import box_edges

    i = int(np.argmax(np.where(ok, data["reward"], -np.inf)))
    g_all = np.asarray(data["gains"], np.float64)
    edges = box_edges(problem, g_all[i], low=g_all.min(0), high=g_all.max(0))
    summary["edges"] = edges
  if args.json:
    print(json.dumps(summary))
    return 0
  print(f"sweep: {stats['rows']} rows ({stats['new_rows']} new, {stats['wall_s']:.0f} s) on the {args.plant} plant; "
        f"{int((~ok).sum())} crashed")
  if ok.any():
    from pidtune.tuners.constrained import edge_line

    gains = "  ".join(f"{j}={','.join(f'{x:.4g}' for x in g)}" for j, g in zip(joints, data["gains"][i]))
    print(f"best     reward {data['reward'][i]:.5g}: {gains}")
    for e in edges:
      print("edge     " + edge_line(e, box="sweep's range", widen="the sweep's design: --grid's STOP, or the robot "
                                                                 "file's gain box for --samples"))
  print(f"written  {args.out}, {best}" + ("" if args.no_plots else " and its figures beside it"))
  print(f"next     pidtune export --sweep-best {best} --format ros2 --out gains.yaml   (gated; --entry N for "
        f"another apple's)")
  return 0


def _robustness(args) -> int:
  from pathlib import Path

  from pidtune import flags as F
  from pidtune.files import write_json
  from pidtune.studies import robustness as R

  runs = [(run, *R.gains_from_run(run, args.which)) for run in args.run or []]
  if (runs and args.robot is None and args.task is None and args.apple is None
      and (Path(runs[0][0]) / "settings.json").is_file()):  # a task run's robot and task
    from pidtune.export.source import from_run

    src = from_run(runs[0][0], args.which)
    args.robot, args.task = src.robot_file, src.task_file
  if not args.joints and runs:  # the joints the (first) run tuned
    args.joints = list(runs[0][2])
  law = ("legacy", ())  # the runs' controller (their gain rows' columns): one for all of them
  if runs:
    from pidtune.run.config import load_settings

    laws = {(c.sim.antiwindup, tuple(c.sim.terms)) for c in (load_settings(r[0]) for r in runs)}
    if len(laws) > 1:
      raise ValueError("the runs were tuned with different controllers (--antiwindup / --terms): compare runs of one")
    law = laws.pop()
  F.robot_of(args)  # resolves --plant
  problem = F.problem(args, sim=S.SimSettings(plant=args.plant, antiwindup=law[0], terms=law[1]))
  robot, joints = problem.robot, problem.joints
  sets = {}
  if args.baseline or not (args.gains or args.run):
    sets["baseline"] = problem.baseline()
  if args.gains:
    given = F.gains_by_joint(args.gains, robot)
    extra = [j for j in given if j not in joints]
    if extra:
      raise ValueError(f"--gains names {extra[0]}, not among --joints {' '.join(joints)}")
    sets[args.label or "given"] = problem.gains_with(given)
  for run, label, gd in runs:
    missing = [j for j in joints if j not in gd]
    if missing:
      raise ValueError(f"run {run!r} did not tune {', '.join(missing)}; pass --joints {' '.join(gd)}")
    sets[label] = problem.check_gains(np.array([[gd[j] for j in joints]]))[0]
  if args.plants < 1:
    raise ValueError(f"--plants must be >= 1, got {args.plants}")
  out = check_new_file(args.out, args.overwrite)
  fig = check_new_file(Path(args.out).with_suffix(".png"), args.overwrite)
  perturb = F.perturb(args)
  F.start_jax()
  rep = R.report(problem.simulator, sets, problem.traj, joints, args.plants, perturb, args.seed)
  rep["motion"] = args.motion
  if args.robot is not None or args.task is not None:
    rep.update(robot=problem.robot.name, robot_file=problem.robot_file, task=problem.task_file)
  write_json(out, rep)
  R.figure(fig, rep)
  w = max(28, *(len(k) + 1 for k in rep["gain_sets"]))
  print(f"{'gain set':<{w}} {'nominal':>10} {'p5':>10} {'p50':>10} {'p95':>10} {'crash':>6}  saturation (median)")
  for k, s in rep["gain_sets"].items():
    sat = " ".join(f"{j} {100 * s['time_at_saturation'][j]['median']:.1f}%" for j in joints)
    print(f"{k:<{w}} {s['nominal_reward']:>10.5f} {s['reward_p5']:>10.5f} {s['reward_p50']:>10.5f} "
          f"{s['reward_p95']:>10.5f} {s['crash_rate']:>6.1%}  {sat}")
  print(f"report   {out}\nfigure   {fig}")
  return 0


def _sweep_plots(args, problem, data) -> None:
  """The sweep's figures; one that this design cannot give (no gain varies, too few rows) is
  skipped with a note: a finished sweep never fails on its figures."""
  from pathlib import Path

  from pidtune.run import plots
  from pidtune.studies import sweep as SW

  names = SW.gain_columns(problem.joints)
  X = data["gains"].reshape(len(data["gains"]), -1)
  swept = [i for i in range(X.shape[1]) if np.ptp(X[:, i]) > 0]
  stem = Path(args.out).with_suffix("")
  if not swept:
    cliargs.note("no gain varies in this design: the reward-vs-gain and heat-map figures are skipped")
    return
  if problem.task.kind != "apples":
    where = f"task {problem.task.name!r} ({len(problem)} targets)"
  else:
    apples = problem.task.points.tolist()
    where = f"apple {apples[0]}" if len(apples) == 1 else f"{len(apples)} apples"
  plots.sweep_reward_vs_gain(Path(f"{stem}.reward_vs_gain.png"), data["gains"], data["reward"],
                             data["crashed"], names, f"sweep {Path(args.out).name}, {where}")
  if len(swept) < 2:
    cliargs.note("only one gain varies: the heat map is skipped")
    return
  if args.heatmap:
    ix, iy = (names.index(n) for n in args.heatmap.split(","))
  else:
    ix, iy = plots.informative_pair(data["gains"], data["reward"], data["crashed"], swept)
  if np.ptp(X[:, ix]) == 0 or np.ptp(X[:, iy]) == 0:
    cliargs.note(f"{names[ix]} or {names[iy]} does not vary in this design: the heat map is skipped")
    return
  plots.sweep_heatmap(Path(f"{stem}.heatmap_{names[ix]}_{names[iy]}.png"), data["gains"], data["reward"],
                      data["crashed"], names, ix, iy,
                      f"{Path(args.out).name}, {where}: best reward over the other gains")


TRAIN_HELP = """pidtune train: tune PID gains in a run directory (settings, metrics, checkpoints,
resume, result.json, figures).

    pidtune train --task my_task.toml [--robot my_arm.toml] [--joints J1 J2] [...]
    pidtune train --experiment single_apple [...]   # = python experiments/single_apple.py [...]
    pidtune train --experiment multi_apple [...]    # = python experiments/multi_apple.py [...]

`pidtune train [--experiment E] --help` lists every setting of that experiment (its own
`--preset default|thesis` picks the batched or the thesis' Table 5.1 settings)."""


def _train(argv) -> int:
  from pidtune.run import presets as P
  from pidtune.run.runner import main as run_main

  presets = {"single_apple": (P.SingleApple, P.single_config),
             "multi_apple": (P.MultiApple, P.multi_config),
             "task": (P.TaskTrain, P.task_config)}
  preset = "task"
  if "--experiment" in argv:
    i = argv.index("--experiment")
    if i + 1 >= len(argv) or argv[i + 1] not in presets:
      cliargs.fail(f"--experiment must be one of {', '.join(presets)}, got "
                   f"{argv[i + 1] if i + 1 < len(argv) else 'nothing'!r}")
    preset = argv[i + 1]
    argv = argv[:i] + argv[i + 2:]
  elif argv in (["-h"], ["--help"]):
    print(TRAIN_HELP)
  cls, to_config = presets[preset]
  kind = "train" if preset == "task" else preset
  return run_main(cls, to_config, kind, argv, description=cls.__doc__,
                  prog="pidtune train" + ("" if preset == "task" else f" --experiment {preset}"))


def _import(args) -> int:
  from pidtune.problem import load_problem
  from pidtune.robots import ros2

  st = ros2.ImportSettings(description=args.description, out=args.out, controllers=args.controllers,
                           xacro_args=tuple(args.xacro_arg), packages=tuple(args.package), name=args.name,
                           srdf=args.srdf)
  r = ros2.write(st, log=print)
  from pidtune.robots.robot import load_robot

  ff = any(j.ff_velocity_scale for j in load_robot(r["robot"]).joints)  # a feed-forward runs: simulated with it
  problem = load_problem(robot=r["robot"], task=r["task"],  # the files load as pidtune reads them
                         sim=S.SimSettings(terms=("ff_velocity_scale",) if ff else ()))
  w = max(len(n) for n in r["joints"])
  for n, k in r["joints"].items():
    print(f"{n:<{w}}  " + ("the HEBI module's own cascade (its position gains tuned)" if k == "hebi" else
                          f"host PID on the {k} interface" if k in ros2.TUNABLE else "position only: held, not tuned"))
  print(f"robot    {r['robot']} ({problem.robot.name}: {len(problem.robot.tuned)} tunable joint(s))")
  print(f"drives   {r['drives']} (every number imported or ASSUMED, said on its line)")
  print(f"task     {r['task']} ({len(problem)} joint-space reaches)")
  # (or a joint whose controllers.yaml sets a feed-forward: the loop that runs has it)
  vel = [n for n, k in r["joints"].items() if k == "velocity"] + [j.name for j in problem.robot.joints
                                                                    if j.ff_velocity_scale]
  # a JTC on the velocity interface follows the trajectory's velocity only through ff_velocity_scale
  # (ros2_controllers' control law u = k_ff v_d + k_p e + ...; its default 0)
  hebi = any(k == "hebi" for k in r["joints"].values())
  # a HEBI arm's gains are its modules' gains file; its robot config's GravityCompensationEffort
  # plugin sends the gravity torque as each module's effort command (`--terms gravity` simulates it)
  print(f"next     pidtune tune --robot {r['robot']} --task {r['task']} "
        + ("--out gains.xml --format hebi" if hebi else "--out gains.yaml")
        + (" --terms ff_velocity_scale" if vel else "") + (" --terms gravity" if r.get("hebi_gravity") else ""))
  return 0


def main(argv=None) -> int:
  from pidtune import xla

  argv = cliargs.join_negative_values(list(sys.argv[1:] if argv is None else argv), {"--apple"})
  if argv[:1] == ["render"]:  # MuJoCo reads MUJOCO_GL when imported: choose the offscreen backend first
    from pidtune.export.video import choose_gl

    choose_gl()
  if argv[:1] == ["bench"]:  # one device here, every core in its own subprocess (see the report)
    from pidtune.studies.report import main as bench_main

    return bench_main(argv[1:], prog="pidtune bench")
  xla.configure()  # before JAX is imported: one XLA device per core (the batch is sharded), tuned flags
  if argv[:1] == ["train"]:
    return _train(argv[1:])
  p = cliargs.Parser(prog="pidtune", description=__doc__)
  sub = p.add_subparsers(dest="command", required=True)
  sub.add_parser("train", help="tune gains in a run directory (pidtune train --help)", add_help=False)
  sub.add_parser("bench", help="the benchmark (pidtune bench --help)", add_help=False)
  from pidtune import flags as F
  from pidtune.export import commands

  commands.add_parsers(sub)
  from pidtune.identify import commands as identify

  identify.add_parsers(sub)
  from pidtune import api

  api.add_parser(sub)
  im = sub.add_parser("import", help="a ROS 2 robot (URDF or xacro with <ros2_control> tags, a controllers.yaml) "
                                     "to a robot directory pidtune tunes")
  im.add_argument("description", metavar="ROBOT.urdf|ROBOT.urdf.xacro")
  im.add_argument("--controllers", metavar="controllers.yaml",
                  help="the controller_manager's parameters: each JointTrajectoryController's joints, command "
                       "interface, gains (the baseline) and constraints (the gate's tolerances)")
  im.add_argument("--xacro-arg", action="append", default=[], metavar="NAME:=VALUE", help="a xacro argument (repeat)")
  im.add_argument("--package", action="append", default=[], metavar="NAME=PATH",
                  help="where $(find NAME) and package://NAME/ point: the package's share directory (repeat)")
  im.add_argument("--srdf", default=None, metavar="ROBOT.srdf|ROBOT.srdf.xacro",
                  help="MoveIt's SRDF: its disable_collisions pairs excluded from contact (the adjacent links always are)")
  im.add_argument("--name", default=None, help="the robot's name (default: the URDF's)")
  im.add_argument("--out", required=True, metavar="DIR", help="a new or empty directory")
  e = sub.add_parser("evaluate", help="reward of given PID gains for a task's motions (the thesis arm: the motion to one apple)")
  F.problem_flags(e)
  e.add_argument("--gains", action="append", default=[], metavar="JOINT=KP,KI,KD",
                 help="gains of one joint (repeat per joint; the robot's joint names); the others at the "
                      "robot's defaults (thesis arm: the thesis baseline J1 15,0,1 and J2 30,0,1)")
  e.add_argument("--gains-file", metavar="FILE",
                 help="the tuned gains of a file pidtune export wrote (ros2 / hebi / json / yaml)")
  e.add_argument("--joints", nargs="+", default=None, metavar="JOINT",
                 help="joints whose tracking error the reward sums (default: J1 J2 on the thesis arm, "
                      "every tunable joint of a --robot); any joint named in --gains is added")
  F.controller_flags(e)
  e.add_argument("--json", action="store_true", help="print one JSON object")
  e.add_argument("--trace", metavar="FILE.npz", help="save a trace replayable in C MuJoCo")
  e.add_argument("--overwrite", action="store_true", help="allow --trace to replace a file")
  e.add_argument("--sim-dt", type=float, default=S.SimSettings.sim_dt, help="physics step, s")
  e.add_argument("--ctrl-dt", type=float, default=S.SimSettings.ctrl_dt, help="PID period, s")
  e.add_argument("--payload-kg", type=float, default=None,
                 help="the payload's mass, kg, carried from the grasp on (the thesis arm: the apple; default: the "
                      "drives file's payload on the realistic plant, none on the ideal one)")
  F.plant_flags(e)
  mg = sub.add_parser("margins", help="stability margins of given gains: phase, gain and delay margin, crossover, "
                                      "bandwidth per joint (the loop linearised at the motion's poses)")
  F.problem_flags(mg)
  mg.add_argument("--gains", action="append", default=[], metavar="JOINT=KP,KI,KD",
                  help="gains of one joint (repeat per joint); the others at the robot's defaults")
  mg.add_argument("--joints", nargs="+", default=None, metavar="JOINT",
                  help="joints whose margins to report (default: J1 J2 on the thesis arm, every tunable joint of a "
                       "--robot); any joint named in --gains is added")
  mg.add_argument("--poses", type=int, default=5, help="poses per motion the loop is linearised at (default 5)")
  mg.add_argument("--plants", type=int, default=0, help="also worst over N perturbed plants (the gate's "
                  "perturbations: mass, payload, delay), drawn with --seed (default 0: the nominal plant only)")
  mg.add_argument("--seed", type=int, default=0, help="the perturbed plants' seed (default 0)")
  mg.add_argument("--json", action="store_true", help="print one JSON object")
  mg.add_argument("--plot", metavar="FILE.png", help="a Bode plot of each joint's loop gain at its worst pose, the "
                                                     "baseline's beside it, the phase margin marked")
  mg.add_argument("--overwrite", action="store_true", help="allow --plot to replace a file")
  F.controller_flags(mg)
  F.plant_flags(mg)
  w = sub.add_parser("sweep", help="evaluate a grid / Sobol design / CSV of gains; stream to CSV")
  F.problem_flags(w, apples="many")
  w.add_argument("--joints", nargs="+", default=None,
                 help="swept joints (default J1 J2 on the thesis arm, every tunable joint of a --robot)")
  w.add_argument("--grid", nargs="+", metavar="JOINT.GAIN=START:STOP:POINTS",
                 help="full grid; unswept gains at the baseline")
  w.add_argument("--samples", type=int, help="N scrambled Sobol points over the gain ranges")
  w.add_argument("--gains-csv", help="CSV with columns J1.Kp, J1.Ki, J1.Kd, ...")
  w.add_argument("--out", required=True, help="output CSV; an interrupted sweep resumes into it")
  w.add_argument("--seed", type=int, default=0, help="Sobol scramble seed")
  w.add_argument("--chunk", type=int, default=S.SimSettings.chunk_size, help="rollouts per call")
  w.add_argument("--heatmap", help="two gains for the heat map, e.g. J1.Kp,J1.Kd")
  w.add_argument("--no-plots", action="store_true")
  w.add_argument("--no-progress", action="store_true")
  w.add_argument("--json", action="store_true", help="end with the sweep's summary as one JSON object")
  w.add_argument("--coordinator", default="127.0.0.1:12355",
                 help="multi-host: HOST:PORT of process 0 (jax.distributed.initialize)")
  w.add_argument("--num-processes", type=int, default=1, help="multi-host: number of processes")
  w.add_argument("--process-id", type=int, default=0, help="multi-host: this process's index")
  cliargs.add_ray(w)
  F.plant_flags(w)
  w.add_argument("--randomize", action="store_true",
                 help="score each row on perturbed plants (domain randomisation; the ranges below)")
  w.add_argument("--plant-samples", type=int, default=1, help="with --randomize: plants per row")
  w.add_argument("--objective", choices=["mean", "p5"], default="mean",
                 help="with --plant-samples > 1: a row's score, the mean or the 5th percentile (a sweep "
                      "reports every row; a tuner's constrained objective is `pidtune train --objective constrained`)")
  F.perturb_flags(w)
  r = sub.add_parser("robustness", help="gain sets over N perturbed plants: percentiles, crashes, torque")
  r.add_argument("--gains", action="append", default=[], metavar="JOINT=KP,KI,KD",
                 help="one gain set, a joint per flag (others at the baseline)")
  r.add_argument("--label", help="name of the --gains set in the report (default: given)")
  r.add_argument("--run", action="append", metavar="DIR", help="a finished run's gains (repeat for several)")
  r.add_argument("--which", default="policy", choices=["policy", "best_sample"],
                 help="which gains of a --run: the policy's (default) or the best sample")
  r.add_argument("--baseline", action="store_true", help="add the baseline (the default when no gains are given)")
  r.add_argument("--joints", nargs="+", default=None, metavar="JOINT",
                 help="tuned joints (default: a --run's; else J1 J2 on the thesis arm, every tunable joint "
                      "of a --robot)")
  F.problem_flags(r, apples="many")
  r.add_argument("--plants", type=int, default=256, help="perturbed plants (default 256)")
  r.add_argument("--seed", type=int, default=0, help="seed of the plants and their noise")
  r.add_argument("--out", default="robustness.json", help="report (JSON; the figure beside it, .png)")
  r.add_argument("--overwrite", action="store_true", help="replace an existing report")
  F.plant_flags(r)
  F.perturb_flags(r)
  args = p.parse_args(argv)
  try:
    if args.command in ("export", "render"):
      return getattr(commands, args.command)(args)
    if args.command in ("excite", "calibrate"):
      return getattr(identify, args.command)(args)
    if args.command == "tune":
      return api.command(args)
    if args.command == "import":
      return _import(args)
    if args.command == "robustness":
      return _robustness(args)
    if args.command == "margins":
      return _margins(args)
    return _evaluate(args) if args.command == "evaluate" else _sweep(args)
  except (ValueError, FileExistsError, FileNotFoundError) as err:  # InputError is a ValueError
    cliargs.error(err)
    return 2


if __name__ == "__main__":
  sys.exit(main())
