"""The benchmark report: batched MJX closed loop vs C MuJoCo, side by side in one run
(`pidtune bench`, `python experiments/benchmark.py`).

    pidtune bench            # full: the README table
    pidtune bench --quick    # a few seconds of each stage (CI)

Writes bench.json and bench.md to --out. Timings are figures to read, not assertions.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from pidtune import cliargs, settings as S
from pidtune.robots.apple_arm import constants as AA


def table(rows, cols) -> str:
  head = "| " + " | ".join(c for c, _ in cols) + " |\n|" + "---|" * len(cols) + "\n"
  return head + "".join("| " + " | ".join(f(r) for _, f in cols) + " |\n" for r in rows)


def scripts_table(scripts: dict) -> str:
  if not scripts:
    return ""
  if scripts.get("note"):
    return f"\nscripts: {scripts['note']}\n"
  return "\n" + table([{"k": k, **v} for k, v in scripts.items()],
                      [("script (default settings; before = XLA defaults + --full-model)", lambda r: r["k"]),
                       ("whole process s", lambda r: f"{r['process_s']:.1f}"),
                       ("training s", lambda r: f"{r['train_s']:.1f}" if "train_s" in r else ""),
                       ("updates/s", lambda r: f"{r['updates_per_s']:.2f}" if "updates_per_s" in r else "")])


def _robot_bench(args) -> int:
  """`pidtune bench --robot R --task T`: the user's robot's MJX throughput (each stage >= 0.5 s)."""
  from pidtune import xla
  from pidtune.cache import enable_compilation_cache
  from pidtune.files import InputError, write_atomic, write_json
  from pidtune.problem import load_problem

  if args.out.exists() and not args.out.is_dir():
    cliargs.fail(f"--out {str(args.out)!r} is a file; give a directory for bench_robot.json and bench_robot.md")
  args.apple, args.motion = None, "slow"
  try:
    problem = load_problem(robot=args.robot, task=args.task, sim=S.SimSettings(plant=args.plant),
                           traj=S.TrajectorySettings(motion="slow"))
    for line in problem.notes:
      cliargs.note(line)
  except (InputError, FileNotFoundError) as err:
    cliargs.fail(err)
  import mujoco

  xla.configure()
  enable_compilation_cache()
  from pidtune.studies import bench

  batches = [16, 64] if args.quick else [64, 256, 1024]
  off = bool(problem.arm.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT)
  mjcf_contacts = problem.mjcf_contacts
  # the stages: each batch as pidtune runs the robot; then, where it matters, the other contact
  # setting at the smallest batch (bounded: a contact-rich model at the largest batch ran 195 s a
  # call), beside the same batch as pidtune runs it for the on/off ratio
  plan = [(B, None) for B in batches]
  other = True if (mjcf_contacts and off) else (False if not off else None)
  if other is not None:
    plan.append((batches[0], other))
  label = lambda c: f"as pidtune runs it (contacts {'off' if off else 'on'})" if c is None else f"contacts {'on' if c else 'off'}"
  rows, t0, per = [], time.perf_counter(), 0.0
  for i, (B, c) in enumerate(plan):
    t = time.perf_counter()
    rows += bench.robot_rollouts(problem, [B], contacts_on=c)
    took = time.perf_counter() - t
    per = took / B if c is None else per  # the last stage's seconds per rollout, compile and timing in
    rest = plan[i + 1:]
    left = sum(b for b, cc in rest if cc is None) * per
    when = (f"~{left:.0f} s left" + (" and the contact stage" if any(cc is not None for _, cc in rest) else "")
            if rest else f"{time.perf_counter() - t0:.0f} s in all")
    print(f"bench: stage {i + 1}/{len(plan)}: B={B} {label(c)}: {rows[-1]['env_steps_per_s']:,.0f} env-steps/s "
          f"in {took:.0f} s; {when}", flush=True)
  ratio = None
  if other is not None:
    base = next(r for r in rows if r["B"] == batches[0] and r["contacts"] is None)
    on, no = (rows[-1], base) if other else (base, rows[-1])
    ratio = no["env_steps_per_s"] / on["env_steps_per_s"]
    print(f"bench: contacts on cost {ratio:.2f}x contacts off (env-steps/s off / on, B={batches[0]}); pidtune runs "
          f"this robot with them {'off' if off else 'on'}")
  report = {"environment": bench.environment(), "robot": problem.robot.name, "task": problem.task_file,
            "plant": problem.sim.plant, "joints": list(problem.joints), "min_stage_s": bench.MIN_STAGE_S,
            "contacts_in_mjcf": bool(mjcf_contacts), "contacts_in_pidtune": not off, "rows": rows,
            "contacts_on_off_ratio": ratio}
  args.out.mkdir(parents=True, exist_ok=True)
  write_json(args.out / "bench_robot.json", report)
  md = [f"# {problem.robot.name}: MJX rollouts ({problem.sim.plant} plant, its first motion, default gains)", "",
        "| B | devices | contacts | env-steps/s | rollouts/s | s per call (timed calls) |", "|---|---|---|---|---|---|"]
  for r in rows:
    c = label(r["contacts"])
    md.append(f"| {r['B']} | {r['devices']} | {c} | {r['env_steps_per_s']:,.0f} | {r['rollouts_per_s']:,.1f} | "
              f"{r['wall_s']:.3f} ({r['timed_calls']}) |")
  if ratio is not None:
    md += ["", f"Contacts on cost {ratio:.2f}x contacts off (env-steps/s off / on at B={batches[0]})."]
  text = "\n".join(md) + "\n"
  write_atomic(args.out / "bench_robot.md", text.encode())
  print(text)
  return 0


def main(argv=None, prog: str | None = None) -> int:
  p = cliargs.Parser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--quick", action="store_true", help="short horizon, small batches")
  p.add_argument("--out", type=Path, default=Path("bench_out"), help="directory for bench.json/md")
  p.add_argument("--steps", type=int, default=None, help="control steps per rollout (horizon)")
  p.add_argument("--no-scripts", action="store_true",
                 help="skip timing single_apple.py / multi_apple.py before and after (~40 min here)")
  p.add_argument("--only-plant", action="store_true",
                 help="only the plant stages (nominal, params, payload as a composite and as a body, noise, realistic) "
                      "at one batch (--batch): prints their env-steps/s and ratios, writes plant.json to --out")
  p.add_argument("--batch", type=int, default=1024, help="with --only-plant: rollouts per call (default 1024)")
  p.add_argument("--only-levers", action="store_true",
                 help="only issue 23's step levers (scan unroll 2 / 4, chunks of B / 2, the realistic plant without its "
                      "springs, the ideal plant) at one batch (--batch), in alternation: writes levers.json / levers.md")
  p.add_argument("--only-scripts", action="store_true",
                 help="only time the scripts: writes scripts.json / scripts.md to --out")
  p.add_argument("--robot", default=None, metavar="ROBOT.toml",
                 help="benchmark this robot instead (needs --task): MJX throughput of its motions, and the "
                      "cost of contacts where its MJCF has them on; writes bench_robot.json/md")
  p.add_argument("--task", default=None, metavar="TASK.toml", help="with --robot: the task whose first motion runs")
  p.add_argument("--plant", choices=list(S.PLANTS), default="ideal", help="with --robot: the plant (default ideal)")
  args = p.parse_args(argv)
  if args.robot is not None or args.task is not None:
    return _robot_bench(args)
  if args.steps is not None and args.steps < 1:
    cliargs.fail(f"--steps must be an integer >= 1 (control steps), got {args.steps}")
  if args.out.exists() and not args.out.is_dir():
    cliargs.fail(f"--out {str(args.out)!r} is a file; give a directory for bench.json and bench.md")
  if not args.out.parent.is_dir():
    cliargs.fail(f"--out {str(args.out)!r}: directory {str(args.out.parent)!r} does not exist")

  from pidtune import xla

  # this process: one device with pidtune's tuned flags, as the scripts run (the plant and lever
  # stages); each per-batch and engines stage sets its own in its subprocess
  xla.configure(devices=1)
  from pidtune.cache import enable_compilation_cache
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan
  from pidtune.studies import bench  # JAX from here on

  enable_compilation_cache()
  if args.only_plant:
    args.out.mkdir(parents=True, exist_ok=True)
    sim = Simulator(S.SimSettings(plant="ideal"))
    steps = args.steps or 500
    traj = plan(sim.arm, AA.THESIS_APPLE).head(steps)
    plant = bench.mjx_plant_params(sim, traj, args.batch, repeats=3)
    rates = {k: v["env_steps_per_s"] for k, v in plant.items()}
    ratios = {"plant_payload_composite_vs_body": rates["payload"] / rates["payload_body"],
              **{f"plant_{k}_vs_constant_model": rates[k] / rates["constant"] for k in rates if k != "constant"}}
    for k, v in rates.items():
      print(f"{k:14s} {v:10.0f} env-steps/s")
    for k, v in ratios.items():
      print(f"{k:40s} {v:.2f}x")
    (args.out / "plant.json").write_text(json.dumps({"environment": bench.environment(), "steps": steps,
                                                      "stages": plant, "ratios": ratios}, indent=2))
    return 0
  if args.only_levers:
    args.out.mkdir(parents=True, exist_ok=True)
    steps = args.steps or 500
    traj = plan(Simulator(S.SimSettings(plant="ideal")).arm, AA.THESIS_APPLE).head(steps)
    lev = bench.step_levers(traj, args.batch, repeats=3)
    md = (f"Step levers (issue 23): B = {args.batch}, {steps} control steps, thesis apple, baseline gains, one device, "
          f"in alternation, best of 3 rounds >= {bench.MIN_STAGE_S} s\n\n" + table(
              [{"k": k, **v} for k, v in lev["stages"].items()],
              [("stage", lambda r: r["k"]), ("env-steps/s", lambda r: f"{r['env_steps_per_s']:,.0f}"),
               ("s per call", lambda r: f"{r['wall_s']:.3f}"),
               ("max reward change vs realistic", lambda r: "" if r["max_reward_change"] is None else f"{r['max_reward_change']:.1e}")])
          + "\n" + table([{"k": k, "v": v} for k, v in lev["ratios"].items()],
                         [("ratio", lambda r: r["k"]), ("value", lambda r: f"{r['v']:.2f}x")]))
    print(md)
    (args.out / "levers.json").write_text(json.dumps({"environment": bench.environment(), **lev}, indent=2))
    (args.out / "levers.md").write_text(md)
    return 0
  if args.only_scripts:
    args.out.mkdir(parents=True, exist_ok=True)
    scripts = bench.script_times(args.quick)
    md = scripts_table(scripts)
    print(md)
    (args.out / "scripts.json").write_text(json.dumps({"environment": bench.environment(), "scripts": scripts}, indent=2))
    (args.out / "scripts.md").write_text(md)
    return 0
  steps = args.steps or (100 if args.quick else 500)
  # quick (CI): one small batch size per stage, every stage still run and, like the full run,
  # timed over repeated calls for at least bench.MIN_STAGE_S: its ratios are measured, at small
  # sizes (the README quotes only the full run's)
  per_device = [16] if args.quick else [64, 256, 1024, 4096]
  mid = per_device[-2] if len(per_device) > 1 else per_device[0]  # the default flags' and plant stages' size
  n_cpu = os.cpu_count() or 1
  # quick: every core only (the one-device rows are the same program at another batch shape)
  devices = [n_cpu] if args.quick else sorted({1, n_cpu})
  train_batch, train_updates = (8, 2) if args.quick else (64, 10)
  args.out.mkdir(parents=True, exist_ok=True)

  sim = Simulator(S.SimSettings(plant="ideal"))
  traj = plan(sim.arm, AA.THESIS_APPLE).head(steps)
  print(f"horizon: {steps} control steps x {sim.substeps} physics steps of {sim.sim.sim_dt} s, "
        f"thesis apple {AA.THESIS_APPLE}, baseline gains; {n_cpu} cores; every MJX stage in its own "
        f"process with the XLA flags it names", flush=True)
  pd = ",".join(map(str, per_device))
  # the per-batch MJX tables, each in its own process (quick: the full model's and the default
  # flags' only; the welded and realistic models run in the engines stage below all the same)
  mjx = {"tuned": [r for n in devices for r in bench.in_subprocess(n, "mjx", steps, pd, 0)],
         "default": bench.in_subprocess(n_cpu, "mjx", steps, mid, 0, tuned=False)}
  if not args.quick:
    mjx.update(tuned_mjx=[r for n in devices for r in bench.in_subprocess(n, "mjx", steps, pd, 0, "mjx")],
               frozen=bench.in_subprocess(n_cpu, "mjx", steps, pd, 1),
               auto=bench.in_subprocess(n_cpu, "mjx", steps, pd, "auto"),
               realistic=bench.in_subprocess(n_cpu, "mjx", steps, pd, "real"))
  # MJX against C in alternation in one process, every core: the ratios between engines
  eng = bench.in_subprocess(n_cpu, "engines", steps, per_device[-2 if len(per_device) > 1 else -1] * n_cpu,
                            *((2, "quick") if args.quick else (3,)))
  print("MJX and engine stages done", flush=True)
  # quick (CI): the plant stage's constant model against PlantParams only, the welds' reward error
  # at the thesis apple only, the training rate after the levers only (each a compile in the
  # suite's cold run; the full run measures the rest)
  plant = bench.mjx_plant_params(sim, traj, mid, repeats=2 if args.quick else 3,
                                 stages=("constant", "params") if args.quick else None)
  py = bench.python_loop(sim, traj)
  freeze = bench.freeze_error(sim, 0 if args.quick else 100)
  train = {k: bench.in_subprocess(n_cpu, "train", train_batch, train_updates, int(k == "after"), tuned=k == "after")
           for k in (("after",) if args.quick else ("before", "after"))}
  # quick (CI): the rollout's cold and warm start only; the training update's is the full run's
  comp = bench.compile_times(steps, 64 if not args.quick else 16, train_batch, train=not args.quick)
  scripts = {} if args.no_scripts else bench.script_times(args.quick)

  best = lambda rows: max(rows, key=lambda r: r["env_steps_per_s"])
  full, default = best(mjx["tuned"]), best(mjx["default"])
  rate = lambda r: r["env_steps_per_s"]
  es = eng["stages"]
  ratios = {
      **eng["ratios"],  # MJX vs C, welded vs full, realistic vs ideal: in alternation, one process
      "frozen_vs_full_model": rate(es["mjx_frozen"]) / rate(es["mjx"]),
      **({"auto_welds_vs_full_model": rate(es["mjx_auto_welds"]) / rate(es["mjx"])} if "mjx_auto_welds" in es else {}),
      "tuned_vs_default_flags": rate(full) / rate(default),
      "mjx_vs_python_loop": rate(full) / rate(py),
  }
  if "before" in train:
    ratios["a2c_updates_after_vs_before"] = train["after"]["updates_per_s"] / train["before"]["updates_per_s"]
  for k in ("params", "payload", "noise", "realistic"):
    name = "plant_params" if k == "params" else f"plant_{k}"
    if k in plant:
      ratios[f"{name}_vs_constant_model"] = plant[k]["env_steps_per_s"] / plant["constant"]["env_steps_per_s"]
  if "payload_body" in plant:
    ratios["plant_payload_composite_vs_body"] = plant["payload"]["env_steps_per_s"] / plant["payload_body"]["env_steps_per_s"]

  report = {"environment": bench.environment(), "horizon_steps": steps, "xla_tuned_flags": list(xla.TUNED_CPU_FLAGS),
            "mjx": mjx, "engines": eng, "mjx_plant_params": plant, "python_loop": py, "freeze_error": freeze,
            "training": train, "compile": comp, "scripts": scripts, "ratios": ratios,
            "best_mjx": {k: {"B": best(r)["B"], "devices": best(r)["devices"]} for k, r in mjx.items()}}

  fmt = lambda x: f"{x:,.0f}"
  label = {"tuned": "tuned flags", "tuned_mjx": "tuned flags", "frozen": "tuned flags, frozen model (all constant joints welded)",
           "auto": "tuned flags, the welds a run chooses", "default": "XLA default flags",
           "realistic": "tuned flags, the realistic plant (nominal; payload from a quarter in)"}
  def mjx_what(k, r):
    calls = f" in {r['calls']} calls" if r["calls"] > 1 else ""
    welded = f" (welded: {', '.join(r['welded'])})" if r["welded"] else ""
    engine = "pidtune's chain step" if r.get("engine") == "chain" else "MJX (mjx.step)"
    return f"{engine}, {label[k]}, {r['devices']} dev x {r['per_device']} = B {r['B']}{calls}{welded}"

  engine_label = {"mjx": "MJX, full model", "mjx_frozen": "MJX, every constant joint welded",
                  "mjx_auto_welds": "MJX, the welds a run chooses", "mjx_realistic": "MJX, the realistic plant",
                  "chain": "pidtune's chain step, full model", "chain_frozen": "pidtune's chain step, every constant joint welded",
                  "chain_realistic": "pidtune's chain step, the realistic plant",
                  "mujoco_rollout": "mujoco.rollout open loop (the C ceiling)",
                  "mujoco_rollout_realistic": "mujoco.rollout open loop, the realistic plant's model",
                  "c_closed_loop": "C closed loop, Rollout per control step", "mujoco_batch": "C closed loop, mujoco.batch",
                  "c_closed_loop_realistic": "C closed loop, realistic plant (drives in numpy, no noise), Rollout per step"}

  def engine_what(k, r):
    on = f"{r['devices']} dev" if r["devices"] else f"{r['threads']} threads"
    return f"engines in alternation: {engine_label[k]}, B {r['B']}, {on}"

  rows = ([{"what": mjx_what(k, r), **r}
           for k in ("default", "tuned", "tuned_mjx", "frozen", "auto", "realistic") if k in mjx for r in mjx[k]]
          + [{"what": engine_what(k, r), "peak_rss_mb": eng["peak_rss_mb"], **r} for k, r in es.items()]
          + [{"what": f"MJX, B={plant[k]['B']}, {what}", **plant[k]}
             for k, what in (("constant", "model as a constant (today), alternating"),
                             ("params", "PlantParams as arguments (nominal), alternating"),
                             ("payload", "PlantParams with a 0.2 kg payload, alternating"),
                             ("noise", "PlantParams with 1e-4 encoder noise, alternating"),
                             ("realistic", "the realistic plant (drives, 0.2 kg payload), alternating")) if k in plant]
          + [{"what": "Python loop over mj_step + numpy PID, B=1", **py}])
  md = ("Every MJX stage runs in its own process; tuned flags = "
        f"`{' '.join(xla.TUNED_CPU_FLAGS)}`. MJX stages are the best of one warm call each.\n\n")
  md += table(rows, [("stage", lambda r: r["what"]), ("env-steps/s", lambda r: fmt(r["env_steps_per_s"])),
                     ("rollouts/s", lambda r: f"{r['env_steps_per_s'] / (steps * sim.substeps):,.1f}"),
                     ("wall s", lambda r: f"{r['wall_s']:.3f}"), ("peak RSS MB", lambda r: fmt(r["peak_rss_mb"]))])
  md += "\n" + table([{"k": k, "v": v} for k, v in ratios.items()],
                      [("ratio", lambda r: r["k"]), ("value", lambda r: f"{r['v']:.2f}x")])
  md += "\n" + table([{"k": k, **v} for k, v in freeze.items() if k != "gains"],
                      [("welded-model reward error", lambda r: f"{r['k']} (welded: {', '.join(r['welded'])})"),
                       ("median relative", lambda r: f"{r['median']:.1e}"), ("max relative", lambda r: f"{r['max']:.1e}")])
  md += "\n" + table([{"k": k, **v} for k, v in comp.items()],
                      [("first call", lambda r: f"{r['k']} (B={r['B']})"),
                       ("s", lambda r: f"{r['first_call_s']:.1f}"),
                       ("whole process s", lambda r: f"{r['process_s']:.1f}"),
                       ("peak RSS MB", lambda r: fmt(r["peak_rss_mb"]))])
  md += "\n" + table([{"k": k, **v} for k, v in train.items()],
                      [("actor-critic at the thesis apple (whole motion)", lambda r: f"{r['k']}: B={r['B']}, "
                        f"{r['devices']} devices, welded: {', '.join(r['welded']) or 'none'}"),
                       ("updates/s", lambda r: f"{r['updates_per_s']:.2f}"),
                       ("rollouts/s", lambda r: f"{r['rollouts_per_s']:.0f}")])
  md += scripts_table(scripts)
  env = report["environment"]
  md += (f"\n{env['device']} ({env['cpu_count']} cores, {env['machine']}), jax {env['jax']}, "
         f"mujoco {env['mujoco']}, flax {env['flax']}\n")
  print(md)
  (args.out / "bench.json").write_text(json.dumps(report, indent=2))
  (args.out / "bench.md").write_text(md)
  print(f"wrote {args.out / 'bench.json'} and {args.out / 'bench.md'}")
  return 0
