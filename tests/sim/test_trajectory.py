"""Trajectories against the limits handed to Ruckig."""

import numpy as np
import pytest

from pidtune import settings as S
from pidtune.sim.trajectory import joint_targets, plan

LIM = S.TrajectorySettings()
DT = S.SimSettings.ctrl_dt
APPLES = np.array([[0.0, 0.625, 0.5], [-0.5, 0.75, 1.2], [0.5, 0.5, 0.3], [-0.3, 0.55, 0.9]])


@pytest.fixture(scope="module")
def traj(arm):
  return plan(arm, APPLES, LIM, DT)


def test_shapes(arm, traj):
  N, T, J = traj.q_cmd.shape
  assert (N, J) == (4, len(arm.names)) and traj.v_cmd.shape == (N, T, J)
  assert traj.mask.shape == (N, T) and traj.t.shape == (T,)
  assert traj.mask[np.arange(N), traj.mask.sum(1) - 1].all()
  assert traj.mask.sum(1).max() == T  # the longest motion sets T


def test_start_end_home_at_rest(arm, traj):
  for i in range(len(traj)):
    n = traj.mask[i].sum()
    np.testing.assert_allclose(traj.q_cmd[i, 0], arm.home, atol=1e-12)
    np.testing.assert_allclose(traj.q_cmd[i, n - 1:], np.broadcast_to(arm.home, traj.q_cmd[i, n - 1:].shape), atol=1e-9)
    np.testing.assert_allclose(traj.v_cmd[i, [0, n - 1, -1]], 0.0, atol=1e-9)


def test_holds_at_ik_target(arm, traj):
  tgt = joint_targets(arm, APPLES)
  for i in range(len(traj)):
    at = np.all(np.abs(traj.q_cmd[i] - tgt[i]) < 1e-9, axis=1)
    held = at.sum() * DT
    assert held == pytest.approx(LIM.grasp_time, abs=2 * DT)
    # samples just inside the next segment are still within 1e-9 rad, moving at ~1e-6 rad/s
    np.testing.assert_allclose(traj.v_cmd[i, at], 0.0, atol=1e-5)


def test_within_ruckig_limits(arm, traj):
  """Finite differences of the sampled arrays never exceed the limits (1 % for rounding)."""
  q, v = traj.q_cmd, traj.v_cmd
  vmax, amax, jmax = arm.trajectory_limits()  # the robot file's (LIM overrides none)
  assert np.all(np.abs(v) <= vmax * 1.0001)
  assert np.all(np.abs(np.diff(q, axis=1)) / DT <= vmax * 1.01)
  acc = np.diff(v, axis=1) / DT
  assert np.all(np.abs(acc) <= amax * 1.01)
  assert np.all(np.abs(np.diff(acc, axis=1)) / DT <= jmax * 1.01)
  # and the motions do use the limits (the test would pass vacuously on a standing arm)
  assert np.abs(v).max(axis=(0, 1))[1] > 0.9 * vmax[1]


@pytest.mark.parametrize("field", ["max_velocity", "max_acceleration", "max_jerk"])
def test_wrong_length_limits_refused(arm, field):
  bad = S.TrajectorySettings(**{field: (1.0, 1.0)})
  with pytest.raises(ValueError, match=f"{field} must have 7 entries"):
    plan(arm, APPLES[:1], bad, DT)


def test_nonpositive_limits_refused(arm):
  bad = S.TrajectorySettings(max_jerk=(1.0,) * 6 + (0.0,))
  with pytest.raises(ValueError, match="max_jerk must be finite and > 0"):
    plan(arm, APPLES[:1], bad, DT)
