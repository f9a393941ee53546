"""Tuners side by side at equal budgets, seeds and plant (README, "Leaderboard").

    python experiments/leaderboard.py                   # the leaderboard (about 2 h on 2 cores)
    python experiments/leaderboard.py --quick --out-dir /tmp/lb     # a minute-scale check (CI)
    python experiments/leaderboard.py --plants realistic --seeds 3 --max-budget 4096
    python experiments/leaderboard.py --tuners cmaes --controllers pid ff bc ci df all   # which terms pay
    python experiments/leaderboard.py --ray auto        # its cells as tasks on a running Ray cluster

Runs a2c, random, sobol, cmaes and grad for several seeds (realistic plant: budgets 256, 1024,
4096, 16384 rollouts; ideal plant: up to 4096; 3 seeds each -- to fit 2 hours the ideal plant was
cut first, then the seeds: `--seeds 5` for the issue's five), relay once per rule, on the thesis apple and the multi-apple task (100 training apples,
scored on 100 held-out ones), and a per-apple CMA-ES oracle on 20 held-out apples. Everything
streams into --out-dir and a re-run resumes where it stopped (`pidtune.studies.leaderboard`);
a re-run with other settings into the same folder is refused. The tables: `leaderboard.md`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
  from pidtune import cliargs, xla
  from pidtune.studies.leaderboard import CONTROLLERS, ITERATIVE, Plan

  p = cliargs.Parser(prog="leaderboard.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--quick", action="store_true", help="a tiny plan (ideal plant, 2 seeds, budgets 16 and 32)")
  p.add_argument("--out-dir", type=Path, default=Path("studies/leaderboard"))
  p.add_argument("--plants", nargs="+", choices=["realistic", "ideal"], default=None)
  p.add_argument("--tasks", nargs="+", choices=["thesis", "multi"], default=None)
  p.add_argument("--tuners", nargs="+", choices=list(ITERATIVE), default=None)
  p.add_argument("--seeds", type=int, default=None, help="seeds on every plant (default: 3)")
  p.add_argument("--max-budget", type=int, default=None, help="leave out the budgets above this")
  p.add_argument("--no-relay", action="store_true")
  p.add_argument("--constrained", nargs="*", choices=list(ITERATIVE), default=None,
                 help="tuners also run with the constrained objective (default: cmaes random a2c; none: no such rows)")
  p.add_argument("--score-keys", type=int, default=None, help="thesis task: noise keys per score (default 16)")
  p.add_argument("--gate-targets", type=int, default=None, help="the gate's held-out motions (default 100; 0: no gate)")
  p.add_argument("--gate-plants", type=int, default=None, help="the gate's perturbed plants (default 64)")
  p.add_argument("--gate-seeds", type=int, default=None, help="the gate's seeds (default 2)")
  p.add_argument("--heldout-keys", type=int, default=None,
                 help="multi task: noise keys per held-out apple, the same for every tuner (default 1)")
  p.add_argument("--oracle-apples", type=int, default=None,
                 help="multi task: held-out apples the per-apple CMA-ES oracle tunes (default 20; 0: no oracle)")
  p.add_argument("--oracle-budget", type=int, default=None, help="the oracle's rollouts per apple (default 1024)")
  p.add_argument("--controllers", nargs="+", choices=list(CONTROLLERS), default=None,
                 help="every tuner once per controller (default pid: the legacy PID): ff velocity feed-forward, "
                      "bc back-calculation, ci conditional integration, none, df derivative filter, grav gravity "
                      "feed-forward, all (bc + ff + df + grav); labels TUNER@NAME")
  cliargs.add_ray(p)
  args = p.parse_args(argv)
  cliargs.check_ray(args)
  plan = Plan.quick() if args.quick else Plan()
  if args.plants:
    plan = dataclasses.replace(plan, plants=tuple(args.plants))
  if args.tasks:
    plan = dataclasses.replace(plan, tasks=tuple(args.tasks))
  if args.tuners:
    plan = dataclasses.replace(plan, tuners=tuple(args.tuners))
  if args.controllers:
    plan = dataclasses.replace(plan, controllers=tuple(dict.fromkeys(args.controllers)))
  if args.no_relay:
    plan = dataclasses.replace(plan, relay_rules=())
  if args.constrained is not None:
    plan = dataclasses.replace(plan, constrained=tuple(args.constrained))
  for name, least in (("score_keys", 2), ("gate_targets", 0), ("gate_plants", 0), ("gate_seeds", 1),
                      ("heldout_keys", 1), ("oracle_apples", 0), ("oracle_budget", 1)):
    v = getattr(args, name)
    if v is not None:
      if v < least:
        cliargs.fail(f"--{name.replace('_', '-')} must be >= {least}, got {v}")
      plan = dataclasses.replace(plan, **{name: v})
  if args.seeds is not None:
    if args.seeds < 1:
      cliargs.fail("--seeds must be >= 1")
    plan = dataclasses.replace(plan, seeds={k: args.seeds for k in plan.seeds})
  if plan.oracle_apples > plan.n_test:
    cliargs.fail(f"--oracle-apples {plan.oracle_apples} is more than the {plan.n_test} held-out apples")
  budgets = {k: tuple(b for b in v if args.max_budget is None or b <= args.max_budget) for k, v in plan.budgets.items()}
  if any(not budgets.get(k) for k in plan.plants):
    cliargs.fail(f"--max-budget {args.max_budget} leaves no budget (smallest: {min(min(v) for v in plan.budgets.values())})")
  plan = dataclasses.replace(plan, budgets=budgets)
  missing = [k for k in plan.plants if k not in plan.seeds or k not in plan.budgets]
  if missing:
    cliargs.fail(f"--plants {' '.join(missing)}: not in this plan (--quick runs the ideal plant)")
  # the folder's plan is checked before anything runs: a resume must be the same leaderboard
  out = args.out_dir
  if out.exists() and not out.is_dir():
    cliargs.fail(f"--out-dir {str(out)!r} is a file")
  plan_file = out / "plan.json"
  want = json.loads(json.dumps(dataclasses.asdict(plan)))
  if plan_file.is_file():
    try:
      have = json.loads(plan_file.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
      cliargs.fail(f"{str(plan_file)!r} is not JSON: move the folder aside or give another --out-dir")
    have.setdefault("controllers", ["pid"])  # a plan from before the controllers axis
    if have != want:
      cliargs.fail(f"{str(out)!r} holds a leaderboard of other settings ({str(plan_file)!r}); give another --out-dir")
  elif out.is_dir() and any(out.iterdir()):
    cliargs.fail(f"--out-dir {str(out)!r} is not empty and holds no leaderboard plan.json")

  xla.configure()
  from pidtune.cache import enable_compilation_cache
  from pidtune.files import write_json
  from pidtune.studies.cells import Pool
  from pidtune.studies.leaderboard import Leaderboard, summarize

  enable_compilation_cache()
  out.mkdir(parents=True, exist_ok=True)
  if not plan_file.is_file():
    write_json(plan_file, want)
  command = "python experiments/leaderboard.py " + " ".join(argv if argv is not None else sys.argv[1:])
  say = lambda s: print(s, flush=True)
  t0 = time.perf_counter()
  from pidtune.files import InputError

  try:
    with Pool(args.ray, args.workers, say=say) as pool:
      Leaderboard(plan, out, progress=say).run_all(pool)
  except InputError as err:  # a cell's (a run directory that cannot resume): one line, the folder kept
    cliargs.fail(err)
  say(f"cells done in {time.perf_counter() - t0:.0f} s ({'in this process' if args.ray == 'off' else 'ray ' + args.ray})")
  summary = summarize(out, plan, command.strip())
  print((out / "leaderboard.md").read_text())
  print(f"wrote {out / 'leaderboard.md'}, {out / 'leaderboard.json'}, {out / 'leaderboard.png'}")
  return 0 if summary["table"] else 1


if __name__ == "__main__":
  sys.exit(main())
