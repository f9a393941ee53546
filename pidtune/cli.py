"""The `pidtune` command line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from pidtune import cliargs, settings as S
from pidtune.robots.apple_arm import constants as AA


def _apple(text: str):
  parts = text.split(",")
  try:
    xyz = [float(p) for p in parts]
  except ValueError:
    xyz = []
  if len(xyz) != 3:
    raise argparse.ArgumentTypeError(f"apple {text!r} must read X,Y,Z in metres, e.g. 0,0.625,0.5 "
                                     f"or -0.3,0.6,0.5")
  return xyz


def _gains_by_joint(specs) -> dict:
  from pidtune import gains as G

  given = {}
  for spec in specs:
    j, g = G.parse_gain_spec(spec)
    if j in given:
      raise ValueError(f"--gains names {j} twice ({j}={','.join(map(repr, given[j]))} and {spec!r}); "
                       f"give each joint once")
    given[j] = g
  return given


def _gains_from_file(gf, path) -> dict:
  """The tuned joints' gains of an exported file for the thesis arm, checked against the arm's
  description: the joints it holds at their defaults, the clamps and torque limits must be the
  arm's, as `pidtune evaluate` simulates those."""
  from pidtune.robots import apple_arm

  arm = apple_arm.robot()
  if gf.robot not in (arm.name, "?") or gf.meta.get("robot_file"):
    raise ValueError(f"gain file {str(path)!r} is for robot {gf.robot!r}; pidtune evaluate runs the thesis arm")
  specs = {j.name: j for j in arm.joints}
  limits = dict(zip(arm.names, arm.load().torque_limit))  # MuJoCo only (no JAX): the model's limits
  for j in gf.joints:
    spec = specs.get(j.name)
    if spec is None:
      raise ValueError(f"gain file {str(path)!r}: joint {j.name!r} is not a joint of {arm.name}")
    if j.i_clamp != spec.i_clamp:
      raise ValueError(f"gain file {str(path)!r}: {j.name} i_clamp {j.i_clamp:g} differs from the arm's {spec.i_clamp:g}")
    if np.isfinite(j.torque_limit) and j.torque_limit != limits[j.name]:  # Humble's files state none
      raise ValueError(f"gain file {str(path)!r}: {j.name} torque limit {j.torque_limit:g} differs from the "
                       f"arm's {limits[j.name]:g}")
    if not j.tuned and (j.kp, j.ki, j.kd) != tuple(spec.gains):
      raise ValueError(f"gain file {str(path)!r}: {j.name} is not marked tuned but its gains "
                       f"{j.kp:g}/{j.ki:g}/{j.kd:g} differ from the arm's defaults {'/'.join(f'{x:g}' for x in spec.gains)}")
  return {j.name: (j.kp, j.ki, j.kd) for j in gf.joints if j.tuned}


def _baseline_with(joints, given: dict):
  """`[J, 3]`: the baseline gains of `joints` with the `given` joints' replaced, checked."""
  from pidtune import gains as G

  gains = G.baseline(joints)
  for k, j in enumerate(joints):
    if j in given:
      gains[k] = given[j]
  return G.check_gains(gains[None], joints)[0]


def _evaluate(args) -> int:
  from pidtune import gains as G
  from pidtune.files import check_new_file
  from pidtune.robots.apple_arm import kinematics

  # Everything is validated before JAX is imported and the simulator built.
  kinematics.inverse_kinematics(args.apple)
  given = _gains_by_joint(args.gains)
  if args.gains_file:
    from pidtune.export import read

    for j, g in _gains_from_file(read(args.gains_file), args.gains_file).items():
      if j in given:
        raise ValueError(f"--gains names {j}, which --gains-file {args.gains_file!r} sets too; give it once")
      given[j] = g
  joints = G.check_joints(tuple(dict.fromkeys(tuple(args.joints) + tuple(given))))
  gains = _baseline_with(joints, given)
  if args.trace:
    check_new_file(args.trace, args.overwrite)
  sim_settings = S.SimSettings(sim_dt=args.sim_dt, ctrl_dt=args.ctrl_dt, plant=args.plant, payload=args.payload_kg)
  sim_settings.validate()
  traj_settings = S.TrajectorySettings(motion=args.motion)
  _check_drives(args)

  _start_jax()
  from pidtune.sim.evaluate import evaluate, save_trace
  from pidtune.sim.rollout import Simulator

  sim = Simulator(sim_settings)
  ev = evaluate(args.apple, gains, joints, sim, traj_settings, traces=bool(args.trace))
  out = ev.summary()
  if args.trace:
    save_trace(args.trace, sim, ev)
  if args.json:
    print(json.dumps(out))
  else:
    print(f"apple    {out['apple']}   ({args.plant} plant, {args.motion} motion)")
    print(f"reward   {out['reward']:.6f}   (minus the sum of the integrals below; crash -> "
          f"{sim_settings.crash_reward})")
    print(f"crashed  {out['crashed']}")
    for j in joints:
      kp, ki, kd = out["gains"][j]
      print(f"{j:<4} Kp={kp:<8g} Ki={ki:<6g} Kd={kd:<6g} integral |e| dt = {out['joint_error'][j]:.6f} rad s")
    if args.trace:
      print(f"trace    {args.trace}")
  return 0


