"""Is it the optimiser or the log? The replay's cost along the straight line (in log-parameters)
from a recovery-study fit to its hidden plant's truth, at the fit's delay and at the truth's
(docs/plant.md, "The structure stage's start"): a cost that falls all the way to the truth at the
true delay says the log tells the truth apart and the fit stopped short of it.

    python experiments/calibration_segment.py 0 studies/calibration/structures/recovery.jsonl

SEED: a hidden plant of `calibration_study.py --arm host`; ROWS: the study's rows (the plant's row
names its fitted values; its structure must be the truth's, so that both points share parameters).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))


def main(argv=None) -> int:
  from pidtune import cliargs, xla

  p = cliargs.Parser(prog="calibration_segment.py", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("seed", type=int)
  p.add_argument("rows", type=Path)
  p.add_argument("--points", type=int, default=None, help="points on the line (default: one replay batch)")
  args = p.parse_args(argv)
  if not args.rows.is_file():
    p.error(f"{args.rows}: no such file")
  rows = [json.loads(ln) for ln in args.rows.read_text().splitlines() if ln.strip()]
  row = next((r for r in rows if r.get("seed") == args.seed), None)
  if row is None:
    p.error(f"{args.rows} has no row for plant {args.seed}")
  if not row["structure_right"]:
    p.error(f"plant {args.seed}'s fit chose another structure than the truth's: the two points share no parameter set")
  xla.configure()
  from calibration_study import host_case
  from pidtune.identify import fit as F

  arm, t_arm, sim, log, gains, truth, stiff, delay = host_case(args.seed, row["seconds_asked"], args.rows.parent)  # the seconds the study asked for
  rep = F.Replay(t_arm, sim, log, gains, F.parameters(t_arm, t_arm.robot.load_drives(), log.joints))
  fitted = {q["name"]: q["fit"] for q in row["parameters"]}
  names = [q.name for q in rep.pars]
  x_truth, x_fit = np.log([truth[n] for n in names]), np.log([fitted[n] for n in names])
  a = np.linspace(0.0, 1.0, args.points or rep.width)
  X = x_fit[None] + a[:, None] * (x_truth - x_fit)[None]
  print(f"plant {args.seed}: the fit (delay {row['delay_fit']}, cost {row['cost']:.0f}) to the truth (delay {delay}), "
        f"{a.size} points")
  for d in sorted({row["delay_fit"], delay}):
    R, _ = rep.residuals(X, np.full(a.size, d))
    print(f"delay {d}: " + " ".join(f"{c:.0f}" for c in (R**2).sum(1)), flush=True)
  return 0


if __name__ == "__main__":
  sys.exit(main())
