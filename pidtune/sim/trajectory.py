"""Home -> apple -> hold -> home joint trajectories, planned once with Ruckig (host side).

Ruckig's free version has no intermediate waypoints, so the motion is two time-optimal,
time-synchronised segments (rest to rest, jerk limited) with a hold between them. Sampling is
vectorised: each segment's per-joint seven-phase jerk profile (`Trajectory.profiles`) is evaluated
in closed form at all sample times at once.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import ruckig

from pidtune import settings as S
from pidtune.robots.arm import Arm


@dataclasses.dataclass(frozen=True)
class Trajectories:
  """A batch of commanded motions sampled at the control step, padded to a common length.

  Attributes:
    t: `[T]` s, sample times `k * ctrl_dt`.
    q_cmd: `[N, T, J_all]` commanded positions (rad or m), held at home after the motion ends.
    v_cmd: `[N, T, J_all]` commanded velocities, zero after the motion ends.
    mask: `[N, T]` bool, True on samples 0 .. ceil(duration / ctrl_dt), the motion itself.
    duration: `[N]` s, length of each motion.
    apples: `[N, 3]` the apples they go to.
    targets: `[N, J_all]` the joint targets at the apple.
    grasp: `[N]` int, the first control step at the target (the grasp: a payload rides from here
      to the end of the motion); T where a motion has none.
  """

  t: np.ndarray
  q_cmd: np.ndarray
  v_cmd: np.ndarray
  mask: np.ndarray
  duration: np.ndarray
  apples: np.ndarray
  targets: np.ndarray
  grasp: np.ndarray | None = None

  def __post_init__(self):
    if self.grasp is None:  # built without one: no grasp in the motion
      object.__setattr__(self, "grasp", np.full(self.q_cmd.shape[0], self.q_cmd.shape[1], np.int32))
    if np.shape(self.grasp) != (self.q_cmd.shape[0],):
      raise ValueError(f"Trajectories.grasp must have one step per motion ({self.q_cmd.shape[0]}), "
                       f"got shape {np.shape(self.grasp)}")

  @property
  def dt(self) -> float:
    return float(self.t[1] - self.t[0])

  def __len__(self) -> int:
    return self.q_cmd.shape[0]

  def constant_joints(self, arm: Arm, tuned=()) -> tuple[tuple[str, float], ...]:
    """`(name, position)` of every joint of `arm` not in `tuned` whose command never leaves its
    home position in any of these motions: the joints `Simulator(weld=...)` may fix in place."""
    home = arm.home
    still = np.all(self.q_cmd == home, axis=(0, 1)) & np.all(self.v_cmd == 0, axis=(0, 1))
    return tuple((n, float(home[i])) for i, n in enumerate(arm.names) if still[i] and n not in tuned)

  def head(self, steps: int) -> "Trajectories":
    """The first `steps` control steps of every motion (a fixed horizon)."""
    s = min(steps, self.q_cmd.shape[1])
    return dataclasses.replace(self, t=self.t[:s], q_cmd=self.q_cmd[:, :s], v_cmd=self.v_cmd[:, :s],
                               mask=self.mask[:, :s])

  def take(self, idx) -> "Trajectories":
    """The trajectories at `idx` (an int array), keeping the common length."""
    idx = np.asarray(idx)
    return dataclasses.replace(
        self, q_cmd=self.q_cmd[idx], v_cmd=self.v_cmd[idx], mask=self.mask[idx],
        duration=self.duration[idx], apples=self.apples[idx], targets=self.targets[idx],
        grasp=self.grasp[idx])


def _limits(values, name: str, names) -> list[float]:
  # Ruckig accepts a list of the wrong length without complaint: check here.
  n = len(names)
  v = np.asarray(values, dtype=np.float64)
  if v.shape != (n,):
    raise ValueError(f"TrajectorySettings.{name} must have {n} entries (one per joint in "
                     f"{', '.join(names)}), got {v.shape[0] if v.ndim else 'a scalar'}")
  if not np.all(np.isfinite(v)) or np.any(v <= 0):
    raise ValueError(f"TrajectorySettings.{name} must be finite and > 0, got {v.tolist()}")
  return v.tolist()


def _segment(start, goal, lim) -> ruckig.Trajectory:
  n = len(start)
  inp = ruckig.InputParameter(n)
  inp.current_position, inp.target_position = list(start), list(goal)
  inp.current_velocity = inp.current_acceleration = [0.0] * n
  inp.target_velocity = inp.target_acceleration = [0.0] * n
  inp.max_velocity, inp.max_acceleration, inp.max_jerk = lim
  traj = ruckig.Trajectory(n)
  result = ruckig.Ruckig(n).calculate(inp, traj)
  if result != ruckig.Result.Working:
    raise RuntimeError(f"Ruckig failed ({result}) from {list(start)} to {list(goal)}")
  return traj


def _sample(traj: ruckig.Trajectory, t: np.ndarray):
  """Positions, velocities `[len(t), n]` of a rest-to-rest Ruckig trajectory at times `t`."""
  n = traj.degrees_of_freedom
  q, v = np.empty((t.size, n)), np.empty((t.size, n))
  for k, prof in enumerate(traj.profiles[0]):
    assert prof.brake.duration == 0 and prof.accel.duration == 0  # we start at rest within limits
    edges = np.concatenate([[0.0], np.cumsum(prof.t)])
    ph = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, 6)
    tau = np.clip(t - edges[ph], 0.0, np.asarray(prof.t)[ph])
    p0, v0, a0, j = (np.asarray(x)[ph] for x in (prof.p, prof.v, prof.a, prof.j))
    q[:, k] = p0 + tau * (v0 + tau * (a0 / 2 + tau * j / 6))
    v[:, k] = v0 + tau * (a0 + tau * j / 2)
    done = t >= edges[-1]
    q[done, k], v[done, k] = prof.pf, prof.vf
  return q, v


def joint_targets(arm: Arm, apples) -> np.ndarray:
  """The thesis arm's joint targets of `apples` (`pidtune.robots.apple_arm.apples.joint_targets`)."""
  from pidtune.robots.apple_arm.apples import joint_targets as targets

  return targets(arm, apples)