def _check_drives(args) -> None:
  """The realistic plant and the fast motion need the thesis arm's drives file: read it now."""
  if args.plant == "realistic" or args.motion == "fast":
    from pidtune.robots import apple_arm

    apple_arm.robot().load_drives()


def _perturb(args) -> S.Perturbations:
  p = S.Perturbations(mass=args.mass, friction=tuple(args.friction),
                      payload=None if args.payload is None else tuple(args.payload), latency=args.latency)
  p.validate()
  return p


def _sweep(args) -> int:
  from pidtune import gains as G
  from pidtune.studies import sweep as SW

  joints = G.check_joints(args.joints)
  modes = [m for m in ("grid", "samples", "gains_csv") if getattr(args, m) is not None]
  if len(modes) != 1:
    given = ", ".join("--" + m.replace("_", "-") for m in modes) or "none"
    raise ValueError(f"give exactly one of --grid, --samples, --gains-csv (given: {given})")
  if args.chunk < 1:
    raise ValueError(f"--chunk must be an integer >= 1 (rollouts per call), got {args.chunk}")
  if args.num_processes < 1:
    raise ValueError(f"--num-processes must be >= 1, got {args.num_processes}")
  if args.grid is not None:
    gains = SW.grid_design(args.grid, joints)
  elif args.samples is not None:
    gains = SW.sobol_design(args.samples, joints, args.seed)
  else:
    gains = SW.read_gains_csv(args.gains_csv, joints)
  if args.heatmap:
    names = SW.gain_columns(joints)
    pair = args.heatmap.split(",")
    if len(pair) != 2 or not all(n in names for n in pair) or pair[0] == pair[1]:
      raise ValueError(f"--heatmap {args.heatmap!r} must name two different gains of {', '.join(names)}")
  apples = args.apple or [list(AA.THESIS_APPLE)]
  total = len(apples) * len(gains)
  block = None
  if args.num_processes > 1:  # one process of a multi-host sweep: its block of rows, its own CSV
    block = SW.process_block(total, args.process_id, args.num_processes)
    args.out = f"{args.out}.part{args.process_id}of{args.num_processes}.csv"
  _, done = SW.check_sweep(apples, gains, joints, args.out, block)  # before the simulator is built
  _check_drives(args)
  S.check_scoring(args.randomize, args.plant_samples, args.objective)
  perturb = _perturb(args) if args.randomize else None
  record = {"plant": args.plant, "motion": args.motion, "randomize": args.randomize}
  if args.randomize:
    record.update(perturbations=dataclasses.asdict(perturb), plant_samples=args.plant_samples,
                  objective=args.objective)
  if args.randomize or args.plant == "realistic":
    record["seed"] = args.seed
  record_path = SW.plant_record(args.out, record, done)
  print(f"sweep: {len(apples)} apple(s) x {len(gains)} gain sets = {total} rows"
        + (f", rows {block[0]}..{block[1] - 1} here" if block else "")
        + f", {done} already in {args.out}", file=sys.stderr)

  _start_jax()
  if args.num_processes > 1:
    import jax

    # JAX's multi-controller runtime: every process joins the coordinator; each then works on
    # its own block with its local devices (jax.process_index() / process_count() agree with it).
    jax.distributed.initialize(coordinator_address=args.coordinator, num_processes=args.num_processes,
                               process_id=args.process_id)
    if (jax.process_index(), jax.process_count()) != (args.process_id, args.num_processes):
      raise ValueError(f"jax.distributed reports process {jax.process_index()} of {jax.process_count()}")

  from pidtune.sim.rollout import Simulator

  sim = Simulator(S.SimSettings(chunk_size=args.chunk, plant=args.plant))
  SW.write_plant_record(record_path, record)
  stats = SW.run_sweep(sim, apples, gains, joints, args.out, S.TrajectorySettings(motion=args.motion),
                       progress=not args.no_progress, block=block, perturb=perturb, samples=args.plant_samples,
                       objective=args.objective, seed=args.seed)
  data = SW.load(args.out, joints)  # read once for the best gains and the plots
  best = SW.write_best(args.out, data, joints)
  if not args.no_plots:
    _sweep_plots(args, joints, data)
  print(json.dumps({**stats, "best": str(best), "devices": len(sim.devices), "plant": args.plant}))
  return 0


