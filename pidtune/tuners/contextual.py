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

Start: b at the box's middle, W = 0 (every motion the same gains), a step of 0.3 as `cmaes`; a
sample whose b or whose u before the clip leaves [0, 1] is penalised by the squared distance
(averaged over its motions), so the distribution stays inside. With W held at 0 this is `cmaes`
on the same box. The recommendation: the best candidate map seen (by its training mean).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from pidtune.tuners.base import AskTell, BestSoFar, BlackBoxMetrics
from pidtune.tuners.cmaes import STD_INIT


@struct.dataclass
class ContextState:
  best: BestSoFar  # gains at the mean feature (the metrics' columns), reward: the best map's
  best_theta: jnp.ndarray  # [D] the best map seen
  key: jax.Array
  step: jnp.ndarray
  es: object
  x: jnp.ndarray  # [P, D] the last generation
  plant_key: jax.Array | None = None


class ContextualCMAES(AskTell):
  name = "ccmaes"

  def __init__(self, joints, batch: int, reward_fn, low, high, seed: int = 0, per_candidate: int = 1,
               states=None, featurize=None):
    """`states` `[N, S]`: the training motions' states (apples, or a task's features);
    `featurize`: states -> features in [-1, 1] (default: apples scaled over the thesis workspace)."""
    super().__init__(joints, batch, reward_fn, low, high, seed, per_candidate)
    from evosax.algorithms import CMA_ES

    from pidtune.tuners.a2c import agent as A

    if states is None:
      raise ValueError("the contextual tuner needs the motions' states")
    self.featurize = A.scale_apples if featurize is None else featurize
    self.features = jnp.asarray(self.featurize(jnp.asarray(states, jnp.float32)), jnp.float32)
    self.G, self.F = int(self.low.size), int(self.features.shape[-1])
    self.dim = self.G * (1 + self.F)
    self.es = CMA_ES(population_size=self.batch, solution=jnp.zeros(self.dim))
    self.params = self.es.default_params.replace(std_init=STD_INIT)
    self.mean_feature = self.features.mean(0)

  @classmethod
  def create(cls, setup):
    return cls(*setup.box_args(), per_candidate=setup.cfg.per_candidate, states=setup.states,
               featurize=setup.featurize)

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
    key, k = jax.random.split(key)
    es = self.es.init(k, self.theta0(), self.params)
    t0 = self.theta0()
    return ContextState(best=BestSoFar(gains=self.gains(t0, self.mean_feature),
                                       reward=jnp.array(-jnp.inf, jnp.float32)),
                        best_theta=t0, key=key, step=jnp.array(0), es=es, x=jnp.zeros((self.batch, self.dim)))

  def recommend(self, state: ContextState, states):
    """The best map's gains `[N, J, 3]` for N motions' states (featurised as the training motions')."""
    return self.gains(state.best_theta, jnp.asarray(self.featurize(jnp.asarray(states, jnp.float32)), jnp.float32))

  def _update(self, data, state: ContextState, idx):
    m = self.per_candidate
    plant_key = jax.random.fold_in(state.plant_key, state.step)
    key, k_ask, k_tell = jax.random.split(state.key, 3)
    x, es = self.es.ask(k_ask, state.es, self.params)  # [P, D]
    th = jnp.repeat(x, m, axis=0)  # [B, D]: candidate p on motions p*m .. p*m+m-1
    f = self.features[idx]
    g = self.gains(th, f)
    reward, crashed = self.reward_fn(data, g, idx, plant_key)
    r_c, c_c = reward.reshape(-1, m).mean(-1), crashed.reshape(-1, m).any(-1)
    u = self.unit(th, f)
    outside = (jnp.sum((u - jnp.clip(u, 0, 1)) ** 2, -1).reshape(-1, m).mean(-1)
               + jnp.sum((x[:, : self.G] - jnp.clip(x[:, : self.G], 0, 1)) ** 2, -1))
    es, _ = self.es.tell(k_tell, x, -r_c + outside, es, self.params)
    ok = jnp.where(c_c, -jnp.inf, r_c)
    i = jnp.argmax(ok)
    better = ok[i] > state.best.reward
    theta = jnp.where(better, x[i], state.best_theta)
    best = BestSoFar(gains=self.gains(theta, self.mean_feature), reward=jnp.where(better, ok[i], state.best.reward))
    state = state.replace(best=best, best_theta=theta, key=key, es=es, x=x, step=state.step + 1)
    return state, BlackBoxMetrics(reward_mean=r_c.mean(), reward_max=r_c.max(), crash_rate=c_c.mean(),
                                  best_reward=best.reward, best_gains=best.gains, gains=g, reward=reward,
                                  crashed=crashed, idx=idx)
