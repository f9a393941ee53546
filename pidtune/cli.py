"""The `pidtune` command line."""

from __future__ import annotations

import argparse
import json
import sys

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


def _evaluate(args) -> int:
  from pidtune import gains as G
  from pidtune.files import check_new_file
  from pidtune.robots.apple_arm import kinematics

  # Everything is validated before JAX is imported and the simulator built.
  kinematics.inverse_kinematics(args.apple)
  given = _gains_by_joint(args.gains)
  joints = G.check_joints(tuple(dict.fromkeys(tuple(args.joints) + tuple(given))))
  gains = G.baseline(joints)
  for k, j in enumerate(joints):
    if j in given:
      gains[k] = given[j]
  G.check_gains(gains, joints)
  if args.trace:
    check_new_file(args.trace, args.overwrite)
  sim_settings = S.SimSettings(sim_dt=args.sim_dt, ctrl_dt=args.ctrl_dt)
  sim_settings.validate()

  _start_jax()
  from pidtune.sim.evaluate import evaluate, save_trace
  from pidtune.sim.rollout import Simulator

  sim = Simulator(sim_settings)
  ev = evaluate(args.apple, gains, joints, sim, traces=bool(args.trace))
  out = ev.summary()
  if args.trace:
    save_trace(args.trace, sim, ev)
  if args.json:
    print(json.dumps(out))
  else:
    print(f"apple    {out['apple']}")
    print(f"reward   {out['reward']:.6f}   (minus the sum of the integrals below; crash -> "
          f"{sim_settings.crash_reward})")
    print(f"crashed  {out['crashed']}")
    for j in joints:
      kp, ki, kd = out["gains"][j]
      print(f"{j:<4} Kp={kp:<8g} Ki={ki:<6g} Kd={kd:<6g} integral |e| dt = {out['joint_error'][j]:.6f} rad s")
    if args.trace:
      print(f"trace    {args.trace}")
  return 0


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

  sim = Simulator(S.SimSettings(chunk_size=args.chunk))
  stats = SW.run_sweep(sim, apples, gains, joints, args.out, progress=not args.no_progress, block=block)
  data = SW.load(args.out, joints)  # read once for the best gains and the plots
  best = SW.write_best(args.out, data, joints)
  if not args.no_plots:
    _sweep_plots(args, joints, data)
  print(json.dumps({**stats, "best": str(best), "devices": len(sim.devices)}))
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
  plots.sweep_reward_vs_gain(Path(f"{stem}.reward_vs_gain.png"), data["gains"], data["reward"],
                             data["crashed"], names,
                             f"sweep {Path(args.out).name}")
  pair = args.heatmap.split(",") if args.heatmap else [names[i] for i in swept[:2]]
  if len(pair) != 2:
    cliargs.note("only one gain varies: the heat map is skipped")
    return
  ix, iy = names.index(pair[0]), names.index(pair[1])
  if np.ptp(X[:, ix]) == 0 or np.ptp(X[:, iy]) == 0:
    cliargs.note(f"{pair[0]} or {pair[1]} does not vary in this design: the heat map is skipped")
    return
  plots.sweep_heatmap(Path(f"{stem}.heatmap_{pair[0]}_{pair[1]}.png"), data["gains"], data["reward"],
                      data["crashed"], names, ix, iy, "best reward over the other gains")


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
  e = sub.add_parser("evaluate", help="reward of given PID gains for the motion to one apple")
  e.add_argument("--apple", type=_apple, default=list(AA.THESIS_APPLE),
                 help="X,Y,Z of the apple in metres (default: the thesis apple 0,0.625,0.5)")
  e.add_argument("--gains", action="append", default=[], metavar="JOINT=KP,KI,KD",
                 help="gains of one joint (repeat per joint); J1 and J2 default to the thesis "
                      "baseline 15,0,1 and 30,0,1, other joints to their fixed defaults.")
  e.add_argument("--joints", nargs="+", default=["J1", "J2"], metavar="JOINT",
                 help="joints whose tracking error the reward sums (default: J1 J2); any joint "
                      "named in --gains is added")
  e.add_argument("--json", action="store_true", help="print one JSON object")
  e.add_argument("--trace", metavar="FILE.npz", help="save a trace replayable in C MuJoCo")
  e.add_argument("--overwrite", action="store_true", help="allow --trace to replace a file")
  e.add_argument("--sim-dt", type=float, default=S.SimSettings.sim_dt, help="physics step, s")
  e.add_argument("--ctrl-dt", type=float, default=S.SimSettings.ctrl_dt, help="PID period, s")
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
  args = p.parse_args(argv)
  try:
    return _evaluate(args) if args.command == "evaluate" else _sweep(args)
  except (ValueError, FileExistsError, FileNotFoundError) as err:
    cliargs.error(err)
    return 2


if __name__ == "__main__":
  sys.exit(main())
