"""The "which terms pay" table of studies/terms (README, "Which terms pay"): python studies/terms/table.py"""
import csv, json, math
from pathlib import Path

import numpy as np

here = Path(__file__).parent
rows = list(csv.DictReader(open(here / "leaderboard.csv")))
gates = {(g["tuner"], g["budget"]): g for g in map(json.loads, open(here / "gate.jsonl"))}
held = {h["tuner"]: h for h in map(json.loads, open(here / "heldout.jsonl"))} if (here / "heldout.jsonl").exists() else {}
NAMES = {"cmaes": "PID alone", "cmaes@ff": "+ ff_velocity_scale", "cmaes@bc": "+ back_calculation",
         "cmaes@ci": "+ conditional_integration", "cmaes@df": "+ derivative filter", "cmaes@all": "all (bc + ff + df + gravity)"}
out = ["| controller | thesis apple, 256 | 1,024 | 4,096 rollouts (16-key mean, 95 % CI) | gate at 4,096 (worst J1 saturation, overshoot) | held-out apples, 4,096 (100 x 4 keys) | paired vs PID alone (95 % CI) | apples better |",
       "|---|---|---|---|---|---|---|---|"]
base = np.asarray(held["cmaes"]["reward_keys"]).mean(1) if "cmaes" in held else None
for t, name in NAMES.items():
  th = {r["budget"]: r for r in rows if r["task"] == "thesis" and r["tuner"] == t}
  if not th:
    continue
  g = gates.get((t, 4096))
  sat = [float(f.split("bound ")[1].split(" %")[0]) for f in g["failed"] if "J1 time at the torque bound" in f]
  ov = [float(f.split("overshoot ")[1].split(" rad")[0]) for f in g["failed"] if "J1 overshoot" in f]
  gate = ("passed" if g["passed"] else f"refused ({sat[0]:.0f} %, {ov[0]:.3f} rad)" if sat and ov else "refused")
  cell = lambda b: f"{float(th[b]['reward']):.4f}" if b in th else ""
  r4 = th.get("4096")
  c4 = f"**{float(r4['reward']):.5f}** [{float(r4['reward_lo']):.5f}, {float(r4['reward_hi']):.5f}]" if r4 else ""
  h = held.get(t)
  hc = pc = wins = ""
  if h is not None:
    per = np.asarray(h["reward_keys"]).mean(1)
    hc = f"{per.mean():.5f}"
    if base is not None and t != "cmaes":
      d = per - base
      se = d.std(ddof=1) / math.sqrt(len(d))
      pc = f"{d.mean():+.5f} [{d.mean() - 1.984 * se:+.5f}, {d.mean() + 1.984 * se:+.5f}]"
      wins = f"{int((d > 0).sum())}/{len(d)}"
  out.append(f"| {name} | {cell('256')} | {cell('1024')} | {c4} | {gate} | {hc} | {pc} | {wins} |")
print("\n".join(out))

# ---- the thesis apple over three tuner seeds (studies/terms-seeds) ------------------------------
seeds_dir = here.parent / "terms-seeds"
if (seeds_dir / "leaderboard.csv").exists():
  srows = [r for r in csv.DictReader(open(seeds_dir / "leaderboard.csv")) if r["budget"] == "4096"]
  sg = {(g["tuner"], g["seed"]): g["passed"] for g in map(json.loads, open(seeds_dir / "gate.jsonl")) if g["budget"] == 4096}
  by = {}
  for r in srows:
    by.setdefault(r["tuner"], {})[int(r["seed"])] = float(r["reward"])
  print("\n| controller | seed 0 | seed 1 | seed 2 | mean | seeds above PID alone's best seed | gate passed |")
  print("|---|---|---|---|---|---|---|")
  pid = by.get("cmaes", {})
  for t, name in NAMES.items():
    if t not in by:
      continue
    v = by[t]
    better = "" if t == "cmaes" or not pid else f"{sum(x > max(pid.values()) for x in v.values())}/{len(v)}"
    passed = sum(bool(sg.get((t, s))) for s in v)
    print(f"| {name} | " + " | ".join(f"{v[s]:.5f}" if s in v else "" for s in range(3))
          + f" | {np.mean(list(v.values())):.5f} | {better} | {passed}/{len(v)} |")

# ---- the held-out apples at 16,384 rollouts (studies/terms-16k; PID alone: studies/verdict-realistic) -----
k16 = here.parent / "terms-16k" / "heldout.jsonl"
v16 = here.parent / "verdict-realistic" / "heldout.jsonl"
if k16.exists() and v16.exists():
  pid16 = next(h for h in map(json.loads, open(v16)) if h["tuner"] == "cmaes")
  b16 = np.asarray(pid16["reward_keys"]).mean(1)
  print("\n| controller, 16,384 rollouts | held-out apples (100 x 4 keys) | paired vs PID alone (95 % CI) | apples better |")
  print("|---|---|---|---|")
  print(f"| PID alone (studies/verdict-realistic) | {b16.mean():.5f} |  |  |")
  for h in map(json.loads, open(k16)):
    per = np.asarray(h["reward_keys"]).mean(1)
    d = per - b16
    se = d.std(ddof=1) / math.sqrt(len(d))
    print(f"| {NAMES[h['tuner']]} | {per.mean():.5f} | {d.mean():+.5f} [{d.mean() - 1.984 * se:+.5f}, "
          f"{d.mean() + 1.984 * se:+.5f}] | {int((d > 0).sum())}/{len(d)} |")
