"""Tasks as data: joint-space targets, and site targets solved by the general IK, checked against
MuJoCo's own forward kinematics."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from pidtune.robots import apple_arm
from pidtune.robots.apple_arm import kinematics
from pidtune.robots.robot import load_robot
from pidtune.robots.tasks import IK_TOLERANCE, load_task, solve_site

HERE = Path(__file__).resolve().parent / "three_link"


@pytest.fixture(scope="module")
def three():
  return load_robot(HERE / "three_link.toml").load()


def fk(arm, q, site):
  d = mujoco.MjData(arm.model)
  d.qpos[:] = arm.home_qpos
  d.qpos[arm.qpos_adr] = q
  mujoco.mj_kinematics(arm.model, d)
  return d.site(site).xpos.copy()


def test_joint_task_sets_named_joints_and_keeps_the_rest_at_home(three):
  task = load_task(HERE / "reach.toml", three)
  np.testing.assert_array_equal(task.targets[0], [0.6, -0.2, 0.8])
  np.testing.assert_array_equal(task.targets[1], [-0.4, three.home[1], -0.5])
  np.testing.assert_array_equal(task.holds, [0.3, 0.3])
  assert np.all(np.abs(task.features(three)) <= 1)


def test_site_task_reaches_its_points_by_mujoco_fk(three):
  task = load_task(HERE / "points.toml", three)
  np.testing.assert_array_equal(task.holds, [0.2, 0.4])
  for q, p in zip(task.targets, task.points):
    assert np.linalg.norm(fk(three, q, "tool") - p) < IK_TOLERANCE
    assert np.all(q >= three.joint_range[:, 0]) and np.all(q <= three.joint_range[:, 1])


def test_general_ik_agrees_with_the_thesis_arms_closed_form():
  arm = apple_arm.robot().load()
  apples = np.array([[0.0, 0.625, 0.5], [-0.3, 0.6, 0.8], [0.4, 0.7, 1.2]])
  q = solve_site(arm, "grip", apples)
  for qi, p in zip(q, apples):
    assert np.linalg.norm(fk(arm, qi, "grip") - p) < IK_TOLERANCE
  # position only, so the redundant wrist may differ; the grasp point may not
  closed = kinematics.inverse_kinematics(apples)
  np.testing.assert_allclose(q[:, 0], closed[:, 0], atol=2e-3)  # the rail carries the height


@pytest.mark.parametrize("text, needle", [
    ('kind = "site"\n[[target]]\nxyz = [3.0, 0.0, 0.2]\n', "out of reach of site 'tool'"),
    ('kind = "joints"\n[[target]]\nknee = 0.1\n', "unknown joint 'knee'"),
    ('kind = "joints"\n[[target]]\nyaw = 9.0\n', "yaw = 9 is outside its range"),
    ('kind = "dance"\n[[target]]\nyaw = 0.1\n', 'kind must be "joints" or "site"'),
    ('kind = "joints"\n', "no [[target]] entries"),
    ('kind = "joints"\nhold = -1\n[[target]]\nyaw = 0.1\n', "hold must be a number >= 0"),
    ('kind = "site"\n[[target]]\nxyz = [0.1, 0.2]\n', "xyz must be 3 numbers"),
])
def test_bad_task_names_the_file_and_the_problem(three, tmp_path, text, needle):
  p = tmp_path / "task.toml"
  p.write_text(text)
  with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("(", r"\(")):
    load_task(p, three)


def test_nearby_targets_are_new_targets_of_the_same_job(three):
  """The gate's held-out motions of a task (`Task.nearby`): every moved joint shifted by 1-100 %
  of `spread` x its range (so never a training target), inside the range; unmoved joints stay
  home; the same seed draws the same targets."""
  task = load_task(HERE / "reach.toml", three)
  near = task.nearby(three, 10, seed=3, spread=0.05)
  lo, hi = three.joint_range[:, 0], three.joint_range[:, 1]
  base = task.targets[np.arange(10) % 2]
  moved = np.abs(base - three.home) > 1e-9
  shift = np.abs(near.targets - base)
  assert np.all((near.targets >= lo) & (near.targets <= hi))
  assert np.all(shift[~moved] == 0)
  clipped = np.isclose(near.targets, lo) | np.isclose(near.targets, hi)
  assert np.all((shift[moved] >= 0.01 * 0.05 * (hi - lo)[np.nonzero(moved)[1]] - 1e-12) | clipped[moved])
  assert np.all(shift[moved] <= 0.05 * (hi - lo)[np.nonzero(moved)[1]] + 1e-12)
  assert not any(np.allclose(t, b) for t in near.targets for b in task.targets)
  np.testing.assert_array_equal(near.holds, task.holds[np.arange(10) % 2])
  np.testing.assert_array_equal(task.nearby(three, 10, seed=3).targets, near.targets)
