"""Command-line settings of the two thesis experiments and their presets (Table 5.1).

No JAX here: the scripts parse and check these before the simulator is imported."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

import numpy as np

from pidtune import settings as S
from pidtune.robots.apple_arm import constants as AA
from pidtune.run.config import AgentSettings, RunConfig
from pidtune.tuners import registry

JOINT_CHOICES = {"J1": ("J1",), "J2": ("J2",), "both": ("J1", "J2")}


@dataclasses.dataclass(frozen=True)
class Common:
  preset: Literal["default", "thesis"] = "default"
  """`default`: the batched settings measured best here; `thesis`: Table 5.1 with B = 1."""
  tuner: Literal[registry.NAMES] = "a2c"
  """`a2c`: the thesis' actor-critic (batched); `random`: uniform random search; `sobol`: a
  scrambled Sobol design over the gain box; `cmaes`: CMA-ES (population = batch); `ccmaes`: contextual CMA-ES (an affine map from each motion's features to its gains, its parameters searched); `grad`: Adam on
  the reward's gradient through the MJX rollout (batch chains; a gradient costs several
  rollouts); `relay`: a relay experiment per joint and a tuning rule (one update scores it). The
  same budget: updates x batch rollouts."""
  per_candidate: int = 1
  """random/sobol/cmaes/grad: motions each candidate is scored on (batch / this candidates per update)."""
  relay_rule: Literal["zn", "tl", "zn-no-overshoot"] = "tl"
  """--tuner relay: Ziegler-Nichols, Tyreus-Luyben or ZN without overshoot."""
  updates: int | None = None
  """Number of updates (None: the preset's)."""
  batch: int | None = None
  """Gain samples per update (None: the preset's)."""
  lr_actor: float | None = None
  """Actor learning rate alpha (None: the preset's)."""
  lr_critic: float | None = None
  """Critic learning rate beta (None: the preset's)."""
  log_every: int | None = None
  """Updates per jitted block; a metrics flush and checkpoint after each (None: the preset's)."""
  advantage: Literal["raw", "normalized"] | None = None
  """a2c: the actor's sample weights, `raw` (the thesis' delta = r - V) or `normalized` over the
  batch (None: the preset's, normalized; raw with --preset thesis)."""
  sigma_floor: float | None = None
  """a2c: the policy's least spread per gain, pre-sigmoid (None: the preset's, 0.05; 1e-3 with
  --preset thesis, which only keeps log pi finite)."""
  no_keep_best: bool = False
  """a2c: recommend the last policy, not the best by the validation score (the default preset
  scores the policy's mean after every logging block on 16 rollouts with noise keys training never
  draws, and keeps the best; --preset thesis never does)."""
  patience: int | None = None
  """a2c with the best policy kept: stop after this many checks without a better one (None: the
  preset's, 0 = never)."""
  scale: Literal["linear", "log"] | None = None
  """a2c: how the policy's sample maps onto the gain box, `linear` (the thesis' sigmoid times the
  range) or `log` (a step is a factor of the gain) (None: the preset's)."""
  seed: int = 0
  plant: Literal["ideal", "realistic"] | None = None
  """`realistic`: the robot's drives (encoder, latency, torque lag, speed-torque line, payload);
  `ideal`: a perfect sensor and torque source, as the thesis' Gazebo (None: realistic, or ideal
  with --preset thesis, the thesis reproduction)."""
  payload_kg: float | None = None
  """The apple's mass (kg) carried from the grasp on (None: the drives file's, 0.2 kg, on the
  realistic plant; none on the ideal one)."""
  motion: Literal["slow", "fast"] = "slow"
  """`slow`: the robot file's trajectory limits; `fast`: the drives file's, near the datasheet speeds."""
  antiwindup: Literal["legacy", "none", "back_calculation", "conditional_integration"] = "legacy"
  """The tuned joints' integral anti-windup as control_toolbox's Pid computes it (`legacy`: clamp the
  term; back_calculation adds its tracking time constant to the tuned gains)."""
  terms: tuple[str, ...] = ()
  """Controller terms tuned beside Kp, Ki, Kd: ff_velocity_scale (the JTC's velocity feed-forward),
  derivative_cutoff (a first-order filter on the derivative's velocity, Hz), gravity (the model's
  gravity torque at the commanded pose, fed forward; no gain)."""
  randomize: bool = False
  """Domain randomisation: train on perturbed plants (masses within 20 percent, friction x0.5-2,
  payload, latency +-1 period, noise)."""
  plant_samples: int = 1
  """With --randomize: plants each gain set is scored on (cost: that many rollouts)."""
  objective: Literal["mean", "p5", "constrained"] = "mean"
  """With --plant-samples > 1: the expected reward or its 5th percentile; `constrained`: the mean
  subject to the gate's figures (needs --randomize, --plant-samples >= 4; the motions hold 0.5 s
  at home for the settle window)."""
  engine: Literal["auto", "mjx"] = "mjx"
  """What steps the physics: `mjx` `mjx.step` (the default); `auto` pidtune's chain step where the
  model is a contact-free tree of hinges and slides (the same equations as MuJoCo's Euler step),
  else `mjx.step`: 1.08x on this job, measured (docs/benchmark.md, "The engine")."""
  full_model: bool = False
  """Tune on the full model (default: untuned joints the task never moves are welded in place,
  faster; evaluation and results always use the full model)."""
  run_dir: Path | None = None
  """Run directory (default runs/<experiment>-<timestamp>)."""
  resume: Path | None = None
  """Continue the run in this directory from its last checkpoint (its own settings are used)."""
  no_progress: bool = False
  """Hide the progress bar."""
  json: bool = False
  """End with the run's summary as JSON (the whole result is the run directory's result.json
  either way) instead of a few lines: the result against the baseline, the files, the next command."""


@dataclasses.dataclass(frozen=True)
class SingleApple(Common):
  """Thesis 5.1.1: train on one apple."""

  apple: tuple[float, float, float] = AA.THESIS_APPLE
  """The apple [x, y, z] in metres."""
  joints: Literal["J1", "J2", "both"] = "both"
  """Tuned actuators; the others hold their defaults."""


@dataclasses.dataclass(frozen=True)
class MultiApple(Common):
  """Thesis 5.1.2: train on 100 apples, test on 100 others."""

  n_train: int = 100
  n_test: int = 100
  epochs: int | None = None
  """Epochs over the shuffled training set (None: the preset's); sets the number of updates."""
  min_distance: float = 0.01
  """A sample closer than this to the previous one is redrawn (m)."""
  z: float = 0.5
  """All apples at this height (thesis: z = 0.5)."""


def sample_apples(n: int, seed: int, z: float = 0.5, min_distance: float = 0.01) -> np.ndarray:
  """Thesis 5.1.2: uniform x in [-0.5, 0.5], y in [0.5, 0.75], fixed z; a draw closer than
  `min_distance` to the previous apple is redrawn."""
  if n < 1:
    raise ValueError(f"the apple set is empty: n = {n}")
  rng = np.random.default_rng(seed)
  lo, hi = AA.WORKSPACE_LOW[:2], AA.WORKSPACE_HIGH[:2]
  out = []
  while len(out) < n:
    p = np.array([*rng.uniform(lo, hi), z])
    if out and np.linalg.norm(p - out[-1]) < min_distance:
      continue
    out.append(p)
  return np.array(out)


def _plant(cli: Common, robot=None) -> dict:
  """The RunConfig fields of the plant flags. No --plant: realistic, but ideal for the thesis
  preset (the thesis reproduction) and for a robot without a drives file (with a note)."""
  plant = cli.plant or ("ideal" if cli.preset == "thesis" else "realistic")
  if cli.plant is None and robot is not None and robot.drives is None:
    from pidtune.cliargs import note

    note(f"robot {robot.name!r} has no drives file: the ideal plant (perfect sensor, torque source); "
         f"add one for the realistic plant (docs/plant.md)")
    plant = "ideal"
  return dict(per_candidate=cli.per_candidate, relay_rule=cli.relay_rule,
              sim=dataclasses.replace(S.SimSettings(), plant=plant, payload=cli.payload_kg, antiwindup=cli.antiwindup,
                                      terms=tuple(cli.terms), engine=cli.engine),
              traj=dataclasses.replace(S.TrajectorySettings(), motion=cli.motion,
                                       settle_time=S.GATE_SETTLE if cli.objective == "constrained" else 0.0),
              randomize=cli.randomize, plant_samples=cli.plant_samples, objective=cli.objective,
              freeze=not cli.full_model)


#: The default preset's actor-critic, stabilised (issue 21; README "The actor-critic, stabilised"):
#: normalised advantages, a spread floor, the best policy by a validation score. --preset thesis
#: keeps Table 5.1's learner: raw advantages, a free spread, the last policy.
STABLE = dict(advantage="normalized", sigma_floor=0.05, keep_best=True, patience=0)
THESIS_LEARNER = dict(advantage="raw", sigma_floor=1e-3, keep_best=False, patience=0)


def _learner(cli: Common) -> dict:
  """The AgentSettings fields of the learner flags over the preset's."""
  out = dict(THESIS_LEARNER if cli.preset == "thesis" else STABLE)
  for k in ("advantage", "sigma_floor", "patience", "scale"):
    if getattr(cli, k) is not None:
      out[k] = getattr(cli, k)
  if cli.no_keep_best:
    out.update(keep_best=False, patience=0 if cli.patience is None else cli.patience)
  return out


def _override(cli: Common, **preset) -> dict:
  for k in ("updates", "batch", "lr_actor", "lr_critic", "log_every"):
    if getattr(cli, k) is not None:
      preset[k] = getattr(cli, k)
  return preset


def single_config(cli: SingleApple) -> RunConfig:
  joints = JOINT_CHOICES[cli.joints]
  if cli.preset == "thesis":  # Table 5.1
    p = dict(updates=1000, lr_actor=5e-4, lr_critic=1e-4) if len(joints) == 1 else dict(
        updates=3000, lr_actor=5e-5, lr_critic=1e-5)
    p.update(batch=1, log_every=50)
  else:
    p = dict(updates=250, batch=64, lr_actor=1e-3, lr_critic=1e-3, log_every=10)
  p = _override(cli, **p)
  agent = AgentSettings(joints=joints, batch=p["batch"], lr_actor=p["lr_actor"],
                        lr_critic=p["lr_critic"], seed=cli.seed, **_learner(cli))
  name = f"single_apple-{cli.joints}"
  return RunConfig(experiment=name, agent=agent, updates=p["updates"], log_every=p["log_every"],
                   train_apples=(tuple(float(v) for v in cli.apple),), tuner=cli.tuner, **_plant(cli))


def multi_config(cli: MultiApple) -> RunConfig:
  train = sample_apples(cli.n_train, cli.seed, cli.z, cli.min_distance)
  test = sample_apples(cli.n_test, cli.seed + 1000, cli.z, cli.min_distance)
  if cli.preset == "thesis":  # Table 5.1: 100 epochs of 100 single-sample steps
    p = dict(epochs=100, batch=1, lr_actor=5e-5, lr_critic=1e-5, log_every=100)
  else:
    p = dict(epochs=100, batch=50, lr_actor=1e-3, lr_critic=1e-3, log_every=10)
  p = _override(cli, **p)
  if cli.epochs is not None:
    p["epochs"] = cli.epochs
  updates = p["updates"] if cli.updates is not None else -(-p["epochs"] * cli.n_train // p["batch"])
  agent = AgentSettings(joints=("J1", "J2"), batch=p["batch"], lr_actor=p["lr_actor"],
                        lr_critic=p["lr_critic"], seed=cli.seed, **_learner(cli))
  return RunConfig(experiment="multi_apple", agent=agent, updates=updates, log_every=p["log_every"],
                   train_apples=tuple(map(tuple, train.tolist())),
                   test_apples=tuple(map(tuple, test.tolist())), tuner=cli.tuner, **_plant(cli))


@dataclasses.dataclass(frozen=True)
class TaskTrain(Common):
  """Tune any robot on any task: a robot file and a task file (TOML, see the README)."""

  task: Path | None = None
  """The task file: joint-space or site targets (required)."""
  robot: Path | None = None
  """The robot file (default: the thesis arm shipped with pidtune)."""
  joints: tuple[str, ...] | None = None
  """Tuned joints (default: every joint the robot file marks tuned)."""


def task_config(cli: TaskTrain) -> RunConfig:
  from pidtune.robots import apple_arm
  from pidtune.robots.robot import load_robot

  if cli.task is None:
    raise ValueError("--task FILE is required (a task file; see the docs/robots.md)")
  robot = apple_arm.robot() if cli.robot is None else load_robot(cli.robot)
  joints = tuple(cli.joints) if cli.joints else robot.tuned
  p = _override(cli, updates=100, batch=32, lr_actor=1e-3, lr_critic=1e-3, log_every=10)
  agent = AgentSettings(joints=joints, batch=p["batch"], lr_actor=p["lr_actor"],
                        lr_critic=p["lr_critic"], seed=cli.seed, **_learner(cli))
  return RunConfig(experiment=f"train-{robot.name}-{Path(cli.task).stem}", agent=agent,
                   updates=p["updates"], log_every=p["log_every"],
                   robot=None if cli.robot is None else str(Path(cli.robot).resolve()),
                   task=str(Path(cli.task).resolve()), tuner=cli.tuner, **_plant(cli, robot))
