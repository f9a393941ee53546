"""The gate's figures against hand-worked motions, and its limits' validation."""

import numpy as np
import pytest

from pidtune import settings as S
from pidtune.export import gate


def _motion():
  """One joint: rest at 0 (steps 0-1), a move up to 1 (2-4), rest at 1 (5-8), a move down to 0.5
  (9-10), rest at 0.5 (11-13); the motion's mask ends at step 13 (step 14 is padding)."""
  q_cmd = np.array([0, 0, .2, .6, .9, 1, 1, 1, 1, .8, .6, .5, .5, .5, .5])
  v_cmd = np.array([0, 0, 1, 1, 1, 0, 0, 0, 0, -1, -1, 0, 0, 0, 0.0])
  mask = np.arange(15) < 14
  return q_cmd[None, :, None], v_cmd[None, :, None], mask[None]


def test_overshoot_is_the_excursion_past_a_rest_position_in_the_direction_of_the_move():
  q_cmd, v_cmd, mask = _motion()
  q = q_cmd.copy()
  q[0, 6, 0] = 1.03  # 0.03 past 1 after moving up: an overshoot
  q[0, 7, 0] = 0.95  # short of 1: not an overshoot
  q[0, 12, 0] = 0.46  # 0.04 below 0.5 after moving down: an overshoot
  q[0, 14, 0] = 0.0  # padding, outside the motion: ignored
  assert gate.overshoot(q, q_cmd, v_cmd, mask)[0, 0] == pytest.approx(0.04)
  q[0, 12, 0] = 0.5
  assert gate.overshoot(q, q_cmd, v_cmd, mask)[0, 0] == pytest.approx(0.03)
  q[0, 6, 0] = 1.0
  assert gate.overshoot(q, q_cmd, v_cmd, mask)[0, 0] == 0.0  # lag and undershoot are not overshoot


def test_the_first_rest_has_no_move_before_it_and_a_still_joint_no_overshoot():
  q_cmd, v_cmd, mask = _motion()
  q = q_cmd.copy()
  q[0, 1, 0] = 0.3  # off its rest before anything moved: no direction, so not an overshoot
  assert gate.overshoot(q, q_cmd, v_cmd, mask)[0, 0] == 0.0
  still = np.zeros((1, 15, 1))
  assert gate.overshoot(still + 0.1, still, still, mask)[0, 0] == 0.0


def test_final_error_is_read_at_the_motions_last_step():
  q_cmd, v_cmd, mask = _motion()
  q = q_cmd.copy()
  q[0, 13, 0] = 0.507
  q[0, 14, 0] = 9.0  # padding
  assert gate.final_error(q, q_cmd, mask)[0, 0] == pytest.approx(0.007)


@pytest.mark.parametrize("field, value", [("max_crash_rate", 2.0), ("max_saturation", -0.1),
                                          ("max_overshoot", float("nan")), ("worst_error_ratio", True)])
def test_bad_limits_are_refused(field, value):
  with pytest.raises(ValueError, match="gate limit"):
    S.GateLimits(**{field: value}).validate()


def test_a_failed_check_reads_as_one_line_with_its_flag_and_the_baseline():
  c = {"figure": "J2 time at the torque bound", "flag": "--max-saturation", "value": 0.254, "limit": 0.1,
       "unit": "of the motion", "passed": False, "where": "perturbed plant 0 (motion 0)", "baseline": 0.0}
  assert gate.describe(c) == ("J2 time at the torque bound 25.4 % at perturbed plant 0 (motion 0) > limit "
                              "10.0 % (--max-saturation); baseline 0.0 %")
