"""Every tuner by name, in one place (no JAX here: settings and flags are checked against it before
JAX is imported). Every list of tuner names derives from `TUNERS`.

A new tuner is one file (its class: the interface of `pidtune.tuners.base`, with a classmethod
`create(setup)` building it from a `Setup`, which `AskTell` already has) and one line here.
"""

from __future__ import annotations

import dataclasses
import importlib


@dataclasses.dataclass(frozen=True)
class Entry:
  module: str  # the module that defines it
  cls: str  # its class there
  iterative: bool  # its budget grows with the updates (the relay's is one experiment and one update)
  summary: str


TUNERS: dict[str, Entry] = {
    "a2c": Entry("pidtune.tuners.a2c.train", "Trainer", True, "the thesis' actor-critic (batched)"),
    "random": Entry("pidtune.tuners.random_search", "RandomSearch", True, "uniform random search in the gain box"),
    "sobol": Entry("pidtune.tuners.sobol", "SobolSearch", True, "a scrambled Sobol design over the gain box"),
    "cmaes": Entry("pidtune.tuners.cmaes", "CMAES", True, "CMA-ES (evosax; population = batch)"),
    "ccmaes": Entry("pidtune.tuners.contextual", "ContextualCMAES", True,
                    "contextual CMA-ES: an affine map from each motion's features to its gains"),
    "grad": Entry("pidtune.tuners.grad", "GradAscent", True, "Adam on the reward's gradient through the MJX rollout"),
    "relay": Entry("pidtune.tuners.relay", "RelayTuner", False, "a relay experiment per joint and a tuning rule"),
}

NAMES: tuple[str, ...] = tuple(TUNERS)
ITERATIVE: tuple[str, ...] = tuple(n for n, e in TUNERS.items() if e.iterative)


def load(name: str):
  """The tuner class of `name` (imports its module, and so JAX)."""
  if name not in TUNERS:
    raise ValueError(f"unknown tuner {name!r}; tuners: {', '.join(NAMES)}")
  e = TUNERS[name]
  return getattr(importlib.import_module(e.module), e.cls)


@dataclasses.dataclass(frozen=True)
class Setup:
  """What a tuner is built from: the run's settings (`RunConfig`), its `Problem`, the objective
  (`reward_fn`, `pidtune.tuners.base.RewardFn`), the motions' states (the policy's input `[N, F]`)
  and `featurize` (states -> the networks' input; None: the thesis' apple scaling)."""

  cfg: object
  problem: object
  reward_fn: object
  states: object
  featurize: object = None

  def box_args(self) -> tuple:
    """`(joints, batch, reward_fn, low, high, seed)`: the arguments of every black-box tuner."""
    low, high = self.problem.bounds()
    a = self.cfg.agent
    return (a.joints, a.batch, self.reward_fn, low, high, a.seed)
