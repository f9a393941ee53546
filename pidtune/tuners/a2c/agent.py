"""The actor-critic of thesis 4.3-4.4 in Flax NNX: networks, the squashed Gaussian policy, losses.

Actor: MLP 3 -> 256 -> 256 -> 2G (a mean and a spread per tuned gain, G = 3 per tuned joint).
Critic: MLP 3 -> 256 -> 256 -> 1. Input: the apple scaled to [-1, 1] over the workspace.

Policy: x ~ N(mu, sigma) per gain, gain = low + (high - low) * sigmoid(x) (or, `scale="log"`, a
log-scale map of sigmoid(x) over the box: `squash`). The action the
log-probability refers to is x, the sample actually drawn: log pi(x | s) = sum log N(x; mu, sigma).
(The sigmoid's Jacobian depends on x alone, not on the parameters, so it would add nothing to
the policy gradient.)

One-step A2C (thesis Algorithm 1), averaged over a batch of B (apple, sample) pairs:
    delta = r - V(s)
    critic loss = mean(delta^2)
    actor loss  = mean(-log pi(x | s) * stop_gradient(delta))
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from pidtune.robots.apple_arm import constants as AA

LOG_SQRT_2PI = 0.5 * jnp.log(2 * jnp.pi)
SIGMA_MIN = 1e-3  # the default floor: keeps log pi finite when the spread collapses


class MLP(nnx.Module):
  def __init__(self, din: int, dout: int, hidden: int, rngs: nnx.Rngs):
    self.l1 = nnx.Linear(din, hidden, rngs=rngs)
    self.l2 = nnx.Linear(hidden, hidden, rngs=rngs)
    self.l3 = nnx.Linear(hidden, dout, rngs=rngs)

  def __call__(self, x):
    return self.l3(nnx.relu(self.l2(nnx.relu(self.l1(x)))))


class Actor(nnx.Module):
  """`s [..., F] -> (mu [..., G], sigma [..., G])` in the pre-squash space (F = 3: an apple)."""

  def __init__(self, n_gains: int, rngs: nnx.Rngs, hidden: int = 256, init_mean=None,
               init_sigma: float = 0.5, n_features: int = 3, sigma_floor: float = SIGMA_MIN):
    self.n_gains, self.sigma_floor = n_gains, sigma_floor
    self.net = MLP(n_features, 2 * n_gains, hidden, rngs)
    # Start every apple at the same policy: zero last-layer weights, bias = the initial mean and
    # the spread's inverse softplus. (Small weights keep the state dependence learnable.)
    self.net.l3.kernel[...] = self.net.l3.kernel[...] * 1e-2
    mean0 = jnp.zeros(n_gains) if init_mean is None else jnp.asarray(init_mean, jnp.float32)
    sig0 = jnp.full(n_gains, jnp.log(jnp.expm1(init_sigma - sigma_floor)))
    self.net.l3.bias[...] = jnp.concatenate([mean0, sig0])

  def __call__(self, s):
    out = self.net(s)
    mu, raw = out[..., : self.n_gains], out[..., self.n_gains:]
    return mu, jax.nn.softplus(raw) + self.sigma_floor


class Critic(nnx.Module):
  """`s [..., F] -> V(s) [...]`."""

  def __init__(self, rngs: nnx.Rngs, hidden: int = 256, n_features: int = 3):
    self.net = MLP(n_features, 1, hidden, rngs)

  def __call__(self, s):
    return self.net(s)[..., 0]


def scale_apples(apples):
  """`[..., 3]` metres -> [-1, 1] over the thesis workspace."""
  lo, hi = jnp.asarray(AA.WORKSPACE_LOW), jnp.asarray(AA.WORKSPACE_HIGH)
  return (2 * (apples - lo) / (hi - lo) - 1).astype(jnp.float32)


def gain_bounds(low, high):
  """`(low [G], high [G])` for G = 3 * J from the tuned joints' ranges `[J, 3]` each."""
  return (jnp.asarray(low, jnp.float32).reshape(-1), jnp.asarray(high, jnp.float32).reshape(-1))


#: `scale="log"`: the decades of each gain the sigmoid's (0, 1) spans below the box's top (the
#: constrained search's `LOG_DECADES`, `pidtune.tuners.constrained.box_map`).
LOG_DECADES = 4.0


def squash(x, low, high, scale: str = "linear"):
  """Pre-squash sample `[..., G]` -> gains in [low, high]: "linear" (the thesis' sigmoid times the
  box), low + (high - low) sigmoid(x); "log", low + (high - low) 10^(-D (1 - sigmoid(x))): a step
  of the policy is a factor of the gain (PID gains are scale parameters: the module's stable gains
  span decades inside the thesis box), its bottom 10^-D of the span above `low`."""
  p = jax.nn.sigmoid(x)
  if scale == "log":
    p = 10.0 ** (-LOG_DECADES * (1.0 - p))
  return low + (high - low) * p


def unsquash(gains, low, high, scale: str = "linear"):
  """Gains -> pre-squash value (the inverse of `squash`), for choosing an initial policy."""
  r = (jnp.asarray(gains) - low) / (high - low)
  if scale == "log":
    r = 1.0 + jnp.log10(jnp.maximum(r, 10.0 ** -LOG_DECADES)) / LOG_DECADES
  p = jnp.clip(r, 1e-4, 1 - 1e-4)
  return jnp.log(p) - jnp.log1p(-p)


def log_prob(x, mu, sigma):
  """`sum_G log N(x; mu, sigma)` -> `[...]`."""
  z = (x - mu) / sigma
  return jnp.sum(-0.5 * z**2 - jnp.log(sigma) - LOG_SQRT_2PI, axis=-1)


def losses(actor: Actor, critic: Critic, s, x, r, normalize: bool = False):
  """`(actor_loss, critic_loss, delta [B])` for states s `[B, 3]`, samples x `[B, G]`, rewards r `[B]`;
  `normalize`: the actor weighs each sample by delta standardised over the batch,
  (delta - mean) / (std + 1e-8), in place of delta (`AgentSettings.advantage`)."""
  mu, sigma = actor(s)
  delta = r - critic(s)
  adv = (delta - delta.mean()) / (delta.std() + 1e-8) if normalize else delta
  actor_loss = jnp.mean(-log_prob(x, mu, sigma) * jax.lax.stop_gradient(adv))
  critic_loss = jnp.mean(delta**2)
  return actor_loss, critic_loss, delta
