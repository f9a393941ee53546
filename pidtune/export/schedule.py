"""A gain schedule (`pidtune export --run DIR --schedule`): a conditioned run's gains as a table
of rows, each through the gate, written beside the controller's parameters file.

A conditioned tuner (`a2c`, `ccmaes`) gives each target its own gains; a controller holds one set
at a time. The schedule makes that runnable: rows at points of the task's feature space (the
thesis arm: a grid over the apple workspace; a task: its own targets), each row the tuner's gains
for its point, and one rule to pick a row for a goal, **the row whose point is nearest the goal's**
(Euclidean in that space; a tie goes to the lower row). Each row is gated on the held-out motions
the rule gives it and on its own point's motion, so what is verified is the rule, not only the
points. A row's `params` are the controller's own parameter names (`gains.<joint>.p`, ... and the
`constraints` it passed), checked against the controller's definition as the parameters file is.

Switching, on the robot: joint_trajectory_controller re-reads its parameters at each update
(ros2_controllers, `joint_trajectory_controller.cpp`: `param_listener_->try_update_params` on
rolling, `is_old` on humble / jazzy, then `update_pids()` -> `control_toolbox::Pid::set_gains`),
so a row is applied by setting its `params` (one `set_parameters_atomically` call, or `ros2 param
set` per key) while the arm holds still at home, before the goal is sent; the integral term carries
over, so switch at rest. The parameters file starts the controller on the `startup_row`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import yaml

from pidtune.files import InputError

SUFFIX = ".schedule.yaml"
#: The thesis arm's rows: a grid of NX x NY apples over the workspace's x and y at the run's apple height.
DEFAULT_GRID = (5, 3)
SWITCHING = ("joint_trajectory_controller re-reads its parameters at each update (try_update_params / is_old, "
             "then update_pids -> Pid::set_gains): set a row's params in one set_parameters_atomically call (or "
             "`ros2 param set` per key) while the arm holds still at home, then send the goal; the integral term "
             "carries over, so switch at rest.")


@dataclasses.dataclass(frozen=True)
class Schedule:
  space: str  # what a point's coordinates are, in words
  points: np.ndarray  # [R, F]
  joints: tuple[str, ...]  # tuned joints (pidtune's names)
  gains: np.ndarray  # [R, J, 3]
  startup_row: int = 0
  rows_meta: tuple = ()  # per row: its gate record and params

  def row_of(self, features) -> np.ndarray:
    """`[N]`: the rule's row for each goal's features `[N, F]`: the nearest point (ties: the lower row)."""
    f = np.asarray(features, np.float64).reshape(-1, self.points.shape[1])
    return np.argmin(np.linalg.norm(f[:, None, :] - self.points[None], axis=-1), axis=1)


def grid_points(apples, grid=DEFAULT_GRID) -> np.ndarray:
  """`[NX * NY, 3]`: the thesis workspace's x and y on an NX x NY grid at the median height of `apples`."""
  from pidtune.robots.apple_arm import constants as AA

  nx, ny = grid
  xs = np.linspace(AA.WORKSPACE_LOW[0], AA.WORKSPACE_HIGH[0], nx) if nx > 1 else np.array([0.0])
  lo, hi = AA.WORKSPACE_LOW[1], AA.WORKSPACE_HIGH[1]
  ys = np.linspace(lo, hi, ny) if ny > 1 else np.array([(lo + hi) / 2])
  z = float(np.median(np.asarray(apples, np.float64)[:, 2]))
  return np.array([[x, y, z] for y in ys for x in xs])


def parse_grid(text: str) -> tuple[int, int]:
  try:
    nx, ny = (int(v) for v in text.split(","))
  except ValueError:
    nx = ny = 0
  if nx < 1 or ny < 1 or nx * ny < 2:
    raise ValueError(f"--schedule-grid {text!r}: give NX,NY, two integers >= 1 with at least 2 rows")
  return nx, ny


def row_task(problem, train_apples, grid):
  """`(Task, space)`: the schedule's rows as a task: the task's own targets, or the thesis arm's grid."""
  if problem.task.kind != "apples":
    return problem.task, (f"task {problem.task.name!r}'s features: each target's moved joints scaled to "
                          f"[-1, 1] over their ranges, as the tuner saw them")
  from pidtune.robots.apple_arm.apples import apple_task

  return apple_task(problem.arm, grid_points(train_apples, grid)), "apple position x, y, z (m), the arm's base frame"


