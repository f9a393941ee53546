"""CMA-ES in the normalised gain box (`--tuner cmaes`), with evosax's `CMA_ES`: it runs inside the
jitted update like the actor-critic (ask, the batch's rollouts, tell in one `lax.scan` step), so
a run's whole budget is one program. The `cmaes` package is the plain numpy reference; evosax was
chosen because a host-side optimiser would leave jit once per generation.

Search space: x in R^(3J), the gains `low + (high - low) * clip(x, 0, 1)`, starting at the box's
middle with a step of 0.3 (a third of every range, the usual CMA-ES start). A sample outside the
box is scored at its clipped gains plus the squared distance to the box, so the distribution is
pulled back inside rather than piling up on a bound. Population = the batch (B rollouts per
generation). evosax minimises: the fitness is -reward (a crash: +3)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from pidtune.tuners.base import AskTell, BestSoFar

#: The initial step in the normalised box.
STD_INIT = 0.3


@struct.dataclass
class CMAState:
  best: BestSoFar
  key: jax.Array
  step: jnp.ndarray
  es: object  # evosax's CMA_ES State
  x: jnp.ndarray  # [B, 3J] the last generation, in the normalised box (tell needs it)
  plant_key: jax.Array | None = None  # set by AskTell.init


class CMAES(AskTell):
  name = "cmaes"

  def __init__(self, joints, batch: int, reward_fn, low, high, seed: int = 0, per_candidate: int = 1):
    super().__init__(joints, batch, reward_fn, low, high, seed, per_candidate)
    from evosax.algorithms import CMA_ES

    self.dim = int(self.low.size)
    self.es = CMA_ES(population_size=self.batch, solution=jnp.zeros(self.dim))
    self.params = self.es.default_params.replace(std_init=STD_INIT)

  def init_tuner(self, key) -> CMAState:
    key, k = jax.random.split(key)
    es = self.es.init(k, jnp.full(self.dim, 0.5), self.params)
    return CMAState(best=self._best0(), key=key, step=jnp.array(0), es=es,
                    x=jnp.zeros((self.batch, self.dim)))

  def _gains(self, x):
    u = jnp.clip(x, 0.0, 1.0).reshape((-1,) + self.low.shape)
    return self.low + (self.high - self.low) * u

  def ask(self, state: CMAState):
    key, k = jax.random.split(state.key)
    x, es = self.es.ask(k, state.es, self.params)
    return self._gains(x), state.replace(key=key, es=es, x=x)

  def tell(self, state: CMAState, gains, reward, crashed):
    key, k = jax.random.split(state.key)
    outside = jnp.sum((state.x - jnp.clip(state.x, 0.0, 1.0)) ** 2, axis=-1)
    fitness = -reward + outside
    es, _ = self.es.tell(k, state.x, fitness, state.es, self.params)
    return state.replace(key=key, es=es)
