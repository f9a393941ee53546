"""`pidtune calibrate` end to end on a log from a hidden plant, read from a ROS 2 bag: the files it
writes load, and the parameter the log excites most (Coulomb friction, moved 1.6x on J1) comes back
towards the truth; the same log as CSV is the held-out one."""

import dataclasses
import json

import numpy as np
import pytest

from pidtune import settings as S
from pidtune.cli import main
from pidtune.identify import excite as X
from pidtune.identify.bags import write_bag
from pidtune.identify.fit import simulate_log
from pidtune.identify.logs import write_log
from pidtune.robots.apple_arm import load_arm
from pidtune.robots.robot import load_robot


@pytest.fixture(scope="module")
def case():
  """The realistic plant with J1's Coulomb friction 1.6x (truth 0.64 Nm, nominal 0.4) and its log."""
  from pidtune.sim.rollout import Simulator

  sim = S.SimSettings(plant="realistic")
  arm = load_arm(sim_dt=sim.sim_dt)
  traj = X.excitation(arm, ("J1", "J2"), sim.ctrl_dt).head(2500)  # 5 s: the small amplitudes
  nom = Simulator(sim, arm).nominal_params()
  fs = nom.friction_scale.copy()
  fs[arm.index("J1")] = 1.6
  hidden = dataclasses.replace(nom, friction_scale=fs, payload=np.zeros(()))
  gains = arm.default_gains[[arm.index("J1"), arm.index("J2")]]
  return sim, arm, gains, simulate_log(arm, sim, traj, ("J1", "J2"), gains, hidden, key=3)


def test_calibrate_writes_a_drives_file_that_loads_and_finds_the_friction(case, tmp_path, capsys):
  sim, arm, gains, log = case
  bag = write_bag(tmp_path / "bag", log, arm.robot, "mcap")
  csv = write_log(tmp_path / "log.csv", log)
  out = tmp_path / "cal"
  assert main(["calibrate", "--log", str(bag), "--held-out", str(csv), "--out", str(out), "--iterations", "2"]) == 0
  report = json.loads((out / "calibration.json").read_text())
  fr = next(p for p in report["parameters"] if p["name"] == "J1.friction")
  # truth 0.64 Nm, nominal 0.4: at least half the way there after two iterations
  assert abs(fr["value"] - 0.64) < 0.5 * abs(0.4 - 0.64)
  robot = load_robot(out / "robot.toml")
  dr = robot.load_drives()
  assert dr.friction[robot.names.index("J1")] == float(f"{fr['value']:.5g}")
  assert report["rms_calibrated"]["J1"] < report["rms_nominal"]["J1"]
  assert report["held_out"]["rms_calibrated"][0] < report["held_out"]["rms_nominal"][0]
  assert (out / "calibration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
  resp = report["frf"]["joints"]  # the loop's response, the log's beside both replays'
  assert set(resp) == {"J1", "J2"} and len(resp["J1"]["log_db"]) == len(report["frf"]["f_hz"]) > 10
  assert "Frequency response from reference to reading" in (out / "calibration.md").read_text()
  assert "calibrated in" in capsys.readouterr().out
  assert main(["calibrate", "--log", str(csv), "--out", str(out)]) == 2  # an output is never overwritten


def test_mujoco_sysid_on_the_same_residual_finds_the_friction_too(case):
  """`mujoco.sysid.optimize` handed calibrate's residual (`pidtune.identify.sysid`): two of its
  iterations move J1's friction at least half-way to the truth as well."""
  from pidtune.identify.sysid import calibrate_sysid

  sim, arm, gains, log = case
  r = calibrate_sysid(arm, sim, log, gains, max_iter=2)
  names = [f"{j}.{k}" for j in ("J1", "J2") for k in ("friction", "damping", "armature", "stiffness")]
  fr = r["values"][names.index("J1.friction")]
  assert abs(fr - 0.64) < 0.5 * abs(0.4 - 0.64)


def test_each_box_is_centred_on_the_drives_files_nominal():
  """Every default box is a factor either way of the nominal (`fit.BOUNDS`): the thesis arm's
  stiff wrist drive's 100 Hz torque bandwidth, outside the 5..60 Hz box it once had, sits at its
  box's centre in log; a drives file's own box that does not hold its nominal is refused in one
  line."""
  from pidtune.files import InputError
  from pidtune.identify.fit import _bounded, parameters

  arm = load_arm(sim_dt=0.002)
  pars = parameters(arm, arm.robot.load_drives(), ("wrist", "J2"))
  for p in pars:
    assert p.low < p.nominal < p.high and abs(np.log(p.high / p.nominal) - np.log(p.nominal / p.low)) < 1e-9, p
  bw = next(p for p in pars if p.name == "wrist.torque_bandwidth")
  assert bw.nominal == 100.0 and bw.high > 60.0
  with pytest.raises(InputError, match="does not hold its nominal 100"):
    _bounded("wrist", "torque_bandwidth", 100.0, (5.0, 60.0))


def test_a_fit_with_a_torque_lag_says_its_delay_trades_against_it():
  """`Fit.warnings`: where a torque loop's bandwidth is fitted beside the delay, one line says the
  delay trades against it and what the recovery study found comes through (the phase margin); a
  fit of friction alone has no such line. No simulation: a Fit built by hand."""
  from pidtune.identify.fit import DELAY_TRADE, Fit, Parameter

  def fit(kinds):
    pars = [Parameter("J1", k, 1.0, 0.5, 2.0) for k in kinds]
    one = np.ones(len(pars))
    return Fit(pars=pars, joints=("J1",), values=one, low=0.9 * one, high=1.1 * one, excited=np.ones(len(pars), bool),
               delay=1, sensor_delay=1, actuator_delay=0, nominal_delay=2, noise_std=np.zeros(1),
               rms_nominal=np.zeros(1), rms_fit=np.zeros(1), floor=np.ones(1), wall_s=0.0, rollouts=0)

  lines = [w for w in fit(("friction", "torque_bandwidth")).warnings() if "delay" in w]
  assert lines == [f"the delay (1 period) trades against the torque loops' lag on such a log: {DELAY_TRADE}"]
  assert not [w for w in fit(("friction",)).warnings() if "delay" in w]
