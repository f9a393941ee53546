"""The policy, the losses and the update, on toy rewards (no simulator)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.stats import norm

from pidtune import gains as G
from pidtune.tuners.a2c import agent as A
from pidtune.tuners.a2c.train import AgentSettings, Trainer, schedule

LOW, HIGH = A.gain_bounds(*G.bounds(("J1", "J2")))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1e4, 1e4), min_size=6, max_size=6))
def test_squash_maps_every_sample_into_range(x):
  g = np.asarray(A.squash(jnp.asarray(x, jnp.float32), LOW, HIGH))
  assert np.all(g >= np.asarray(LOW)) and np.all(g <= np.asarray(HIGH))


def test_unsquash_inverts_squash():
  g = jnp.array([800.0, 0.3, 5.0, 15.0, 0.01, 99.0])
  np.testing.assert_allclose(A.squash(A.unsquash(g, LOW, HIGH), LOW, HIGH), g, rtol=1e-4)


def test_the_log_scale_maps_a_step_to_a_factor_and_inverts():
  """`scale="log"`: the box's top at sigmoid 1, 10^-4 of the span at sigmoid 0, and equal steps of
  sigmoid(x) equal factors of the gain (written from the definition g = low + span 10^(-4 (1 - p)));
  `unsquash` inverts it (rtol 1e-4: float32 through log10 and the logit)."""
  p = jnp.array([0.0, 0.25, 0.5, 0.75, 1.0])
  x = jnp.log(jnp.clip(p, 1e-7, 1 - 1e-7)) - jnp.log1p(-jnp.clip(p, 1e-7, 1 - 1e-7))
  g = np.asarray(A.squash(x[:, None], LOW[0], HIGH[0], "log"))[:, 0]  # Kp over [0, 1000]
  np.testing.assert_allclose(g, 1000.0 * 10.0 ** (-4 * (1 - np.asarray(p))), rtol=1e-4)
  np.testing.assert_allclose(g[2] / g[1], g[3] / g[2], rtol=1e-4)
  gains = jnp.array([800.0, 0.3, 5.0, 15.0, 0.01, 99.0])
  back = A.squash(A.unsquash(gains, LOW, HIGH, "log"), LOW, HIGH, "log")
  np.testing.assert_allclose(back, gains, rtol=1e-4)


def test_log_prob_matches_scipy():
  rng = np.random.default_rng(0)
  x, mu = rng.normal(size=(5, 6)), rng.normal(size=(5, 6))
  sigma = rng.uniform(0.1, 2.0, size=(5, 6))
  ref = norm.logpdf(x, mu, sigma).sum(-1)
  np.testing.assert_allclose(A.log_prob(jnp.asarray(x), jnp.asarray(mu), jnp.asarray(sigma)), ref,
                             rtol=1e-5)


# A toy reward with a known optimum: Kp at 80 % of its range, Ki at 20 %, Kd at 10 % (both joints).
TARGET = jnp.array([800.0, 0.2, 10.0, 800.0, 0.2, 10.0])


def toy_reward(data, gains, idx, key=None):
  g = gains.reshape(gains.shape[0], -1)
  r = -jnp.sum(((g - TARGET) / (HIGH - LOW)) ** 2, axis=-1)
  return r + data["nan"][idx], jnp.zeros(r.shape, bool)


APPLES = np.array([[0.0, 0.625, 0.5], [0.3, 0.7, 0.5]])
DATA = {"nan": jnp.zeros(2)}


@pytest.fixture(scope="module")
def toy_trainer():
  return Trainer(AgentSettings(batch=32, lr_actor=3e-3, lr_critic=3e-3, init_sigma=0.5),
                 toy_reward, APPLES)


def test_actor_moves_towards_optimum_and_critic_to_mean_reward(toy_trainer):
  tr = toy_trainer
  st0 = tr.init()
  g0 = np.asarray(tr.policy_mean(st0, APPLES))
  state, m = tr.run(st0, DATA, schedule(2, 32, 0, 300, 0))
  g1 = np.asarray(tr.policy_mean(state, APPLES))
  span = np.asarray(HIGH - LOW).reshape(2, 3)
  d0 = np.abs((g0 - np.asarray(TARGET).reshape(2, 3)) / span).mean()
  d1 = np.abs((g1 - np.asarray(TARGET).reshape(2, 3)) / span).mean()
  assert d1 < 0.5 * d0, (d0, d1)
  assert m.reward_mean[-20:].mean() > m.reward_mean[:20].mean()
  # the critic tracks the batch's mean reward
  from flax import nnx

  v = nnx.merge(tr.critic_def, state.critic)(A.scale_apples(jnp.asarray(APPLES)))
  np.testing.assert_allclose(np.asarray(v).mean(), m.reward_mean[-20:].mean(), atol=0.05)


def test_nan_reward_leaves_parameters_unchanged_and_is_counted(toy_trainer):
  tr = toy_trainer
  st0 = tr.init()
  nan_data = {"nan": jnp.array([jnp.nan, 0.0])}
  idx = np.zeros((1, 32), np.int32)
  state, m = tr.run(st0, nan_data, idx)
  assert int(state.skipped) == 1 and int(m.skipped[0]) == 1
  for a, b in zip(jax.tree.leaves(st0.actor) + jax.tree.leaves(st0.critic),
                  jax.tree.leaves(state.actor) + jax.tree.leaves(state.critic)):
    np.testing.assert_array_equal(a, b)
  # and a finite batch afterwards does update
  state2, _ = tr.run(state, DATA, idx)
  assert int(state2.skipped) == 1
  assert any(not np.array_equal(a, b) for a, b in zip(jax.tree.leaves(state.actor), jax.tree.leaves(state2.actor)))


def test_schedule_walks_shuffled_epochs():
  s = schedule(10, 4, 0, 5, seed=3)  # 20 draws = two epochs of 10
  flat = s.reshape(-1)
  assert sorted(flat[:10]) == list(range(10)) and sorted(flat[10:]) == list(range(10))
  assert not np.array_equal(flat[:10], flat[10:])
  np.testing.assert_array_equal(schedule(10, 4, 2, 3, seed=3), s[2:])  # depends on the step alone


@pytest.mark.parametrize("kw, needle", [
    ({"batch": -1}, "batch must be an integer >= 1"),
    ({"joints": ("J1", "J7")}, "unknown joint 'J7'"),
    ({"lr_actor": float("nan")}, "lr_actor must be finite and > 0"),
    ({"init_gains": ((15.0, 0.0, 1.0), (30.0, 2.0, 1.0))}, r"J2.Ki of set 0 is 2.0; allowed range \[0, 1\]"),
    ({"advantage": "clipped"}, "advantage must be raw or normalized"),
    ({"advantage": "normalized", "batch": 1}, "needs batch >= 2"),
])
def test_bad_agent_settings_refused(kw, needle):
  with pytest.raises(ValueError, match=needle):
    AgentSettings(**kw).validate()



def test_normalized_advantages_against_a_hand_computation():
  """The actor loss with `normalize`: mean(-log pi(x|s) * (delta - mean) / std) with delta = r - V(s),
  written out in numpy from the networks' own outputs (1e-5: float32); the critic's loss is the
  same either way."""
  from flax import nnx

  actor = A.Actor(6, nnx.Rngs(0), hidden=16, init_sigma=0.5)
  critic = A.Critic(nnx.Rngs(1), hidden=16)
  s = jnp.asarray(A.scale_apples(jnp.asarray(np.tile(APPLES, (2, 1)), jnp.float32)))
  x = jnp.asarray(np.random.default_rng(0).normal(size=(4, 6)), jnp.float32)
  r = jnp.array([-0.1, -0.12, -3.0, -0.09], jnp.float32)
  a_raw, c_raw, _ = A.losses(actor, critic, s, x, r)
  a_n, c_n, delta = A.losses(actor, critic, s, x, r, normalize=True)
  mu, sigma = (np.asarray(t, np.float64) for t in actor(s))
  d = np.asarray(r, np.float64) - np.asarray(critic(s), np.float64)
  lp = norm.logpdf(np.asarray(x, np.float64), mu, sigma).sum(-1)
  np.testing.assert_allclose(a_n, np.mean(-lp * (d - d.mean()) / d.std()), rtol=1e-5)
  np.testing.assert_allclose(a_raw, np.mean(-lp * d), rtol=1e-5)
  assert float(c_n) == float(c_raw)


def test_spread_floor_holds_when_the_network_drives_it_to_zero():
  """`sigma_floor`: softplus(raw) + floor, so a spread pushed to -inf before the softplus is the floor."""
  from flax import nnx

  actor = A.Actor(6, nnx.Rngs(0), hidden=8, init_sigma=0.5, sigma_floor=0.05)
  actor.net.l3.bias[...] = actor.net.l3.bias[...].at[6:].set(-1e4)
  _, sigma = actor(jnp.zeros((2, 3)))
  np.testing.assert_allclose(np.asarray(sigma), 0.05, rtol=1e-6)
  _, sigma0 = A.Actor(6, nnx.Rngs(0), hidden=8, init_sigma=0.5, sigma_floor=0.05)(jnp.zeros((1, 3)))
  np.testing.assert_allclose(np.asarray(sigma0), 0.5, rtol=1e-5)  # the start spread is init_sigma still


def test_keep_best_recommends_the_best_checked_policy_and_stops_on_patience():
  """A run of two blocks on the toy: one check per block on the policy mean. A policy moved away
  from the optimum scores worse at the next check and is not recommended; `done` once `patience`
  checks bring nothing better. The score is the toy's reward at the policy's mean (validation
  rollouts of the training motions in turn), computed here by hand."""
  tr = Trainer(AgentSettings(batch=8, lr_actor=3e-3, lr_critic=3e-3, init_sigma=0.5, keep_best=True,
                             validation=4, patience=2), toy_reward, APPLES)
  st = tr.init()
  st, _ = tr.run(st, DATA, schedule(2, 8, 0, 3, 0))
  g0 = np.asarray(tr.policy_mean(st, APPLES))
  want = float(np.mean(toy_reward(DATA, jnp.asarray(g0[[0, 1, 0, 1]]), jnp.array([0, 1, 0, 1]))[0]))
  assert int(st.best.checks) == 1 and float(st.best.score) == pytest.approx(want, rel=1e-5)
  # push the actor's mean far from the optimum (every gain to its lower bound), then check again
  bad = jax.tree.map(lambda x: x, st.actor)
  bad["net"]["l3"]["bias"][...] = bad["net"]["l3"]["bias"][...].at[:6].set(-20.0)
  st_bad = st.replace(actor=bad)
  st2, _ = tr.run(st_bad, DATA, schedule(2, 8, 3, 1, 0))
  assert int(st2.best.checks) == 2 and int(st2.best.since) == 1 and not tr.done(st2)
  np.testing.assert_allclose(np.asarray(tr.recommend(st2, APPLES)), g0, rtol=1e-6)  # the kept one
  assert np.all(np.asarray(tr.policy_mean(st2, APPLES)) < g0)  # the live one is the bad one
  st3, _ = tr.run(st2, DATA, schedule(2, 8, 4, 1, 0))
  assert int(st3.best.since) == 2 and tr.done(st3) and tr.summary(st3)["stopped_early"]


@pytest.mark.parametrize("kw, needle", [
    ({"sigma_floor": 0.0}, "sigma_floor must be > 0"),
    ({"sigma_floor": 2.0}, "below init_sigma"),
    ({"patience": 3}, "needs keep_best"),
    ({"keep_best": True, "validation": 0}, "validation must be an integer >= 1"),
])
def test_bad_learner_settings_refused(kw, needle):
  with pytest.raises(ValueError, match=needle):
    AgentSettings(**kw).validate()


def test_runs_that_differ_only_in_the_seed_share_one_compiled_update():
  """The seed enters through the state and the validation key argument, never as a constant of the
  jitted update: the programs two seeds lower to are the same text (so a second seed, or a resumed
  run's, loads the first one's compiled program from the cache instead of compiling its own);
  the validation rewards still differ with the seed's keys (a toy whose reward reads the key)."""
  def noisy(data, gains, idx, key):
    r, c = toy_reward(data, gains, idx)
    return r + jax.random.normal(key, r.shape), c

  def lowered(seed):
    tr = Trainer(AgentSettings(batch=8, lr_actor=3e-3, lr_critic=3e-3, keep_best=True, validation=4,
                               seed=seed), noisy, APPLES)
    st = tr.init()
    idx = schedule(2, 8, 0, 2, seed)
    return tr._run_jit.lower(st, DATA, idx, tr._val_key).as_text(), float(tr.run(st, DATA, idx)[0].best.score)

  (text0, score0), (text1, score1) = lowered(0), lowered(1)
  assert text0 == text1
  assert score0 != score1
