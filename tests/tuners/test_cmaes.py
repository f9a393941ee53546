"""CMA-ES behind the tuner interface: toy objectives with known optima, inside the box and on its
bounds (its run directory's resume: tests/tuners/test_resume.py)."""


import jax.numpy as jnp
import numpy as np
import pytest

from pidtune import gains as G
from pidtune.tuners.a2c.train import schedule
from pidtune.tuners.cmaes import CMAES


LOW, HIGH = G.bounds(("J1", "J2"))


def toy_at(target):
  def toy(data, gains, idx, key=None):
    r = -jnp.sum(((gains - target) / (HIGH - LOW)) ** 2, axis=(-1, -2))
    return r, r < -2.0
  return toy


@pytest.mark.parametrize("target, tol", [
    (np.array([[700.0, 0.3, 20.0], [250.0, 0.8, 60.0]]), 1e-3),  # inside the box
    (np.array([[1000.0, 1.0, 20.0], [250.0, 0.0, 100.0]]), 1e-3),  # four gains on a bound
])
def test_cmaes_finds_the_toy_optimum_within_its_budget(target, tol):
  tuner = CMAES(("J1", "J2"), 16, toy_at(target), LOW, HIGH, seed=0)
  state, m = tuner.run(tuner.init(), {}, schedule(1, 16, 0, 64, 0))  # 1024 rollouts
  g = np.asarray(tuner.recommend(state, np.zeros((1, 3))))[0]
  assert np.all(g >= LOW) and np.all(g <= HIGH)
  assert np.all(np.abs(g - target) / (HIGH - LOW) < tol), (g, target)
  best = np.maximum.accumulate(np.where(np.asarray(m.crashed), -np.inf, np.asarray(m.reward)).max(-1))
  np.testing.assert_array_equal(np.asarray(m.best_reward), best)


def test_the_controllers_terms_are_more_dimensions_of_the_same_box():
  """With back-calculation, velocity feed-forward and the derivative filter each joint's row has 6
  columns (`pidtune.settings.gain_names`): CMA-ES, random and Sobol search the [2, 6] box unchanged,
  answer inside it, and CMA-ES finds a toy optimum set in the new columns (within 1e-3 of each range)."""
  from pidtune.tuners.random_search import RandomSearch
  from pidtune.tuners.sobol import SobolSearch

  cols = ("ff_velocity_scale", "tracking_time_constant", "derivative_cutoff")
  low, high = G.bounds(("J1", "J2"), columns=cols)
  assert low.shape == (2, 6)
  target = np.array([[700.0, 0.3, 20.0, 12.0, 0.5, 40.0], [250.0, 0.8, 60.0, 3.0, 7.0, 150.0]])
  toy = lambda data, gains, idx, key=None: (-jnp.sum(((gains - target) / (high - low)) ** 2, axis=(-1, -2)),
                                            jnp.zeros(gains.shape[0], bool))
  tuner = CMAES(("J1", "J2"), 16, toy, low, high, seed=0)
  state, _ = tuner.run(tuner.init(), {}, schedule(1, 16, 0, 96, 0))
  g = np.asarray(tuner.recommend(state, np.zeros((1, 3))))[0]
  assert np.all(np.abs(g - target) / (high - low) < 1e-3), (g, target)
  for cls in (RandomSearch, SobolSearch):
    t = cls(("J1", "J2"), 16, toy, low, high, seed=0)
    st, m = t.run(t.init(), {}, schedule(1, 16, 0, 2, 0))
    s = np.asarray(m.gains)
    assert s.shape[-2:] == (2, 6) and np.all(s >= low.astype(np.float32)) and np.all(s <= high.astype(np.float32))