def fast_limits(arm: Arm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """The `fast` preset's (max_velocity, max_acceleration, max_jerk) `[J_all]` from the robot's
  drives file (its `fast_*` fields, near the actuators' datasheet speeds)."""
  dr = arm.robot.load_drives()
  cols = [arm.robot.names.index(n) for n in arm.names]
  return tuple(getattr(dr, f"fast_max_{k}")[cols] for k in ("velocity", "acceleration", "jerk"))


def plan(arm: Arm, apples, traj_settings: S.TrajectorySettings = S.TrajectorySettings(),
         ctrl_dt: float = S.SimSettings.ctrl_dt) -> Trajectories:
  """Home -> apple -> hold -> home for each apple `[N, 3]` (or `[3]`, m) of the thesis arm: the
  apples as a task (`apple_task`), planned as every task is (`plan_task`)."""
  from pidtune.robots.apple_arm.apples import apple_task

  return plan_task(arm, apple_task(arm, apples), traj_settings, ctrl_dt)


def plan_task(arm: Arm, task, traj_settings: S.TrajectorySettings = S.TrajectorySettings(),
              ctrl_dt: float = S.SimSettings.ctrl_dt) -> Trajectories:
  """Every motion of a `pidtune.robots.tasks.Task`: home -> target -> hold -> home, with the
  task's holds (or `grasp_time` where it has none); `T = ceil(max duration / ctrl_dt) + 1`
  samples. The trajectories' `apples` are the task's Cartesian points (NaN for joint targets)."""
  return plan_targets(arm, task.targets, traj_settings, ctrl_dt, apples=task.points, holds=task.holds)


def plan_targets(arm: Arm, targets, traj_settings: S.TrajectorySettings = S.TrajectorySettings(),
                 ctrl_dt: float = S.SimSettings.ctrl_dt, apples=None, holds=None) -> Trajectories:
  """Home -> target -> hold -> home for joint-space targets `[N, J_all]` of any robot (the
  robot's joint order), each motion two time-optimal rest-to-rest Ruckig segments. `holds [N]`:
  s at each target (default `grasp_time`); `apples [N, 3]`: the Cartesian points the targets
  reach, when known (NaN otherwise)."""
  names = arm.names
  n = len(names)
  targets = np.atleast_2d(np.asarray(targets, dtype=np.float64))
  if targets.ndim != 2 or targets.shape[1] != n or targets.shape[0] == 0:
    raise ValueError(f"joint targets must have shape [N, {n}] ({', '.join(names)}), got {targets.shape}")
  arm.check_targets(targets, "target")
  if traj_settings.motion not in S.MOTIONS:
    raise ValueError(f"motion must be one of {', '.join(S.MOTIONS)}, got {traj_settings.motion!r}")
  robot_lim = arm.trajectory_limits() if traj_settings.motion == "slow" else fast_limits(arm)
  lim = tuple(_limits(robot_lim[i] if getattr(traj_settings, f) is None else getattr(traj_settings, f), f, names)
              for i, f in enumerate(("max_velocity", "max_acceleration", "max_jerk")))
  if not traj_settings.grasp_time >= 0 or not traj_settings.settle_time >= 0:
    raise ValueError("grasp_time and settle_time must be >= 0")
  holds = np.full(len(targets), traj_settings.grasp_time) if holds is None else np.asarray(holds, float)
  if holds.shape != (len(targets),) or not np.all(holds >= 0):
    raise ValueError(f"holds must be {len(targets)} times >= 0 (s), got {holds.tolist()}")
  home = arm.home
  segs = [(_segment(home, g, lim), _segment(g, home, lim)) for g in targets]
  durations = np.array([a.duration + h + b.duration + traj_settings.settle_time
                        for (a, b), h in zip(segs, holds)])
  T = int(np.ceil(durations.max() / ctrl_dt - 1e-9)) + 1
  t = np.arange(T) * ctrl_dt
  q_cmd = np.empty((len(segs), T, n))
  v_cmd = np.empty((len(segs), T, n))
  for i, (out, back) in enumerate(segs):
    t_back = out.duration + holds[i]
    first = t < t_back
    q_cmd[i, first], v_cmd[i, first] = _sample(out, t[first])
    q_cmd[i, ~first], v_cmd[i, ~first] = _sample(back, t[~first] - t_back)
  # The motion's samples: k = 0 .. ceil(D / dt), the last at or just past its end D.
  mask = t[None] < durations[:, None] + ctrl_dt - 1e-9
  apples = np.full((len(targets), 3), np.nan) if apples is None else apples
  # The grasp: the first sample at or after the arrival at the target.
  grasp = np.array([int(np.ceil(out.duration / ctrl_dt - 1e-9)) for out, _ in segs], np.int32)
  return Trajectories(t=t, q_cmd=q_cmd, v_cmd=v_cmd, mask=mask, duration=durations,
                      apples=apples, targets=targets, grasp=grasp)
