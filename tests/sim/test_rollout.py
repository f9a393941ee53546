"""The batched MJX rollout against C MuJoCo, the reward against scipy, crashes, determinism."""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from pidtune import settings as S
from pidtune.problem import reward_fn
from pidtune.robots.apple_arm import constants as AA
from pidtune.sim.reference import closed_loop
from pidtune.sim.reward import spline_integral

from helpers import GAINS, PARITY_ATOL, gains_all as _gains_all


@pytest.mark.parametrize("i", [0, 1])
def test_mjx_matches_c_mujoco(simulator, thesis_traj, traced, i):
  ref = closed_loop(simulator.arm, simulator.sim, _gains_all(simulator, GAINS[i]),
                    thesis_traj.q_cmd[0], thesis_traj.v_cmd[0])
  np.testing.assert_allclose(traced.traces.q[i], ref["q"], atol=PARITY_ATOL, err_msg="q")
  np.testing.assert_allclose(traced.traces.qpos[i], ref["qpos"], atol=PARITY_ATOL, err_msg="qpos")


def test_mjx_matches_c_with_substeps(thesis_traj):
  """ctrl_dt = 2 sim_dt: torque and friction held over both physics steps."""
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan

  sim = Simulator(S.SimSettings(sim_dt=0.001, ctrl_dt=0.002, plant="ideal"))
  assert sim.substeps == 2
  traj = plan(sim.arm, AA.THESIS_APPLE, ctrl_dt=0.002)
  short = traj.head(600)
  res = sim.rollout(GAINS[1], short, record=S.Record(traces=True))
  ref = closed_loop(sim.arm, sim.sim, _gains_all(sim, GAINS[1]), short.q_cmd[0], short.v_cmd[0])
  np.testing.assert_allclose(res.traces.q[0], ref["q"], atol=PARITY_ATOL, err_msg="q")


def test_reward_matches_scipy_spline(traced, thesis_traj):
  n = thesis_traj.mask[0].sum()
  t = thesis_traj.t[:n]
  for i in range(len(GAINS)):
    e = np.abs(traced.traces.q_cmd[i, :n, 1:3] - traced.traces.q[i, :n, 1:3]).astype(np.float64)
    ref = [spline_integral(t, e[:, j]) for j in range(2)]
    np.testing.assert_allclose(traced.joint_error[i], ref, rtol=1e-3, err_msg=f"gain set {i}")
    np.testing.assert_allclose(traced.reward[i], -sum(ref), rtol=1e-3)


def test_results_are_finite_and_stable_gains_do_not_crash(traced):
  assert not traced.crashed.any()
  assert np.all(np.isfinite(traced.reward)) and np.all(traced.reward < 0)
  # the thesis' finding: high Kp, low Kd tracks far better than the baseline
  assert traced.reward[1] > 5 * traced.reward[0]


def test_unstable_gains_crash_with_crash_reward(simulator, thesis_traj):
  # Wrist Kd = 100 Nm s/rad on ~2e-3 kg m^2: Kd dt / I ~ 100 >> 2, a saturated limit cycle.
  # J1 with zero gains cannot follow the motion at all.
  g = np.array([[[15.0, 0.0, 1.0], [20.0, 0.5, 100.0]], [[0.0, 0.0, 0.0], [20.0, 0.5, 0.2]]])
  res = simulator.rollout(g, thesis_traj, ("J1", "wrist"))
  assert res.crashed.all()
  np.testing.assert_array_equal(res.reward, S.SimSettings.crash_reward)
  assert np.all(np.isfinite(res.joint_error))


def test_deterministic(simulator, thesis_traj, traced):
  again = simulator.rollout(GAINS, thesis_traj, ("J1", "J2"), record=S.Record(traces=True))
  np.testing.assert_array_equal(again.reward, traced.reward)
  np.testing.assert_array_equal(again.traces.q, traced.traces.q)


def test_chunking_gives_the_same_rewards(thesis_traj, traced):
  from pidtune.sim.rollout import Simulator

  small = Simulator(dataclasses.replace(S.SimSettings(plant="ideal"), chunk_size=3))
  res = small.rollout(GAINS, thesis_traj)
  np.testing.assert_allclose(res.reward, traced.reward, rtol=1e-6)


