"""The actor-critic's settings (no JAX: entry points check them before JAX is imported)."""

from __future__ import annotations

import dataclasses

import numpy as np

from pidtune import gains as G, settings as S


@dataclasses.dataclass(frozen=True)
class AgentSettings:
  """The learner. Defaults: the batched preset measured best here (see README)."""

  joints: tuple[str, ...] = ("J1", "J2")
  """Tuned joints, thesis names."""
  batch: int = 64
  """Gain samples (and apples) per update; 1 is the thesis' single-sample A2C."""
  lr_actor: float = 1e-3
  """Adam learning rate alpha of the actor."""
  lr_critic: float = 1e-3
  """Adam learning rate beta of the critic."""
  clip_norm: float = 1.0
  """Global-norm gradient clipping (thesis 5.2.2)."""
  hidden: int = 256
  """Hidden width of both MLPs (thesis 5.1.3: 256)."""
  init_sigma: float = 1.0
  """Initial policy spread in the pre-sigmoid space."""
  init_gains: tuple[tuple[float, float, float], ...] | None = None
  """Initial policy mean gains per tuned joint; None: the middle of every range."""
  seed: int = 0
  advantage: str = "raw"
  """The actor's weight of each sample: `raw`, delta = r - V(s) as the thesis' one-step A2C (a
  crash's -3 then outweighs a batch of ~0.1 errors); `normalized`, delta standardised over the
  update's batch (zero mean, unit spread; needs a batch of 2 or more). The critic learns r either way."""
  sigma_floor: float = 1e-3
  """The least spread of the policy per gain, in the pre-sigmoid space (1e-3: only keeps log pi
  finite, the thesis' free spread; the default preset's 0.05 keeps exploring)."""
  keep_best: bool = False
  """After every logging block score the policy's mean on `validation` rollouts of the training
  motions with noise keys (and plants) training never draws, the same ones at every check, and
  recommend the best policy so checked, not the last."""
  validation: int = 16
  """With keep_best: rollouts per check (the training motions in turn)."""
  patience: int = 0
  """With keep_best: stop after this many checks without a better score (0: never)."""
  scale: str = "linear"
  """How the policy's squashed sample maps onto the gain box: `linear` (the thesis' sigmoid times
  the range) or `log` (a step is a factor of the gain, 4 decades below the box's top; `agent.squash`)."""

  def validate(self, robot=None) -> None:
    G.check_joints(self.joints, robot)
    if not S.is_int(self.batch) or self.batch < 1:
      raise ValueError(f"batch must be an integer >= 1, got {self.batch!r}")
    for name in ("lr_actor", "lr_critic", "clip_norm", "init_sigma"):
      v = getattr(self, name)
      if not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {v}")
    if self.advantage not in ("raw", "normalized"):
      raise ValueError(f"advantage must be raw or normalized, got {self.advantage!r}")
    if self.advantage == "normalized" and self.batch < 2:
      raise ValueError("advantage normalized standardises over the batch: it needs batch >= 2")
    if not isinstance(self.sigma_floor, (int, float)) or not 0 < self.sigma_floor < self.init_sigma:
      raise ValueError(f"sigma_floor must be > 0 and below init_sigma {self.init_sigma}, got {self.sigma_floor}")
    if not isinstance(self.keep_best, bool):
      raise ValueError(f"keep_best must be true or false, got {self.keep_best!r}")
    for name in ("validation", "patience"):
      v = getattr(self, name)
      if not S.is_int(v) or v < (1 if name == "validation" else 0):
        raise ValueError(f"{name} must be an integer >= {1 if name == 'validation' else 0}, got {v!r}")
    if self.scale not in ("linear", "log"):
      raise ValueError(f"scale must be linear or log, got {self.scale!r}")
    if self.patience and not self.keep_best:
      raise ValueError("patience stops on the validation score: it needs keep_best")
    if not S.is_int(self.hidden) or self.hidden < 1:
      raise ValueError(f"hidden must be >= 1, got {self.hidden}")
    if self.init_gains is not None:
      G.check_gains(np.asarray(self.init_gains), self.joints, robot)
