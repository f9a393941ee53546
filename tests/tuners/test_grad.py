"""Gradient ascent: the rollout's gradient against central finite differences of the forward
rollout (ideal plant), and the tuner on toy objectives with a known optimum, crashes and NaN
gradients (its run directory: tests/tuners/test_resume.py)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from helpers import APPLE, FAST
from pidtune import gains as G
from pidtune.problem import reward_fn
from pidtune.tuners.a2c.train import schedule
from pidtune.tuners.grad import GradAscent

LOW, HIGH = G.bounds(("J1", "J2"))
TARGET = np.array([[700.0, 0.3, 20.0], [250.0, 0.8, 60.0]])


def test_rollout_gradient_matches_finite_differences(simulator):
  from pidtune.sim.trajectory import plan

  traj = plan(simulator.arm, np.array([APPLE]), FAST, simulator.sim.ctrl_dt)
  data = simulator.traj_data(traj)
  idx = jnp.zeros(2, int)
  fwd = jax.jit(lambda g: reward_fn(simulator, ("J1", "J2"))(data, g, idx)[0])
  grad_fn = reward_fn(simulator, ("J1", "J2"), remat=True)
  vg = jax.jit(jax.value_and_grad(lambda g: grad_fn(data, g, idx)[0].sum()))
  g0 = jnp.array([[[300.0, 0.5, 20.0], [200.0, 0.5, 5.0]], [[80.0, 0.2, 2.0], [60.0, 0.9, 1.0]]])
  value, grad = vg(g0)
  # the checkpointed (segmented) loop computes the same rewards as the plain scan
  np.testing.assert_allclose(float(value), float(fwd(g0).sum()), rtol=1e-6)
  for joint, gain, h in [(0, 0, 1.0), (1, 0, 1.0), (0, 2, 0.1), (1, 2, 0.1), (0, 1, 0.05)]:
    e = jnp.zeros_like(g0).at[:, joint, gain].set(h)
    fd = (fwd(g0 + e) - fwd(g0 - e)) / (2 * h)
    np.testing.assert_allclose(np.asarray(grad[:, joint, gain]), np.asarray(fd), rtol=0.05, atol=1e-7)


def test_checkpointed_rollout_on_the_realistic_plant_is_the_plain_scan(realistic):
  """The plant path's segmented loop pads its per-step inputs (the step index, a reading offset)
  right: it once padded the absent offset with the step index, so every gradient rollout on the
  realistic (or a perturbed) plant read its encoder k rad off at step k and crashed. Same program
  but for the checkpoints: the rewards agree to float32 rounding, amplified where the two compiled
  programs' last-ulp difference moves an encoder reading across a rounding boundary: one count in
  the HEBI module's per-tick derivative (Kd x 0.38 mrad / 1 ms) then stays in the loop. Measured
  9e-6 and 6.5e-4 relative on the two sets below (1e-6 before J1/J2 ran on their modules, with
  the host's 500 Hz PID); bound 2e-3. The bug this guards against crashed every rollout."""
  from pidtune.sim.trajectory import plan

  traj = plan(realistic.arm, np.array([APPLE]), FAST, realistic.sim.ctrl_dt)
  data, idx = realistic.traj_data(traj), jnp.zeros(2, int)
  # gain sets inside the HEBI module's stable region (the position gains of `pidtune tune`'s
  # recommendations, Ki per tick): a set that saturates the PWM bang-bang (Ki 1 per tick, Kd 40)
  # makes the loop amplify the two programs' float32 rounding past 1e-6 (measured 1.8 %)
  g0 = jnp.array([[[60.0, 0.002, 0.0], [60.0, 0.002, 0.0]], [[75.6, 0.0018, 0.79], [110.0, 0.0005, 0.78]]])
  plain = jax.jit(reward_fn(realistic, ("J1", "J2")))(data, g0, idx, jax.random.key(3))
  remat = jax.jit(reward_fn(realistic, ("J1", "J2"), remat=True))(data, g0, idx, jax.random.key(3))
  assert not np.any(np.asarray(plain[1]))
  np.testing.assert_array_equal(np.asarray(remat[1]), np.asarray(plain[1]))
  np.testing.assert_allclose(np.asarray(remat[0]), np.asarray(plain[0]), rtol=2e-3)


@jax.custom_jvp
def _nan_slope(x, bad):
  return x


# the value is x; the derivative NaN where `bad`: a finite reward with a non-finite gradient
_nan_slope.defjvp(lambda p, t: (p[0], t[0] * jnp.where(p[1], jnp.nan, 1.0)))


def toy(data, gains, idx, key=None):
  """A quadratic with its optimum at TARGET; J1 Kp > 950 crashes; J2 Kd > 80 gives a NaN gradient."""
  u = (gains - TARGET) / (HIGH - LOW)
  r = -jnp.sum(u ** 2, axis=(-1, -2))
  r = _nan_slope(r, gains[:, 1, 2] > 80.0)
  crashed = gains[:, 0, 0] > 950.0
  return jnp.where(crashed, -3.0, r), crashed


def test_grad_ascent_finds_the_toy_optimum_and_counts_crashes_and_nan_gradients():
  tuner = GradAscent(("J1", "J2"), 32, toy, LOW, HIGH, seed=1)
  state, m = tuner.run(tuner.init(), {}, schedule(1, 32, 0, 100, 0))
  g = np.asarray(tuner.recommend(state, np.zeros((1, 3))))[0]
  assert np.all(np.abs(g - TARGET) / (HIGH - LOW) < 0.01), g
  s = tuner.summary(state)
  # uniform starts: ~5 % of chains start in the crash region, ~20 % in the NaN one
  assert s["crashed_grads"] > 0 and s["nonfinite_grads"] > 0
  assert int(np.asarray(m.bad_grads)[-1]) == s["crashed_grads"] + s["nonfinite_grads"]
  assert np.all(np.isfinite(np.asarray(state.x))) and np.all((np.asarray(state.x) >= 0) & (np.asarray(state.x) <= 1))


@pytest.mark.parametrize("per_candidate", [4])
def test_grad_ascent_scores_each_chain_on_several_motions(per_candidate):
  """A toy whose optimum depends on the motion (idx): the chains find the mean optimum."""
  shift = jnp.array([-0.1, 0.1, -0.05, 0.05])

  def per_motion(data, gains, idx, key=None):
    u = (gains - TARGET) / (HIGH - LOW) - shift[idx][:, None, None]
    r = -jnp.sum(u ** 2, axis=(-1, -2))
    return r, jnp.zeros_like(r, bool)

  tuner = GradAscent(("J1", "J2"), 16, per_motion, LOW, HIGH, seed=0, per_candidate=per_candidate)
  idx = np.tile(np.arange(4), (100, 4))  # every candidate sees the 4 motions each update
  state, m = tuner.run(tuner.init(), {}, idx)
  assert tuner.batch == 4 and np.asarray(m.gains).shape == (100, 16, 2, 3)
  g = np.asarray(tuner.recommend(state, np.zeros((1, 3))))[0]
  assert np.all(np.abs(g - TARGET) / (HIGH - LOW) < 0.01), g
