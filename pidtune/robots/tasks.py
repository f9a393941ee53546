"""Tasks as data: what the arm is asked to do, as a set of motions home -> target -> hold -> home.

A task file (TOML) gives the targets either in joint space or as Cartesian points for a site:

    kind = "joints"              # targets by joint name; joints not named stay at home
    hold = 0.5                   # s at each target (a target may set its own)
    [[target]]
    J1 = 0.6
    J2 = -0.3

    kind = "site"                # points for a site, solved by damped least squares on MuJoCo's
    site = "tool"                # Jacobian (default: the robot file's site)
    [[target]]
    xyz = [0.35, 0.10, 0.30]
    hold = 1.0

Each target is one motion; a tuner trains on all of them (the actor-critic sees each motion's
target joint vector, scaled to [-1, 1] over the joint ranges).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from pidtune.files import InputError, read_toml

IK_TOLERANCE = 1e-3  # m: a site target further than this from the solved pose is refused
IK_DAMPING = 1e-2  # lambda of the damped least squares step, m
IK_ITERATIONS = 200
IK_MAX_STEP = 0.2  # rad or m per iteration: keeps the linearisation honest far from the target
IK_RESTARTS = 16


@dataclasses.dataclass(frozen=True)
class Task:
  """`targets [N, J_all]` joint targets (the robot's joint order), `holds [N]` s (None: every
  motion holds `TrajectorySettings.grasp_time`), `points [N, 3]` the Cartesian positions they
  reach (NaN for joint-space tasks). `kind`: "joints", "site" (a task file) or "apples" (the
  thesis' apples, `pidtune.robots.apple_arm.apples`: the policy sees the apple's coordinates)."""

  name: str
  targets: np.ndarray
  holds: np.ndarray | None
  points: np.ndarray
  source: Path | None = None
  kind: str = "joints"

  def __len__(self) -> int:
    return len(self.targets)

  def features(self, arm) -> np.ndarray:
    """The policy's input per motion: the apple `[N, 3]` (m) for the thesis' apples, else the
    targets `[N, J_all]` scaled to [-1, 1] over the joint ranges."""
    if self.kind == "apples":
      return np.asarray(self.points)
    lo, hi = arm.joint_range[:, 0], arm.joint_range[:, 1]
    return 2 * (self.targets - lo) / (hi - lo) - 1

  def nearby(self, arm, n: int, seed: int = 0, spread: float = 0.05) -> "Task":
    """n motions near this task's but none of them its own: target i mod N with every joint it
    moves (target != home) shifted by U[-spread, spread] x that joint's range (at least 1 % of
    the range away from the training value), inside the range; the holds are the task's. For a
    gate's held-out motions: targets the tuner never saw, of the same job."""
    if n < 1:
      raise ValueError(f"held-out motions: n must be >= 1, got {n}")
    lo, hi = arm.joint_range[:, 0], arm.joint_range[:, 1]
    rng = np.random.default_rng(seed)
    src = np.arange(n) % len(self)
    base = self.targets[src]
    moved = np.abs(base - arm.home) > 1e-9
    mag = rng.uniform(0.01, 1.0, base.shape) * spread * (hi - lo)
    step = np.where(rng.random(base.shape) < 0.5, -mag, mag)
    # a step that would leave the range goes the other way
    step = np.where((base + step < lo) | (base + step > hi), -step, step)
    targets = np.where(moved, np.clip(base + step, lo, hi), base)
    holds = None if self.holds is None else self.holds[src]
    return dataclasses.replace(self, name=f"{self.name} (near)", targets=targets, holds=holds,
                               points=np.full((n, 3), np.nan))

  def take(self, idx) -> "Task":
    """The motions at `idx` (an int array) as a task of their own."""
    idx = np.asarray(idx)
    return dataclasses.replace(self, targets=self.targets[idx], points=self.points[idx],
                               holds=None if self.holds is None else self.holds[idx])


def _err(path, msg) -> InputError:
  return InputError(f"task file {str(path)!r}: {msg}")


