"""The realistic plant: the drive law against plain loops and scipy, MJX against C MuJoCo with the
same sensing, latency, lag and noise seeds, the payload from the grasp, and the drives file."""

import dataclasses

import jax
import numpy as np
import pytest
from scipy import signal

from pidtune import settings as S
from pidtune.problem import reward_fn
from pidtune.sim import law
from pidtune.sim.plant import PlantParams
from pidtune.sim.reference import Options, closed_loop
from pidtune.sim.reward import trapezoid_weights

from helpers import gains_all as _gains_all


# --- the law, against plain loops and scipy --------------------------------------------------

def test_velocity_estimate_is_a_first_order_lowpass_of_the_differenced_reading():
  rng = np.random.default_rng(0)
  lsb, a, dt = 1e-3, 0.4, 0.002
  q = np.cumsum(rng.normal(0, 3e-3, 400))
  noise = rng.normal(0, 5e-4, 400)
  q_prev, v = law.quantize(np, q[:1] * 0 + q[0], lsb), np.zeros(1)
  got_q, got_v = [], []
  for k in range(400):
    q_prev, v = law.sense(np, q[k:k + 1], noise[k:k + 1], (q_prev, v), lsb, a, dt)
    got_q.append(q_prev[0])
    got_v.append(v[0])
  reading = lsb * np.floor((q + noise) / lsb + 0.5)  # round half up: ties have probability 0 here
  np.testing.assert_allclose(got_q, reading, atol=1e-15)
  diff = np.diff(np.concatenate([[lsb * np.floor(q[0] / lsb + 0.5)], reading])) / dt
  np.testing.assert_allclose(got_v, signal.lfilter([a], [1, -(1 - a)], diff), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("d", [0, 1, 3])
def test_delay_line_returns_the_reading_d_steps_old(d):
  buf = np.zeros((4, 2))
  for k in range(10):
    buf = law.push(np, buf, np.array([k, -k], float))
    want = max(k - d, 0) if k - d >= 0 else 0
    assert law.delayed(buf, d)[0] == (k - d if k >= d else 0) == want


def test_drive_lags_then_follows_the_speed_torque_line():
  # a step of 10 Nm into the lag: after n steps, 10 (1 - (1 - a)^n), as a first-order system
  a, tau = 0.3, np.zeros(1)
  for n in range(1, 6):
    tau, sat = law.drive(np, tau, np.array([10.0]), a, np.zeros(1), np.array([16.0]), np.array([1.6]))
    np.testing.assert_allclose(tau, 10 * (1 - (1 - a) ** n))
    assert not sat[0]
  # the datasheet line: at half the no-load speed half the stall torque when motoring, all of it braking
  u_max, w0 = np.array([16.0, 16.0, 16.0]), np.array([1.6, 1.6, 1.6])
  v = np.array([0.8, -0.8, 2.0])
  tau, sat = law.drive(np, np.array([16.0, 16.0, 5.0]), np.array([16.0, 16.0, 5.0]), 1.0, v, u_max, w0)
  np.testing.assert_allclose(tau, [8.0, 16.0, 0.0])
  assert sat.tolist() == [True, True, True]


# --- MJX against C MuJoCo --------------------------------------------------------------------

# `realistic` (the simulator) and `motion` (600 steps, grasp at 250): tests/conftest.py


# Stable gain sets on this plant (the baseline and a moderate one). At gains where the loop
# chatters against the torque bound, float32 and float64 readings fall on different sides of an
# encoder step within a few hundred steps and the two engines part like two noise seeds do.
# J1/J2 run HEBI's module cascade: position gains in the module's units (Ki per 1 ms tick): the
# thesis baseline, and a `pidtune tune` recommendation (the second set was (100, 0.5, 5) / (100, 0.2, 2)
# for the host's PID; as module gains Ki 0.5 per tick is 500 Nm/(rad s) and saturates the PWM)
STABLE = np.array([[[15.0, 0.0, 1.0], [30.0, 0.0, 1.0]], [[75.6, 0.0018, 0.79], [110.0, 0.0005, 0.78]]])


def noise_of(key, n, T, std, J):
  """The encoder noise the MJX rollout draws: per rollout key b, step k: normal(fold_in(key_b, k))."""
  keys = jax.random.split(key, n)
  z = jax.vmap(lambda kb: jax.vmap(lambda k: jax.random.normal(jax.random.fold_in(kb, k), (J,)))(np.arange(T)))(keys)
  return np.asarray(z, np.float64) * std


@pytest.fixture(scope="module")
def plants(realistic):
  """The nominal realistic plant and one with other delays, heavier links, a 0.3 kg apple."""
  nom = realistic.nominal_params()
  other = dataclasses.replace(nom, sensor_delay=np.array(2, np.int32), actuator_delay=np.array(0, np.int32),
                              payload=np.array(0.3), mass_scale=np.full_like(nom.mass_scale, 1.15))
  return jax.tree.map(lambda a, b: np.stack([a, b]), nom, other)


@pytest.fixture(scope="module")
def mjx_run(realistic, motion, plants):
  return realistic.rollout(STABLE, motion, params=plants, key=11, record=S.Record(traces=True, metrics=True))


def test_mjx_matches_c_on_the_realistic_plant(realistic, motion, plants, mjx_run):
  T, J = motion.q_cmd.shape[1], len(realistic.arm.names)
  tuned = [realistic.arm.index("J1"), realistic.arm.index("J2")]
  w = trapezoid_weights(motion.mask, motion.dt)[0]
  for b in range(2):
    one = jax.tree.map(lambda a: a[b], plants)
    noise = noise_of(jax.random.key(11), 2, T, np.asarray(one.q_noise_std), J)[b]
    ref = closed_loop(realistic.arm, realistic.sim, _gains_all(realistic, STABLE[b]), motion.q_cmd[0],
                      motion.v_cmd[0], params=one, q_noise=noise,
                      opts=Options(w=w, mask=motion.mask[0], grasp=int(motion.grasp[0]), metrics=True))
    # A reading near an encoder step can round to the other count in float32 than in float64; the
    # loop then runs a count (3.8e-4 rad on J1 / J2) apart for a while. Measured: J1 / J2 part by
    # at most 7.3e-4 rad (two counts, after the grasp; 5e-5 without noise or without payload) and
    # come back together; the 12-bit wrist and finger encoders by a few of their 1.5e-3 rad counts.
    # Which counts flip is one draw: a 1e-6 rad offset on the readings (`offset`) takes MJX's step
    # to 1.3e-3 rad apart; pidtune's chain step parts by 1.6e-3 with none, 0.7e-3 with it (plant
    # 1, after the grasp; 2026-12-18). Hence 2.5e-3: six counts.
    np.testing.assert_allclose(mjx_run.traces.q[b][:, tuned], ref["q"][:, tuned], atol=2.5e-3, err_msg=f"plant {b}")
    np.testing.assert_allclose(mjx_run.traces.q[b], ref["q"], atol=1e-2, err_msg=f"plant {b}")
    assert bool(mjx_run.crashed[b]) == ref["crashed"]
    # The integrals and the time at the torque bound over 600 steps of a loop that chatters (the
    # gripper roll's smooth friction is stiff for an explicit step: float32 rounding grows 7x per
    # step there) are one draw each: a 1e-7 rad offset on the tuned joints' readings (one float32
    # ulp) moves plant 1's joint error against C from 0.3 % to 1.1 % (MJX's step) and from 1.8 % to
    # 0.5 % (pidtune's chain step), its time at the bound by up to 0.035 (21 of 600 steps; measured
    # 2026-12-18, offsets 1e-7 to 1e-6 of either sign). The bounds hold that spread, not one draw.
    np.testing.assert_allclose(mjx_run.joint_error[b], ref["joint_error"][tuned], rtol=2.5e-2, err_msg=f"plant {b}")
    # The peak of a series-elastic joint's spring torque moves with those count flips: measured 3.7 %
    # (J1, with noise) and 5 % (J2, without); 0.2 % with the encoders' rounding off (1e9 counts).
    # Since the MJX rollout carries the payload as the site body's composite and C as a body of its
    # own (2026-12-17: the same rigid body by another float32 path, so other count flips): 9.9 % (J2).
    np.testing.assert_allclose(mjx_run.peak_torque[b], ref["peak_torque"][tuned], rtol=0.12, atol=1e-2)
    np.testing.assert_allclose(mjx_run.saturation[b], ref["saturation"][tuned], atol=5e-2)


def test_a_reading_offset_is_the_encoder_noise_given_from_outside(realistic, motion, mjx_run, plants):
  """`rollout(offset=...)` (a log's noise replayed, `pidtune.identify.fit.Replay`): the tuned
  joints' noise switched off and the very draws of `mjx_run` given as the offset reproduce it."""
  T, J = motion.q_cmd.shape[1], len(realistic.arm.names)
  tuned = [realistic.arm.index("J1"), realistic.arm.index("J2")]
  std = np.asarray(plants.q_noise_std)
  off = np.stack([noise_of(jax.random.key(11), 2, T, std[b], J)[b][:, tuned] for b in range(2)])
  quiet = std.copy()
  quiet[:, tuned] = 0.0
  res = realistic.rollout(STABLE, motion, params=dataclasses.replace(plants, q_noise_std=quiet), key=11, offset=off,
                          record=S.Record(traces=True))
  # the same noise, added in float64 here and in float32 there: a count may flip (see above)
  np.testing.assert_allclose(res.traces.q[..., tuned], mjx_run.traces.q[..., tuned], atol=1e-3)
  np.testing.assert_allclose(res.reward, mjx_run.reward, rtol=1e-2)
  # and without the offset, the tuned joints' motion is another one
  calm = realistic.rollout(STABLE, motion, params=dataclasses.replace(plants, q_noise_std=quiet), key=11)
  assert np.all(np.abs(calm.reward - mjx_run.reward) > np.abs(res.reward - mjx_run.reward))
  with pytest.raises(ValueError, match="offset of shape"):
    realistic.rollout(STABLE, motion, params=plants, offset=off[:, :10])


def test_longer_delay_lines_give_the_same_rollout_to_the_bit(realistic, motion, mjx_run, plants):
  """`Simulator(lines=...)` (a fit's replay at every delay of its scan, one compiled program): delay
  lines longer than the batch's delays need change no number, traces and metrics included."""
  from pidtune.sim.rollout import Simulator

  longer = Simulator(realistic.sim, realistic.full_arm, lines=(5, 3)).rollout(
      STABLE, motion, params=plants, key=11, record=S.Record(traces=True, metrics=True))
  for a, b in zip(jax.tree.leaves(longer), jax.tree.leaves(mjx_run)):
    np.testing.assert_array_equal(a, b)


def test_noise_is_seeded_per_rollout_key(realistic, motion, mjx_run, plants):
  again = realistic.rollout(STABLE, motion, params=plants, key=11, record=S.Record(metrics=True))
  np.testing.assert_array_equal(again.reward, mjx_run.reward)
  other = realistic.rollout(STABLE, motion, params=plants, key=12, record=S.Record(metrics=True))
  assert np.all(other.reward != mjx_run.reward)


def test_the_payload_rides_from_the_grasp_on(realistic, motion):
  nom = realistic.nominal_params()
  light = dataclasses.replace(nom, payload=np.array(0.0))
  heavy = dataclasses.replace(nom, payload=np.array(0.3))
  g = STABLE[1:]
  a = realistic.rollout(g, motion, params=light, key=1, record=S.Record(traces=True))
  b = realistic.rollout(g, motion, params=heavy, key=1, record=S.Record(traces=True))
  k = int(motion.grasp[0])
  # the same until the grasp (float32 of two programs: to rounding), apart after it
  np.testing.assert_allclose(a.traces.qpos[0, :k - 1], b.traces.qpos[0, :k - 1], atol=1e-6)
  assert np.abs(a.traces.qpos[0, k + 50:] - b.traces.qpos[0, k + 50:]).max() > 1e-4


def test_realistic_and_ideal_differ_and_ideal_is_the_thesis_plant(realistic, simulator, thesis_traj):
  from helpers import GAINS

  from pidtune.sim.trajectory import plan

  assert simulator.sim.plant == "ideal"
  r = realistic.rollout(GAINS[:1], thesis_traj).reward
  i = simulator.rollout(GAINS[:1], thesis_traj).reward
  assert abs(r[0] - i[0]) > 1e-3 * abs(i[0])
  assert plan(realistic.arm, thesis_traj.apples).grasp.tolist() == thesis_traj.grasp.tolist()


def test_reward_fn_on_perturbed_plants_is_seeded_and_reduces_by_objective(realistic, motion):
  data = realistic.traj_data(motion)
  g = np.repeat(STABLE[1:], 4, axis=0).astype(np.float32)
  idx = np.zeros(4, np.int32)
  pert = S.Perturbations()
  mean = jax.jit(reward_fn(realistic, ("J1", "J2"), perturb=pert, samples=3, objective="mean"))
  p5 = jax.jit(reward_fn(realistic, ("J1", "J2"), perturb=pert, samples=3, objective="p5"))
  r1, c1 = mean(data, g, idx, jax.random.key(0))
  r2, _ = mean(data, g, idx, jax.random.key(0))
  r3, _ = mean(data, g, idx, jax.random.key(1))
  np.testing.assert_array_equal(r1, r2)
  assert np.all(np.asarray(r1) != np.asarray(r3))
  assert len(set(np.asarray(r1).tolist())) == 4  # each gain set on its own plants
  q, _ = p5(data, g, idx, jax.random.key(0))
  assert np.all(np.asarray(q) <= np.asarray(r1) + 1e-7)  # the 5th percentile of the same three plants
  assert not np.any(c1)


# --- the drives file and the fast motion -------------------------------------------------------

def test_fast_motion_keeps_the_drives_limits_and_is_shorter(realistic):
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.sim.trajectory import fast_limits, plan

  arm = realistic.arm
  slow = plan(arm, np.array([AA.THESIS_APPLE]))
  fast = plan(arm, np.array([AA.THESIS_APPLE]), S.TrajectorySettings(motion="fast"))
  vmax, amax, _ = fast_limits(arm)
  assert np.all(np.abs(fast.v_cmd).max(axis=(0, 1)) <= vmax + 1e-9)
  acc = np.abs(np.diff(fast.v_cmd, axis=1)).max(axis=(0, 1)) / fast.dt
  assert np.all(acc <= amax * 1.01)
  assert fast.duration[0] < 0.7 * slow.duration[0]  # measured 3.25 s against 5.49 s


def _drives_file(tmp_path, text):
  from pidtune.robots.apple_arm import ROBOT_FILE

  src = (ROBOT_FILE.parent / "drives.toml").read_text()
  p = tmp_path / "drives.toml"
  p.write_text(text(src))
  return p


@pytest.mark.parametrize("edit, needle", [
    (lambda s: s.replace("torque_bandwidth = 30.0", "torque_bandwidth = -30.0", 1), "torque_bandwidth must be > 0"),
    (lambda s: s.replace("sensor_delay = 1", "sensor_delay = 1.5"), "sensor_delay must be an integer"),
    (lambda s: s.replace('name = "J2"', 'name = "J7"'), "unknown joint"),
    (lambda s: s.replace("no_load_speed = 1.571\n", ""), "no_load_speed required"),
    (lambda s: s + "\n[extra]\n", "unknown section"),
    (lambda s: s.replace('name = "J1"', 'name = "J1"\ncalibrate = { friction = [0.6, 0.5] }'), "low < high"),
    (lambda s: s.replace('name = "J1"', 'name = "J1"\ncalibrate = { mass = [0.5, 2] }'), "calibrate must be a table"),
    (lambda s: s + '\n[[body]]\nname = "forearm"\nmass_scale = -1\n', "mass_scale must be > 0"),
    (lambda s: s + '\n[[body]]\nname = "forearm"\n', "exactly name"),
])
def test_bad_drives_file_refused_with_one_line(tmp_path, edit, needle):
  from pidtune.robots import apple_arm
  from pidtune.robots.drives import load_drives

  with pytest.raises(ValueError, match=needle) as err:
    load_drives(_drives_file(tmp_path, edit), apple_arm.robot().names)
  assert "drives.toml" in str(err.value)


def test_a_robot_without_drives_runs_only_the_ideal_plant():
  from pathlib import Path

  from pidtune.robots.robot import load_robot
  from pidtune.sim.rollout import Simulator

  three = load_robot(Path(__file__).resolve().parents[1] / "robots" / "three_link" / "three_link.toml")
  with pytest.raises(ValueError, match="has no drives file.*--plant ideal"):
    Simulator(S.SimSettings(plant="realistic"), arm=three.load())


def test_plant_delays_must_be_integers(realistic):
  p = dataclasses.replace(realistic.nominal_params(), sensor_delay=np.array(1.5))
  with pytest.raises(ValueError, match="sensor_delay must be integers"):
    p.check(realistic.full_arm.model, 7)
  PlantParams.nominal(realistic.full_arm.model, 7).check(realistic.full_arm.model, 7)


def test_the_payload_is_a_setting_on_both_plants(realistic, simulator, motion):
  """SimSettings.payload replaces the drives file's 0.2 kg; on the ideal plant it adds one; the
  rollout, the jitted reward and the C reference agree on it."""
  from pidtune.sim.rollout import Simulator

  heavy = Simulator(dataclasses.replace(realistic.sim, payload=0.3))
  assert float(heavy.nominal_params().payload) == 0.3 and float(realistic.nominal_params().payload) == 0.2
  p3 = dataclasses.replace(realistic.nominal_params(), payload=np.array(0.3))
  np.testing.assert_array_equal(heavy.rollout(STABLE, motion, key=2).reward,
                                realistic.rollout(STABLE, motion, params=p3, key=2).reward)
  ideal_heavy = Simulator(dataclasses.replace(simulator.sim, payload=0.3))
  r = ideal_heavy.rollout(STABLE[1:], motion, record=S.Record(traces=True))
  ref = closed_loop(ideal_heavy.arm, ideal_heavy.sim, _gains_all(ideal_heavy, STABLE[1]), motion.q_cmd[0],
                    motion.v_cmd[0], opts=Options(grasp=int(motion.grasp[0])))
  np.testing.assert_allclose(r.traces.q[0], ref["q"], atol=5e-4)
  assert abs(r.reward[0] - simulator.rollout(STABLE[1:], motion).reward[0]) > 1e-6
  data = ideal_heavy.traj_data(motion)
  fn = jax.jit(reward_fn(ideal_heavy, ("J1", "J2")))
  np.testing.assert_allclose(fn(data, STABLE[1:].astype(np.float32), np.zeros(1, np.int32))[0], r.reward, rtol=1e-5)


def test_a_drives_files_calibrate_box_is_the_one_calibrate_fits_in(tmp_path):
  """A drive's `calibrate = {KIND = [low, high]}` replaces that kind's default box; the others keep
  theirs (written back by `calibrated_drives`: tests/identify/test_bodies.py)."""
  from pidtune.identify.fit import BOUNDS, parameters
  from pidtune.robots import apple_arm
  from pidtune.robots.apple_arm import load_arm
  from pidtune.robots.drives import load_drives

  path = _drives_file(tmp_path, lambda s: s.replace('name = "J1"', 'name = "J1"\ncalibrate = { friction = [0.3, 0.7] }', 1))
  dr = load_drives(path, apple_arm.robot().names)
  pars = {p.name: p for p in parameters(load_arm(), dr, ("J1", "J2"))}
  assert (pars["J1.friction"].low, pars["J1.friction"].high) == (0.3, 0.7)
  _, lo, hi = BOUNDS["friction"]
  assert (pars["J2.friction"].low, pars["J2.friction"].high) == (lo * pars["J2.friction"].nominal, hi * pars["J2.friction"].nominal)


def test_a_drives_files_intervals_are_what_perturbed_plants_draw(tmp_path):
  """Intervals (`interval = {KIND = [low, high]}` per drive, `[[body]]` interval): every perturbed
  plant's value of that kind lies inside, 4096 draws reach within 2 % of both ends (log-uniform:
  the chance that all 4096 miss the outer 2 % of the log-range on one side is (1 - 0.02)^4096
  ~ 1e-36), the other joints' and kinds' draws are what they were without intervals."""
  import jax
  import mujoco

  from pidtune.robots import apple_arm
  from pidtune.robots.apple_arm import load_arm
  from pidtune.sim.rollout import Simulator

  # J1's shipped interval (its motor side's armature) gets two more kinds
  edit = lambda s: (s.replace('interval = { armature = [0.075, 0.3] }',
                              'interval = { armature = [0.075, 0.3], friction = [0.3, 0.5], stiffness = [40, 90] }', 1)
                    + '\n[[body]]\nname = "forearm"\nmass_scale = 1.1\ninterval = [1.0, 1.3]\n')
  drives = _drives_file(tmp_path, edit)
  src = apple_arm.robot()
  robot = dataclasses.replace(src, drives=drives)
  sim = S.SimSettings(plant="realistic")
  arm = load_arm(sim_dt=sim.sim_dt)
  calibrated = Simulator(sim, dataclasses.replace(arm, robot=robot))
  plain = Simulator(sim, arm)
  key = jax.random.key(5)
  p = jax.tree.map(np.asarray, calibrated.sample_plants(key, 4096, S.Perturbations()))
  q = jax.tree.map(np.asarray, plain.sample_plants(key, 4096, S.Perturbations()))
  j1, j2 = arm.index("J1"), arm.index("J2")
  fb = mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_BODY, "forearm")
  for got, lo, hi in ((p.friction_scale[:, j1] * arm.friction[j1], 0.3, 0.5), (p.stiffness[:, j1], 40.0, 90.0),
                      (p.mass_scale[:, fb], 1.0, 1.3)):
    assert np.all((got >= lo * (1 - 1e-6)) & (got <= hi * (1 + 1e-6)))
    r = np.log(hi / lo)
    assert np.log(got.min() / lo) < 0.02 * r and np.log(hi / got.max()) < 0.02 * r
  np.testing.assert_array_equal(p.friction_scale[:, j2], q.friction_scale[:, j2])
  np.testing.assert_array_equal(p.stiffness[:, j2], q.stiffness[:, j2])
  np.testing.assert_array_equal(np.delete(p.mass_scale, fb, 1), np.delete(q.mass_scale, fb, 1))
  np.testing.assert_array_equal(p.sensor_delay, q.sensor_delay)
