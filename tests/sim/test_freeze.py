"""Tuning on the model with the joints a task never moves welded in place: which joints, the
reward error against the full model, and the welded MJX rollout against C MuJoCo on the same
welded model (so the column plumbing is checked, not only the physics)."""

import dataclasses

import numpy as np
import pytest

from pidtune import settings as S
from pidtune.sim.plant import PlantParams
from pidtune.sim.reference import Options, closed_loop
from pidtune.sim.reward import trapezoid_weights

from helpers import GAINS, PARITY_ATOL

#: The welded model's reward within this relative error of the full model's at the thesis apple.
#: Measured (README, "Speed"): 7e-6 .. 1.4e-4 over GAINS, the largest for J1's Kd = 0 (GAINS[3]),
#: where C MuJoCo in float64 shows the same 1.3e-4 between the two models: it is the physics of
#: the swinging gripper, not float32 (MJX's own error against C on the full model is ~4e-5).
MAX_RELATIVE_ERROR = 2e-4


@pytest.fixture(scope="module")
def frozen(simulator, thesis_traj):
  from pidtune.sim.rollout import Simulator

  return Simulator(simulator.sim, arm=simulator.arm, weld=thesis_traj.constant_joints(simulator.arm, ("J1", "J2")))


def test_the_joints_the_thesis_motion_never_moves(simulator, thesis_traj, frozen):
  # z = 0.5 is the home height: the rail stays, as do the gripper roll and fingers
  assert [n for n, _ in frozen.weld] == ["rail", "gripper_roll", "finger_left", "finger_right"]
  assert frozen.arm.names == ("J1", "J2", "wrist")
  assert dict(thesis_traj.constant_joints(simulator.arm, ("J1", "J2", "wrist", "rail"))) == {
      "gripper_roll": 0.0, "finger_left": 0.4, "finger_right": 0.4}


def test_welded_reward_is_within_the_stated_error(traced, thesis_traj, frozen):
  res = frozen.rollout(GAINS, thesis_traj)
  rel = np.abs(res.reward - traced.reward) / np.abs(traced.reward)
  assert rel.max() < MAX_RELATIVE_ERROR, rel
  assert not res.crashed.any()


def test_welded_mjx_matches_c_on_the_welded_model(frozen, thesis_traj):
  short = thesis_traj.head(800)
  res = frozen.rollout(GAINS[1], short, record=S.Record(traces=True))
  g = frozen.default_gains.copy()
  g[[frozen.arm.index("J1"), frozen.arm.index("J2")]] = GAINS[1]
  cols = [frozen.full_arm.index(n) for n in frozen.arm.names]
  ref = closed_loop(frozen.arm, frozen.sim, g, short.q_cmd[0][:, cols], short.v_cmd[0][:, cols],
                    opts=Options(w=trapezoid_weights(short.mask, short.dt)[0], mask=short.mask[0]))
  np.testing.assert_allclose(res.traces.q[0], ref["q"], atol=PARITY_ATOL)
  np.testing.assert_allclose(res.joint_error[0], ref["joint_error"][[0, 1]], rtol=1e-4)


def test_welded_simulator_takes_the_full_models_plant_parameters(frozen, simulator, thesis_traj):
  """PlantParams are given over the full model; the welded simulator maps them (bodies and dofs
  by name, joint fields by column): a welded rollout on heavier links and more friction lands
  where the full model's does, as the nominal ones do (within the weld's 1e-5)."""
  m = frozen.full_arm.model
  params = dataclasses.replace(PlantParams.nominal(m, len(frozen.full_arm.names)),
                               mass_scale=np.linspace(0.9, 1.2, m.nbody), friction_scale=np.linspace(0.5, 2.0, 7),
                               damping_scale=np.linspace(0.8, 1.3, m.nv))
  a = frozen.rollout(GAINS[:2], thesis_traj, params=params).reward
  b = simulator.rollout(GAINS[:2], thesis_traj, params=params).reward
  np.testing.assert_allclose(a, b, rtol=1e-4)
  nominal = simulator.rollout(GAINS[:2], thesis_traj).reward
  assert np.all(np.abs(b - nominal) > 1e-3 * np.abs(nominal))


def test_tuned_joint_cannot_be_welded_away(frozen, thesis_traj):
  with pytest.raises(ValueError, match="unknown joint 'rail'"):
    frozen.rollout(np.array([[[100.0, 0.0, 1.0]]]), thesis_traj, joints=("rail",))


# ---- which joints a run welds (pidtune.sim.freeze) ----------------------------------------------

