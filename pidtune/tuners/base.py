"""The tuner interface the run directory drives, and the ask/tell base of black-box tuners.

A tuner owns its state (a pytree with a PRNG `key` and an update counter `step`, checkpointed by
the run directory) and runs K updates per call, fused in one jitted `lax.scan`:

    state = tuner.init()
    state, metrics = tuner.run(state, data, idx_block)   # idx_block [K, B]: the motions per update
    gains = tuner.recommend(state, states)               # [N, J, 3]: its answer for N motions

`metrics` is an `UpdateMetrics`-like pytree `[K, ...]` with at least `reward_mean`, `reward_max`,
`crash_rate`, and the samples `gains [K, B, J, 3]`, `reward`, `crashed`, `idx` (every rollout is
kept, so the budget is counted in rollouts: B per update; `reward_mean`, `reward_max` and
`crash_rate` are over the update's candidates). `metric_fields` / `metric_row` give the
tuner's own columns of metrics.csv. The actor-critic (`tuners/a2c`) is a fused update of this
kind; a black-box tuner writes only `ask` and `tell` on `AskTell`, and `run` is built from them.
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
from flax import struct

from pidtune import settings as S

# reward_fn(data, gains [B, J, 3], idx [B], key) -> (reward [B], crashed [B]); data is a pytree of
# arrays, key seeds the plant (sensor noise, a randomised plant; see pidtune.problem.reward_fn).
RewardFn = Callable[[Any, jnp.ndarray, jnp.ndarray, jax.Array], tuple[jnp.ndarray, jnp.ndarray]]


@struct.dataclass
class BlackBoxMetrics:
  """One row per update; `[K, ...]` after `run`."""

  reward_mean: jnp.ndarray
  reward_max: jnp.ndarray
  crash_rate: jnp.ndarray
  best_reward: jnp.ndarray  # best non-crashed reward so far
  best_gains: jnp.ndarray  # [J, 3]
  gains: jnp.ndarray  # [B, J, 3]
  reward: jnp.ndarray  # [B]
  crashed: jnp.ndarray  # [B]
  idx: jnp.ndarray  # [B]


@struct.dataclass
class BestSoFar:
  gains: jnp.ndarray  # [J, 3]
  reward: jnp.ndarray  # scalar, -inf before any non-crashed sample


class AskTell:
  """Base of black-box tuners: subclasses write `init_tuner(key)`, `ask(state) -> (gains [P, J, 3],
  state)` and `tell(state, gains, reward, crashed) -> state`, all pure JAX. The run directory sees
  the interface above; the tuner state carries `best` (a `BestSoFar`), `key`, `step` and
  `plant_key` (the plant's noise and perturbations, one key per update folded from it).

  `per_candidate` m: each candidate gain set is scored on m motions of the update's batch (the
  mean reward; crashed if any crashes), so an update asks P = B / m candidates for its B rollouts.
  On a task of many motions (the multi-apple task) a candidate scored on one motion is ranked by
  how easy its motion was; m > 1 averages that out at the same budget in rollouts.

  Nothing seed-dependent is compiled into the jitted update (the seed enters through the state),
  so runs that differ only in the seed share one compiled program."""

  name = "black-box"
  #: the columns of a gain row (Kp, Ki, Kd and the controller's terms; set from the Problem)
  gain_names = S.GAIN_NAMES

  def __init__(self, joints, batch: int, reward_fn: RewardFn, low, high, seed: int = 0,
               per_candidate: int = 1):
    if per_candidate < 1 or batch % per_candidate:
      raise ValueError(f"per_candidate {per_candidate} must divide the batch {batch}")
    self.joints, self.reward_fn, self.seed = tuple(joints), reward_fn, seed
    self.per_candidate, self.batch = per_candidate, batch // per_candidate  # candidates per update
    self.low, self.high = jnp.asarray(low, jnp.float32), jnp.asarray(high, jnp.float32)  # [J, 3]
    self.run = jax.jit(self._run)

  @classmethod
  def create(cls, setup):
    """The tuner of a run (`pidtune.tuners.registry.Setup`): the gain box of its problem, its batch,
    seed and `per_candidate`."""
    return cls(*setup.box_args(), per_candidate=setup.cfg.per_candidate)

  # -- the interface ----------------------------------------------------------------------------

  def init(self):
    return self.init_tuner(jax.random.key(self.seed)).replace(plant_key=jax.random.key(self.seed + 1_000_003))

  def recommend(self, state, states):
    """The best gain set found so far, for every motion: `[N, J, 3]`."""
    return jnp.broadcast_to(state.best.gains, (len(states),) + state.best.gains.shape)

  def metric_fields(self, joints) -> list[str]:
    return (["step", "reward_mean", "reward_max", "crash_rate", "best_reward", "wall_s"]
            + [f"{j}.{k}" for j in joints for k in self.gain_names])

  def metric_row(self, m, i: int) -> dict:
    row = {"best_reward": m.best_reward[i]}
    row.update({f"{j}.{g}": m.best_gains[i, a, b] for a, j in enumerate(self.joints)
                for b, g in enumerate(self.gain_names)})
    return row

  def summary(self, state) -> dict:
    return {"best_reward_seen": float(state.best.reward)}

  # -- built from ask / tell --------------------------------------------------------------------

  def _score(self, data, gains, idx, key):
    """`((reward [P], crashed [P]), (gains, reward, crashed) [B] per rollout)` of P candidates
    on the update's B motions `idx` (`per_candidate` each)."""
    m = self.per_candidate
    g = jnp.repeat(gains, m, axis=0) if m > 1 else gains
    reward, crashed = self.reward_fn(data, g, idx, key)
    if m == 1:
      return (reward, crashed), (g, reward, crashed)
    return (reward.reshape(-1, m).mean(-1), crashed.reshape(-1, m).any(-1)), (g, reward, crashed)

  @staticmethod
  def _better(best: BestSoFar, gains, reward, crashed) -> BestSoFar:
    ok = jnp.where(crashed, -jnp.inf, reward)
    i = jnp.argmax(ok)
    better = ok[i] > best.reward
    return BestSoFar(gains=jnp.where(better, gains[i], best.gains), reward=jnp.where(better, ok[i], best.reward))

  def _update(self, data, state, idx):
    plant_key = jax.random.fold_in(state.plant_key, state.step)  # one per update
    gains, state = self.ask(state)
    (reward, crashed), rollouts = self._score(data, gains, idx, plant_key)
    state = self.tell(state, gains, reward, crashed)
    best = self._better(state.best, gains, reward, crashed)
    state = state.replace(best=best, step=state.step + 1)
    m = BlackBoxMetrics(reward_mean=reward.mean(), reward_max=reward.max(), crash_rate=crashed.mean(),
                        best_reward=best.reward, best_gains=best.gains, gains=rollouts[0],
                        reward=rollouts[1], crashed=rollouts[2], idx=idx)
    return state, m

  def _run(self, state, data, idx_block):
    return jax.lax.scan(lambda st, idx: self._update(data, st, idx), state, idx_block)

  def _best0(self) -> BestSoFar:
    return BestSoFar(gains=(self.low + self.high) / 2, reward=jnp.array(-jnp.inf, jnp.float32))
