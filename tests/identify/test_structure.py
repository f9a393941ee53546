"""`pidtune calibrate --structure auto` (`pidtune.identify.structure`) tells a stiff drive from a
series-elastic one, and finds the delay, from logs its own rollout did not write: C MuJoCo's
`mj_step` closed loop for a stiff drive behind 3 periods (the issue's hidden log: a stiff drive
with a long delay, which calibrate used to fit as a soft spring with no delay), and the rotor-joint
oracle of a series-elastic drive (`reference.series_elastic_closed_loop`: the spring and the motor
as a joint of their own, integrated by C MuJoCo) for a spring the drives file does not have.

The three-link arm's yaw on its stiff torque drives (tests/robots/three_link/torque_drives.toml),
a 5 s excitation log, the robot file's gains, one Levenberg-Marquardt iteration of the full fit.
What is asserted: the candidate chosen, and the stiff drive's delay. Not the spring's stiffness
nor its delay: on this light
arm (a 0.01 kg m^2 motor side, the file's 100 Hz torque loop) the law's two-mass drive and the
rotor-joint oracle agree to 5e-4 rad RMS (a third of a count), as close as stiffnesses of k and 2k
differ in the log (measured, 100 Nm/rad: 5.2e-4 against 4.4e-4 rad), so the log cannot pin the
stiffness through the law (calibrate's interval says so); the recovery study measures it on the
thesis arm."""

import dataclasses

import numpy as np
import pytest

from pidtune import settings as S
from pidtune.identify import excite as X
from pidtune.identify import structure as ST
from pidtune.identify.fit import Scope, calibrate, select_structure
from pidtune.identify.logs import Log
from pidtune.robots.robot import load_robot
from pidtune.sim.reference import closed_loop, series_elastic_closed_loop
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

ROBOT = ROOT / "tests" / "robots" / "three_link" / "torque.toml"


@pytest.fixture(scope="module")
def yaw():
  sim = S.SimSettings(plant="realistic")
  arm = load_robot(ROBOT).load(sim.sim_dt)
  traj = X.excitation(arm, ("yaw",), sim.ctrl_dt).head(2500)
  return sim, arm, traj, arm.default_gains[[arm.index("yaw")]]


def _log(arm, q, traj, sensor_delay: int) -> Log:
  """The log a host writes of the true positions `q` `[T, J_all]`: the encoder's count, seen
  `sensor_delay` periods late (the controller's reading, what calibrate's replay compares)."""
  i = arm.index("yaw")
  lsb = 1.0 / arm.robot.load_drives().counts_per_unit[i]
  read = np.round(q[:, i] / lsb) * lsb
  read = np.concatenate([np.repeat(read[:1], sensor_delay), read[:read.size - sensor_delay]])
  T = read.size
  return Log(time=traj.t[:T].copy(), joints=("yaw",), position=read[:, None], reference=traj.q_cmd[0, :T, i:i + 1],
             reference_velocity=traj.v_cmd[0, :T, i:i + 1], effort=np.zeros((T, 1)), source="oracle")


def test_a_stiff_drive_behind_three_periods_is_found_stiff_with_its_delay(yaw):
  sim, arm, traj, gains = yaw
  from pidtune.sim.rollout import Simulator

  nom = Simulator(sim, arm).nominal_params()
  truth = dataclasses.replace(nom, sensor_delay=np.array(2, np.int32), actuator_delay=np.array(1, np.int32),
                              payload=np.zeros(()))
  g = np.array(Simulator(sim, arm).default_gains, float)
  out = closed_loop(arm, sim, g, traj.q_cmd[0], traj.v_cmd[0], params=truth)
  changes, table, start, _ = select_structure(arm, sim, _log(arm, out["q"], traj, 2), gains, Scope())  # the stage alone
  assert [r["label"] for r in table] == ["yaw stiff", "yaw series-elastic"]
  assert changes == {} and table[0]["chosen"] and start["delay"] == 3, table


def test_a_spring_the_drives_file_does_not_have_is_found_and_written(yaw, tmp_path):
  sim, arm, traj, gains = yaw
  drives = arm.robot.load_drives()
  spring = dict(ST.hypothesised_spring(arm, drives, arm.index("yaw")), spring_stiffness=100.0,
                spring_stiffness_full=100.0)
  truth, _ = ST.arm_with(arm, drives, {"yaw": spring})  # the hidden arm: a 100 Nm/rad spring
  from pidtune.sim.rollout import Simulator

  g = np.array(Simulator(sim, arm).default_gains, float)
  q = series_elastic_closed_loop(truth, sim, g, traj.q_cmd[0], traj.v_cmd[0])
  fit = calibrate(arm, sim, _log(arm, q, traj, drives.sensor_delay), gains, Scope(), max_iter=1)
  chosen, stiff = (next(r for r in fit.structures if r["label"] == f"yaw {s}") for s in ("series-elastic", "stiff"))
  assert chosen["chosen"] and fit.structure["yaw"] is not None, fit.structures
  # decisively: the stiff drive's held-out cost is over twice the spring's (measured 3.0x)
  assert stiff["cost_held"] > 2 * chosen["cost_held"], fit.structures
  # not the delay: with two LM iterations per delay, 1 fitted this log better than the truth's 2
  # (the law's coarser step against the oracle's finer one: cost 1332 at delay 1 against 1620 at 2,
  # 300 Nm/rad); with one (today's) the stage's delay is 2 and the full fit's 1. The stiff test
  # above asserts the delay
  # the calibrated drives file carries the spring (loads as a series-elastic drive, the fitted
  # stiffness on its line) and the md report the candidates' table
  from pidtune.identify.commands import _markdown, calibrated_drives
  from pidtune.robots.drives import load_drives

  (tmp_path / "drives.toml").write_text(calibrated_drives(arm.robot, arm, fit))
  d = load_drives(tmp_path / "drives.toml", arm.robot.names)
  i = arm.index("yaw")
  k = fit.values[[p.name for p in fit.pars].index("yaw.stiffness")]
  assert d.series_elastic[i] and not d.series_elastic[arm.index("pitch")]
  assert d.spring_stiffness[i] == float(f"{k:.5g}") and d.peak_torque[i] == arm.torque_limit[i]
  assert "calibrate chose yaw series-elastic" in (tmp_path / "drives.toml").read_text()
  report = {"robot": "three_link", "log": "oracle", "samples": 2500, "rollouts": fit.rollouts, "wall_s": fit.wall_s,
            "parameters": [], "delay": {"round_trip": fit.delay, "nominal": 2, "sensor": 1, "actuator": 1},
            "rms_nominal": {}, "cost": fit.cost, "cost_roughness": fit.roughness, "held_out": None, "warnings": [],
            "structures": fit.structures}
  row = next(ln for ln in _markdown(report).splitlines() if ln.startswith("| yaw series-elastic | 6 |"))
  assert row.endswith("| **chosen** |"), row


def test_only_host_loop_hinges_have_a_choice_and_a_drive_module_keeps_its_own():
  """The thesis arm's J1 and J2 run HEBI's cascade on the module (a spring HEBI measures at):
  no candidate but the file's; the rail is a slide (a spring's units differ): none either."""
  from pidtune.robots.apple_arm import load_arm

  arm = load_arm()
  drives = arm.robot.load_drives()
  assert ST.flexible(arm, drives, ("rail", "J1", "J2")) == []
  assert ST.candidates(arm, drives, ("J1", "J2")) == [{}]
  with pytest.raises(ValueError, match="only a host-loop drive"):
    from pidtune.robots.drives import with_structure

    with_structure(drives, {arm.index("J1"): None})
