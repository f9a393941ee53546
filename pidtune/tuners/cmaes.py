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


class BoxES:
  """evosax's CMA-ES in the normalised box [0, 1]^dim: the one wrapper every CMA-ES of pidtune
  runs (`--tuner cmaes`, the contextual map's, `pidtune tune`'s, the leaderboard's oracle). Its
  start: `x0` (default the box's middle) with a step of `std` (default `STD_INIT`); `tell` adds to
  the fitness (minimised) the squared distance of each sample to the box, so the distribution is
  pulled back inside rather than piling up on a bound. Pure: jit, vmap and scan as evosax's."""

  def __init__(self, popsize: int, dim: int, std: float = STD_INIT):
    from evosax.algorithms import CMA_ES

    self.dim = int(dim)
    self.es = CMA_ES(population_size=int(popsize), solution=jnp.zeros(self.dim))
    self.params = self.es.default_params.replace(std_init=std)

  def init(self, key, x0=None, std=None):
    """The state at `x0` (`[dim]`; default the middle), its step `std` (default the wrapper's)."""
    x0 = jnp.full(self.dim, 0.5) if x0 is None else jnp.asarray(x0, jnp.float32)
    return self.es.init(key, x0, self.params if std is None else self.params.replace(std_init=std))

  def ask(self, key, state):
    """`(x [popsize, dim], state)`: the generation's samples."""
    return self.es.ask(key, state, self.params)

  def tell(self, key, state, x, fitness, penalty=None):
    """The state after the samples `x` scored `fitness` (`[popsize]`, lower better) plus
    `penalty` (default their squared distance to the box, `outside(x)`)."""
    return self.es.tell(key, x, fitness + (outside(x) if penalty is None else penalty), state, self.params)[0]


def outside(x):
  """`[...]`: each sample's squared distance to the box [0, 1]^dim (its last axis)."""
  return jnp.sum((x - jnp.clip(x, 0.0, 1.0)) ** 2, axis=-1)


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
    self.dim = int(self.low.size)
    self.es = BoxES(self.batch, self.dim)

  def init_tuner(self, key) -> CMAState:
    key, k = jax.random.split(key)
    es = self.es.init(k)
    return CMAState(best=self._best0(), key=key, step=jnp.array(0), es=es,
                    x=jnp.zeros((self.batch, self.dim)))

  def _gains(self, x):
    u = jnp.clip(x, 0.0, 1.0).reshape((-1,) + self.low.shape)
    return self.low + (self.high - self.low) * u

  def ask(self, state: CMAState):
    key, k = jax.random.split(state.key)
    x, es = self.es.ask(k, state.es)
    return self._gains(x), state.replace(key=key, es=es, x=x)

  def tell(self, state: CMAState, gains, reward, crashed):
    key, k = jax.random.split(state.key)
    return state.replace(key=key, es=self.es.tell(k, state.es, state.x, -reward))
