"""The log's frequency response (`pidtune.identify.frf`) against pidtune's linearisation of the same
loop (`pidtune.sim.margins.reference_response`, itself checked against python-control and the C
rollout in tests/sim/test_margins.py): the three-link test arm's yaw (a vertical axis: no gravity
stiffness; the host PID through its stiff torque drive), frictionless as the linearisation is,
logged through `simulate_log` (the reading the controller saw: the encoder's counts and noise,
one sensor delay later) on a swept sine alone (`excite.chirp`)."""

import dataclasses
from pathlib import Path

import numpy as np

from pidtune import settings as S
from pidtune.identify import excite as X, frf
from pidtune.identify.fit import simulate_log
from pidtune.robots.robot import load_robot
from pidtune.sim import margins as MG
from pidtune.sim.plant import PlantParams
from pidtune.sim.trajectory import Trajectories

ROBOT = Path(__file__).parents[1] / "robots" / "three_link" / "torque.toml"


def test_the_logs_response_is_the_linear_loops():
  """Where the log's coherence is at least 0.9 between 0.5 and 10 Hz, its response equals the
  linear loop's (after the sensor's delay, which the log's reading carries; the velocity command
  the sweep's central difference) to 1.5 dB and 12 deg: measured 1.1 dB and 8 deg, several times
  Welch's random error at that coherence (0.2-0.5 dB): a sweep is not stationary (each window sees
  a band of it) and the encoder's rounding is correlated with the motion, both biases of the H1
  estimate. Without the velocity command's path in the linear loop the error grows to 6 dB and
  57 deg at 8 Hz (measured), so the bound tells a wrong model apart."""
  rob = load_robot(ROBOT)
  sim = S.SimSettings(plant="realistic")
  arm = rob.load(sim.sim_dt)
  j = arm.index("yaw")
  # a sweep of its own, several encoder counts (1.5 mrad) up to 10 Hz: 40 rad/s^2 and no jerk cap
  # (excite's caps, the robot file's, leave under a count above 2.5 Hz on this arm)
  q, v = X.chirp(arm.home[j], 0.2, (1.5, 40.0, 1e6), sim.ctrl_dt, (X.CHIRP_F0, X.CHIRP_F1, 20.0))
  T = len(q)
  q_cmd, v_cmd = np.repeat(arm.home[None], T, 0), np.zeros((T, len(arm.names)))
  q_cmd[:, j], v_cmd[:, j] = q, v
  traj = Trajectories(t=sim.ctrl_dt * np.arange(T), q_cmd=q_cmd[None], v_cmd=v_cmd[None], mask=np.ones((1, T), bool),
                      duration=np.array([sim.ctrl_dt * (T - 1)]), apples=np.zeros((1, 3)), targets=q_cmd[None, -1])
  nominal = PlantParams.nominal_realistic(arm.model, rob.load_drives(), arm)
  fr = dataclasses.replace(nominal, friction_scale=np.zeros_like(np.asarray(nominal.friction_scale, float)),
                           payload=np.zeros(()))
  gains = arm.default_gains[[j]]
  log = simulate_log(arm, sim, traj, ("yaw",), gains, fr, key=2)
  f, H, coh = frf.estimate(log.reference, log.position, sim.ctrl_dt)
  lin = MG.linear(MG.Loops(arm, sim, [j], fr), arm.default_gains[None].astype(float), arm.home[None], fr)[0][j][0]
  w = 2 * np.pi * f
  z = np.exp(1j * w * sim.ctrl_dt)
  rate = (z - 1 / z) / (2 * sim.ctrl_dt)  # the sweep's velocity command: its central difference
  Tl = MG.reference_response(lin, w, rate)[0, 0] * z ** -int(fr.sensor_delay)
  ok = (f >= 0.5) & (f <= 10.0) & (coh[:, 0] >= frf.COHERENT)
  assert ok.sum() >= 20, (ok.sum(), coh[:, 0].round(2))
  db = lambda h: 20 * np.log10(np.abs(h))
  err_db = np.abs(db(H[ok, 0]) - db(Tl[ok]))
  err_deg = np.abs(np.degrees(np.angle(H[ok, 0] / Tl[ok])))
  assert err_db.max() < 1.5 and err_deg.max() < 12.0, (f[ok][np.argmax(err_db)], err_db.max(), err_deg.max())
