"""Robots as data: the description file, the torque-limit rule, position actuators turned into
pidtune's torque drive, and a second robot's rollout against C MuJoCo."""

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from pidtune import gains as G, settings as S
from pidtune.robots import apple_arm
from pidtune.robots.robot import load_robot
from pidtune.sim.reference import Options, closed_loop
from pidtune.sim.reward import trapezoid_weights
from pidtune.sim.trajectory import plan_targets

from helpers import PARITY_ATOL

HERE = Path(__file__).resolve().parent
THREE = HERE / "three_link" / "three_link.toml"


@pytest.fixture(scope="module")
def three():
  return load_robot(THREE).load(sim_dt=0.002)


def test_apple_arm_description_matches_its_mjcf_and_the_thesis():
  arm = apple_arm.robot().load()
  assert arm.names == ("rail", "J1", "J2", "wrist", "gripper_roll", "finger_left", "finger_right")
  assert arm.joint_names[1:3] == ["shoulder", "elbow"]
  # motors with ctrlrange = the drives' peak torque (X8-16 16 Nm, X8-9 9 Nm): used as they are
  np.testing.assert_array_equal(arm.torque_limit[1:3], [16.0, 9.0])
  np.testing.assert_array_equal(arm.torque_limit, arm.model.actuator_ctrlrange[arm.act_id, 1])
  assert G.baseline(("J1", "J2")).tolist() == [[15.0, 0.0, 1.0], [30.0, 0.0, 1.0]]  # Table 5.2
  assert apple_arm.robot().tuned == ("J1", "J2", "wrist", "gripper_roll", "finger_left", "finger_right")


def test_torque_limits_follow_the_rule_and_servos_become_motors(three):
  m = three.model
  np.testing.assert_array_equal(three.torque_limit, [8.0, 12.0, 5.0])  # actuatorfrcrange, forcerange, file
  for a, lim in zip(three.act_id, three.torque_limit):
    assert m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED and m.actuator_gainprm[a, 0] == 1
    assert m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE and m.actuator_gear[a, 0] == 1
    np.testing.assert_array_equal(m.actuator_ctrlrange[a], [-lim, lim])
  d = mujoco.MjData(m)  # displaced, ctrl = 0: a position servo would push; a motor does not
  d.qpos[:] = [0.5, -0.4, 1.0]
  d.qvel[:] = [0.3, 0.2, -0.1]
  mujoco.mj_forward(m, d)
  np.testing.assert_array_equal(d.actuator_force, 0.0)
  d.ctrl[:] = [100.0, -100.0, 100.0]  # saturates at the limits
  mujoco.mj_forward(m, d)
  np.testing.assert_array_equal(d.actuator_force, [8.0, -12.0, 5.0])
  # the file on disk is untouched: its actuators are still servos
  raw = mujoco.MjModel.from_xml_path(str(HERE / "three_link" / "three_link.xml"))
  assert raw.actuator_biastype[0] == mujoco.mjtBias.mjBIAS_AFFINE


def _copy_robot(tmp_path, toml_edit=None, xml_edit=None):
  d = tmp_path / "robot"
  shutil.copytree(HERE / "three_link", d)
  for name, edit in (("three_link.toml", toml_edit), ("three_link.xml", xml_edit)):
    if edit:
      (d / name).write_text(edit((d / name).read_text()))
  return d / "three_link.toml"


def test_an_mjcf_damping_above_the_default_kd_is_named_in_one_note(tmp_path):
  """A published model's servo damping (200 Nm s/rad on a 1 Nm s/rad default Kd) would silently
  carry every tuned gain: one note names each joint whose PID commands a torque; the test arm's 0.5
  gives none, and a velocity interface's gains (other units: (rad/s)/rad) are not compared."""
  from pidtune.problem import load_problem

  task = THREE.parent / "points.toml"
  ideal = S.SimSettings(plant="ideal")
  assert not [n for n in load_problem(robot=THREE, task=task, sim=ideal).notes if "damping" in n]
  path = _copy_robot(tmp_path, xml_edit=lambda s: s.replace('damping="0.5"', 'damping="200"'))
  notes = [n for n in load_problem(robot=path, task=path.parent / "points.toml", sim=ideal).notes if "damping" in n]
  assert len(notes) == 1 and "joint 'yaw' (200 against Kd 1)" in notes[0] and "joint 'elbow'" in notes[0]
  vel = load_problem(robot=THREE.parent / "velocity.toml", task=task, sim=S.SimSettings(plant="realistic"))
  assert not [n for n in vel.notes if "damping" in n]  # yaw, pitch on velocity; the elbow's 0.5 < its Kd


