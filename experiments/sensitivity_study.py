"""Which assumptions of the realistic plant decide the tuning (README, "Sensitivity"): the thesis
arm's drives file with one assumed number changed at a time, and at the corners: J1's and J2's
sensor delay 0 to 3 periods (the actuator's stays 1), the HEBI module's effort-loop kp 0.03 to 1
PWM/Nm (HEBI's X8 default 0.1; its kits use 0.05-0.3), spring stiffness at rest 30 to 1000 Nm/rad
(the stiffness at full load scaled with it, the file's ratio), and the motor side's inertia x 0.5
to 4 of the MJCF armature (HEBI publishes no rotor inertia; corners over the first three). Per variant
the optimum of one Sobol design over J1 and J2 at the thesis apple (each gain set's mean over 4
noise keys, the same keys for every variant) with its reward over 16 fresh keys, and the gate's
verdict (`pidtune.export.gate`, 64 perturbed plants) on the main job's gains and on that optimum.

    python experiments/sensitivity_study.py                     # 18 variants x 256 gain sets
    python experiments/sensitivity_study.py --samples 32 --only delay=0   # a quick look

Each variant is a drives file and a robot file written under --out-dir (a user can train on any
of them: `--robot DIR/variant/robot.toml`); one row per variant streams to `sensitivity.jsonl`
(a killed study resumes), the summary is `sensitivity.json` / `.md` and `sensitivity.png`.
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
import sys
from pathlib import Path

import numpy as np

#: The main job's gains on the realistic plant (`python experiments/single_apple.py` on its defaults,
#: HEBI's cascade on J1/J2, 2026-12-23: the policy's gains of its result.json, module units): J1, J2.
MAIN_JOB = np.array([[96.80, 0.9736, 5.517], [258.65, 0.8666, 5.620]])
JOINTS = ("J1", "J2")
NOMINAL = {"delay": 1, "effort_kp": 0.1, "stiffness": 50.0, "inertia": 1.0}
ONE_AT_A_TIME = {"delay": (0, 2, 3), "effort_kp": (0.03, 0.3, 1.0), "stiffness": (30.0, 150.0, 1000.0),
                 "inertia": (0.5, 2.0, 4.0)}
CORNERS = {"delay": (0, 3), "effort_kp": (0.03, 1.0), "stiffness": (30.0, 1000.0)}


def variants() -> dict[str, dict]:
  out = {"nominal": dict(NOMINAL)}
  for k, vals in ONE_AT_A_TIME.items():
    for v in vals:
      out[f"{k}={v:g}"] = NOMINAL | {k: v}
  for combo in itertools.product(*CORNERS.values()):
    v = dict(zip(CORNERS, combo))
    out["corner " + ", ".join(f"{k}={x:g}" for k, x in v.items())] = NOMINAL | v
  return out


def write_variant(root: Path, name: str, v: dict) -> Path:
  """The thesis arm's robot + drives files with the variant's numbers (J1 and J2's drives)."""
  from pidtune.robots import apple_arm

  src = Path(apple_arm.__file__).parent
  arm = apple_arm.load_arm()
  text = (src / "drives.toml").read_text()
  text = re.sub(r"(?m)^sensor_delay = .*$", f"sensor_delay = {int(v['delay'])}", text, count=1)
  blocks = text.split("[[drive]]")
  for i, b in enumerate(blocks):
    if re.search(r'(?m)^name = "J[12]"$', b):
      full = float(re.search(r"(?m)^spring_stiffness_full = (.*)$", b).group(1))
      k0 = float(re.search(r"(?m)^spring_stiffness = (.*)$", b).group(1))
      name = re.search(r'(?m)^name = "(J[12])"$', b).group(1)
      b = re.sub(r"(?m)^(effort = \{ kp = )[0-9.e-]+", lambda m: f"{m.group(1)}{v['effort_kp']!r}", b)
      arm_j = float(arm.model.dof_armature[arm.dof_adr[arm.index(name)]])  # apple_arm.xml's armature
      b = re.sub(r'(?m)^(name = "J[12]")$', lambda m: f"{m.group(1)}\narmature = {arm_j * v['inertia']!r}", b)
      b = re.sub(r"(?m)^spring_stiffness = .*$", f"spring_stiffness = {v['stiffness']!r}", b)
      b = re.sub(r"(?m)^spring_stiffness_full = .*$", f"spring_stiffness_full = {full / k0 * v['stiffness']!r}", b)
      blocks[i] = b
  d = root / re.sub(r"[^A-Za-z0-9=.]+", "_", name)
  d.mkdir(parents=True, exist_ok=True)
  (d / "drives.toml").write_text(f"# sensitivity_study.py variant {name}: {v}\n" + "[[drive]]".join(blocks))
  robot = (src / "robot.toml").read_text()
  robot = re.sub(r'(?m)^mjcf\s*=.*$', f"mjcf = {json.dumps(str((src / 'apple_arm.xml').resolve()))}", robot, count=1)
  (d / "robot.toml").write_text(robot)
  return d / "robot.toml"


def one_variant(robot_path: Path, samples: int, gate_plants: int) -> dict:
  from pidtune import gains as G, settings as S
  from pidtune.export import gate
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.robots.arm import build_arm
  from pidtune.robots.robot import load_robot
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan
  from pidtune.studies.robustness import over_keys
  from pidtune.studies.sweep import sobol_design

  sim_s = S.SimSettings(plant="realistic")
  robot = load_robot(robot_path)
  arm = build_arm(robot, sim_s.sim_dt)
  sim = Simulator(sim_s, arm)
  traj = plan(arm, AA.THESIS_APPLE)

  rewards = lambda g, n_keys, seed: over_keys(sim, g, traj, JOINTS, n_keys, seed)
  # the gate's motion holds at home after the return, as `pidtune export`'s (--gate-settle 0.5 s):
  # its settle window is where the controller's goal tolerance is read
  gate_traj = plan(arm, AA.THESIS_APPLE, S.TrajectorySettings(settle_time=0.5))

  design = sobol_design(samples, JOINTS, seed=0, robot=robot)
  best = design[int(np.argmax(rewards(design, 4, 100).mean(1)))]
  scored = rewards(np.stack([best, MAIN_JOB, G.baseline(JOINTS, robot=robot)]), 16, 200)
  base = G.baseline(JOINTS, robot=robot)
  verdicts = {}
  for name, g in (("main_job", MAIN_JOB), ("optimum", best)):
    rep = gate.run(sim, g, base, JOINTS, gate_traj, S.GateSettings(plants=gate_plants, seeds=1))
    verdicts[name] = {"passed": rep["passed"], "failed": rep["failed"]}
  return {"optimum_gains": best.tolist(), "optimum_reward": float(scored[0].mean()),
          "optimum_reward_ci95": float(1.96 * scored[0].std(ddof=1) / 4.0),
          "main_job_reward": float(scored[1].mean()), "baseline_reward": float(scored[2].mean()), "gate": verdicts}


def markdown(rows: dict, cmd: str) -> str:
  lines = [f"`{cmd}`", "", "| variant | optimum J1 (Kp, Ki, Kd) | optimum J2 | optimum reward (16 keys) | "
           "main job's reward | gate: main job | gate: optimum |", "|---|---|---|---|---|---|---|"]
  g = lambda x: "(" + ", ".join(f"{v:.3g}" for v in x) + ")"
  for name, r in rows.items():
    v = lambda k: "passes" if r["gate"][k]["passed"] else f"refused ({len(r['gate'][k]['failed'])} figures)"
    lines.append(f"| {name} | {g(r['optimum_gains'][0])} | {g(r['optimum_gains'][1])} | {r['optimum_reward']:.4g} "
                 f"± {r['optimum_reward_ci95']:.1g} | {r['main_job_reward']:.4g} | {v('main_job')} | {v('optimum')} |")
  return "\n".join(lines) + "\n"


def figure(rows: dict, path: Path) -> None:
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  fig, ax = plt.subplots(1, 4, figsize=(17, 3.8))
  for a, (k, vals) in zip(ax, ONE_AT_A_TIME.items()):
    xs = sorted(set(vals) | {NOMINAL[k]})
    names = ["nominal" if x == NOMINAL[k] else f"{k}={x:g}" for x in xs]
    have = [(x, rows[n]) for x, n in zip(xs, names) if n in rows]
    if not have:
      continue
    x = [h[0] for h in have]
    a.plot(x, [-h[1]["optimum_reward"] for h in have], "o-", label="optimum of the design")
    a.plot(x, [-h[1]["main_job_reward"] for h in have], "s--", label="main job's gains")
    for xi, h in have:
      a.annotate("gate ok" if h["gate"]["optimum"]["passed"] else "refused", (xi, -h["optimum_reward"]), fontsize=7)
    a.set_xlabel({"delay": "sensor delay (periods)", "effort_kp": "module effort kp (PWM/Nm)",
                  "stiffness": "spring stiffness at rest (Nm/rad)", "inertia": "motor-side inertia / MJCF's"}[k])
    if k != "delay":
      a.set_xscale("log")
    a.set_yscale("log")
    a.set_ylabel("tracking error (-reward)")
  ax[0].legend(fontsize=8)
  fig.tight_layout()
  fig.savefig(path, dpi=100)
  plt.close(fig)


def main(argv=None) -> int:
  from pidtune import cliargs, xla

  p = cliargs.Parser(prog="sensitivity_study.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--samples", type=int, default=256, help="Sobol gain sets per variant")
  p.add_argument("--gate-plants", type=int, default=64)
  p.add_argument("--only", action="append", default=[], help="run only these variants (by name; repeatable)")
  p.add_argument("--out-dir", type=Path, default=Path("studies/sensitivity"))
  args = p.parse_args(argv)
  if args.samples < 1 or args.gate_plants < 0:
    cliargs.fail("--samples must be >= 1 and --gate-plants >= 0")
  all_v = variants()
  bad = [n for n in args.only if n not in all_v]
  if bad:
    cliargs.fail(f"--only {bad[0]!r} is not a variant; the variants: {', '.join(all_v)}")
  chosen = {n: v for n, v in all_v.items() if not args.only or n in args.only}
  args.out_dir.mkdir(parents=True, exist_ok=True)
  xla.configure()
  from pidtune.cache import enable_compilation_cache
  from pidtune.files import append_jsonl, resume_jsonl, write_atomic

  enable_compilation_cache()
  stream = args.out_dir / "sensitivity.jsonl"
  done = resume_jsonl(stream, {"samples": args.samples, "gate_plants": args.gate_plants}, "variant")
  for name, v in chosen.items():
    if name in done:
      continue
    r = one_variant(write_variant(args.out_dir / "variants", name, v), args.samples, args.gate_plants)
    r |= {"variant": name, "values": v, "samples": args.samples, "gate_plants": args.gate_plants}
    append_jsonl(stream, r)
    done[name] = r
    print(f"{name}: optimum {r['optimum_reward']:.4g}, main job {r['main_job_reward']:.4g}, gate main job "
          f"{'passes' if r['gate']['main_job']['passed'] else 'refused'}, optimum "
          f"{'passes' if r['gate']['optimum']['passed'] else 'refused'}", flush=True)
  rows = {n: done[n] for n in chosen}
  cmd = "python experiments/sensitivity_study.py" + "".join(f" {a}" for a in (argv if argv is not None else sys.argv[1:]))
  write_atomic(args.out_dir / "sensitivity.json", json.dumps({"command": cmd, "variants": rows}, indent=2))
  md = markdown(rows, cmd)
  write_atomic(args.out_dir / "sensitivity.md", md)
  figure(rows, args.out_dir / "sensitivity.png")
  print(md)
  return 0


if __name__ == "__main__":
  sys.exit(main())
