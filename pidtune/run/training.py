"""A run's tuning set-up on its `Problem`, without a run directory: the training model (the welds a
run may choose), the motions' device arrays, the objective and the tuner. `Run` trains one in a
directory; the leaderboard's relay experiments, its oracle and grad's cost probe use one directly."""

from __future__ import annotations

import dataclasses

from pidtune.problem import from_config, reward_fn as objective_of
from pidtune.sim.rollout import Simulator
from pidtune.tuners import registry


@dataclasses.dataclass
class Training:
  """`cfg` (RunConfig), `problem` (its `Problem`: `sim`, its full-model simulator, and the training
  motions `train_traj`), `train_sim` (the model training runs on), `data` (`train_sim.traj_data`),
  `reward_fn` (the objective the tuner sees), `tuner`, `weld_report` (what the weld probe found)."""

  cfg: object
  problem: object
  train_sim: Simulator
  data: dict
  reward_fn: object
  tuner: object
  weld_report: dict

  @property
  def sim(self) -> Simulator:
    return self.problem.simulator

  @property
  def joints(self) -> tuple[str, ...]:
    return self.problem.joints

  @property
  def train_traj(self):
    return self.problem.traj


def prepare(cfg, problem=None) -> Training:
  """The set-up of `cfg` (validated by the caller) on `problem` (default `from_config(cfg)`).

  Training may run on a model with the joints the motions never move welded (`cfg.freeze`); every
  reward a run reports comes from the full model. Only on the ideal plant: on the realistic one the
  encoder's quantisation and noise amplify any change of the model (a weld the ideal probe puts at
  2e-9 moved a realistic reward by 2e-2 at a chattering gain set, measured), so it trains on the
  full model."""
  problem = problem if problem is not None else from_config(cfg)
  sim, joints = problem.simulator, problem.joints
  if cfg.freeze and cfg.sim.plant == "ideal":
    weld, report = problem.welds()
  else:
    weld, report = (), ({"skipped": "the realistic plant trains on the full model"} if cfg.freeze else {})
  train_sim = problem.welded_simulator(weld)
  data = train_sim.traj_data(problem.traj)
  gate = None
  if cfg.objective == "constrained":
    gate = constraints(problem)
    data |= train_sim.gate_data(problem.traj, joints, gate[0].goal_time)
  reward_fn = objective_of(train_sim, joints, perturb=cfg.perturb if cfg.randomize else None,
                                  samples=cfg.plant_samples, objective=cfg.objective,
                                  remat=cfg.tuner == "grad", gate=gate)
  # the thesis' apples: the policy sees the apple; a task file: each motion's scaled target
  states = problem.task.features(sim.arm)
  featurize = None if cfg.task is None else (lambda x: x)
  tuner = registry.load(cfg.tuner).create(registry.Setup(cfg, problem, reward_fn, states, featurize))
  tuner.gain_names = problem.gain_names  # the gain row's columns: metrics.csv's names
  return Training(cfg, problem, train_sim, data, reward_fn, tuner, report)


def constraints(problem, limits=None):
  """`(Tolerances, GateLimits)` of the constrained objective on `problem`: the gate's default
  limits (`pidtune tune` takes them as flags), the site's tolerances mapped per joint by its lever
  over the training motions (`feasibility.tolerances`, the gate's). ValueError where a motion rests at its end no
  longer than the goal time (no settle window: every candidate would be infeasible)."""
  import numpy as np

  from pidtune import settings as S
  from pidtune.sim import feasibility  # the gate's rule (pidtune.export.gate writes its report)

  limits = limits or S.GateLimits()
  goal_time = S.goal_time_of(limits, problem.robot)  # a flag's, else the robot file's, else pidtune's
  rest = feasibility.settle_steps(problem.traj) * problem.traj.dt
  if np.any(rest <= goal_time):
    raise ValueError(f"the constrained objective holds the goal from goal_time {goal_time:g} s after the "
                     f"motion's end; the training motions rest {float(rest.min()):.3g} s there: give them a "
                     f"settle time above it (the presets use {S.GATE_SETTLE:g} s)")
  return feasibility.tolerances(problem.arm, problem.joints, limits, feasibility.configurations(problem.traj)), limits