def concat(a, b):
  """Task a's motions then b's (the same kind)."""
  holds = None if a.holds is None or b.holds is None else np.concatenate([a.holds, b.holds])
  return dataclasses.replace(a, targets=np.concatenate([a.targets, b.targets]),
                             points=np.concatenate([a.points, b.points]), holds=holds)


def params(gains_row, joints, mjcf: dict, tolerances: dict | None, distro: str) -> dict:
  """One row's controller parameters, flat (`gains.<mjcf>.p`, ..., `constraints.<mjcf>.goal`, ...),
  every key checked against the controller's definition for `distro`."""
  from pidtune.export import ros2_control

  gains = {mjcf[j]: {"p": float(g[0]), "i": float(g[1]), "d": float(g[2])} for j, g in zip(joints, gains_row)}
  nested = {"joints": [mjcf[j] for j in joints], "gains": gains}
  if tolerances:
    nested["constraints"] = ros2_control.constraints(tolerances, mjcf)
  ros2_control.check_params(nested, distro)
  flat = {f"gains.{m}.{k}": v for m, e in gains.items() for k, v in e.items()}
  for k, v in nested.get("constraints", {}).items():
    if isinstance(v, dict):
      flat.update({f"constraints.{k}.{kk}": vv for kk, vv in v.items()})
    else:
      flat[f"constraints.{k}"] = v
  return flat


def dump(s: Schedule, meta: dict) -> str:
  head = [f"# pidtune gain schedule: {len(s.points)} rows for {meta.get('controller')} ({meta.get('file')}'s "
          f"gains are row {s.startup_row}'s)",
          "# rule: the row whose point is nearest the goal's (Euclidean; a tie goes to the lower row)",
          f"# space: {s.space}",
          f"# switching: {SWITCHING}"]
  if any(not r["gate"]["passed"] for r in s.rows_meta):
    head.insert(1, "# WARNING: rows the safety gate refused are in this file (written with --force): see each row's gate")
  doc = {"schedule": {**meta, "rule": "nearest", "space": s.space, "joints": list(s.joints),
                      "startup_row": int(s.startup_row), "switching": SWITCHING,
                      "rows": [{"row": i, "point": [float(v) for v in p],
                                "gains": {j: [float(v) for v in g] for j, g in zip(s.joints, s.gains[i])},
                                **s.rows_meta[i]} for i, p in enumerate(s.points)]}}
  return "\n".join(head) + "\n" + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120)


def load(path) -> Schedule:
  """A schedule file back; InputError naming the file and what is wrong."""
  path = Path(path)
  try:
    doc = yaml.safe_load(path.read_text())
  except (OSError, UnicodeDecodeError) as err:
    raise InputError(f"schedule file {str(path)!r} cannot be read ({type(err).__name__})") from None
  except yaml.YAMLError as err:
    raise InputError(f"schedule file {str(path)!r} is not valid YAML ({str(err).splitlines()[0]})") from None
  sch = doc.get("schedule") if isinstance(doc, dict) else None
  if not isinstance(sch, dict) or not isinstance(sch.get("rows"), list) or not sch["rows"]:
    raise InputError(f"schedule file {str(path)!r} has no schedule rows")
  if sch.get("rule") != "nearest":
    raise InputError(f"schedule file {str(path)!r}: unknown rule {sch.get('rule')!r} (pidtune writes 'nearest')")
  joints = tuple(sch.get("joints") or ())
  try:
    pts = np.array([r["point"] for r in sch["rows"]], np.float64)
    gains = np.array([[r["gains"][j] for j in joints] for r in sch["rows"]], np.float64)
  except (KeyError, TypeError, ValueError):
    raise InputError(f"schedule file {str(path)!r}: every row needs a point and gains for {', '.join(joints)}") from None
  if pts.ndim != 2 or gains.shape != (len(pts), len(joints), 3) or not (np.isfinite(pts).all() and np.isfinite(gains).all()):
    raise InputError(f"schedule file {str(path)!r}: rows of unequal or non-finite points or gains")
  start = sch.get("startup_row", 0)
  if not isinstance(start, int) or not 0 <= start < len(pts):
    raise InputError(f"schedule file {str(path)!r}: startup_row {start!r} is not a row")
  return Schedule(space=str(sch.get("space", "")), points=pts, joints=joints, gains=gains, startup_row=start,
                  rows_meta=tuple({k: v for k, v in r.items() if k not in ("row", "point", "gains")} for r in sch["rows"]))
