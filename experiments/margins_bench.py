"""The margins' cost beside a batch of rollouts (issue 38): B gain sets drawn in the thesis box on
the realistic thesis arm, their margins (`Problem.margins`, 5 poses) and their rollouts
(`Problem.rollout`, the thesis motion, the nominal plant), each timed after one warm-up call of
the same shapes (the compiles apart), the median of `--repeats` calls.

    python experiments/margins_bench.py --batch 1024 --repeats 3
"""

import argparse
import json
import time

import numpy as np


def main():
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--batch", type=int, default=1024)
  ap.add_argument("--repeats", type=int, default=3)
  a = ap.parse_args()
  from pidtune import settings as S
  from pidtune.cache import enable_compilation_cache
  from pidtune.problem import load_problem

  enable_compilation_cache()
  p = load_problem(sim=S.SimSettings(plant="realistic"))
  low, high = p.bounds()
  g = np.random.default_rng(0).uniform(low, high * 0.1, (a.batch,) + low.shape)
  out = {"batch": a.batch, "robot": "thesis arm", "plant": "realistic", "poses": len(p.poses())}
  for name, fn in (("margins", lambda: p.margins(g)), ("rollouts", lambda: p.rollout(g))):
    t = time.perf_counter()
    fn()
    first = time.perf_counter() - t
    runs = []
    for _ in range(a.repeats):
      t = time.perf_counter()
      fn()
      runs.append(time.perf_counter() - t)
    out[name] = {"first_s": round(first, 2), "median_s": round(float(np.median(runs)), 2),
                 "runs_s": [round(x, 2) for x in runs]}
  out["ratio_rollouts_over_margins"] = round(out["rollouts"]["median_s"] / out["margins"]["median_s"], 2)
  print(json.dumps(out))


if __name__ == "__main__":
  main()
