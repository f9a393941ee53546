"""Batched one-step A2C: the whole update -- sample B gain sets, roll them out, step both
optimisers -- is one jitted function, and `Trainer.run` scans K of them between logging points."""

from __future__ import annotations

import functools
from typing import Any, Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import nnx, struct

from pidtune import gains as G, settings as S
from pidtune.tuners.a2c.settings import AgentSettings  # noqa: F401  (re-exported: the learner's settings)
from pidtune.tuners.a2c import agent as A

# reward_fn(data, gains [B, J, 3], idx [B], key) -> (reward [B], crashed [B]); data is a pytree of arrays.
RewardFn = Callable[[Any, jnp.ndarray, jnp.ndarray], tuple[jnp.ndarray, jnp.ndarray]]


@struct.dataclass
class TrainState:
  actor: Any  # nnx.State of the actor's Params
  critic: Any
  actor_opt: Any
  critic_opt: Any
  key: jax.Array
  step: jnp.ndarray  # updates done
  skipped: jnp.ndarray  # updates skipped for a non-finite loss or gradient
  best: Any = None  # `Kept` with AgentSettings.keep_best, else None


@struct.dataclass
class Kept:
  """The best policy by the validation score (`AgentSettings.keep_best`): its actor, its score
  (mean reward over the validation rollouts), the checks since it was found and the checks done."""

  actor: Any
  score: jnp.ndarray
  since: jnp.ndarray
  checks: jnp.ndarray


@struct.dataclass
class UpdateMetrics:
  """One row per update; `[K, ...]` after `Trainer.run`."""

  reward_mean: jnp.ndarray
  reward_max: jnp.ndarray
  crash_rate: jnp.ndarray
  skipped: jnp.ndarray
  actor_loss: jnp.ndarray
  critic_loss: jnp.ndarray
  policy_gains: jnp.ndarray  # [J, 3] squash(mu) averaged over the batch
  gains: jnp.ndarray  # [B, J, 3] the samples
  reward: jnp.ndarray  # [B]
  crashed: jnp.ndarray  # [B]
  idx: jnp.ndarray  # [B] apple indices


def _optimizer(lr: float, clip: float) -> optax.GradientTransformation:
  # apply_if_finite: an update whose gradient has a NaN/inf is dropped (thesis 5.2.2), never applied.
  return optax.apply_if_finite(optax.chain(optax.clip_by_global_norm(clip), optax.adam(lr)),
                               max_consecutive_errors=1_000_000)


def _finite(tree) -> jnp.ndarray:
  return jnp.all(jnp.array([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(tree)]))