@pytest.fixture(scope="module")
def chosen(arm, simulator, thesis_traj):
  from pidtune.sim.freeze import choose_welds

  return choose_welds(arm, simulator.sim, thesis_traj, ("J1", "J2"))


def test_a_run_welds_only_what_its_probes_allow(chosen):
  weld, report = chosen
  # Measured: the rail and gripper roll change no probe by 1e-8; the fingers by 2e-5 and 5e-5,
  # above the probe bound of 1e-5, so they stay joints.
  assert [n for n, _ in weld] == ["rail", "gripper_roll"]
  assert set(report["candidates"]) == {"rail", "gripper_roll", "finger_left", "finger_right"}
  assert report["candidates"]["finger_left"] > 1e-5 and report["candidates"]["rail"] < 1e-8
  assert report["chosen"] <= report["max_relative_error"] == 1e-5


def test_chosen_welds_hold_on_gains_the_probes_never_tried(arm, simulator, thesis_traj, chosen):
  """Out of sample, in float64 C MuJoCo: GAINS (not probe points) on the chosen welded model."""
  from pidtune.robots.arm import build_arm

  weld, _ = chosen
  welded = build_arm(arm.robot, simulator.sim.sim_dt, weld=weld)
  cols = [arm.index(n) for n in welded.names]
  w, mask = trapezoid_weights(thesis_traj.mask, thesis_traj.dt)[0], thesis_traj.mask[0]
  for g in GAINS[1:]:
    full_g = simulator.default_gains.copy()
    full_g[[arm.index("J1"), arm.index("J2")]] = g
    weld_g = np.delete(full_g, [arm.index(n) for n, _ in weld], axis=0)
    a = closed_loop(arm, simulator.sim, full_g, thesis_traj.q_cmd[0], thesis_traj.v_cmd[0],
                    opts=Options(w=w, mask=mask))
    b = closed_loop(welded, simulator.sim, weld_g, thesis_traj.q_cmd[0][:, cols], thesis_traj.v_cmd[0][:, cols],
                    opts=Options(w=w, mask=mask))
    ra, rb = a["joint_error"][[1, 2]].sum(), b["joint_error"][[welded.index("J1"), welded.index("J2")]].sum()
    assert abs(rb - ra) / ra <= 1e-4, (g.tolist(), ra, rb)


def test_the_tolerance_decides(arm, simulator, thesis_traj):
  from pidtune.sim.freeze import choose_welds

  assert choose_welds(arm, simulator.sim, thesis_traj, ("J1", "J2"), max_error=0.0)[0] == ()
  every = choose_welds(arm, simulator.sim, thesis_traj, ("J1", "J2"), max_error=np.inf)[0]
  assert every == thesis_traj.constant_joints(arm, ("J1", "J2"))


def test_a_joint_the_task_moves_is_never_welded(arm, simulator):
  from pidtune.sim.trajectory import plan

  high = plan(arm, np.array([[0.0, 0.625, 0.8]]))  # above home: the rail moves
  assert "rail" not in dict(high.constant_joints(arm, ("J1", "J2")))


def test_a_change_is_judged_against_the_rounding_control():
  """`freeze.equivalent`: the margin is the control's 2.5-97.5 % range of per-plant shifts, the
  change's mean shift must have its 90 % interval inside it. On draws with a known answer (64
  samples, the study's size; seed 0): a change distributed as the control itself is accepted, one
  whose mean sits at the margin's end is refused (half its interval lies outside), and a change
  with a spread four times the control's but no mean shift is accepted (its mean's interval,
  1.645 x 4 / 8 = 0.82 control sd, is inside the control's +-1.96 sd range), as the test's
  definition says; an empty margin (a control with no spread) refuses any nonzero shift."""
  from pidtune.sim.freeze import equivalent

  rng = np.random.default_rng(0)
  control = rng.normal(0.0, 1e-4, 64)
  assert equivalent(rng.normal(0.0, 1e-4, 64), control)["accepted"]
  edge = np.percentile(control, 97.5)
  assert not equivalent(rng.normal(edge, 1e-4, 64), control)["accepted"]
  wide = rng.normal(0.0, 4e-4, 64)
  wide -= wide.mean()
  r = equivalent(wide, control)
  assert r["accepted"] and r["margin"][0] < r["ci90"][0] < 0 < r["ci90"][1] < r["margin"][1]
  assert not equivalent(np.full(64, 1e-9) + rng.normal(0, 1e-12, 64), np.zeros(64))["accepted"]
