"""Gradient ascent on the reward through the differentiable MJX rollout (`--tuner grad`).

B chains, each a gain set x in the normalised box [0, 1]^(3J), start uniformly at random; every
update differentiates the batch's rewards with respect to x (`jax.value_and_grad` of a rollout
whose control loop runs under `jax.checkpoint`, `pidtune.problem.reward_fn(remat=True)`: memory grows
as sqrt(T)), takes one Adam step per chain (optax, one optimiser state per chain) and projects
back into the box. The rewards the gradient pass computes are the samples: the best-so-far is
kept as for every tuner.

Two failures are handled and counted (metrics `bad_grads`, result.json `crashed_grads`,
`nonfinite_grads`):
- a crashed rollout scores the constant crash reward, whose gradient is zero: the chain learns
  nothing there, so it restarts at a fresh uniform point with a fresh Adam state;
- a finite reward with a non-finite gradient (aggressive derivative gains, a chattering loop):
  the step is skipped for that chain (its gradient zeroed), the chain stays where it is.

Learning rate: Adam's step is about `LR` of a gain's range per update whatever the reward's
scale, so 0.05 crosses the box in 20 updates; a budget of a few hundred updates then has room
to converge. Not tuned on the leaderboard's tasks.

Cost: a gradient evaluation costs several forward rollouts of the same batch (measured by
`experiments/leaderboard.py`, which converts the budget; `pidtune train` counts updates x B)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from pidtune import settings as S
from pidtune.tuners.base import AskTell, BestSoFar, BlackBoxMetrics

#: Adam's learning rate in the normalised box (see the module docstring).
LR = 0.05


@struct.dataclass
class GradState:
  best: BestSoFar
  key: jax.Array
  step: jnp.ndarray
  x: jnp.ndarray  # [B, 3J] the chains, in the normalised box
  opt: object  # optax Adam state per chain (leaves [B, ...])
  crashed_grads: jnp.ndarray  # chain updates lost to a crash (restarted)
  nonfinite_grads: jnp.ndarray  # chain updates skipped for a non-finite gradient
  plant_key: jax.Array | None = None  # set by AskTell.init


@struct.dataclass
class GradMetrics(BlackBoxMetrics):
  bad_grads: jnp.ndarray = 0  # crashed + non-finite so far


class GradAscent(AskTell):
  name = "grad"

  def __init__(self, joints, batch: int, reward_fn, low, high, seed: int = 0, per_candidate: int = 1,
               lr: float = LR):
    """`reward_fn` must be differentiable in the gains (`pidtune.problem.reward_fn(remat=True)`);
    `batch / per_candidate` chains, each scored (and differentiated) on `per_candidate` motions."""
    self.dim = int(np.size(low))
    self.tx = optax.adam(lr)
    super().__init__(joints, batch, reward_fn, low, high, seed, per_candidate)

  def _gains(self, x):
    return self.low + (self.high - self.low) * x.reshape((-1,) + self.low.shape)

  def init_tuner(self, key) -> GradState:
    key, k = jax.random.split(key)
    x = jax.random.uniform(k, (self.batch, self.dim))
    return GradState(best=self._best0(), key=key, step=jnp.array(0), x=x,
                     opt=jax.vmap(self.tx.init)(x), crashed_grads=jnp.array(0),
                     nonfinite_grads=jnp.array(0))

  def metric_fields(self, joints) -> list[str]:
    f = super().metric_fields(joints)
    return f[:5] + ["bad_grads"] + f[5:]

  def metric_row(self, m, i: int) -> dict:
    return {**super().metric_row(m, i), "bad_grads": m.bad_grads[i]}

  def summary(self, state: GradState) -> dict:
    return {**super().summary(state), "crashed_grads": int(state.crashed_grads),
            "nonfinite_grads": int(state.nonfinite_grads)}

  def _update(self, data, state: GradState, idx):
    plant_key = jax.random.fold_in(state.plant_key, state.step)

    def total(x):
      (reward, crashed), rollouts = self._score(data, self._gains(x), idx, plant_key)
      return reward.sum(), (reward, crashed, rollouts)

    (_, (reward, crashed, rollouts)), g = jax.value_and_grad(total, has_aux=True)(state.x)
    nonfinite = ~crashed & ~jnp.all(jnp.isfinite(g), axis=-1)
    g = jnp.where((crashed | nonfinite)[:, None], 0.0, g)
    upd, opt = jax.vmap(self.tx.update)(-g, state.opt)  # ascent
    x = jnp.clip(optax.apply_updates(state.x, upd), 0.0, 1.0)
    key, k = jax.random.split(state.key)
    fresh = jax.random.uniform(k, x.shape)
    x = jnp.where(crashed[:, None], fresh, x)  # a crashed chain restarts
    opt = jax.tree.map(lambda new, o: jnp.where(crashed.reshape((-1,) + (1,) * (o.ndim - 1)), new, o),
                       jax.vmap(self.tx.init)(fresh), opt)
    gains = self._gains(state.x)
    best = self._better(state.best, gains, reward, crashed)
    state = state.replace(best=best, key=key, step=state.step + 1, x=x, opt=opt,
                          crashed_grads=state.crashed_grads + crashed.sum(),
                          nonfinite_grads=state.nonfinite_grads + nonfinite.sum())
    m = GradMetrics(reward_mean=reward.mean(), reward_max=reward.max(), crash_rate=crashed.mean(),
                    best_reward=best.reward, best_gains=best.gains, gains=rollouts[0],
                    reward=rollouts[1], crashed=rollouts[2], idx=idx, bad_grads=state.crashed_grads + state.nonfinite_grads)
    return state, m