def solve_site(arm, site: str, points: np.ndarray) -> np.ndarray:
  """Joint targets `[N, J_all]` putting `site` at each point `[N, 3]`: damped least squares on
  MuJoCo's site Jacobian over the controlled joints, from the home pose, clipped to the joint
  ranges. Raises ValueError naming a point it cannot reach within `IK_TOLERANCE`."""
  import mujoco

  m = arm.model
  d = mujoco.MjData(m)
  sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
  if sid < 0:
    raise ValueError(f"the robot has no site named {site!r}")
  lo, hi = arm.joint_range[:, 0], arm.joint_range[:, 1]
  jac = np.zeros((3, m.nv))
  # Starts: the home pose, then seeded draws inside the joint ranges (a point DLS cannot reach
  # from home because a joint limit blocks the way is usually reached from elsewhere).
  starts = [arm.home] + list(np.random.default_rng(0).uniform(lo, hi, (IK_RESTARTS, len(lo))))

  def descend(q, p):
    for _ in range(IK_ITERATIONS):
      d.qpos[arm.qpos_adr] = q
      mujoco.mj_kinematics(m, d)
      mujoco.mj_comPos(m, d)
      e = p - d.site_xpos[sid]
      if np.linalg.norm(e) < 1e-7:
        break
      mujoco.mj_jacSite(m, d, jac, None, sid)
      J = jac[:, arm.dof_adr]
      dq = J.T @ np.linalg.solve(J @ J.T + IK_DAMPING**2 * np.eye(3), e)
      q = np.clip(q + np.clip(dq, -IK_MAX_STEP, IK_MAX_STEP), lo, hi)
    d.qpos[arm.qpos_adr] = q
    mujoco.mj_kinematics(m, d)
    return q, float(np.linalg.norm(p - d.site_xpos[sid]))

  out = []
  for i, p in enumerate(np.asarray(points, np.float64)):
    d.qpos[:] = arm.home_qpos
    best = (None, np.inf)
    for q0 in starts:
      best = min(best, descend(np.array(q0, np.float64), p), key=lambda r: r[1])
      if best[1] <= IK_TOLERANCE / 10:
        break
    q, miss = best
    if miss > IK_TOLERANCE:
      raise ValueError(f"target {i} {p.tolist()} is out of reach of site {site!r} "
                       f"(closest {miss * 1000:.1f} mm away)")
    out.append(q)
  return np.array(out)


def load_task(path: str | Path, arm) -> Task:
  """Reads a task file for `arm` and resolves its targets to joint space (host side, once)."""
  path = Path(path)
  raw = read_toml(path, "task file")
  unknown = set(raw) - {"name", "kind", "hold", "site", "target"}
  if unknown:
    raise _err(path, f"unknown field(s) {', '.join(sorted(unknown))}")
  kind = raw.get("kind")
  if kind not in ("joints", "site"):
    raise _err(path, f"kind must be \"joints\" or \"site\", got {kind!r}")
  rows = raw.get("target", [])
  if not rows:
    raise _err(path, "no [[target]] entries")
  default_hold = raw.get("hold", 0.5)
  holds = []
  for i, r in enumerate(rows):
    h = r.get("hold", default_hold)
    if not isinstance(h, (int, float)) or not np.isfinite(h) or h < 0:
      raise _err(path, f"target {i}: hold must be a number >= 0 (s), got {h!r}")
    holds.append(float(h))
  if kind == "joints":
    targets = np.repeat(arm.home[None], len(rows), axis=0)
    for i, r in enumerate(rows):
      for name, v in r.items():
        if name == "hold":
          continue
        if name not in arm.names:
          raise _err(path, f"target {i}: unknown joint {name!r}; the robot has {', '.join(arm.names)}")
        if not isinstance(v, (int, float)) or not np.isfinite(v):
          raise _err(path, f"target {i}: {name} must be a number, got {v!r}")
        targets[i, arm.index(name)] = float(v)
    points = np.full((len(rows), 3), np.nan)
  else:
    site = raw.get("site", arm.robot.site)
    if site is None:
      raise _err(path, "a site task needs site = \"...\" (or a site in the robot file)")
    points = []
    for i, r in enumerate(rows):
      if set(r) - {"xyz", "hold"}:
        raise _err(path, f"target {i}: a site target has xyz (and hold), got {sorted(r)}")
      p = np.asarray(r.get("xyz", []), dtype=np.float64)
      if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise _err(path, f"target {i}: xyz must be 3 numbers (m), got {r.get('xyz')!r}")
      points.append(p)
    points = np.array(points)
    try:
      targets = solve_site(arm, site, points)
    except ValueError as err:
      raise _err(path, str(err)) from None
  lo, hi = arm.joint_range[:, 0], arm.joint_range[:, 1]
  for i, q in enumerate(targets):
    bad = np.flatnonzero((q < lo) | (q > hi))
    if bad.size:
      j = bad[0]
      raise _err(path, f"target {i}: {arm.names[j]} = {q[j]:g} is outside its range [{lo[j]:g}, {hi[j]:g}]")
  return Task(name=str(raw.get("name", path.stem)), targets=targets, holds=np.array(holds),
              points=points, source=path, kind=kind)
