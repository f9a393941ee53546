"""Where exported gains come from, resolved before any simulation: a run directory (its
result.json and settings.json), a sweep's best-gains file (`OUT.best.json`, its plant record
beside it), gains given on the command line or an exported file (`pidtune render`); and the held-out
motions the gate runs them on."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from pidtune import gains as G
from pidtune.files import InputError, read_json

#: The gate's held-out apples for the thesis arm when a run has none of its own: the multi-apple
#: experiment's test set (`experiments/multi_apple.py` defaults: 100 apples, seed 0 + 1000).
HELDOUT_APPLES, HELDOUT_SEED = 100, 1000


@dataclasses.dataclass(frozen=True)
class Source:
  kind: str  # "run", "sweep" or "gains"
  path: str | None
  which: str | None
  gains: dict  # {joint: [Kp, Ki, Kd]} of the tuned joints
  plant: str
  motion: str
  robot_file: str | None = None  # None: the thesis arm
  task_file: str | None = None
  test_apples: tuple = ()  # a multi-apple run's own test set
  task: str = ""  # what the gains were tuned for, in words
  traj: object = None  # the run's TrajectorySettings (its motion limits); None: the defaults
  sim: object = None  # the run's SimSettings; None: the defaults

  def record(self) -> dict:
    return {"kind": self.kind, "path": self.path, "which": self.which}


def from_run(run_dir, which: str = "policy") -> Source:
  from pidtune.run.config import load_settings
  from pidtune.run.config import gains_from_run

  try:
    cfg = load_settings(run_dir)
  except InputError as err:  # its words are a resume's
    raise InputError(str(err).replace("cannot resume: ", "").replace("cannot resume ", "run ")) from None
  _, gains = gains_from_run(run_dir, which)
  return Source(kind="run", path=str(run_dir), which=which, gains=gains, plant=cfg.sim.plant,
                motion=cfg.traj.motion, robot_file=cfg.robot, task_file=cfg.task,
                test_apples=tuple(cfg.test_apples), task=_task_words(cfg), traj=cfg.traj,
                sim=cfg.sim)


def _task_words(cfg) -> str:
  if cfg.task is not None:
    return f"task file {cfg.task}"
  if len(cfg.train_apples) == 1:
    return f"{cfg.experiment}: the motion to apple {list(cfg.train_apples[0])} and back"
  return f"{cfg.experiment}: {len(cfg.train_apples)} training apples, {len(cfg.test_apples)} test apples"


def from_sweep(best_json, index: int = 0) -> Source:
  """Entry `index` of a sweep's `OUT.best.json` (the best gains per apple)."""
  best = read_json(best_json, "sweep best-gains file")
  if not isinstance(best, list) or not best:
    raise InputError(f"sweep best-gains file {str(best_json)!r} holds no entries")
  if not 0 <= index < len(best):
    raise InputError(f"--entry {index}: {str(best_json)!r} has entries 0..{len(best) - 1}")
  e = best[index]
  if not isinstance(e, dict) or "gains" not in e:
    raise InputError(f"entry {index} of {str(best_json)!r} has no gains (every row of its apple crashed?)")
  stem = str(best_json)[:-len(".best.json")] if str(best_json).endswith(".best.json") else str(best_json)
  rec = Path(stem + ".plant.json")
  plant = read_json(rec, "sweep plant record") if rec.exists() else {"plant": "ideal", "motion": "slow"}
  where = f"apple {e.get('apple')}" if "target" not in e else f"target {e['target']} of task file {plant.get('task')}"
  return Source(kind="sweep", path=str(best_json), which=f"entry {index} ({where})",
                gains={j: [float(x) for x in g] for j, g in e["gains"].items()},
                plant=plant.get("plant", "ideal"), motion=plant.get("motion", "slow"),
                robot_file=plant.get("robot"), task_file=plant.get("task"),
                task=f"the sweep's best gains at {where}")


def from_cli(given: dict, plant: str, motion: str, robot_file=None, task_file=None) -> Source:
  return Source(kind="gains", path=None, which="--gains", gains={j: list(g) for j, g in given.items()},
                plant=plant, motion=motion, robot_file=None if robot_file is None else str(robot_file),
                task_file=None if task_file is None else str(task_file),
                task="gains given on the command line" + (f" for task file {task_file}" if task_file else ""))


