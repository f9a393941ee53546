"""The settings of a training run (learner + run) and the checks on a run directory that need no
JAX: entry points call them first, so bad input is answered in well under a second.

A run directory's `settings.json` is `RunConfig.to_json()`; its `experiment` names the experiment
that made it (`single_apple-both`, `multi_apple`, ...), whose part before the first `-` is the
kind a resume must match.
"""

from __future__ import annotations

import dataclasses
import json
from datetime import datetime
from pathlib import Path

import numpy as np

from pidtune import gains as G, settings as S
from pidtune.files import InputError, read_json
from pidtune.tuners import registry
from pidtune.tuners.a2c.settings import AgentSettings  # noqa: F401  (a run's learner settings)
from pidtune.robots.apple_arm import kinematics


TUNER_NAMES = registry.NAMES
RELAY_RULES = ("zn", "tl", "zn-no-overshoot")  # pidtune.tuners.relay.RULES (no JAX here)


@dataclasses.dataclass(frozen=True)
class RunConfig:
  """Everything a run depends on; saved as settings.json and compared on resume."""

  experiment: str
  agent: AgentSettings
  updates: int
  log_every: int
  train_apples: tuple[tuple[float, float, float], ...] = ()
  test_apples: tuple[tuple[float, float, float], ...] = ()
  sim: S.SimSettings = S.SimSettings()
  traj: S.TrajectorySettings = S.TrajectorySettings()
  robot: str | None = None
  """Robot description file (TOML); None: the thesis arm shipped with pidtune."""
  task: str | None = None
  """Task file (TOML) to train on, for any robot; None: the apples above (thesis arm)."""
  tuner: str = "a2c"
  """`a2c` (the thesis' actor-critic, batched), `random` (uniform random search), `sobol` (a
  scrambled Sobol design over the gain box), `cmaes` (CMA-ES in the normalised box, evosax),
  `grad` (Adam on the reward's gradient through the MJX rollout) or `relay` (a relay-feedback
  experiment per joint and a tuning rule)."""
  per_candidate: int = 1
  """Black-box and gradient tuners: motions each candidate gain set is scored on per update (the
  batch's rollouts split among batch / per_candidate candidates)."""
  relay_rule: str = "tl"
  """`relay`: the rule from the ultimate gain and period (zn, tl, zn-no-overshoot)."""
  freeze: bool = True
  """Tune on a model with the untuned joints the task never moves welded in place, each only if
  C MuJoCo probes show it moves no reward by more than 1e-5 relative (a tenth of the 1e-4 target) (`pidtune.sim.freeze`;
  README "Speed"). Results and evaluation always use the full model. Ideal plant only: the
  realistic plant always trains on the full model."""
  randomize: bool = False
  """Domain randomisation: every training rollout runs on a plant drawn from `perturb` (masses,
  friction, payload, latency, noise) instead of the nominal one."""
  perturb: S.Perturbations = S.Perturbations()
  plant_samples: int = 1
  """With `randomize`: plants each gain set is scored on (its rollouts cost that many)."""
  objective: str = "mean"
  """With `randomize` and `plant_samples` > 1: `mean` (expected reward) or `p5` (its 5th percentile);
  `constrained` (plant_samples >= 4): the mean subject to the gate's figures, every candidate of an
  update on the same plants (`pidtune.problem.reward_fn`, `pidtune.sim.feasibility`)."""

  def load_robot(self):
    from pidtune.robots import apple_arm
    from pidtune.robots.robot import load_robot

    return apple_arm.robot() if self.robot is None else load_robot(self.robot)

  @property
  def kind(self) -> str:
    """The experiment without its variant: `single_apple-both` -> `single_apple`."""
    return self.experiment.split("-")[0]

  def validate(self) -> None:
    if not self.experiment or "/" in self.experiment:
      raise ValueError(f"experiment name {self.experiment!r} must be non-empty, without '/'")
    if not isinstance(self.freeze, bool):
      raise ValueError(f"freeze must be true or false, got {self.freeze!r}")
    if self.tuner not in TUNER_NAMES:
      raise ValueError(f"tuner must be one of {', '.join(TUNER_NAMES)}, got {self.tuner!r}")
    if not S.is_int(self.per_candidate) or self.per_candidate < 1 or self.agent.batch % self.per_candidate:
      raise ValueError(f"per_candidate must be an integer >= 1 dividing the batch {self.agent.batch}, "
                       f"got {self.per_candidate!r}")
    if self.tuner == "a2c" and self.per_candidate != 1:
      raise ValueError("per_candidate is for the black-box and gradient tuners; the actor-critic sees every motion")
    if self.relay_rule not in RELAY_RULES:
      raise ValueError(f"relay_rule must be one of {', '.join(RELAY_RULES)}, got {self.relay_rule!r}")
    robot = self.load_robot()
    self.agent.validate(robot)
    if not S.is_int(self.updates) or self.updates < 1:
      raise ValueError(f"updates must be an integer >= 1, got {self.updates!r}")
    if not S.is_int(self.log_every) or self.log_every < 1:
      raise ValueError(f"log_every must be an integer >= 1, got {self.log_every!r}")
    if self.task is not None:
      if self.train_apples or self.test_apples:
        raise ValueError("give a task or apples, not both")
      if not Path(self.task).is_file():
        raise FileNotFoundError(f"task file {self.task!r} does not exist")
    else:
      if self.robot is not None:
        raise ValueError("apples are the thesis arm's task; give another robot a task file")
      if not self.train_apples:
        raise ValueError("the training apple set is empty")
      kinematics.inverse_kinematics(np.array(self.train_apples))
      if self.test_apples:
        kinematics.inverse_kinematics(np.array(self.test_apples))
    self.sim.validate()
    if self.sim.plant == "realistic" or self.traj.motion == "fast":
      robot.load_drives()  # the realistic plant and the fast motion need the robot's drives file
    if not isinstance(self.randomize, bool):
      raise ValueError(f"randomize must be true or false, got {self.randomize!r}")
    self.perturb.validate()
    S.check_scoring(self.randomize, self.plant_samples, self.objective)

  def to_json(self) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(self)))

  @classmethod
  def from_json(cls, d: dict) -> "RunConfig":
    """The inverse of `to_json` (JSON lists back to the tuples the dataclasses hold)."""
    def tup(x):
      return tuple(tup(v) for v in x) if isinstance(x, list) else x

    def build(kind, fields: dict, **nested):
      return kind(**{k: tup(v) for k, v in fields.items() if k not in nested}, **nested)

    d = {k: v for k, v in d.items() if k != "environment"}  # a record (`Run`), not a setting
    d.setdefault("freeze", False)  # runs made before the option tuned on the full model
    # runs made before the realistic plant ran the ideal one; before pidtune's chain step, MJX's
    d["sim"] = {"plant": "ideal", "engine": "mjx", **d["sim"]}
    sim = build(S.SimSettings, d["sim"], pid=build(S.PIDDefaults, d["sim"].get("pid") or {}))
    return build(cls, d, agent=build(AgentSettings, d["agent"]), sim=sim,
                 traj=build(S.TrajectorySettings, d["traj"]),
                 perturb=build(S.Perturbations, d.get("perturb") or {}))


