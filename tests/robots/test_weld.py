"""Welding joints in place (`build_arm(weld=...)`) against MuJoCo's own forward kinematics of the
full model with those joints at the same positions."""

import mujoco
import numpy as np
import pytest

from pidtune.robots import apple_arm
from pidtune.robots.arm import build_arm


@pytest.fixture(scope="module")
def full():
  return build_arm(apple_arm.robot(), 0.002)


@pytest.mark.parametrize("weld", [
    (("gripper_roll", 0.7), ("finger_left", 0.1), ("finger_right", 0.65)),  # hinges off home
    (("rail", 1.2), ("J2", 2.0)),  # a slide off home, and a hinge with children
])
def test_welded_bodies_sit_where_the_joints_put_them(full, weld):
  w = build_arm(full.robot, 0.002, weld=weld)
  welded = dict(weld)
  assert w.names == tuple(n for n in full.names if n not in welded)
  assert w.welded == weld
  assert w.model.nq == full.model.nq - len(weld) and w.model.nu == full.model.nu - len(weld)
  q = np.random.default_rng(0).uniform(-0.3, 0.3, full.model.nq) + full.home_qpos  # any pose of the rest
  for n, v in welded.items():
    q[full.qpos_adr[full.index(n)]] = v
  d = mujoco.MjData(full.model)
  d.qpos[:] = q
  mujoco.mj_forward(full.model, d)
  dw = mujoco.MjData(w.model)
  dw.qpos[:] = q[[full.qpos_adr[full.index(n)] for n in w.names]]
  mujoco.mj_forward(w.model, dw)
  for b in range(1, full.model.nbody):
    name = full.model.body(b).name
    np.testing.assert_allclose(dw.body(name).xpos, d.body(name).xpos, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(dw.body(name).xmat, d.body(name).xmat, atol=1e-12, err_msg=name)
  np.testing.assert_array_equal(w.model.body_mass, full.model.body_mass)
  np.testing.assert_array_equal(w.model.body_inertia, full.model.body_inertia)
  # the home keyframe keeps the other joints' entries; their ids and limits follow them
  np.testing.assert_array_equal(w.home, [full.home[full.index(n)] for n in w.names])
  np.testing.assert_array_equal(w.torque_limit, [full.torque_limit[full.index(n)] for n in w.names])
  assert [w.model.actuator(a).name for a in w.act_id] == [full.model.actuator(a).name
                                                          for a in full.act_id[[full.index(n) for n in w.names]]]


def test_unknown_joint_is_refused(full):
  with pytest.raises(ValueError, match="unknown joint 'elbow'"):
    build_arm(full.robot, 0.002, weld=(("elbow", 0.0),))
