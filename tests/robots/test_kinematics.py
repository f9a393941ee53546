"""IK against MuJoCo's own forward kinematics."""

import mujoco
import numpy as np
import pytest

from pidtune.files import InputError
from hypothesis import given, settings, strategies as st

from pidtune.robots.apple_arm import constants as AA, kinematics as K
from pidtune.robots.apple_arm import load_arm
from pidtune.sim.trajectory import joint_targets

ARM = load_arm()
GRIP = ARM.model.site("grip").id


def mujoco_grip(qpos):
  d = mujoco.MjData(ARM.model)
  d.qpos[:] = qpos
  mujoco.mj_kinematics(ARM.model, d)
  return d.site_xpos[GRIP].copy()


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-0.5, 0.5), y=st.floats(0.5, 0.75), z=st.floats(0.3, 1.5),
       roll=st.floats(-3.0, 3.0))
def test_ik_puts_grip_on_apple(x, y, z, roll):
  q = joint_targets(ARM, [x, y, z])[0]
  qpos = ARM.home_qpos.copy()
  qpos[ARM.qpos_adr] = q
  qpos[ARM.qpos_adr[ARM.index("gripper_roll")]] = roll  # the grasp point is on the roll axis
  np.testing.assert_allclose(mujoco_grip(qpos), [x, y, z], atol=1e-3)
  np.testing.assert_allclose(K.forward_kinematics(K.inverse_kinematics([x, y, z])), [[x, y, z]],
                             atol=1e-9)


def test_home_keyframe_is_over_the_basket():
  np.testing.assert_allclose(mujoco_grip(ARM.home_qpos), AA.BASKET, atol=1e-6)
  np.testing.assert_allclose(ARM.home[1:4], K.inverse_kinematics(AA.BASKET, workspace=False)[0, 1:],
                             atol=1e-7)


def test_stretched_arm_is_one_metre():
  qpos = ARM.home_qpos.copy()
  qpos[ARM.qpos_adr[1:4]] = 0.0
  np.testing.assert_allclose(mujoco_grip(qpos), [1.0, 0.0, qpos[0]], atol=1e-9)


@pytest.mark.parametrize("apple, needle", [
    ([0.6, 0.6, 0.5], "x=0.6 is outside the workspace [-0.5, 0.5]"),
    ([0.0, 0.4, 0.5], "y=0.4 is outside the workspace [0.5, 0.75]"),
    ([0.0, 0.6, 1.6], "z=1.6 is outside the workspace [0.3, 1.5]"),
    ([0.0, np.nan, 0.5], "y=nan is not finite"),
])
def test_apple_outside_workspace(apple, needle):
  with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
    K.inverse_kinematics(apple)


def test_unreachable_apple():
  with pytest.raises(ValueError, match="out of reach"):
    K.inverse_kinematics([0.0, 1.2, 0.5], workspace=False)


def test_wrong_shape():
  with pytest.raises(ValueError, match=r"shape \[N, 3\]"):
    K.inverse_kinematics([[0.0, 0.6]])


def test_missing_model_file(tmp_path):
  with pytest.raises(InputError, match="does not exist"):
    load_arm(tmp_path / "nope.xml")
