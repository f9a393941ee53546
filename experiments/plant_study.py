"""What a plant makes of the tuning question (README, "The realistic plant"): at the thesis apple,
a Sobol sweep over both joints' gains (best reward and gains, the all-max corner, the baseline,
the fraction of the box that crashes, whether the optimum lies inside the box); over random
workspace apples, the best fixed gain set against each apple's own optimum of the same design
(the regret a per-apple policy could remove).

    python experiments/plant_study.py                       # realistic plant: 4096 + 20 x 1024 rollouts
    python experiments/plant_study.py --plant ideal --out-dir studies/ideal
    python experiments/plant_study.py --samples 64 --apples 3 --regret-samples 32   # a quick look

Both sweeps stream to CSV in --out-dir and resume when re-run; the summary is `plant_study.json`
and `plant_study.md` there.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: A gain within this fraction of its range from a bound counts as "at the bound".
AT_BOUND = 0.02


def _summary_at_apple(data, joints, low, high, baseline, corner, crash_reward) -> dict:
  ok = ~data["crashed"]
  i = int(np.flatnonzero(ok)[np.argmax(data["reward"][ok])]) if ok.any() else None
  out = {"rows": int(len(data["reward"])), "crash_fraction": float(data["crashed"].mean()),
         "baseline_reward": baseline, "all_max_corner_reward": corner}
  if i is not None:
    g = data["gains"][i]
    frac = (g - low) / (high - low)
    at = [f"{j}.{k}" for a, j in enumerate(joints) for b, k in enumerate(("Kp", "Ki", "Kd"))
          if frac[a, b] < AT_BOUND or frac[a, b] > 1 - AT_BOUND]
    out.update(best_reward=float(data["reward"][i]), best_gains={j: g[a].tolist() for a, j in enumerate(joints)},
               gains_at_a_bound=at, optimum_inside_box=not at)
  return out


def main(argv=None) -> int:
  from pidtune import cliargs, xla

  p = cliargs.Parser(prog="plant_study.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--plant", choices=["ideal", "realistic"], default="realistic")
  p.add_argument("--motion", choices=["slow", "fast"], default="slow")
  p.add_argument("--samples", type=int, default=4096, help="Sobol points at the thesis apple")
  p.add_argument("--apples", type=int, default=20, help="random workspace apples of the regret study")
  p.add_argument("--regret-samples", type=int, default=1024, help="Sobol points per apple (one design for all)")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--out-dir", type=Path, default=Path("studies/realistic"))
  p.add_argument("--no-progress", action="store_true")
  args = p.parse_args(argv)
  if min(args.samples, args.apples, args.regret_samples) < 1:
    cliargs.fail("--samples, --apples and --regret-samples must be >= 1")
  args.out_dir.mkdir(parents=True, exist_ok=True)
  xla.configure()
  from pidtune.cache import enable_compilation_cache

  enable_compilation_cache()
  from pidtune import gains as G, settings as S
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.problem import on_simulator
  from pidtune.run.presets import sample_apples
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan
  from pidtune.studies import sweep as SW

  joints = ("J1", "J2")
  sim = Simulator(S.SimSettings(plant=args.plant))
  traj_s = S.TrajectorySettings(motion=args.motion)
  low, high = G.bounds(joints)
  record = {"plant": args.plant, "motion": args.motion, "randomize": False, "seed": args.seed}
  summary = {"plant": args.plant, "motion": args.motion, "command": "python experiments/plant_study.py " + " ".join(
      argv if argv is not None else sys.argv[1:])}

  def sweep(apples, gains, name):
    out = args.out_dir / f"{name}.csv"
    problem = on_simulator(sim, apples, joints=joints, traj=traj_s)
    done = SW.check_sweep(problem, gains, out)
    SW.write_plant_record(SW.plant_record(out, record, done), record)
    stats = SW.run_sweep(problem, gains, out, progress=not args.no_progress, scoring=SW.Scoring(seed=args.seed))
    print(f"{name}: {stats['rows']} rows, {stats['new_rows']} new in {stats['wall_s']:.1f} s", file=sys.stderr)
    return SW.load(out, joints), stats

  # 1. the thesis apple
  apple = np.array([AA.THESIS_APPLE])
  traj = plan(sim.arm, apple, traj_s, sim.sim.ctrl_dt)
  fixed = np.stack([G.baseline(joints), high])
  r = sim.rollout(fixed, traj, joints).reward
  data, stats = sweep(apple, SW.sobol_design(args.samples, joints, args.seed), "thesis_apple")
  summary["thesis_apple"] = {**_summary_at_apple(data, joints, low, high, float(r[0]), float(r[1]),
                                                 sim.sim.crash_reward),
                             "cycle_time_s": float(traj.duration[0]), "rows_per_s": stats["rows_per_s"]}

  # 2. the regret of one fixed gain set over random workspace apples
  apples = sample_apples(args.apples, args.seed + 2000)
  gains = SW.sobol_design(args.regret_samples, joints, args.seed + 1)
  data, _ = sweep(apples, gains, "regret")
  R = data["reward"].reshape(len(apples), len(gains))  # crashes are at the crash reward
  best_fixed = int(np.argmax(R.mean(0)))
  own = R.max(1)
  regret = own - R[:, best_fixed]
  cycle = plan(sim.arm, apples, traj_s, sim.sim.ctrl_dt).duration
  summary["regret"] = {
      "apples": apples.tolist(), "design": len(gains),
      "best_fixed_gains": G.as_dict(gains[best_fixed], joints),
      "best_fixed_reward": R[:, best_fixed].tolist(), "own_optimum_reward": own.tolist(),
      "own_optimum_gains": [G.as_dict(gains[int(np.argmax(R[a]))], joints) for a in range(len(apples))],
      "regret_median": float(np.median(regret)), "regret_max": float(regret.max()),
      "relative_regret_median": float(np.median(regret / np.abs(own))),
      "relative_regret_max": float((regret / np.abs(own)).max()),
      "baseline_reward": sim.rollout(np.repeat(G.baseline(joints)[None], len(apples), 0),
                                     plan(sim.arm, apples, traj_s, sim.sim.ctrl_dt), joints).reward.tolist(),
      "cycle_time_s": {"median": float(np.median(cycle)), "min": float(cycle.min()), "max": float(cycle.max())},
  }
  from pidtune.files import write_atomic, write_json

  write_json(args.out_dir / "plant_study.json", summary)
  t, g = summary["thesis_apple"], summary["regret"]
  fmt = lambda gd: "; ".join(f"{j} " + "/".join(f"{v:.3g}" for v in vals) for j, vals in (gd or {}).items())
  md = [f"# Plant study: {args.plant} plant, {args.motion} motion", "", f"`{summary['command']}`", "",
        "| thesis apple | |", "|---|---|",
        f"| rows | {t['rows']} |", f"| best reward | {t.get('best_reward', float('nan')):.6f} |",
        f"| best gains (Kp/Ki/Kd) | {fmt(t.get('best_gains'))} |", f"| all-max corner | {t['all_max_corner_reward']:.6f} |",
        f"| baseline | {t['baseline_reward']:.6f} |", f"| crash fraction of the box | {t['crash_fraction']:.3f} |",
        f"| gains at a bound (within {AT_BOUND:.0%}) | {', '.join(t.get('gains_at_a_bound', [])) or 'none'} |",
        f"| cycle time | {t['cycle_time_s']:.2f} s |", "",
        f"| {args.apples} workspace apples, {args.regret_samples} gain sets each | |", "|---|---|",
        f"| best fixed gains (Kp/Ki/Kd) | {fmt(g['best_fixed_gains'])} |",
        f"| regret vs each apple's optimum, median / max | {g['regret_median']:.2e} / {g['regret_max']:.2e} |",
        f"| relative regret, median / max | {g['relative_regret_median']:.2%} / {g['relative_regret_max']:.2%} |",
        f"| cycle time median (min-max) | {g['cycle_time_s']['median']:.2f} s "
        f"({g['cycle_time_s']['min']:.2f}-{g['cycle_time_s']['max']:.2f}) |", ""]
  write_atomic(args.out_dir / "plant_study.md", "\n".join(md))
  print(json.dumps({k: summary[k] for k in ("plant", "motion")} | {"thesis_apple": t, "regret": {
      k: g[k] for k in ("best_fixed_gains", "regret_median", "regret_max", "relative_regret_median",
                        "relative_regret_max")}}, indent=2))
  return 0


if __name__ == "__main__":
  sys.exit(main())