@pytest.mark.parametrize("gains, needle", [
    (GAINS[:, :1], r"shape \[B, 2, 3\]"),
    (np.full((1, 2, 3), np.nan), r"J1.Kp of set 0 is nan; allowed range \[0, 1000\]"),
    (np.array([[[15, -1, 1], [30, 0, 1]]]), r"J1.Ki of set 0 is -1.0; allowed range \[0, 1\]"),
    (np.array([[[15, 0, 1], [30, 0, 101]]]), r"J2.Kd of set 0 is 101.0; allowed range \[0, 100\]"),
])
def test_bad_gains_refused(simulator, thesis_traj, gains, needle):
  with pytest.raises(ValueError, match=needle):
    simulator.rollout(gains, thesis_traj)


def test_bad_joint_and_batch_mismatch(simulator, thesis_traj, arm):
  with pytest.raises(ValueError, match="unknown joint 'J3'"):
    simulator.rollout(GAINS[:1, :1], thesis_traj, ("J3",))
  from pidtune.sim.trajectory import plan

  two = plan(arm, [[0.0, 0.6, 0.5], [0.1, 0.6, 0.5]])
  with pytest.raises(ValueError, match="4 gain sets for 2 trajectories"):
    simulator.rollout(GAINS, two)


def test_trace_replays_open_loop_in_c(tmp_path, simulator):
  """The trace file alone reproduces the motion in plain C MuJoCo."""
  from pidtune.sim.evaluate import evaluate, save_trace

  ev = evaluate(AA.THESIS_APPLE, GAINS, ("J1", "J2"), simulator, traces=True)
  save_trace(tmp_path / "t.npz", simulator, ev, i=1)
  z = np.load(tmp_path / "t.npz")
  m = mujoco.MjModel.from_xml_path(str(z["model_path"]))
  m.opt.timestep = S.SimSettings.sim_dt
  d = mujoco.MjData(m)
  d.qpos[:], d.qvel[:] = z["qpos0"], z["qvel0"]
  qpos = []
  for ctrl, f in zip(z["ctrl"], z["qfrc_applied"]):
    d.ctrl[:], d.qfrc_applied[:] = ctrl, f
    for _ in range(int(z["substeps"])):
      mujoco.mj_step(m, d)
    qpos.append(d.qpos.copy())
  np.testing.assert_allclose(np.array(qpos), z["qpos"], atol=PARITY_ATOL, err_msg="replayed qpos")
  assert list(z["joint_names"]) == ["rail", "shoulder", "elbow", "wrist", "gripper_roll",
                                    "finger_left", "finger_right"]
  assert z["gains"].shape == (7, 3) and z["q"].shape == z["q_cmd"].shape == (len(z["t"]), 7)


def test_training_batch_larger_than_a_chunk_is_simulated_in_chunks(simulator, thesis_traj):
  """B > chunk_size goes through `lax.map` over chunks (memory bounded by the chunk), with the
  rewards of the one-shot batch: elementwise the same program, so equal to float32 rounding."""
  from pidtune.sim.rollout import Simulator

  small = Simulator(dataclasses.replace(simulator.sim, chunk_size=3), arm=simulator.arm)
  data = simulator.traj_data(thesis_traj.head(400))
  gains = jnp.asarray(np.concatenate([GAINS, GAINS[:1]]), jnp.float32)  # B = 5: chunks 3 + 2 (padded)
  idx = jnp.zeros(5, jnp.int32)
  r_one, c_one = jax.jit(reward_fn(simulator, ("J1", "J2")))(data, gains, idx)
  jaxpr = jax.make_jaxpr(reward_fn(small, ("J1", "J2")))(data, gains, idx)
  assert "scan" in str(jaxpr) and "length=2" in str(jaxpr)  # lax.map: a scan over 2 chunks
  r_ch, c_ch = jax.jit(reward_fn(small, ("J1", "J2")))(data, gains, idx)
  np.testing.assert_allclose(np.asarray(r_ch), np.asarray(r_one), rtol=1e-5)
  np.testing.assert_array_equal(np.asarray(c_ch), np.asarray(c_one))
