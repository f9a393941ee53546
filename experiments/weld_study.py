"""Model changes on the realistic plant, judged by distributions (issue 23; README "No welds on
the realistic plant", "pidtune's chain step"): each gain set on the same 64 perturbed plants and
noise keys on the model as it was and as changed, the mean shift with its 95 % interval.

  --change weld    (default) the C probe's candidate welds of the thesis apple's motion, against
                   the full model; writes studies/welds/welds.{json,md}
  --change engine  pidtune's chain step (`pidtune.sim.chain`) against `mjx.step`, the full
                   model; writes studies/engine/engine.{json,md}

    python experiments/weld_study.py [--change weld|engine] [--samples 64] [--out-dir DIR]
"""

import argparse
import sys
from pathlib import Path

#: per --change: the engine the model as it was steps, the files' folder and name, the report's title
#: and what an acceptance is for
CHANGES = {"weld": {"engine": "auto", "out_dir": "studies/welds", "name": "welds", "title": "Welds",
                    "use": "for training on the realistic plant"},
           "engine": {"engine": "mjx", "out_dir": "studies/engine", "name": "engine", "title": "pidtune's chain step",
                      "use": "as the rollout's engine"}}


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--change", choices=("weld", "engine"), default="weld")
  p.add_argument("--samples", type=int, default=64)
  p.add_argument("--out-dir", type=Path, default=None, help="default: studies/welds or studies/engine")
  args = p.parse_args(argv)
  if args.samples < 2:
    p.error("--samples must be >= 2")
  change = CHANGES[args.change]
  out_dir = args.out_dir or Path(change["out_dir"])
  from pidtune import xla

  xla.configure()
  from pidtune.cache import enable_compilation_cache

  enable_compilation_cache()
  import numpy as np

  from pidtune import gains as G, settings as S
  from pidtune.files import write_atomic, write_json
  from pidtune.problem import load_problem
  from pidtune.sim import freeze

  problem = load_problem(sim=S.SimSettings(plant="realistic", engine=change["engine"]))
  low, high = G.bounds(problem.joints)
  at = lambda kp, ki, kd: low + (high - low) * np.array([kp, ki, kd])
  gains = np.concatenate([freeze.probe_gains(problem.arm, problem.joints),
                          [at(1.0, 1.0, 0.9), np.array([[300.0, 1.0, 40.0], [175.0, 1.0, 4.5]])]])
  labels = ["baseline", "box middle", "Kp, Ki top, Kd 25 %", "Kp, Ki top, Kd 45 %",
            "Kp, Ki top, Kd 90 % (J2 chatters)", "J1 (300, 1, 40), J2 (175, 1, 4.5) (chatters on the spring)"]
  if args.change == "weld":
    weld, probe = problem.welds()
    if not weld:
      print("no candidate welds")
      return 1
    base, changed = problem.simulator, problem.welded_simulator(weld)
    what, models = f"weld {[list(w) for w in weld]} (the C probe's, ideal plant)", "the full and the welded model"
  else:
    from pidtune.sim.rollout import Simulator

    base = problem.simulator
    changed = Simulator(S.SimSettings(plant="realistic"), arm=base.full_arm)
    if changed.physics.chain is None:
      print(f"pidtune's chain step cannot step this model: {changed.why_not_chain}")
      return 1
    what, models = "pidtune's chain step against mjx.step", "both engines"
  rep = freeze.judge_by_distribution(base, changed, problem.traj, problem.joints, gains, labels, freeze.Draw(n=args.samples),
                                     control=True)
  if args.change == "weld":
    rep["probe"] = probe
  else:
    rep["engines"] = ["mjx", "chain"]
  out_dir.mkdir(parents=True, exist_ok=True)
  name = change["name"]
  write_json(out_dir / f"{name}.json", rep)
  lines = [f"# {change['title']} on the realistic plant, judged by distributions", "",
           f"`python experiments/weld_study.py --change {args.change} --samples {args.samples}`: {what}, thesis "
           f"apple, each gain set on the same {args.samples} perturbed plants and noise keys on {models}. Accepted "
           f"where |shift| <= its 95 % interval and <= {freeze.DIST_MAX_RELATIVE:g} relative.", "",
           "| gain set | before mean | shift | 95 % +- | relative | spread between plants | accepted |",
           "|---|---|---|---|---|---|---|"]
  row = lambda r: (f"| {r['gains']} | {r['full_mean']:.6f} | {r['shift']:+.2e} | {r['ci95']:.2e} | {r['relative']:.2e} | "
                   f"{r['spread_between_plants']:.2e} | {'yes' if r['accepted'] else 'no'} |")
  lines += [row(r) for r in rep["rows"]]
  lines += ["", f"**{'Accepted' if rep['accepted'] else 'Refused'}** {change['use']} by the relative bound."]
  lines += ["", "By equivalence to the rounding control (issue 41; `pidtune.sim.freeze.equivalent`): each gain set's "
            "shift against the model as it was with one float32 ulp (1e-7 rad) on the tuned joints' readings, the "
            "same plants and keys; accepted where the shift's 90 % interval lies inside the control's 2.5-97.5 % "
            "range of per-plant shifts.", "",
            "| gain set | shift | 90 % interval | the control's 95 % range | equivalent |", "|---|---|---|---|---|"]
  for r in rep["rows"]:
    e = r["equivalence"]
    lines.append(f"| {r['gains']} | {e['shift']:+.2e} | {e['ci90'][0]:+.2e} .. {e['ci90'][1]:+.2e} | "
                 f"{e['margin'][0]:+.2e} .. {e['margin'][1]:+.2e} | {'yes' if e['accepted'] else 'no'} |")
  lines += ["", f"**{'Equivalent' if rep['equivalent'] else 'Not equivalent'}** to rounding {change['use']}."]
  ok = [r["control"]["accepted"] for r in rep["rows"]]
  lines += ["", f"The relative bound on rounding alone (the control): accepts {sum(ok)} of {len(ok)} gain sets."]
  write_atomic(out_dir / f"{name}.md", "\n".join(lines) + "\n")
  print("\n".join(lines))
  return 0


if __name__ == "__main__":
  sys.exit(main())