def test_a_joint_without_torque_limit_is_refused_by_name(tmp_path):
  path = _copy_robot(tmp_path, xml_edit=lambda s: s.replace(' forcerange="-12 12"', ""))
  with pytest.raises(ValueError, match="joint 'pitch' .* has no torque limit"):
    load_robot(path).load()


@pytest.mark.parametrize("edit, needle", [
    (lambda s: s.replace('mjcf = "three_link.xml"', 'mjcf = "missing.xml"'), "mjcf 'missing.xml' does not exist"),
    (lambda s: s.replace("gains = [30.0, 0.0, 1.0]", "gains = [30.0, 0.0]"), "joint 1 (yaw).gains must be 3 numbers"),
    (lambda s: s.replace("gains = [60.0, 1.0, 2.0]", "gains = [600.0, 1.0, 2.0]"), "joint pitch: default Kp outside"),
    (lambda s: s + "\n[[joint]]\nmjcf = \"yaw\"\ngains = [1, 0, 0]\n", "joint names repeat"),
    (lambda s: s.replace("[defaults]", "colour = 1\n[defaults]"), "unknown field(s) colour"),
    (lambda s: s.replace("max_jerk = 20.0", "max_jerk = -1"), "trajectory limits > 0"),
    (lambda s: s + "\n[[joint\n", "not valid TOML"),
    (lambda s: s.replace("gain_low = [0.0, 0.0, 0.0]", "gain_low = [0.0, 6.0, 0.0]"),
     "joint 1 (yaw): Ki range gain_low 6 .. gain_high 5 must satisfy 0 <= gain_low <= gain_high"),
])
def test_bad_robot_file_names_the_file_and_field(tmp_path, edit, needle):
  path = _copy_robot(tmp_path, toml_edit=edit)
  with pytest.raises(ValueError, match=needle.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
    load_robot(path)


def test_a_joint_the_model_lacks_is_refused(tmp_path):
  path = _copy_robot(tmp_path, toml_edit=lambda s: s.replace('mjcf = "elbow"', 'mjcf = "knee"'))
  with pytest.raises(ValueError, match=r"joint 3 \(knee\): mjcf 'knee' is not a joint of three_link.xml; "
                                       r"its joints: yaw, pitch, elbow"):
    load_robot(path).load()


def test_second_robot_rollout_matches_c_mujoco(three):
  from pidtune.sim.rollout import Simulator

  sim = Simulator(S.SimSettings(plant="ideal"), arm=three)
  assert np.array_equal(sim.default_gains, three.default_gains)
  targets = np.array([[0.8, -0.2, 0.9], [-0.5, 0.6, -0.3]])
  traj = plan_targets(three, targets, S.TrajectorySettings(grasp_time=0.2))
  gains = np.array([[[30.0, 0.0, 1.0], [60.0, 1.0, 2.0], [40.0, 0.0, 1.0]],
                    [[150.0, 2.0, 5.0], [180.0, 0.5, 8.0], [100.0, 1.0, 3.0]]])
  names = three.names
  res = sim.rollout(gains, traj, names, record=S.Record(traces=True))
  assert not res.crashed.any()
  w = trapezoid_weights(traj.mask, traj.dt)
  for b in range(2):
    ref = closed_loop(three, sim.sim, gains[b], traj.q_cmd[b], traj.v_cmd[b], opts=Options(w=w[b], mask=traj.mask[b]))
    np.testing.assert_allclose(res.traces.q[b], ref["q"], atol=PARITY_ATOL, err_msg=f"q, motion {b}")
    np.testing.assert_allclose(res.joint_error[b], ref["joint_error"], rtol=2e-3)
  assert res.reward[1] > res.reward[0]  # stiffer gains track this arm better
  with pytest.raises(ValueError, match=r"gain pitch.Kp of set 0 is 500.0; allowed range \[0, 200\]"):
    sim.rollout(np.where(np.arange(3)[None, :, None] == 1, 500.0, gains[:1]), traj.take([0]), names)
