"""Uniform random search in the gain box: the simplest honest baseline a tuner must beat.

Each update draws B gain sets uniformly in every tuned gain's range; the recommendation is the
best non-crashed set seen. Fused in the same jitted scan as the actor-critic.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from pidtune.tuners.base import AskTell, BestSoFar


@struct.dataclass
class RandomState:
  best: BestSoFar
  key: jax.Array
  step: jnp.ndarray
  plant_key: jax.Array | None = None  # set by AskTell.init


class RandomSearch(AskTell):
  name = "random"

  def init_tuner(self, key) -> RandomState:
    return RandomState(best=self._best0(), key=key, step=jnp.array(0))

  def ask(self, state: RandomState):
    key, k = jax.random.split(state.key)
    u = jax.random.uniform(k, (self.batch,) + self.low.shape)
    return self.low + (self.high - self.low) * u, state.replace(key=key)

  def tell(self, state, gains, reward, crashed):
    return state  # nothing to learn: the best-so-far is kept by the base
