"""Is a bad calibration the log's fault or the optimiser's? (README, "Calibrate"): each hidden
plant of the recovery study, its true parameters and the fit's (from `recovery.jsonl`) replayed at
every round-trip delay 0-4 in one batch, printed beside the fit's recorded cost.

    python experiments/calibration_truth_costs.py 0 1 2 ... 19   # about 20 s per plant on 2 cores
"""

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from calibration_study import JOINTS, case  # noqa: E402

from pidtune.identify.fit import Replay, parameters  # noqa: E402

rows = {json.loads(line)["seed"]: json.loads(line)
        for line in open(Path(__file__).parents[1] / "studies/calibration/recovery.jsonl")}
for seed in map(int, sys.argv[1:]):
  arm, sim, log, gains, plant, truth, delay = case(seed, 30.0)
  rep = Replay(arm, sim, log, gains, parameters(arm, arm.robot.load_drives(), JOINTS))
  r = rows[seed]
  tv = np.log([truth[p.name] for p in rep.pars])
  fv = np.log([q["fit"] for q in r["parameters"]])
  X, D = np.stack([tv] * 5 + [fv] * 5), np.array(list(range(5)) * 2)
  t0 = time.time()
  R, _ = rep.residuals(X, D)
  c = (R**2).sum(1)
  print(seed, "true delay", delay, "fit delay", r["delay_fit"], "N", R.shape[1], "truth@d", np.round(c[:5]),
        "fit@d", np.round(c[5:]), "recorded fit", round(r["cost"]), f"{time.time() - t0:.1f}s", flush=True)
