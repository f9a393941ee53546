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


@pytest.mark.parametrize("field, value", [("max_crash_rate", 2.0), ("max_saturation", -0.1),
                                          ("site_goal", float("nan")), ("worst_error_ratio", True)])
def test_bad_limits_are_refused(field, value):
  with pytest.raises(ValueError, match="gate limit"):
    S.GateLimits(**{field: value}).validate()


def test_a_failed_check_reads_as_one_line_with_its_flag_and_the_baseline():
  c = {"figure": "J2 time at the torque bound", "flag": "--max-saturation", "value": 0.254, "limit": 0.1,
       "unit": "of the motion", "passed": False, "where": "perturbed plant 0 (motion 0)", "baseline": 0.0}
  assert gate.describe(c) == ("J2 time at the torque bound 25.4 % at perturbed plant 0 (motion 0) > limit "
                              "10.0 % (--max-saturation); baseline 0.0 %")


def _tol(stopped=0.0):
  return gate.Tolerances(joints=("J",), path=np.array([0.1]), goal=np.array([0.02]), grasp=np.array([0.05]),
                         stopped_velocity=stopped, goal_time=0.2, lever=np.ones(1), how=("given",))


def _worked():
  """`_motion` at dt = 0.1 s: the last point's time is step 11 (the first of the final rest, the
  last moving step 10 + 1); the grasp is the rest at 1 (steps 5-8); the settle window is from
  goal_time (2 steps) after the end to the mask's end: step 13 alone."""
  q_cmd, v_cmd, mask = _motion()
  q = q_cmd.copy()
  q[0, 3, 0] = 0.6 - 0.08  # path error 0.08 while moving
  q[0, 9, 0] = 0.8 + 0.09  # 0.09: the path's largest (step 9 is before the last point)
  q[0, 6, 0] = 1.03  # 0.03 over the grasp
  q[0, 11, 0] = 0.5 + 0.04  # outside the goal tolerance (0.02) at the end
  q[0, 12, 0] = 0.5 + 0.01  # inside: the goal is met 1 step (0.1 s) after the end
  q[0, 13, 0] = 0.5 + 0.015  # the settle window's error
  q[0, 14, 0] = 9.0  # padding: never read
  return q, q_cmd, v_cmd, mask


def test_the_controllers_figures_on_a_hand_worked_motion():
  q, q_cmd, v_cmd, mask = _worked()
  v = np.zeros_like(q)
  f = gate.controller_figures(q, v, q_cmd, v_cmd, mask, np.array([5]), 0.1, _tol())
  assert f["path_error"][0, 0] == pytest.approx(0.09)
  assert f["grasp_error"][0, 0] == pytest.approx(0.03)
  assert f["goal_reached"][0] == pytest.approx(0.1)
  assert f["held_error"][0, 0] == pytest.approx(0.015)
  assert f["held_velocity"][0, 0] == 0.0


def test_the_stopped_velocity_delays_the_goal_and_zero_means_unchecked():
  q, q_cmd, v_cmd, mask = _worked()
  v = np.zeros_like(q)
  v[0, 12, 0] = 0.6  # moving at step 12: not stopped at a 0.5 tolerance, so the goal waits a step
  v[0, 13, 0] = -0.3
  f = gate.controller_figures(q, v, q_cmd, v_cmd, mask, np.array([5]), 0.1, _tol(stopped=0.5))
  assert f["goal_reached"][0] == pytest.approx(0.2)
  assert f["held_velocity"][0, 0] == pytest.approx(0.3)
  f0 = gate.controller_figures(q, v, q_cmd, v_cmd, mask, np.array([5]), 0.1, _tol(stopped=0.0))
  assert f0["goal_reached"][0] == pytest.approx(0.1)  # 0: the controller's "not checked"


def test_a_goal_never_met_is_infinite_and_its_settled_error_the_offset():
  q, q_cmd, v_cmd, mask = _worked()
  q[0, 11:14, 0] = 0.6
  f = gate.controller_figures(q, np.zeros_like(q), q_cmd, v_cmd, mask, np.array([5]), 0.1, _tol())
  assert f["goal_reached"][0] == np.inf
  assert f["held_error"][0, 0] == pytest.approx(0.1)


