"""Scrambled Sobol search in the gain box (`--tuner sobol`): the whole budget's design drawn once
(scipy's `qmc.Sobol`, host side, at construction) and handed out batch by batch inside the
jitted update, so B gain sets per update walk one low-discrepancy sequence. The design is part of
the state (checkpointed with it; a function of the seed and the budget), so the compiled update
does not depend on the seed. Resumes exactly."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from pidtune.tuners.base import AskTell, BestSoFar


@struct.dataclass
class SobolState:
  best: BestSoFar
  key: jax.Array
  step: jnp.ndarray
  design: jnp.ndarray  # [N, J, 3] in [0, 1]: the budget's points, in order
  plant_key: jax.Array | None = None  # set by AskTell.init


class SobolSearch(AskTell):
  name = "sobol"

  @classmethod
  def create(cls, setup):
    """The design sized to the run's budget (updates x batch rollouts)."""
    cfg = setup.cfg
    return cls(*setup.box_args(), per_candidate=cfg.per_candidate, budget=cfg.updates * cfg.agent.batch)

  def __init__(self, joints, batch: int, reward_fn, low, high, seed: int = 0, budget: int | None = None,
               per_candidate: int = 1):
    super().__init__(joints, batch, reward_fn, low, high, seed, per_candidate)
    batch = self.batch  # candidates per update
    budget = None if budget is None else -(-budget // per_candidate)
    from scipy.stats import qmc

    n = -(-(budget or batch) // batch) * batch  # whole updates
    shape = self.low.shape
    u = qmc.Sobol(d=int(np.prod(shape)), scramble=True, seed=seed).random(n)
    self.design = np.asarray(u.reshape((n,) + tuple(shape)), np.float32)

  def init_tuner(self, key) -> SobolState:
    return SobolState(best=self._best0(), key=key, step=jnp.array(0), design=jnp.asarray(self.design))

  def ask(self, state: SobolState):
    # past the budget the design starts over (a run asked for more updates than it was built for)
    start = (state.step * self.batch) % state.design.shape[0]
    u = jax.lax.dynamic_slice_in_dim(state.design, start, self.batch)
    return self.low + (self.high - self.low) * u, state

  def tell(self, state, gains, reward, crashed):
    return state  # nothing to learn: the best-so-far is kept by the base