def _robustness(args) -> int:
  from pathlib import Path

  from pidtune import gains as G
  from pidtune.files import check_new_file, write_json
  from pidtune.robots.apple_arm import kinematics
  from pidtune.studies import robustness as R

  kinematics.inverse_kinematics(args.apple or [list(AA.THESIS_APPLE)])
  joints = G.check_joints(tuple(args.joints))
  sets = {}
  if args.baseline or not (args.gains or args.run):
    sets["baseline"] = G.baseline(joints)
  if args.gains:
    given = _gains_by_joint(args.gains)
    extra = [j for j in given if j not in joints]
    if extra:
      raise ValueError(f"--gains names {extra[0]}, not among --joints {' '.join(joints)}")
    sets[args.label or "given"] = _baseline_with(joints, given)
  for run in args.run or []:
    label, gd = R.gains_from_run(run, args.which)
    missing = [j for j in joints if j not in gd]
    if missing:
      raise ValueError(f"run {run!r} did not tune {', '.join(missing)}; pass --joints {' '.join(gd)}")
    sets[label] = G.check_gains(np.array([[gd[j] for j in joints]]), joints)[0]
  if args.plants < 1:
    raise ValueError(f"--plants must be >= 1, got {args.plants}")
  out = check_new_file(args.out, args.overwrite)
  fig = check_new_file(Path(args.out).with_suffix(".png"), args.overwrite)
  _check_drives(args)
  perturb = _perturb(args)
  _start_jax()
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan

  sim = Simulator(S.SimSettings(plant=args.plant))
  traj = plan(sim.arm, np.array(args.apple or [list(AA.THESIS_APPLE)]), S.TrajectorySettings(motion=args.motion),
              sim.sim.ctrl_dt)
  rep = R.report(sim, sets, traj, joints, args.plants, perturb, args.seed)
  rep["motion"] = args.motion
  write_json(out, rep)
  R.figure(fig, rep)
  print(f"{'gain set':<28} {'nominal':>10} {'p5':>10} {'p50':>10} {'p95':>10} {'crash':>6}  saturation (median)")
  for k, s in rep["gain_sets"].items():
    sat = " ".join(f"{j} {100 * s['time_at_saturation'][j]['median']:.1f}%" for j in joints)
    print(f"{k:<28} {s['nominal_reward']:>10.5f} {s['reward_p5']:>10.5f} {s['reward_p50']:>10.5f} "
          f"{s['reward_p95']:>10.5f} {s['crash_rate']:>6.1%}  {sat}")
  print(f"report   {out}\nfigure   {fig}")
  return 0


def _sweep_plots(args, joints, data) -> None:
  """The sweep's figures; one that this design cannot give (no gain varies, too few rows) is
  skipped with a note: a finished sweep never fails on its figures."""
  from pathlib import Path

  import numpy as np

  from pidtune.studies import plots, sweep as SW

  names = SW.gain_columns(joints)
  X = data["gains"].reshape(len(data["gains"]), -1)
  swept = [i for i in range(X.shape[1]) if np.ptp(X[:, i]) > 0]
  stem = Path(args.out).with_suffix("")
  if not swept:
    cliargs.note("no gain varies in this design: the reward-vs-gain and heat-map figures are skipped")
    return
  apples = args.apple or [list(AA.THESIS_APPLE)]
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


def _plant_flags(p) -> None:
  p.add_argument("--plant", choices=list(S.PLANTS), default="realistic",
                 help="realistic (default): the drives' encoder, latency, torque lag, speed-torque "
                      "line and payload; ideal: the thesis' perfect sensor and torque source")
  p.add_argument("--motion", choices=list(S.MOTIONS), default="slow",
                 help="slow (default): the robot file's limits; fast: near the datasheet speeds")


def _perturb_flags(p) -> None:
  d = S.Perturbations()
  p.add_argument("--mass", type=float, default=d.mass, help=f"link masses x U[1-m, 1+m] (default {d.mass})")
  p.add_argument("--friction", type=float, nargs=2, default=list(d.friction), metavar=("LO", "HI"),
                 help=f"friction x log-uniform [LO, HI] (default {d.friction[0]} {d.friction[1]})")
  p.add_argument("--payload", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                 help="payload kg, uniform (default: the drives file's range, 0.1 0.3)")
  p.add_argument("--latency", type=int, default=d.latency,
                 help=f"sensor delay +- this many control periods (default {d.latency})")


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