def test_a_joints_lever_is_its_axis_distance_to_the_site():
  """The thesis arm at home, against the planar chain written out from apple_arm.xml (vertical
  shoulder, elbow and wrist axes; links 0.45, 0.35, then 0.1 to the gripper and 0.1 to the grip
  site): |sum of the links after the joint| in the plane; the rail (a slide) 1 m per m. Tolerance
  1e-9 m: float64 kinematics."""
  from pidtune.robots.apple_arm import load_arm

  arm = load_arm()
  t2, t3 = float(arm.home_qpos[2]), float(arm.home_qpos[3])  # the elbow's and the wrist's home angles
  u = lambda a: np.exp(1j * a)
  j1 = abs(0.45 + 0.35 * u(t2) + 0.2 * u(t2 + t3))
  j2 = abs(0.35 + 0.2 * u(t3))
  got = gate.levers(arm, ("J1", "J2", "rail"), arm.home[None])
  np.testing.assert_allclose(got, [j1, j2, 1.0], atol=1e-9)


def test_site_tolerances_become_each_joints_and_a_joints_own_wins():
  from pidtune.robots.apple_arm import load_arm

  arm = load_arm()
  lim = S.GateLimits(site_path=0.05, site_goal=0.01, site_grasp=0.02, joint_tolerances=(("J2", 0.3, 0.2, 0.1),))
  tol = gate.tolerances(arm, ("J1", "J2"), lim, arm.home[None])
  lv = gate.levers(arm, ("J1",), arm.home[None])[0]
  np.testing.assert_allclose([tol.path[0], tol.goal[0], tol.grasp[0]], np.array([0.05, 0.01, 0.02]) / lv)
  assert (tol.path[1], tol.goal[1], tol.grasp[1]) == (0.3, 0.2, 0.1) and tol.how == ("site", "given")
  with pytest.raises(ValueError, match="does not tune"):
    gate.tolerances(arm, ("J1",), lim, arm.home[None])


def test_a_gate_on_motions_without_a_settle_window_is_refused_before_any_rollout():
  from pidtune.robots.apple_arm import constants as AA, load_arm
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan

  arm = load_arm()
  sim = Simulator(S.SimSettings(plant="ideal"), arm)
  g = arm.default_gains[[arm.index("J1")]]
  traj = plan(arm, AA.THESIS_APPLE)  # no hold at home after the return
  with pytest.raises(ValueError, match="--gate-settle must exceed --goal-time"):
    gate.run(sim, g, g, ("J1",), traj, S.GateSettings(plants=0, seeds=1))
  # the arrival at home plus 0.5 s of 2 ms periods
  assert gate.settle_steps(plan(arm, AA.THESIS_APPLE, S.TrajectorySettings(settle_time=0.5)))[0] == 251


def test_the_gate_checks_each_joints_phase_margin():
  """The gate's margin rows (`gate.margin_checks`): the three-link arm's yaw on its realistic
  torque drives, at its reach task's poses. (60, 0, 4) keeps 55 deg (tests/sim/test_margins.py)
  and passes a 30 deg limit; (150, 0, 0.2) is unstable and fails with one line that says so; a
  limit of 0 checks nothing."""
  from pathlib import Path
  from types import SimpleNamespace

  from pidtune import gains as G, settings as S
  from pidtune.export import gate
  from pidtune.problem import load_problem

  here = Path(__file__).parents[1] / "robots" / "three_link"
  p = load_problem(robot=here / "torque.toml", task=here / "reach.toml", joints=("yaw",),
                   sim=S.SimSettings(plant="realistic"))
  sim = SimpleNamespace(arm=p.arm, sim=p.sim, default_gains=G.defaults_all(p.arm, p.sim))
  base = p.baseline()
  ok = gate.margin_checks(sim, np.array([[60.0, 0.0, 4.0]]), base, ("yaw",), p.traj, S.GateLimits())
  assert [c["figure"] for c in ok] == ["yaw phase margin"] and ok[0]["passed"] and 50 < ok[0]["value"] < 60
  bad = gate.margin_checks(sim, np.array([[150.0, 0.0, 0.2]]), base, ("yaw",), p.traj, S.GateLimits())
  assert not bad[0]["passed"] and not bad[0]["stable"]
  line = gate.describe(dict(bad[0], seed=0))
  assert "yaw phase margin" in line and "< limit 30 deg" in line and "UNSTABLE" in line and "--gate-phase-margin" in line
  assert gate.margin_checks(sim, np.array([[150.0, 0.0, 0.2]]), base, ("yaw",), p.traj,
                            S.GateLimits(gate_phase_margin=0.0)) == []
  # two seeds' perturbed plants: each seed's value is the worst over its plants, the nominal's apart
  seeds = [[None, *p.plants(3, seed=s)] for s in (0, 1)]
  two = gate.margin_checks(sim, np.array([[60.0, 0.0, 4.0]]), base, ("yaw",), p.traj, S.GateLimits(), seeds)[0]
  assert two["nominal"] == pytest.approx(ok[0]["value"]) and len(two["values"]) == 2 and two["plants"] == 4
  assert max(two["values"]) <= two["nominal"] + 1e-9 and two["value"] == min(two["values"])
