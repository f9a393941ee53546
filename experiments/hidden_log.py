"""The issue-39 hidden log, rerun: a log pidtune's rollout did not write (C MuJoCo's `mj_step`
closed loop, `pidtune.sim.reference.closed_loop`) of the thesis arm with J1 and J2 on **stiff**
drives (a 20 Hz torque lag, no spring) behind **3 periods** of round-trip delay, friction x 1.5,
damping x 0.7 and armature x 1.2 of the nominal (picked inside calibrate's boxes, not tuned to a
result), encoder noise of one count; calibrated on the arm whose drives file says J1 and J2 are
series-elastic on the host's PID (its drives file without the `[drive.hebi]` tables,
`pidtune.robots.drives.without_modules`: the plant of the issue, where a host loop's structure
is open). Before the structure stage calibrate fitted that log with delay 0 and a 70 Nm/rad spring.

    python experiments/hidden_log.py                 # 30 s of the excitation (a few minutes)
    python experiments/hidden_log.py --seconds 51 --out-dir studies/calibration

Writes `hidden_log.json` in --out-dir: the structures' table, the chosen one, the delay, the fit.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import numpy as np

JOINTS = ("J1", "J2")


def hidden(seconds: float):
  """`(arm, sim, log, gains, truth)`: the arm calibrate sees (its host plant), the hidden log of
  `seconds` and the gains it ran under, and the truth (`{name: value}` over the both-stiff
  candidate's parameters, "delay")."""
  from pidtune import settings as S
  from pidtune.identify import excite as X
  from pidtune.identify import structure as ST
  from pidtune.identify.logs import Log
  from pidtune.robots import apple_arm
  from pidtune.robots.arm import build_arm
  from pidtune.robots.drives import without_modules
  from pidtune.sim.reference import closed_loop
  from pidtune.sim.rollout import Simulator

  sim = S.SimSettings(plant="realistic")
  src = (Path(apple_arm.__file__).parent / "drives.toml").read_text()
  tmp = Path(tempfile.mkdtemp())
  (tmp / "drives.toml").write_text(without_modules(src))
  arm = build_arm(dataclasses.replace(apple_arm.robot(), drives=tmp / "drives.toml"), sim.sim_dt)
  drives = arm.robot.load_drives()
  # the truth: J1, J2 stiff, a 20 Hz lag, 3 periods, other friction, damping and armature
  truth_arm, truth_drives = ST.arm_with(arm, drives, {j: None for j in JOINTS})
  bw = np.array(truth_drives.torque_bandwidth)
  bw[[arm.index(j) for j in JOINTS]] = 20.0
  truth_arm = dataclasses.replace(truth_arm, robot=truth_arm.robot.with_drives(
      dataclasses.replace(truth_drives, torque_bandwidth=bw)))
  simulator = Simulator(sim, truth_arm)
  nom = simulator.nominal_params()
  cols = [arm.index(j) for j in JOINTS]
  fr, dm, am = nom.friction_scale.copy(), nom.damping_scale.copy(), nom.armature_scale.copy()
  fr[cols], am[cols] = 1.5, 1.2
  dm[arm.dof_adr[cols]] = 0.7
  plant = dataclasses.replace(nom, friction_scale=fr, damping_scale=dm, armature_scale=am, torque_bandwidth=bw,
                              sensor_delay=np.array(2, np.int32), actuator_delay=np.array(1, np.int32),
                              payload=np.zeros(()))
  traj = X.excitation(arm, JOINTS, sim.ctrl_dt)
  traj = traj.head(min(traj.q_cmd.shape[1], int(round(seconds / sim.ctrl_dt)) + 1))
  T = traj.q_cmd.shape[1]
  lsb, std = truth_drives.lsb(), truth_drives.noise_std()
  noise = np.random.default_rng(0).standard_normal((T, len(arm.names))) * std
  t0 = time.perf_counter()
  g = np.array(simulator.default_gains, float)
  out = closed_loop(truth_arm, sim, g, traj.q_cmd[0], traj.v_cmd[0], params=plant, q_noise=noise)
  print(f"hidden log: {T} steps by mj_step in {time.perf_counter() - t0:.1f} s")
  read = np.round((out["q"] + noise) / lsb) * lsb  # the encoder's count, seen 2 periods late
  read = np.concatenate([np.repeat(read[:1], 2, 0), read[:-2]])
  log = Log(time=traj.t[:T].copy(), joints=JOINTS, position=read[:, cols], reference=traj.q_cmd[0][:, cols],
            reference_velocity=traj.v_cmd[0][:, cols], effort=np.zeros((T, 2)), source="hidden log (mj_step)")
  gains = arm.default_gains[cols]
  truth = {"delay": 3}
  for j in JOINTS:
    i = arm.index(j)
    truth.update({f"{j}.friction": 1.5 * float(arm.friction[i]),
                  f"{j}.damping": 0.7 * float(arm.model.dof_damping[arm.dof_adr[i]]),
                  f"{j}.armature": 1.2 * float(arm.model.dof_armature[arm.dof_adr[i]]), f"{j}.torque_bandwidth": 20.0})
  return arm, sim, log, arm.default_gains[cols], truth


def truth_costs(arm, sim, log, gains, truth) -> dict:
  """The both-stiff candidate's cost (the whole log) at the truth, at every delay: does the cost
  itself tell the truth apart, or does the search miss it?"""
  from pidtune.identify import structure as ST
  from pidtune.identify.fit import MAX_DELAY, Replay, parameters

  arm_s, dr_s = ST.arm_with(arm, arm.robot.load_drives(), {j: None for j in JOINTS})
  pars = parameters(arm_s, dr_s, JOINTS)
  rep = Replay(arm_s, sim, log, gains, pars)
  x = np.log([truth[p.name] for p in pars])
  d = np.arange(MAX_DELAY + 1)
  R = rep.residuals(np.repeat(x[None], d.size, 0), d)[0]
  return dict(zip(d.tolist(), (R**2).sum(1).tolist()))


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--seconds", type=float, default=30.0, help="of the excitation log (default 30)")
  p.add_argument("--iterations", type=int, default=12)
  p.add_argument("--truth-only", action="store_true", help="only the truth's cost at every delay")
  p.add_argument("--out-dir", default=None, help="where hidden_log.json goes (default: only printed)")
  args = p.parse_args(argv)
  from pidtune import xla

  xla.configure()  # before JAX: one host device per core, as pidtune's commands run
  from pidtune.cache import enable_compilation_cache

  enable_compilation_cache()
  from pidtune.identify.fit import Scope, calibrate

  arm, sim, log, gains, truth = hidden(args.seconds)
  tc = truth_costs(arm, sim, log, gains, truth)
  print("the truth's cost, both stiff, by delay: " + ", ".join(f"{d}: {c:.6g}" for d, c in tc.items()))
  if args.truth_only:
    return 0
  fit = calibrate(arm, sim, log, gains, Scope(), max_iter=args.iterations, progress=print)
  chosen = next(r for r in fit.structures if r["chosen"])
  res = {"seconds": float(log.duration), "truth": {"structure": "J1 stiff, J2 stiff", "delay": 3, "torque_bandwidth": 20.0},
         "chosen": chosen["label"], "delay": fit.delay, "structures": fit.structures, "wall_s": fit.wall_s,
         "rollouts": fit.rollouts, "fit": {p.name: float(v) for p, v in zip(fit.pars, fit.values)},
         "rms_fit": fit.rms_fit.tolist(), "floor": fit.floor.tolist(), "cost": fit.cost,
         "truth_cost_by_delay": tc}
  for r in fit.structures:
    print(f"  {r['label']:<40} delay {r['delay']}  held-out cost {r['cost_held']:.6g}  criterion {r['criterion']:.1f}"
          f"{'  chosen' if r['chosen'] else ''}")
  print(f"chosen {chosen['label']}, delay {fit.delay} (truth J1 stiff, J2 stiff, 3); fit {res['fit']}; "
        f"{fit.wall_s:.1f} s, {fit.rollouts} rollouts")
  if args.out_dir:
    Path(args.out_dir).mkdir(parents=True, exist_ok=True)
    (Path(args.out_dir) / "hidden_log.json").write_text(json.dumps(res, indent=1) + "\n")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