def _start_jax() -> None:
  """After validation: JAX's persistent compilation cache (this imports JAX)."""
  from pidtune.cache import enable_compilation_cache

  enable_compilation_cache()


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
  from pidtune.export import commands

  commands.add_parsers(sub)
  e = sub.add_parser("evaluate", help="reward of given PID gains for the motion to one apple")
  e.add_argument("--apple", type=_apple, default=list(AA.THESIS_APPLE),
                 help="X,Y,Z of the apple in metres (default: the thesis apple 0,0.625,0.5)")
  e.add_argument("--gains", action="append", default=[], metavar="JOINT=KP,KI,KD",
                 help="gains of one joint (repeat per joint); J1 and J2 default to the thesis "
                      "baseline 15,0,1 and 30,0,1, other joints to their fixed defaults.")
  e.add_argument("--gains-file", metavar="FILE",
                 help="the tuned gains of a file pidtune export wrote (ros2 / hebi / json / yaml)")
  e.add_argument("--joints", nargs="+", default=["J1", "J2"], metavar="JOINT",
                 help="joints whose tracking error the reward sums (default: J1 J2); any joint "
                      "named in --gains is added")
  e.add_argument("--json", action="store_true", help="print one JSON object")
  e.add_argument("--trace", metavar="FILE.npz", help="save a trace replayable in C MuJoCo")
  e.add_argument("--overwrite", action="store_true", help="allow --trace to replace a file")
  e.add_argument("--sim-dt", type=float, default=S.SimSettings.sim_dt, help="physics step, s")
  e.add_argument("--ctrl-dt", type=float, default=S.SimSettings.ctrl_dt, help="PID period, s")
  e.add_argument("--payload-kg", type=float, default=None,
                 help="the apple's mass, kg, from the grasp on (default: the drives file's 0.2 on the "
                      "realistic plant, none on the ideal one)")
  _plant_flags(e)
  w = sub.add_parser("sweep", help="evaluate a grid / Sobol design / CSV of gains; stream to CSV")
  w.add_argument("--apple", type=_apple, action="append", default=None,
                 help="X,Y,Z of an apple (repeat for several; default the thesis apple)")
  w.add_argument("--joints", nargs="+", default=["J1", "J2"], help="swept joints (default J1 J2)")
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
  w.add_argument("--coordinator", default="127.0.0.1:12355",
                 help="multi-host: HOST:PORT of process 0 (jax.distributed.initialize)")
  w.add_argument("--num-processes", type=int, default=1, help="multi-host: number of processes")
  w.add_argument("--process-id", type=int, default=0, help="multi-host: this process's index")
  _plant_flags(w)
  w.add_argument("--randomize", action="store_true",
                 help="score each row on perturbed plants (domain randomisation; the ranges below)")
  w.add_argument("--plant-samples", type=int, default=1, help="with --randomize: plants per row")
  w.add_argument("--objective", choices=list(S.OBJECTIVES), default="mean",
                 help="with --plant-samples > 1: a row's score, the mean or the 5th percentile")
  _perturb_flags(w)
  r = sub.add_parser("robustness", help="gain sets over N perturbed plants: percentiles, crashes, torque")
  r.add_argument("--gains", action="append", default=[], metavar="JOINT=KP,KI,KD",
                 help="one gain set, a joint per flag (others at the baseline)")
  r.add_argument("--label", help="name of the --gains set in the report (default: given)")
  r.add_argument("--run", action="append", metavar="DIR", help="a finished run's gains (repeat for several)")
  r.add_argument("--which", default="policy", choices=["policy", "best_sample"],
                 help="which gains of a --run: the policy's (default) or the best sample")
  r.add_argument("--baseline", action="store_true", help="add the baseline (the default when no gains are given)")
  r.add_argument("--joints", nargs="+", default=["J1", "J2"], metavar="JOINT", help="tuned joints (default J1 J2)")
  r.add_argument("--apple", type=_apple, action="append", default=None,
                 help="X,Y,Z of an apple (repeat; plant i runs on apple i mod A; default the thesis apple)")
  r.add_argument("--plants", type=int, default=256, help="perturbed plants (default 256)")
  r.add_argument("--seed", type=int, default=0, help="seed of the plants and their noise")
  r.add_argument("--out", default="robustness.json", help="report (JSON; the figure beside it, .png)")
  r.add_argument("--overwrite", action="store_true", help="replace an existing report")
  _plant_flags(r)
  _perturb_flags(r)
  args = p.parse_args(argv)
  try:
    if args.command in ("export", "render"):
      return getattr(commands, args.command)(args)
    if args.command == "robustness":
      return _robustness(args)
    return _evaluate(args) if args.command == "evaluate" else _sweep(args)
  except (ValueError, FileExistsError, FileNotFoundError) as err:
    cliargs.error(err)
    return 2


if __name__ == "__main__":
  sys.exit(main())