class Trainer:
  """Owns the network definitions and the jitted update; all mutable state is a `TrainState`."""

  @classmethod
  def create(cls, setup):
    """The run's actor-critic (`pidtune.tuners.registry.Setup`): its agent settings, the motions'
    states, the problem's robot (its gain ranges)."""
    return cls(setup.cfg.agent, setup.reward_fn, setup.states, robot=setup.problem.robot,
               featurize=setup.featurize, box=setup.problem.bounds())

  #: the columns of a gain row (Kp, Ki, Kd and the controller's terms; set from the Problem)
  gain_names = S.GAIN_NAMES

  def __init__(self, settings: AgentSettings, reward_fn: RewardFn, apples: np.ndarray, robot=None,
               featurize=None, box=None):
    """`apples [N, F]`: the training set's states (apples, or any task's features); `featurize`:
    states -> the networks' input in [-1, 1] (default: apples scaled over the thesis workspace);
    `robot`: whose gain ranges bound the policy (a `Robot` or `Arm`; default the thesis arm)."""
    settings.validate(robot)
    self.settings = settings
    self.reward_fn = reward_fn
    self.n_joints = len(settings.joints)
    box = G.bounds(settings.joints, robot) if box is None else box  # (low, high) [J, G]
    self.n_cols = box[0].shape[-1]  # Kp, Ki, Kd and the controller's term columns
    self.n_gains = self.n_cols * self.n_joints
    self.low, self.high = A.gain_bounds(*box)
    self.featurize = A.scale_apples if featurize is None else featurize
    self.states = jnp.asarray(self.featurize(jnp.asarray(apples, jnp.float32)), jnp.float32)  # [N, F]
    self.n_features = self.states.shape[-1]
    self.tx_actor = _optimizer(settings.lr_actor, settings.clip_norm)
    self.tx_critic = _optimizer(settings.lr_critic, settings.clip_norm)
    actor, critic = self._modules(jax.random.key(settings.seed))
    self.actor_def, _ = nnx.split(actor)
    self.critic_def, _ = nnx.split(critic)
    # The validation's noise key enters as an argument, not a constant: nothing seed-dependent is
    # compiled into the update (as for the black-box tuners), so runs that differ only in the seed
    # share one compiled program (a new seed cost a whole compile of the update: ~12 s here).
    self._val_key = jax.random.key(settings.seed + 2_000_003)
    self._run_jit = jax.jit(self._run)
    self.policy_mean = jax.jit(self._policy_mean)

  def run(self, state: TrainState, data, idx_block):
    """K updates on `idx_block [K, B]` (jitted; `_run`), then the validation check (keep_best)."""
    return self._run_jit(state, data, idx_block, self._val_key)

  def _modules(self, key):
    k_actor, k_critic = jax.random.split(key)
    s = self.settings
    init_mean = None if s.init_gains is None else A.unsquash(
        jnp.asarray(s.init_gains, jnp.float32).reshape(-1), self.low, self.high, s.scale)
    actor = A.Actor(self.n_gains, nnx.Rngs(k_actor), s.hidden, init_mean, s.init_sigma,
                    n_features=self.n_features, sigma_floor=s.sigma_floor)
    critic = A.Critic(nnx.Rngs(k_critic), s.hidden, n_features=self.n_features)
    return actor, critic

  def init(self) -> TrainState:
    key = jax.random.key(self.settings.seed)
    actor, critic = self._modules(key)
    a, c = nnx.state(actor), nnx.state(critic)
    best = None
    if self.settings.keep_best:
      best = Kept(actor=a, score=jnp.array(-jnp.inf, jnp.float32), since=jnp.array(0), checks=jnp.array(0))
    return TrainState(actor=a, critic=c, actor_opt=self.tx_actor.init(a),
                      critic_opt=self.tx_critic.init(c), key=jax.random.fold_in(key, 1),
                      step=jnp.array(0), skipped=jnp.array(0), best=best)

  # ---- the tuner interface of `pidtune.tuners.base` ----------------------------------------

  name = "a2c"

  def recommend(self, state: TrainState, states):
    """The policy's mean gains `[N, J, 3]` for N motions' states (apples or task features): the
    best policy by the validation score with `keep_best`, else the last."""
    if state.best is not None:
      state = state.replace(actor=state.best.actor)
    return self.policy_mean(state, states)

  def done(self, state: TrainState) -> bool:
    """Early stopping: `patience` checks without a better validation score."""
    p = self.settings.patience
    return bool(p and state.best is not None and int(state.best.since) >= p)

  def metric_fields(self, joints) -> list[str]:
    return (["step", "reward_mean", "reward_max", "crash_rate", "skipped_updates", "actor_loss",
             "critic_loss", "wall_s"] + [f"{j}.{k}" for j in joints for k in self.gain_names])

  def metric_row(self, m, i: int) -> dict:
    row = {"skipped_updates": m.skipped[i], "actor_loss": m.actor_loss[i], "critic_loss": m.critic_loss[i]}
    row.update({f"{j}.{g}": m.policy_gains[i, a, b] for a, j in enumerate(self.settings.joints)
                for b, g in enumerate(self.gain_names)})
    return row

  def summary(self, state: TrainState) -> dict:
    out = {"skipped_updates": int(state.skipped)}
    if state.best is not None:
      out.update(validation_best=float(state.best.score), validation_checks=int(state.best.checks),
                 validation_since_best=int(state.best.since), stopped_early=self.done(state))
    return out

  def _policy_mean(self, state: TrainState, apples):
    """Gains `[N, J, 3]` at the policy's mean for apples `[N, 3]`."""
    mu, _ = nnx.merge(self.actor_def, state.actor)(
        jnp.asarray(self.featurize(jnp.asarray(apples, jnp.float32)), jnp.float32))
    return A.squash(mu, self.low, self.high, self.settings.scale).reshape(-1, self.n_joints, self.n_cols)

  def _update(self, data, state: TrainState, idx):
    key, k_eps = jax.random.split(state.key)
    s = self.states[idx]
    mu, sigma = nnx.merge(self.actor_def, state.actor)(s)
    x = jax.lax.stop_gradient(mu + sigma * jax.random.normal(k_eps, mu.shape))
    gains = A.squash(x, self.low, self.high, self.settings.scale).reshape(-1, self.n_joints, self.n_cols)
    # the plant's key (sensor noise, a randomised plant) from the sample's, leaving that stream as it was
    reward, crashed = self.reward_fn(data, gains, idx, jax.random.fold_in(k_eps, 1))

    def loss(actor_p, critic_p):
      # delta is stop-gradient in the actor loss, so d(sum)/d(actor) is the actor loss's gradient
      # and d(sum)/d(critic) the critic loss's: one pass gives both.
      a, c, _ = A.losses(nnx.merge(self.actor_def, actor_p), nnx.merge(self.critic_def, critic_p),
                         s, x, reward, normalize=self.settings.advantage == "normalized")
      return a + c, (a, c)

    (_, (la, lc)), (ga, gc) = jax.value_and_grad(loss, argnums=(0, 1), has_aux=True)(
        state.actor, state.critic)
    ua, actor_opt = self.tx_actor.update(ga, state.actor_opt, state.actor)
    uc, critic_opt = self.tx_critic.update(gc, state.critic_opt, state.critic)
    ok = _finite((la, lc, ga, gc))
    skipped = state.skipped + (~ok).astype(jnp.int32)
    new = state.replace(actor=optax.apply_updates(state.actor, ua), critic=optax.apply_updates(state.critic, uc),
                        actor_opt=actor_opt, critic_opt=critic_opt, key=key, step=state.step + 1, skipped=skipped)
    metrics = UpdateMetrics(
        reward_mean=reward.mean(), reward_max=reward.max(), crash_rate=crashed.mean(),
        skipped=skipped, actor_loss=la, critic_loss=lc,
        policy_gains=A.squash(mu, self.low, self.high, self.settings.scale).reshape(-1, self.n_joints, self.n_cols).mean(0),
        gains=gains, reward=reward, crashed=crashed, idx=idx)
    return new, metrics

  def _validate(self, state: TrainState, data, key) -> TrainState:
    """One check of `keep_best`: the policy's mean on the first `validation` training motions in
    turn, on noise keys from a stream training never draws (the same at every check: common
    random numbers between checks); keeps the actor if its mean reward beats the best so far."""
    n = self.settings.validation
    idx = jnp.arange(n) % self.states.shape[0]
    mu, _ = nnx.merge(self.actor_def, state.actor)(self.states[idx])
    gains = A.squash(mu, self.low, self.high, self.settings.scale).reshape(-1, self.n_joints, self.n_cols)
    reward, _ = self.reward_fn(data, gains, idx, key)
    score = jnp.where(jnp.isfinite(reward), reward, -jnp.inf).mean()
    b = state.best
    better = score > b.score
    keep = lambda new, old: jax.tree.map(lambda x, y: jnp.where(better, x, y), new, old)
    return state.replace(best=Kept(actor=keep(state.actor, b.actor), score=jnp.where(better, score, b.score),
                                   since=jnp.where(better, 0, b.since + 1), checks=b.checks + 1))

  def _run(self, state: TrainState, data, idx_block, val_key):
    """K updates: idx_block `[K, B]` apple indices, then (keep_best) one validation check on the
    noise keys of `val_key`. Returns the state and `UpdateMetrics [K, ...]`."""
    state, m = jax.lax.scan(lambda st, idx: self._update(data, st, idx), state, idx_block)
    if state.best is not None:
      state = self._validate(state, data, val_key)
    return state, m


def schedule(n_apples: int, batch: int, start: int, count: int, seed: int) -> np.ndarray:
  """Apple indices `[count, batch]` for updates start .. start+count-1.

  The training set is walked in epochs, each a fresh permutation (seeded by (seed, epoch)), so
  the schedule of an update depends on its number alone: a resumed run sees the same apples.
  """
  per_update = np.empty((count, batch), dtype=np.int32)
  for u in range(count):
    for b in range(batch):
      k = (start + u) * batch + b
      epoch, pos = divmod(k, n_apples)
      perm = _perm(n_apples, seed, epoch)
      per_update[u, b] = perm[pos]
  return per_update


@functools.lru_cache(maxsize=64)
def _perm(n: int, seed: int, epoch: int) -> np.ndarray:
  return np.random.default_rng([seed, epoch]).permutation(n)