def from_file(path) -> Source:
  """An exported gain file (any format), its plant, motion and robot from its metadata."""
  from pidtune.export import read

  from pidtune import settings as S

  gf = read(path)
  antiwindup, terms = gf.law  # the controller its gains were verified with
  return Source(kind="file", path=str(path), which=gf.meta.get("format"),
                gains={n: list(g) for n, g in zip(gf.tuned_names, gf.gains())},
                plant=gf.meta.get("plant", "realistic"), motion=gf.meta.get("motion", "slow"),
                robot_file=gf.meta.get("robot_file"), task_file=gf.meta.get("task_file"),
                task=gf.meta.get("task", {}).get("name", ""),
                sim=S.SimSettings(antiwindup=antiwindup, terms=terms))


def load_robot(src: Source):
  from pidtune.robots import apple_arm
  from pidtune.robots.robot import load_robot as load

  return apple_arm.robot() if src.robot_file is None else load(src.robot_file)


def check(src: Source, robot) -> tuple[tuple[str, ...], np.ndarray]:
  """`(joints, gains [J, G])` of the source (Kp, Ki, Kd and its controller's term columns),
  validated against the robot's ranges."""
  joints = G.check_joints(tuple(src.gains), robot)
  cols = sim_settings(src).term_columns
  return joints, G.check_gains(np.array([src.gains[j] for j in joints]), joints, robot, cols)[0]


def traj_settings(src: Source, **changes):
  """The source's motion settings (a run's own limits and hold) with `src.motion` and `changes`."""
  from pidtune import settings as S

  return dataclasses.replace(src.traj or S.TrajectorySettings(), motion=src.motion, **changes)


def sim_settings(src: Source):
  """The source's simulator settings (a run's own periods, crash test, PID overrides) on `src.plant`."""
  from pidtune import settings as S

  return dataclasses.replace(src.sim or S.SimSettings(), plant=src.plant)


#: A task's held-out motions (`Task.nearby`): each moved joint's target shifted by up to this share of
#: its range. 5 %: near enough to be the same job, far enough that no held-out target is a training one.
NEARBY_SPREAD = 0.05


def heldout(src: Source, problem, n: int, seed: int = 0, task_file=None):
  """`(Trajectories, what)`: the gate's held-out motions, at most n of them, and a line saying
  which (`heldout_task`), planned with the problem's motion settings (its hold at home after the return)."""
  task, what = heldout_task(src, problem, n, seed, task_file)
  return problem.with_task(task).traj, what


def heldout_task(src: Source, problem, n: int, seed: int = 0, task_file=None):
  """`(Task, what)`: the gate's held-out targets, at most n of them: a held-out task file; for a
  task's gains, targets drawn near the task's (which the tuner never saw); a multi-apple run's test
  apples; else the thesis arm's multi-apple test set."""
  from pidtune.problem import load_task

  if task_file is not None:
    task = load_task(task_file, problem.arm)
    task = task.take(np.arange(min(n, len(task))))
    return task, f"the {len(task)} targets of held-out task file {task_file}"
  if src.task_file is not None:
    task = problem.task.nearby(problem.arm, n, seed, NEARBY_SPREAD)  # n >= 1: checked by the caller
    return (task, f"{len(task)} targets drawn near the {len(problem.task)} of task {problem.task.name!r} "
                  f"({src.task_file}; each moved joint shifted by up to {NEARBY_SPREAD:.0%} of its range, seed {seed}), "
                  f"none of them a training target")
  from pidtune.robots.apple_arm.apples import apple_task

  if src.test_apples:
    apples, what = np.array(src.test_apples[:n]), f"the run's first {min(n, len(src.test_apples))} test apples"
  else:
    from pidtune.run.presets import sample_apples

    apples = sample_apples(HELDOUT_APPLES, HELDOUT_SEED)[:n]
    what = f"the multi-apple test set's first {len(apples)} apples (seed {HELDOUT_SEED})"
  return apple_task(problem.arm, apples), what