def load_settings(run_dir: str | Path, kind: str | None = None) -> RunConfig:
  """The `RunConfig` a run directory was started with, checked before anything is built.

  Raises `InputError` naming the directory or file: missing or empty directory, garbled or
  incomplete `settings.json`, settings that no longer validate, or a run of another kind than
  `kind` (e.g. a multi-apple run given to `single_apple.py --resume`).
  """
  d = Path(run_dir)
  if not d.is_dir():
    raise InputError(f"cannot resume {str(d)!r}: no such directory")
  if not any(d.iterdir()):
    raise InputError(f"cannot resume {str(d)!r}: the directory is empty")
  path = d / "settings.json"
  raw = read_json(path, "cannot resume: settings file")
  try:
    cfg = RunConfig.from_json(raw)
    cfg.validate()
  except (KeyError, TypeError, AttributeError, ValueError) as err:
    raise InputError(f"cannot resume: settings file {str(path)!r} is not a pidtune run's "
                     f"({type(err).__name__}: {err})") from None
  if kind is not None and cfg.kind != kind:
    raise InputError(f"cannot resume {str(d)!r}: it is a {cfg.kind} run (experiment "
                     f"{cfg.experiment!r}), not {kind}; resume it with experiments/{cfg.kind}.py")
  return cfg


def check_new_run_dir(run_dir: str | Path) -> Path:
  """A run directory to create: absent, or an empty directory (`Run` creates missing parents)."""
  d = Path(run_dir)
  if d.exists() and not d.is_dir():
    raise InputError(f"run directory {str(d)!r} is a file")
  if d.is_dir() and any(d.iterdir()):
    raise FileExistsError(f"run directory {str(d)!r} is not empty; use --resume to continue it")
  return d


def default_run_dir(experiment: str) -> Path:
  return Path("runs") / f"{experiment}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


#: What `gains_from_run` reads from a run directory's result.json.
RUN_GAINS = ("policy", "best_sample")


def gains_from_run(run_dir: str | Path, which: str = "policy") -> tuple[str, dict]:
  """`(label, {joint: [Kp, Ki, Kd]})` of a finished run's `result.json` entry `which`
  (`policy`: the policy's gains, for a multi-apple run their mean over the test apples;
  `best_sample`: the best sampled gain set). Raises `InputError` naming the file."""
  if which not in RUN_GAINS:
    raise InputError(f"--which must be one of {', '.join(RUN_GAINS)}, got {which!r}")
  path = Path(run_dir) / "result.json"
  res = read_json(path, "run result")
  try:
    gains = {j: [float(v) for v in g] for j, g in res[which]["gains"].items()}
  except (KeyError, TypeError, AttributeError, ValueError):
    raise InputError(f"run result {str(path)!r} has no {which} gains (is the run finished?)") from None
  return f"{Path(run_dir).name}:{which}", gains
