"""Contextual CMA-ES on a toy with a known per-motion optimum: the optimum's gains an affine map
of each motion's features (inside the box), so the tuner must recover that map, and on motions it
never saw beat the best one fixed gain set (whose regret the toy makes known)."""

import jax.numpy as jnp
import numpy as np

from pidtune import gains as G
from pidtune.tuners.a2c import agent as A
from pidtune.tuners.a2c.train import schedule
from pidtune.tuners.cmaes import CMAES
from pidtune.tuners.contextual import Context, ContextualCMAES

LOW, HIGH = (np.asarray(b, np.float64) for b in G.bounds(("J1", "J2")))
SPAN = HIGH - LOW
RNG = np.random.default_rng(0)
B0 = RNG.uniform(0.35, 0.65, (2, 3))  # the map at the workspace's middle, in the unit box
W0 = RNG.uniform(-0.15, 0.15, (2, 3, 3))  # its slopes per scaled coordinate: u stays inside (0, 1)
TRAIN = np.column_stack([RNG.uniform(-0.5, 0.5, 40), RNG.uniform(0.5, 0.75, 40), np.full(40, 0.5)])
TEST = np.column_stack([RNG.uniform(-0.5, 0.5, 30), RNG.uniform(0.5, 0.75, 30), np.full(30, 0.5)])


def optimum(apples):
  """`[N, J, 3]` the toy's optimal gains at each apple."""
  f = np.asarray(A.scale_apples(jnp.asarray(apples, jnp.float32)), np.float64)
  return LOW + SPAN * (B0 + np.einsum("jgf,nf->njg", W0, f))


OPT = jnp.asarray(optimum(TRAIN), jnp.float32)


def toy(data, gains, idx, key=None):
  r = -jnp.sum(((gains - OPT[idx]) / jnp.asarray(SPAN, jnp.float32)) ** 2, axis=(-1, -2))
  return r, jnp.zeros(r.shape, bool)


def test_contextual_cmaes_recovers_a_known_map_and_beats_a_fixed_set_on_unseen_motions():
  """12,800 rollouts each (200 updates of 64: 16 candidates x 4 motions; a 24-dimensional search).
  The worst gain's error, measured under XLA's default flags / pidtune's tuned flags (as the
  tests run): at 48 updates 26 % off; at 150 1.7 % / 3.7 %, where the float32 rounding of the two
  compiles alone moves it across the 3 % line; at 200 0.21 % / 0.35 %; at 300 0.02 % / 0.08 %. The
  recovered map's gains on 30 unseen apples within 3 % of each range of the optimum;
  the best fixed set (CMA-ES at the same budget) cannot follow the map: its regret is the spread
  of the optimum over the apples, more than 5x the contextual tuner's."""
  idx = schedule(len(TRAIN), 64, 0, 200, 0)
  ctx = ContextualCMAES(("J1", "J2"), 64, toy, LOW, HIGH, seed=0, per_candidate=4, context=Context(TRAIN))
  state, m = ctx.run(ctx.init(), {}, idx)
  g = np.asarray(ctx.recommend(state, TEST), np.float64)
  err = np.abs(g - optimum(TEST)) / SPAN
  assert err.max() < 0.03, err.max()
  regret = lambda gains: np.sum(((gains - optimum(TEST)) / SPAN) ** 2, axis=(-1, -2))
  fixed = CMAES(("J1", "J2"), 64, toy, LOW, HIGH, seed=0, per_candidate=4)
  fs, _ = fixed.run(fixed.init(), {}, idx)
  gf = np.asarray(fixed.recommend(fs, TEST), np.float64)
  assert np.median(regret(gf)) > 5 * np.median(regret(g)), (np.median(regret(gf)), np.median(regret(g)))
  assert np.all(np.asarray(m.best_reward)[1:] >= np.asarray(m.best_reward)[:-1])  # best-so-far never drops


def test_the_two_phases_recover_the_map_from_the_best_fixed_set():
  """As a run uses it (`create`: phase 1, b alone, for half the updates): 300 updates, 150 of them
  fixed, recover the map to within 3 % of each range (0.7 % measured); after phase 1 the best
  candidate is a fixed set (every motion the same gains) at least as good as CMA-ES's at the same
  updates would find, and the phase-1 search uses its own 6-dimensional learning rates."""
  idx = schedule(len(TRAIN), 64, 0, 300, 0)
  ctx = ContextualCMAES(("J1", "J2"), 64, toy, LOW, HIGH, seed=0, per_candidate=4,
                        context=Context(TRAIN, fixed_updates=150))
  half, _ = ctx.run(ctx.init(), {}, idx[:150])
  g_half = np.asarray(ctx.recommend(half, TEST))
  np.testing.assert_array_equal(g_half, np.broadcast_to(g_half[:1], g_half.shape))  # phase 1: a fixed set
  assert float(ctx.es_fixed.params.c_mu) > 5 * float(ctx.es.params.c_mu)  # 6 dims learn faster than 24
  state, _ = ctx.run(half, {}, idx[150:])
  err = np.abs(np.asarray(ctx.recommend(state, TEST), np.float64) - optimum(TEST)) / SPAN
  assert err.max() < 0.03, err.max()


def test_a_map_with_zero_slopes_gives_every_motion_the_same_gains():
  ctx = ContextualCMAES(("J1", "J2"), 8, toy, LOW, HIGH, context=Context(TRAIN))
  g = np.asarray(ctx.recommend(ctx.init(), TEST))
  np.testing.assert_allclose(g, np.broadcast_to((LOW + HIGH) / 2, g.shape), rtol=1e-6)
