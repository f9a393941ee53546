"""Contextual CMA-ES (`--tuner ccmaes`): per-motion gains without reinforcement learning.

A gain schedule over the task's features: each motion's gains are an affine map of its features
f (the apple scaled to [-1, 1] over the workspace, or a task's scaled targets),

    u(f) = clip(b + W f, 0, 1),    gains = low + (high - low) * u        (per gain, in the box)

and CMA-ES (evosax's, in the jitted update like `--tuner cmaes`) searches the map's parameters
theta = (b [G], W [G, F]) directly, scoring each candidate map on the update's motions: with
`per_candidate` m, each of the P = B / m candidates is rolled out on m of the batch's motions
at the gains its map gives each (the mean reward; crashed if any crashes). Where the actor-critic
learns the same kind of map from a policy gradient, this searches it as a black box with the
tracking reward as fitness, so a crash's -3 only ranks a candidate last (CMA-ES uses ranks).

Two phases in one jitted program. **Phase 1** (the first `fixed_updates`, default half the run's
updates): CMA-ES over b alone (W = 0: `--tuner cmaes` on the same box, from its middle with a step
of 0.3), so the map starts from the best fixed set the budget can find. **Phase 2**: CMA-ES over
the whole map (b, W), started at phase 1's mean with W = 0 and phase 1's final step (at least
`MAP_STD_MIN`). Searched from the first update instead, the 18 slope coordinates are nearly inert
while b is still far off, and evosax's CMA-ES in 24 dimensions learns its covariance about 10x
slower than in 6 (c_mu 0.009 against 0.089): on the realistic plant's
multi-apple task that search sat at -0.218 held-out after 4,096 rollouts where `cmaes` reached
-0.024, and -0.172 after 16,384 where `cmaes` reached -0.015 (measured, 2026-12-17, the first
verdict run; slopes started smaller, at a quarter, did no better: -0.161 at 4,096).

A sample whose b or whose u before the clip leaves [0, 1] is penalised by the squared distance
(averaged over its motions), so the distribution stays inside. The recommendation: the best
candidate map seen (by its training mean), phase 1's best fixed set included.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from pidtune.tuners.base import AskTell, BestSoFar, BlackBoxMetrics
from pidtune.tuners.cmaes import outside

#: Phase 2's first step at least this (in the unit box and per scaled coordinate of a slope):
#: phase 1 ends converged on the best fixed set (its step 1e-3 and less on a smooth objective), a
#: step from which the slopes never grew (the toy's map not recovered in 150 updates, measured).
MAP_STD_MIN = 0.1


@struct.dataclass
class ContextState:
  best: BestSoFar  # gains at the mean feature (the metrics' columns), reward: the best map's
  best_theta: jnp.ndarray  # [D] the best map seen
  key: jax.Array
  step: jnp.ndarray
  es: object  # phase 2's CMA-ES over the map [D]
  x: jnp.ndarray  # [P, D] the last generation (phase 1: b with W = 0)
  es_fixed: object = None  # phase 1's CMA-ES over b [G]
  plant_key: jax.Array | None = None


class Context(NamedTuple):
  """What the contextual tuner conditions on: `states` `[N, S]` the training motions' states
  (apples, or a task's features); `featurize`: states -> features in [-1, 1] (None: apples scaled
  over the thesis workspace); `fixed_updates`: phase 1's updates (0: the map from the first
  update)."""

  states: Any
  featurize: Any = None
  fixed_updates: int = 0


class ContextualCMAES(AskTell):
  name = "ccmaes"

  def __init__(self, joints, batch: int, reward_fn, low, high, seed: int = 0, per_candidate: int = 1,
               context: Context | None = None):
    """`context`: the training motions' states and phase 1's length (`Context`)."""
    super().__init__(joints, batch, reward_fn, low, high, seed, per_candidate)
    from pidtune.tuners.a2c import agent as A
    from pidtune.tuners.cmaes import BoxES

    if context is None:
      raise ValueError("the contextual tuner needs the motions' states")
    states, featurize, fixed_updates = context.states, context.featurize, context.fixed_updates
    self.featurize = A.scale_apples if featurize is None else featurize
    self.features = jnp.asarray(self.featurize(jnp.asarray(states, jnp.float32)), jnp.float32)
    self.G, self.F = int(self.low.size), int(self.features.shape[-1])
    self.dim = self.G * (1 + self.F)
    self.es = BoxES(self.batch, self.dim)
    self.es_fixed = BoxES(self.batch, self.G)  # its own: evosax derives CMA-ES's learning rates from the dimension
    self.fixed_updates = int(fixed_updates)
    self.mean_feature = self.features.mean(0)

  @classmethod
  def create(cls, setup):
    return cls(*setup.box_args(), per_candidate=setup.cfg.per_candidate,
               context=Context(setup.states, setup.featurize, setup.cfg.updates // 2))

  def theta0(self) -> jnp.ndarray:
    return jnp.concatenate([jnp.full(self.G, 0.5), jnp.zeros(self.G * self.F)])

  def unit(self, theta, feats):
    """The map's u before the clip: theta `[..., D]`, feats `[..., F]` -> `[..., G]`."""
    b = theta[..., : self.G]
    W = theta[..., self.G:].reshape(theta.shape[:-1] + (self.G, self.F))
    return b + jnp.einsum("...gf,...f->...g", W, feats)

  def gains(self, theta, feats):
    """Gains `[..., J, 3]` of map(s) theta at features feats (broadcast)."""
    u = jnp.clip(self.unit(theta, feats), 0.0, 1.0)
    return (self.low.reshape(-1) + (self.high - self.low).reshape(-1) * u).reshape(u.shape[:-1] + self.low.shape)

  def init_tuner(self, key) -> ContextState:
    key, k, k1 = jax.random.split(key, 3)
    es = self.es.init(k, self.theta0())
    t0 = self.theta0()
    return ContextState(best=BestSoFar(gains=self.gains(t0, self.mean_feature),
                                       reward=jnp.array(-jnp.inf, jnp.float32)),
                        best_theta=t0, key=key, step=jnp.array(0), es=es, x=jnp.zeros((self.batch, self.dim)),
                        es_fixed=self.es_fixed.init(k1, t0[: self.G]))

  def recommend(self, state: ContextState, states):
    """The best map's gains `[N, J, 3]` for N motions' states (featurised as the training motions')."""
    return self.gains(state.best_theta, jnp.asarray(self.featurize(jnp.asarray(states, jnp.float32)), jnp.float32))

  def _update(self, data, state: ContextState, idx):
    m = self.per_candidate
    plant_key = jax.random.fold_in(state.plant_key, state.step)
    key, k_ask, k_tell, k_init = jax.random.split(state.key, 4)
    fixed = state.step < self.fixed_updates

    def ask_fixed(_):
      xb, esf = self.es_fixed.ask(k_ask, state.es_fixed)  # [P, G]
      return jnp.concatenate([xb, jnp.zeros((xb.shape[0], self.dim - self.G))], -1), esf, state.es

    def ask_map(_):
      # phase 2 starts at phase 1's mean with W = 0 and phase 1's step (a run with no phase 1: its own start)
      start = self.es.init(k_init, jnp.concatenate([state.es_fixed.mean, jnp.zeros(self.dim - self.G)]),
                           std=jnp.maximum(state.es_fixed.std, MAP_STD_MIN))
      es0 = jax.tree.map(lambda a, b: jnp.where(state.step == self.fixed_updates, a, b), start, state.es) \
          if self.fixed_updates else state.es
      xm, es = self.es.ask(k_ask, es0)
      return xm, state.es_fixed, es

    x, es_fixed, es = jax.lax.cond(fixed, ask_fixed, ask_map, None)  # x [P, D]
    th = jnp.repeat(x, m, axis=0)  # [B, D]: candidate p on motions p*m .. p*m+m-1
    f = self.features[idx]
    g = self.gains(th, f)
    reward, crashed = self.reward_fn(data, g, idx, plant_key)
    r_c, c_c = reward.reshape(-1, m).mean(-1), crashed.reshape(-1, m).any(-1)
    u = self.unit(th, f)
    # the map's gains outside the box, and its offsets b (not its slopes W) outside the box
    fit = -r_c + jnp.sum((u - jnp.clip(u, 0, 1)) ** 2, -1).reshape(-1, m).mean(-1)
    pen = outside(x[:, : self.G])
    es_fixed, es = jax.lax.cond(
        fixed, lambda _: (self.es_fixed.tell(k_tell, es_fixed, x[:, : self.G], fit, pen), es),
        lambda _: (es_fixed, self.es.tell(k_tell, es, x, fit, pen)), None)
    ok = jnp.where(c_c, -jnp.inf, r_c)
    i = jnp.argmax(ok)
    better = ok[i] > state.best.reward
    theta = jnp.where(better, x[i], state.best_theta)
    best = BestSoFar(gains=self.gains(theta, self.mean_feature), reward=jnp.where(better, ok[i], state.best.reward))
    state = state.replace(best=best, best_theta=theta, key=key, es=es, es_fixed=es_fixed, x=x, step=state.step + 1)
    return state, BlackBoxMetrics(reward_mean=r_c.mean(), reward_max=r_c.max(), crash_rate=c_c.mean(),
                                  best_reward=best.reward, best_gains=best.gains, gains=g, reward=reward,
                                  crashed=crashed, idx=idx)
