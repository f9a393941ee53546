"""Welds on the realistic plant, judged by distributions (issue 23; README "No welds on the
realistic plant"): the C probe's candidate welds of the thesis apple's motion (and the multi-apple
task's), each gain set on the same 64 perturbed plants and noise keys on the full and the welded
model, the mean shift with its 95 % interval. Writes studies/welds/welds.{json,md}.

    python experiments/weld_study.py [--samples 64] [--out-dir studies/welds]
"""

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--samples", type=int, default=64)
  p.add_argument("--out-dir", type=Path, default=Path("studies/welds"))
  args = p.parse_args(argv)
  if args.samples < 2:
    p.error("--samples must be >= 2")
  from pidtune import xla

  xla.configure()
  from pidtune.cache import enable_compilation_cache

  enable_compilation_cache()
  import numpy as np

  from pidtune import gains as G, settings as S
  from pidtune.files import write_atomic, write_json
  from pidtune.problem import load_problem
  from pidtune.sim import freeze

  problem = load_problem(sim=S.SimSettings(plant="realistic"))
  weld, probe = problem.welds()
  if not weld:
    print("no candidate welds")
    return 1
  low, high = G.bounds(problem.joints)
  at = lambda kp, ki, kd: low + (high - low) * np.array([kp, ki, kd])
  gains = np.concatenate([freeze.probe_gains(problem.arm, problem.joints),
                          [at(1.0, 1.0, 0.9), np.array([[300.0, 1.0, 40.0], [175.0, 1.0, 4.5]])]])
  labels = ["baseline", "box middle", "Kp, Ki top, Kd 25 %", "Kp, Ki top, Kd 45 %",
            "Kp, Ki top, Kd 90 % (J2 chatters)", "J1 (300, 1, 40), J2 (175, 1, 4.5) (chatters on the spring)"]
  rep = freeze.judge_by_distribution(problem.simulator, problem.welded_simulator(weld), problem.traj, problem.joints,
                                     gains, labels, n=args.samples)
  rep["probe"] = probe
  args.out_dir.mkdir(parents=True, exist_ok=True)
  write_json(args.out_dir / "welds.json", rep)
  lines = [f"# Welds on the realistic plant, judged by distributions", "",
           f"`python experiments/weld_study.py --samples {args.samples}`: weld {rep['weld']} (the C probe's, ideal "
           f"plant), thesis apple, each gain set on the same {args.samples} perturbed plants and noise keys on both "
           f"models. Accepted where |shift| <= its 95 % interval and <= {freeze.DIST_MAX_RELATIVE:g} relative.", "",
           "| gain set | full model mean | shift | 95 % +- | relative | spread between plants | accepted |",
           "|---|---|---|---|---|---|---|"]
  for r in rep["rows"]:
    lines.append(f"| {r['gains']} | {r['full_mean']:.6f} | {r['shift']:+.2e} | {r['ci95']:.2e} | {r['relative']:.2e} | "
                 f"{r['spread_between_plants']:.2e} | {'yes' if r['accepted'] else 'no'} |")
  lines += ["", f"**{'Accepted' if rep['accepted'] else 'Refused'}** for training on the realistic plant."]
  write_atomic(args.out_dir / "welds.md", "\n".join(lines) + "\n")
  print("\n".join(lines))
  return 0


if __name__ == "__main__":
  sys.exit(main())
