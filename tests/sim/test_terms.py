"""The controller's terms beyond the legacy PID (issue 24): each against a hand computation of one
control period and against control_toolbox's `Pid::compute_command` / the JTC's update written out
from their source (below, in plain Python doubles), in numpy and jax.numpy; the gravity
feed-forward against C MuJoCo's `mj_forward`; the MJX rollout with every term against the C
reference loop; the robot file's term table and its refusals."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pidtune import gains as G, settings as S
from pidtune.files import InputError
from pidtune.sim import law

DT = 0.002
THREE_LINK = "tests/robots/three_link/three_link.toml"
POINTS = "tests/robots/three_link/points.toml"
EPS = 2.220446049250313e-16  # control_toolbox's default error_deadband (std::numeric_limits<double>::epsilon)


def ct_compute_command(strategy, kp, ki, kd, tt, i_min, i_max, u_min, u_max, e, de, dt, i_term):
  """control_toolbox `Pid::compute_command(error, error_dot, dt)` at e274281 (Kilted / Rolling;
  Jazzy's 4.x is the same for these strategies), one joint, one period, transcribed line by line:
  returns (cmd, i_term). "legacy" is the removed LEGACY branch (48c3d2a^) with its clamp."""
  p_term, d_term = kp * e, kd * de
  in_deadband = abs(e) <= EPS
  if strategy == "legacy":
    if not in_deadband:
      i_term = min(max(i_term + ki * dt * e, i_min), i_max)
    cmd_unsat = p_term + i_term + d_term
  else:
    cmd_unsat = p_term + i_term + d_term
  cmd = min(max(cmd_unsat, u_min), u_max)
  if not in_deadband:
    if strategy == "back_calculation" and not abs(ki) <= EPS:
      i_term += dt * (ki * e + 1 / tt * (cmd - cmd_unsat))
    elif strategy == "conditional_integration":
      if not (not abs(cmd_unsat - cmd) <= EPS and e * cmd_unsat > 0):
        i_term += dt * ki * e
    elif strategy == "none":
      i_term += dt * ki * e
  i_term = min(max(i_term, i_min), i_max)
  return cmd, i_term


def jtc_command(strategy, gains, i_clamp, u_clamp, e, de, v_ref, effort, i_term, dt):
  """The JTC's effort command per joint (joint_trajectory_controller.cpp, jazzy / master):
  v_ref * ff_velocity_scale + the point's effort + pids_[i]->compute_command(e, de, period)."""
  kp, ki, kd, kff, tt = gains
  cmd, i_term = ct_compute_command(strategy, kp, ki, kd, tt, -i_clamp, i_clamp, -u_clamp, u_clamp, e, de, dt, i_term)
  return v_ref * kff + effort + cmd, i_term


def _terms(strategy, J, ff=True):
  cols = S.term_columns(strategy, ("ff_velocity_scale",) if ff else ())
  idx = {c: 3 + i for i, c in enumerate(cols)}
  return law.Terms(antiwindup=strategy, tuned=np.ones(J, bool), ff=idx.get("ff_velocity_scale"),
                   tt=idx.get("tracking_time_constant")), cols


# ---- one period by hand ---------------------------------------------------------------------------

@pytest.mark.parametrize("strategy, u_want, i_want", [
    # e = 0.5, de = 0.2, I_prev = 0.3, Kp = 10, Ki = 2, Kd = 1, u_max = 5, T_t = 0.1, dt = 0.002:
    # u_unsat = 10 * 0.5 + 0.3 + 1 * 0.2 = 5.5, clipped to 5; Ki e dt = 0.002
    ("legacy", 5.0, 0.302),  # I = clip(0.3 + 0.002) = 0.302 first; u = clip(5 + 0.302 + 0.2) = 5
    ("none", 5.0, 0.302),  # u from I_prev; then I += 0.002
    ("back_calculation", 5.0, 0.3 + 0.002 * (2 * 0.5 + (5.0 - 5.5) / 0.1)),  # 0.3 + 0.002 (1 - 5) = 0.292
    ("conditional_integration", 5.0, 0.3),  # saturated and e u_unsat > 0: no integration
])
@pytest.mark.parametrize("xp", [np, jnp], ids=["numpy", "jax"])
def test_one_period_by_hand(xp, strategy, u_want, i_want):
  terms, cols = _terms(strategy, 1)
  g = np.array([[10.0, 2.0, 1.0] + [0.8 if c == "ff_velocity_scale" else 0.1 for c in cols]])
  u, i = law.pid(xp, g, law.Bounds(np.array([1.0]), np.array([5.0])), np.array([0.3]),
                 law.Track(np.array([0.0]), np.array([0.0]), np.array([0.5]), np.array([0.2])), DT, terms,
                 u_ff=np.array([0.7]))
  # past the clamp: k_ff v* = 0.8 * 0.2 and the 0.7 Nm effort (gravity)
  np.testing.assert_allclose(np.asarray(u), [u_want + 0.8 * 0.2 + 0.7], rtol=1e-6)
  np.testing.assert_allclose(np.asarray(i), [i_want], rtol=1e-6)


def test_derivative_filter_one_period_by_hand():
  """y += a (v - y), a = 1 - exp(-2 pi f dt): f = 50 Hz at 2 ms gives a = 1 - exp(-0.2 pi) = 0.4665;
  a held joint's velocity passes unfiltered."""
  terms = law.Terms(antiwindup="legacy", tuned=np.array([True, False]), fc=3)
  g = np.array([[0.0, 0.0, 0.0, 50.0], [0.0, 0.0, 0.0, 50.0]])
  y = law.derivative_filter(np, np.array([0.1, 0.1]), np.array([1.1, 1.1]), g, terms, DT)
  a = 1 - math.exp(-2 * math.pi * 50 * DT)
  assert abs(a - 0.4665) < 1e-4
  np.testing.assert_allclose(y, [0.1 + a * 1.0, 1.1], rtol=1e-12)


# ---- against the controller's source, over a sequence ---------------------------------------------

@pytest.mark.parametrize("strategy", S.ANTIWINDUP)
@pytest.mark.parametrize("xp", [np, jnp], ids=["numpy", "jax"])
def test_law_is_the_controllers_law_over_a_motion(xp, strategy):
  """pidtune's `law.pid` against `jtc_command` over 600 periods of a drifting error that winds the
  integral up against its clamp and saturates the output (both checked to happen), every strategy,
  with velocity and effort feed-forward: numpy to 1e-12 (same doubles, other order of nothing),
  jax.numpy in float32 to 1e-5 relative of torques up to 16 Nm."""
  rng = np.random.default_rng(7)
  J, T = 3, 600
  terms, cols = _terms(strategy, J)
  tt = 0.05
  base = np.array([[60.0, 40.0, 1.0], [300.0, 5.0, 3.0], [20.0, 0.0, 0.5]])
  g = np.concatenate([base, np.full((J, 1), 0.6)] + ([np.full((J, 1), tt)] if strategy == "back_calculation" else []),
                     axis=1)
  i_clamp, u_max = np.array([2.0, 0.3, 1.0]), np.array([16.0, 9.0, 4.0])
  e = np.cumsum(rng.normal(0, 0.01, (T, J)), axis=0) + 0.05
  de, v_ref, effort = rng.normal(0, 0.3, (T, J)), rng.normal(0, 0.5, (T, J)), rng.normal(0, 0.2, (T, J))
  ref, i_ref, clip_hit, sat_hit = np.zeros((T, J)), np.zeros(J), False, False
  for k in range(T):
    for j in range(J):
      ref[k, j], i_ref[j] = jtc_command(strategy, [*base[j], 0.6, tt], i_clamp[j], u_max[j], e[k, j], de[k, j],
                                        v_ref[k, j], effort[k, j], i_ref[j], DT)
      clip_hit |= abs(i_ref[j]) == i_clamp[j]
      sat_hit |= abs(ref[k, j] - v_ref[k, j] * 0.6 - effort[k, j]) >= u_max[j] - 1e-12
  # (conditional integration stops integrating while saturated: its term need not reach the clamp)
  assert sat_hit and (clip_hit or strategy == "conditional_integration"), "the clamp and the output limit must be hit"
  # the JTC's error e = q* - q and its rate de = v* - v: q = 0, q* = e, v* = v_ref, v = v_ref - de
  i, out = np.zeros(J), []
  for k in range(T):
    x = law.Track(np.zeros(J), v_ref[k] - de[k], e[k], v_ref[k])
    u, i = law.pid(xp, g, law.Bounds(i_clamp, u_max), i, x, DT, terms, u_ff=effort[k])
    out.append(np.asarray(u))
  tol = dict(rtol=1e-12, atol=1e-12) if xp is np else dict(rtol=1e-5, atol=1e-4)
  np.testing.assert_allclose(np.array(out), ref, err_msg=f"{strategy} ({xp.__name__})", **tol)


def test_feed_forward_reads_the_commanded_velocity():
  """k_ff multiplies v* (the trajectory's velocity), not the measured one, on every joint: a held
  joint's column is its own controller's k_ff (its baseline: the robot file's ff_velocity_scale, 0
  unless set), as the JTC runs it on every joint it controls."""
  terms = law.Terms(antiwindup="legacy", tuned=np.array([True, False, False]), ff=3)
  g = np.array([[0.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 0.5], [0.0, 0.0, 0.0, 0.0]])
  u, _ = law.pid(np, g, law.Bounds(np.ones(3), np.full(3, 100.0)), np.zeros(3),
                 law.Track(np.zeros(3), np.full(3, 5.0), np.zeros(3), np.full(3, 1.5)), DT, terms)
  np.testing.assert_allclose(u, [3.0, 0.75, 0.0])


# ---- the gravity feed-forward ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def three_link():
  from pidtune.problem import load_problem

  sim = S.SimSettings(plant="ideal", antiwindup="back_calculation",
                      terms=("ff_velocity_scale", "derivative_cutoff", "gravity"))
  return load_problem(robot=THREE_LINK, task=POINTS, sim=sim)


def test_gravity_is_mj_rne_at_the_commanded_pose(three_link):
  """MJX's g(q*) (`pidtune.sim.device.gravity`: kinematics, com, rne at zero velocity) against C MuJoCo's
  qfrc_bias after mj_forward at the same pose and zero velocity: float32 against float64, 1e-5 Nm
  on torques of ~1-5 Nm. The yaw joint (vertical axis) carries none."""
  import mujoco

  sim = three_link.simulator
  arm = sim.arm
  from pidtune.sim import device

  g = jax.jit(jax.vmap(device.gravity(sim)))
  rng = np.random.default_rng(3)
  qs = rng.uniform(arm.joint_range[:, 0] * 0.8, arm.joint_range[:, 1] * 0.8, (8, len(arm.names)))
  ours = np.asarray(g(jnp.asarray(qs, jnp.float32)))
  d = mujoco.MjData(arm.model)
  for q, mine in zip(qs, ours):
    mujoco.mj_resetDataKeyframe(arm.model, d, arm.model.key(arm.robot.home).id)
    d.qpos[arm.qpos_adr], d.qvel[:] = q, 0.0
    mujoco.mj_forward(arm.model, d)
    np.testing.assert_allclose(mine, d.qfrc_bias[arm.dof_adr], atol=1e-5)
  assert np.abs(ours[:, 1]).max() > 0.5 and np.abs(ours[:, 0]).max() < 1e-6  # pitch carries, yaw does not


def test_the_thesis_arms_tuned_joints_carry_no_gravity(arm):
  """J1 and J2 turn about vertical axes (apple_arm.xml): their gravity torque is zero at any pose, so
  the gravity feed-forward changes nothing there (README, "Which terms pay"); the rail carries it."""
  import mujoco

  d = mujoco.MjData(arm.model)
  rng = np.random.default_rng(0)
  for _ in range(5):
    mujoco.mj_resetDataKeyframe(arm.model, d, arm.model.key(arm.robot.home).id)
    d.qpos[arm.qpos_adr] = rng.uniform(arm.joint_range[:, 0], arm.joint_range[:, 1])
    mujoco.mj_forward(arm.model, d)
    g = d.qfrc_bias[arm.dof_adr]
    assert abs(g[arm.index("J1")]) < 1e-9 and abs(g[arm.index("J2")]) < 1e-9
    assert g[arm.index("rail")] > 30  # N: the carriage and the arm, ~3.3 kg


# ---- the rollout against the C reference ---------------------------------------------------------

def test_mjx_rollout_with_every_term_matches_c(three_link):
  """The ideal three-link arm (gravity on its pitch and elbow) with back-calculation, velocity
  feed-forward, the derivative filter and gravity compensation, tuned on every joint: MJX against
  the C loop (`reference.closed_loop`, the same law over numpy, gravity from mj_forward) on one
  motion. Tolerance: the parity test's 5e-4 rad (float32 against float64 over a whole motion)."""
  from pidtune.sim.reference import Options, closed_loop

  p = three_link
  sim = p.simulator
  g = p.baseline().copy()
  g[:, 1], g[:, 3], g[:, 4], g[:, 5] = 4.0, 1.0, 0.05, 30.0  # Ki, k_ff, T_t, the filter at 30 Hz
  res = p.rollout(g[None], motions=0, record=S.Record(traces=True))
  tuned = [sim.arm.index(j) for j in p.joints]
  ga = sim.default_gains.copy()
  ga[tuned] = g
  ref = closed_loop(sim.arm, sim.sim, ga, p.traj.q_cmd[0], p.traj.v_cmd[0], opts=Options(tuned=tuned))
  np.testing.assert_allclose(res.traces.q[0], ref["q"], atol=5e-4)
  # the terms act: without them the same Kp, Ki, Kd track differently
  plain = dataclasses.replace(sim.sim, antiwindup="legacy", terms=())
  ref0 = closed_loop(sim.arm, plain, ga[:, :3], p.traj.q_cmd[0], p.traj.v_cmd[0], opts=Options(tuned=tuned))
  assert np.abs(ref0["q"] - ref["q"]).max() > 10 * 5e-4


# ---- settings, robot file, refusals ---------------------------------------------------------------

def test_gain_columns_follow_the_settings():
  assert S.gain_names() == ("Kp", "Ki", "Kd")
  assert S.gain_names("back_calculation") == ("Kp", "Ki", "Kd", "tracking_time_constant")
  assert S.gain_names("conditional_integration", ("gravity", "ff_velocity_scale")) == ("Kp", "Ki", "Kd", "ff_velocity_scale")
  with pytest.raises(ValueError, match="antiwindup must be one of"):
    S.SimSettings(antiwindup="clamp").validate()
  with pytest.raises(ValueError, match="controller terms must be distinct names"):
    S.SimSettings(terms=("feedforward",)).validate()


def test_term_ranges_from_the_robot_file_and_its_defaults(tmp_path, arm):
  low, high = G.bounds(("J1",), arm.robot, ("ff_velocity_scale", "tracking_time_constant", "derivative_cutoff"))
  # defaults: k_ff up to Kd's top (100), T_t in [0.01, 10] s, the filter in [1, 250] Hz
  np.testing.assert_array_equal(low[0, 3:], [0.0, 0.01, 1.0])
  np.testing.assert_array_equal(high[0, 3:], [100.0, 10.0, 250.0])
  np.testing.assert_array_equal(G.baseline(("J1",), robot=arm.robot, columns=("ff_velocity_scale", "derivative_cutoff"))[0],
                                [15.0, 0.0, 1.0, 0.0, 250.0])
  from pidtune.robots.robot import load_robot

  src = open(THREE_LINK).read()
  (tmp_path / "three_link.xml").write_text(open("tests/robots/three_link/three_link.xml").read())
  ok = src.replace('gains = [60.0, 1.0, 2.0]', 'gains = [60.0, 1.0, 2.0]\nterms = {ff_velocity_scale = [0.0, 0.5], '
                   'antiwindup = ["legacy", "back_calculation"], gravity = false}')
  (tmp_path / "r.toml").write_text(ok)
  rob = load_robot(tmp_path / "r.toml")
  assert rob.joint("pitch").term_bounds("ff_velocity_scale") == (0.0, 0.5)
  assert rob.joint("pitch").antiwindup == ("legacy", "back_calculation") and not rob.joint("pitch").gravity
  with pytest.raises(ValueError, match="may use the anti-windup strategies legacy, back_calculation"):
    G.check_controller(("pitch",), "conditional_integration", (), rob)
  for bad, needle in (('terms = {ff_gain = [0, 1]}', "unknown field"), ('terms = {derivative_cutoff = [0, 10]}', "0 < low"),
                      ('terms = {antiwindup = ["clamp"]}', "antiwindup must be a list"),
                      ('terms = {gravity = 1}', "gravity must be true or false"),
                      ('terms = {tracking_time_constant = [2, 1]}', "<= high")):
    (tmp_path / "r.toml").write_text(src.replace('gains = [60.0, 1.0, 2.0]', f'gains = [60.0, 1.0, 2.0]\n{bad}'))
    with pytest.raises(InputError, match=needle):
      load_robot(tmp_path / "r.toml")


def test_a_problem_refuses_a_strategy_its_robot_forbids(tmp_path):
  from pidtune.problem import load_problem

  src = open(THREE_LINK).read().replace('[defaults]', '[defaults]\nterms = {antiwindup = ["legacy"]}')
  for f in ("three_link.xml", "points.toml"):
    (tmp_path / f).write_text(open(f"tests/robots/three_link/{f}").read())
  (tmp_path / "r.toml").write_text(src)
  with pytest.raises(InputError, match="not 'back_calculation'"):
    load_problem(robot=tmp_path / "r.toml", task=tmp_path / "points.toml",
                 sim=S.SimSettings(plant="ideal", antiwindup="back_calculation"))


def test_command_line_gains_carry_the_terms_and_a_short_row_is_one_line(capsys):
  """`--gains J=Kp,Ki,Kd,...` with `--terms`: a row without its term columns is refused in one line
  before any work; `--antiwindup` / `--terms` that contradict a source's own controller too."""
  import argparse

  from pidtune import cli, flags as F

  assert cli.main(["evaluate", "--plant", "ideal", "--terms", "ff_velocity_scale", "--gains", "J1=300,0.5,5"]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and "gains of J1: 3 numbers for the columns Kp, Ki, Kd, ff_velocity_scale" in err[0]
  ns = argparse.Namespace(antiwindup="none", terms=None)
  assert F.law_of(ns) == ("none", ())
  assert F.law_of(argparse.Namespace(antiwindup=None, terms=None), ("back_calculation", ("gravity",))) == (
      "back_calculation", ("gravity",))
  with pytest.raises(ValueError, match="differ from the controller the gains were verified with"):
    F.law_of(ns, ("legacy", ()))


def test_the_realistic_plant_with_the_terms_matches_c(monkeypatch):
  """The thesis arm's realistic plant (latency, velocity filter, series-elastic J1 / J2, payload
  from the grasp) with back-calculation, the velocity feed-forward and the derivative filter: MJX
  against the C loop over the first 1,500 steps (3 s: the reach and the grasp), with the encoder's
  noise off and its rounding made negligible (1e-9 rad counts, in both engines): with them a reading
  at a count's edge rounds to the other count in float32 and the loops run counts apart (measured
  here: 1.7e-3 rad with these terms, 9.4e-4 with the legacy law alone at the same gains). Without:
  measured 3.9e-4 rad on J1 / J2 (2.4e-4 for the legacy law: the float32 spring and payload
  paths); tolerance 1e-3 rad."""
  from pidtune.problem import load_problem
  from pidtune.robots import drives as D
  from pidtune.sim.reference import Options, closed_loop

  monkeypatch.setattr(D.Drives, "lsb", lambda self: np.full(len(self.noise_counts), 1e-9))

  sim_s = S.SimSettings(plant="realistic", antiwindup="back_calculation",
                        terms=("ff_velocity_scale", "derivative_cutoff"))
  p = load_problem(sim=sim_s)
  sim = p.simulator
  traj = p.traj.head(1500)
  g = np.array([[300.0, 0.5, 4.0, 0.8, 0.2, 60.0], [180.0, 0.7, 2.8, 0.5, 0.5, 120.0]])
  params = dataclasses.replace(sim.nominal_params(), q_noise_std=np.zeros_like(sim.nominal_params().q_noise_std))
  res = sim.rollout(g[None], traj, p.joints, params=params, record=S.Record(traces=True))
  tuned = [sim.arm.index(j) for j in p.joints]
  ga = sim.default_gains.copy()
  ga[tuned] = g
  ref = closed_loop(sim.arm, sim_s, ga, traj.q_cmd[0], traj.v_cmd[0], params=params,
                    opts=Options(grasp=int(traj.grasp[0]), tuned=tuned))
  np.testing.assert_allclose(res.traces.q[0][:, tuned], ref["q"][:, tuned], atol=1e-3)
