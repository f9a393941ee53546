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
from pathlib import Path

from pidtune import cliargs
from pidtune.robots.apple_arm import constants as AA


def table(rows, cols) -> str:
  head = "| " + " | ".join(c for c, _ in cols) + " |\n|" + "---|" * len(cols) + "\n"
  return head + "".join("| " + " | ".join(f(r) for _, f in cols) + " |\n" for r in rows)


def main(argv=None, prog: str | None = None) -> int:
  p = cliargs.Parser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--quick", action="store_true", help="short horizon, small batches")
  p.add_argument("--out", type=Path, default=Path("bench_out"), help="directory for bench.json/md")
  p.add_argument("--steps", type=int, default=None, help="control steps per rollout (horizon)")
  args = p.parse_args(argv)
  if args.steps is not None and args.steps < 1:
    cliargs.fail(f"--steps must be an integer >= 1 (control steps), got {args.steps}")
  if args.out.exists() and not args.out.is_dir():
    cliargs.fail(f"--out {str(args.out)!r} is a file; give a directory for bench.json and bench.md")
  if not args.out.parent.is_dir():
    cliargs.fail(f"--out {str(args.out)!r}: directory {str(args.out.parent)!r} does not exist")

  from pidtune.cache import enable_compilation_cache
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan
  from pidtune.studies import bench  # JAX from here on

  enable_compilation_cache()
  steps = args.steps or (100 if args.quick else 1000)
  batches = [1, 16, 64] if args.quick else [1, 16, 64, 256, 1024, 4096]
  big = batches[-1]
  n_cpu = os.cpu_count() or 1
  train_batch, train_updates = (8, 2) if args.quick else (64, 10)
  args.out.mkdir(parents=True, exist_ok=True)

  sim = Simulator()
  traj = plan(sim.arm, AA.THESIS_APPLE).head(steps)
  print(f"horizon: {steps} control steps x {sim.substeps} physics steps of {sim.sim.sim_dt} s, "
        f"thesis apple {AA.THESIS_APPLE}, baseline gains; {n_cpu} cores", flush=True)

  mjx_rows = bench.mjx_closed_loop(sim, traj, batches)
  plant = bench.mjx_plant_params(sim, traj, batches[-2], repeats=2 if args.quick else 3)
  sharded = (bench.in_subprocess(n_cpu, "sharded", steps, ",".join(map(str, batches)))
             if n_cpu > 1 and len(sim.devices) == 1 else [])
  controls, state = bench.open_loop_controls(sim, traj)
  roll = [bench.mujoco_rollout(sim, controls, state, big, t) for t in sorted({1, n_cpu})]
  mjb = [bench.mujoco_batch(sim, traj, big, n_cpu)]
  py = bench.python_loop(sim, traj)
  train = bench.in_subprocess(n_cpu, "train", train_batch, train_updates)
  comp = bench.compile_times(steps, 64 if not args.quick else 16, train_batch)

  best = lambda rows: max(rows, key=lambda r: r["env_steps_per_s"])
  mjx_best = best(mjx_rows + sharded)
  single_big = [r for r in mjx_rows if r["B"] == big][0]["env_steps_per_s"]
  ratios = {
      "mjx_vs_mujoco_rollout": mjx_best["env_steps_per_s"] / roll[-1]["env_steps_per_s"],
      "mjx_vs_mujoco_batch": mjx_best["env_steps_per_s"] / mjb[0]["env_steps_per_s"],
      "mjx_vs_python_loop": mjx_best["env_steps_per_s"] / py["env_steps_per_s"],
  }
  for k in ("params", "payload", "noise"):
    name = "plant_params" if k == "params" else f"plant_{k}"
    ratios[f"{name}_vs_constant_model"] = plant[k]["env_steps_per_s"] / plant["constant"]["env_steps_per_s"]
  if sharded:
    ratios["sharded_vs_single_device"] = [r for r in sharded if r["B"] == big][0]["env_steps_per_s"] / single_big
  report = {"environment": bench.environment(), "horizon_steps": steps, "mjx": mjx_rows,
            "mjx_sharded": sharded, "mjx_plant_params": plant, "mujoco_rollout": roll, "mujoco_batch": mjb, "python_loop": py,
            "training": train, "compile": comp, "ratios": ratios,
            "best_mjx": {"B": mjx_best["B"], "devices": mjx_best["devices"]}}

  fmt = lambda x: f"{x:,.0f}"
  rows = ([{"what": f"MJX closed loop, B={r['B']}, {r['devices']} device(s)", **r} for r in mjx_rows + sharded]
          + [{"what": f"MJX closed loop, B={plant[k]['B']}, {what}", **plant[k]}
             for k, what in (("constant", "model as a constant (today), alternating"),
                             ("params", "PlantParams as arguments (nominal), alternating"),
                             ("payload", "PlantParams with a 0.2 kg payload, alternating"),
                             ("noise", "PlantParams with 1e-4 encoder noise, alternating"))]
          + [{"what": f"mujoco.rollout open loop, B={r['B']}, {r['threads']} thread(s)", **r} for r in roll]
          + [{"what": f"mujoco.batch closed loop + numpy PID, B={r['B']}, {r['threads']} thread(s)", **r} for r in mjb]
          + [{"what": "Python loop over mj_step + numpy PID, B=1", **py}])
  md = table(rows, [("stage", lambda r: r["what"]), ("env-steps/s", lambda r: fmt(r["env_steps_per_s"])),
                    ("rollouts/s", lambda r: f"{r['env_steps_per_s'] / (steps * sim.substeps):,.1f}"),
                    ("wall s", lambda r: f"{r['wall_s']:.3f}"), ("peak RSS MB", lambda r: fmt(r["peak_rss_mb"]))])
  md += "\n" + table([{"k": k, "v": v} for k, v in ratios.items()],
                     [("ratio", lambda r: r["k"]), ("value", lambda r: f"{r['v']:.2f}x")])
  md += "\n" + table([{"k": k, **v} for k, v in comp.items()],
                     [("first call", lambda r: f"{r['k']} (B={r['B']})"),
                      ("s", lambda r: f"{r['first_call_s']:.1f}"),
                      ("whole process s", lambda r: f"{r['process_s']:.1f}"),
                      ("peak RSS MB", lambda r: fmt(r["peak_rss_mb"]))])
  md += (f"\nactor-critic training at the thesis apple (whole {plan(sim.arm, AA.THESIS_APPLE).q_cmd.shape[1]}-step "
         f"motion), B={train['B']} on {train['devices']} device(s): {train['updates_per_s']:.2f} updates/s "
         f"({train['rollouts_per_s']:.0f} rollouts/s), peak RSS {train['peak_rss_mb']:.0f} MB\n")
  env = report["environment"]
  md += f"\n{env['device']} ({env['cpu_count']} cores, {env['machine']}), jax {env['jax']}, mujoco {env['mujoco']}, flax {env['flax']}\n"
  print(md)
  (args.out / "bench.json").write_text(json.dumps(report, indent=2))
  (args.out / "bench.md").write_text(md)
  print(f"wrote {args.out / 'bench.json'} and {args.out / 'bench.md'}")
  return 0
