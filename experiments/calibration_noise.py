"""How well does calibrate's replay reproduce a log at the plant that wrote it, by the noise it
feeds back? (docs/plant.md, "The log's noise"): the replay at the truth with the log's exact
encoder noise (read from the traces of the rollout that wrote the log), with the 40 Hz high-pass
estimate calibrate used before 2026-12-25, and with `fit.log_noise` (Wiener's smoother); the cost
at the true delay and its neighbours, one markdown row per log.

    python experiments/calibration_noise.py --host 0 1 2 3      # the recovery study's host plants, 30 s logs
    python experiments/calibration_noise.py --robot R/robot.toml --joints shoulder_lift_joint elbow_joint
        # a robot's own excitation log on its nominal plant (R: `pidtune import`'s folder)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))


def high_pass_40(log, dt):
  """calibrate's estimate before 2026-12-25: the logged position less its 40 Hz zero-phase low-pass."""
  from scipy.signal import butter, filtfilt

  b, a = butter(2, 40.0 * 2 * dt)
  return log.position - filtfilt(b, a, log.position, axis=0)


def costs(arm, sim, log, gains, params, key, truth, delay) -> dict:
  """`{estimate: costs at delay - 1, delay, delay + 1}` of the replay of `log` (its joints excited,
  the rollout of `params` and noise `key` that wrote it) at `truth` (`{parameter name: value}`;
  None: the drives file's nominals)."""
  from pidtune import settings as S
  from pidtune.identify import fit as F
  from pidtune.identify import excite as X
  from pidtune.sim.rollout import Simulator

  joints = log.joints
  traj = X.excitation(arm, joints, sim.ctrl_dt).head(log.time.size)
  res = Simulator(sim, arm).rollout(np.asarray(gains)[None], traj, joints=joints, params=params, key=key,
                                    record=S.Record(traces=True))
  cols = [arm.index(j) for j in joints]
  q_read, q = (np.asarray(getattr(res.traces, k)[0], float)[:, cols] for k in ("q_read", "q"))
  assert np.array_equal(q_read, log.position)  # the log is that rollout's readings
  rep = F.Replay(arm, sim, log, gains, F.parameters(arm, arm.robot.load_drives(), joints))
  ds = F.split_delay(delay, rep.drives)[0]
  exact = np.zeros_like(q_read)
  exact[ds:] = q_read[ds:] - q[:q.shape[0] - ds]  # a reading: the position ds periods before, plus noise
  x = np.log([q.nominal if truth is None else truth[q.name] for q in rep.pars])
  delays = [d for d in (delay - 1, delay, delay + 1) if 0 <= d <= F.MAX_DELAY]
  out = {}
  for name, noise in (("exact", exact), ("40 Hz", high_pass_40(log, sim.ctrl_dt)),
                      ("Wiener", F.log_noise(log, sim.ctrl_dt, rep.scale))):
    rep.noise = noise
    R, _ = rep.residuals(np.repeat(x[None], len(delays), 0), delays)
    out[name] = dict(zip(delays, (R**2).sum(1).tolist()))
  return out


def row(label, c, delay, n) -> str:
  ratio = lambda k: min(v for d, v in c[k].items() if d != delay) / c[k][delay]
  return (f"| {label} | {n:,} | {c['exact'][delay]:,.0f} | {c['40 Hz'][delay]:,.0f} | **{c['Wiener'][delay]:,.0f}** | "
          f"{ratio('40 Hz'):.1f} → {ratio('Wiener'):.1f} |")


def main(argv=None) -> int:
  from pidtune import cliargs, xla

  p = cliargs.Parser(prog="calibration_noise.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--host", type=int, nargs="*", default=[], help="hidden plants of calibration_study.py --arm host")
  p.add_argument("--robot", type=Path, help="a robot file: its excitation log on its nominal plant")
  p.add_argument("--joints", nargs="+", default=None, help="--robot's joints to excite (default: every tunable one)")
  p.add_argument("--out-dir", type=Path, default=Path("studies/calibration/structures"),
                 help="where the host arm's drives file is written (calibration_study.py's)")
  args = p.parse_args(argv)
  if not args.host and args.robot is None:
    p.error("give --host SEED ... or --robot ROBOT.toml (or both)")
  if args.robot is not None and not args.robot.is_file():
    p.error(f"--robot {args.robot}: no such file")
  xla.configure()
  print("| log | readings | exact noise | 40 Hz high-pass | Wiener | next delay ÷ the true one (40 Hz → Wiener) |")
  print("|---|---|---|---|---|---|")
  if args.robot:
    from pidtune import settings as S
    from pidtune.identify.fit import simulate_log
    from pidtune.identify import excite as X
    from pidtune.robots.arm import build_arm
    from pidtune.robots.robot import load_robot

    sim = S.SimSettings(plant="realistic")
    arm = build_arm(load_robot(args.robot), sim.sim_dt)
    joints = tuple(args.joints or [j.name for j in arm.robot.joints if j.tuned])
    gains = arm.default_gains[[arm.index(j) for j in joints]]
    log = simulate_log(arm, sim, X.excitation(arm, joints, sim.ctrl_dt), joints, gains)
    dr = arm.robot.load_drives()
    delay = int(dr.sensor_delay + dr.actuator_delay)
    c = costs(arm, sim, log, gains, None, 0, None, delay)
    print(row(f"{arm.robot.name}, nominal, {log.duration:.0f} s (delay {delay})", c, delay, log.position.size), flush=True)
  if args.host:
    from calibration_study import _unloaded, host_case

    args.out_dir.mkdir(parents=True, exist_ok=True)
    for seed in args.host:
      arm, t_arm, sim, log, gains, truth, stiff, delay = host_case(seed, 30.0, args.out_dir)
      c = costs(t_arm, sim, log, gains, _unloaded(sim, t_arm), 2 * seed + 1, truth, delay)
      print(row(f"host plant {seed} (delay {delay}), 30 s", c, delay, log.position.size), flush=True)
  return 0


if __name__ == "__main__":
  sys.exit(main())
