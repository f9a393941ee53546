"""An excitation motion for identifying a robot's plant: per joint (the joints at once, the others
held at home), moves of several amplitudes at two speeds with speed reversals through home and holds,
inside the joint's range and the robot file's velocity, acceleration and jerk limits. Each move is
a minimum-jerk segment (peak velocity 1.875 A / T, acceleration 5.77 A / T^2, jerk 60 A / T^3 for
a move of A in T); then per joint, one at a time, a swept sine from 0.3 to 20 Hz (`chirp`) for the
loop's frequency response. Written as a reference CSV (`pidtune.identify.logs`) and as a
`control_msgs/action/FollowJointTrajectory` goal YAML (`trajectory_msgs/JointTrajectory` under
`trajectory:`), which `ros2 action send_goal` takes.
"""

from __future__ import annotations

import numpy as np

from pidtune.sim.trajectory import Trajectories

#: Amplitudes as fractions of the room from home to the nearer end of the range (and at most
#: MAX_AMPLITUDE rad or m), speeds as fractions of the robot file's max_velocity.
AMPLITUDES = (0.1, 0.3, 0.6)
SPEEDS = (0.5, 1.0)
MAX_AMPLITUDE = 0.5
HOLD_S = 0.2
#: The swept sine each joint ends on, one joint at a time (the others holding): log-swept from
#: CHIRP_F0 to CHIRP_F1 Hz over CHIRP_S s, its amplitude at each instant the largest inside the
#: robot file's velocity and acceleration limits and the drives file's fast jerk at that frequency
#: (x CHIRP_MARGIN, `_chirp_limits`) and the smallest move's room: it shows the loop's frequency
#: response (`pidtune.identify.frf`) where the moves show its large-signal behaviour. On the thesis
#: arm the caps leave about one encoder count (0.38 mrad) at 10 Hz; 20 Hz, the sweep's top, is
#: past what a log there resolves (the estimate's coherence says where).
CHIRP_F0, CHIRP_F1, CHIRP_S, CHIRP_MARGIN = 0.3, 20.0, 8.0, 0.8


def chirp(home: float, room: float, caps, dt: float, sweep=(CHIRP_F0, CHIRP_F1, CHIRP_S)) -> tuple[np.ndarray, np.ndarray]:
  """(q, v) of a log-swept sine about `home`, `caps` its (v_max, a_max, j_max), `sweep` its (f0,
  f1 Hz, duration T s): frequency f(t) = f0 (f1 / f0)^(t / T), amplitude
  A(t) = CHIRP_MARGIN x (a smooth) min(room, v_max / w, a_max / w^2, j_max / w^3) at w = 2 pi f(t),
  faded in and out over one period of f0 (a raised cosine), so the motion starts and ends at rest
  at home."""
  v_max, a_max, j_max = caps
  f0, f1, duration = sweep
  t = np.arange(int(round(duration / dt)) + 1) * dt
  k = np.log(f1 / f0) / duration
  f = f0 * np.exp(k * t)
  phase = 2 * np.pi * f0 * (np.exp(k * t) - 1.0) / k
  w = 2 * np.pi * f
  # a smooth minimum of the caps (the p-norm of their reciprocals, p = 4: at most the least of them),
  # so the envelope has no kink where one cap takes over from another (a kink is a step of its
  # slope: an acceleration spike)
  caps = np.stack([np.full_like(w, room), v_max / w, a_max / w**2, j_max / w**3])
  amp = CHIRP_MARGIN * np.sum(caps**-4.0, axis=0) ** -0.25
  ramp = min(1.0 / f0, duration / 4)
  fade = np.clip(np.minimum(t, duration - t) / ramp, 0.0, 1.0)
  env = amp * 0.5 * (1 - np.cos(np.pi * fade))
  q = home + env * np.sin(phase)
  v = np.gradient(q, dt)
  return q, v


def _segment(a, b, v_max, a_max, j_max, dt):
  """(q, v) samples of a minimum-jerk move from a to b within the limits (the first sample at a)."""
  A = abs(b - a)
  if A == 0:
    return np.empty(0), np.empty(0)
  T = max(1.875 * A / v_max, np.sqrt(5.7735 * A / a_max), np.cbrt(60.0 * A / j_max))
  T = dt * np.ceil(T / dt)
  s = np.arange(1, int(round(T / dt)) + 1) * dt / T
  q = a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)
  v = (b - a) / T * (30 * s**2 - 60 * s**3 + 30 * s**4)
  return q, v


def _chirp_limits(arm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """The swept sine's velocity, acceleration and jerk caps `[J_all]`: the robot file's velocity and
  acceleration (the user's motion limits), and the drives file's fast-motion jerk where it gives
  one (the robot file's jerk is a planner's smoothness choice: the thesis arm's slow 6 rad/s^3
  would leave under an encoder count above 4 Hz, its fast 67 rad/s^3 one count at 10 Hz)."""
  vmax, amax, jmax = (a.copy() for a in arm.trajectory_limits())
  if arm.robot.drives is not None:
    f = np.asarray(arm.robot.load_drives().fast_max_jerk, float)
    jmax = np.where(np.isfinite(f) & (f > jmax), f, jmax)
  return vmax, amax, jmax


def excitation(arm, joints, dt: float, chirps: bool = True) -> Trajectories:
  """The excitation motion of `joints` (the robot's names) of `arm`, sampled at `dt`: one
  `Trajectories` of one motion, every joint of the arm in it (the others at home). The joints
  move at once, each its own sequence (every other joint's amplitudes in reverse order, so no two
  move alike), the shorter ones holding at home at the end; then (`chirps`) each joint's swept
  sine (`chirp`) in turn, the smallest move's room its largest amplitude."""
  home = arm.home.copy()
  vmax, amax, jmax = arm.trajectory_limits()
  hold = int(round(HOLD_S / dt))
  seqs = {}
  for n, name in enumerate(joints):
    j = arm.index(name)
    lo, hi = arm.joint_range[j]
    room = min(home[j] - lo, hi - home[j], MAX_AMPLITUDE / AMPLITUDES[-1])
    if room <= 0:
      raise ValueError(f"joint {name}: home {home[j]:g} is at an end of its range [{lo:g}, {hi:g}]; "
                       f"an excitation needs room on both sides")
    here, qs, vs = home[j], [np.array([home[j]])], [np.zeros(1)]
    for amp in AMPLITUDES if n % 2 == 0 else AMPLITUDES[::-1]:
      for speed in SPEEDS:
        for target in (home[j] + amp * room, home[j] - amp * room, home[j]):
          q, v = _segment(here, target, speed * vmax[j], amax[j], jmax[j], dt)
          qs += [q, np.full(hold, target)]
          vs += [v, np.zeros(hold)]
          here = target
    seqs[j] = (np.concatenate(qs), np.concatenate(vs))
  moves = max(len(q) for q, _ in seqs.values()) + hold
  # then each joint's swept sine in turn, the others holding at home
  sweeps = {}
  start = moves
  caps = _chirp_limits(arm)
  for name in joints if chirps else ():
    j = arm.index(name)
    lo, hi = arm.joint_range[j]
    room = AMPLITUDES[0] * min(home[j] - lo, hi - home[j], MAX_AMPLITUDE / AMPLITUDES[-1])
    q, v = chirp(home[j], room, [lim[j] for lim in caps], dt)
    sweeps[j] = (start, q, v)
    start += len(q) + hold
  T = start
  q_cmd, v_cmd = np.repeat(home[None], T, 0), np.zeros((T, len(home)))
  for j, (q, v) in seqs.items():
    q_cmd[:len(q), j], v_cmd[:len(v), j] = q, v
  for j, (a, q, v) in sweeps.items():
    q_cmd[a:a + len(q), j], v_cmd[a:a + len(v), j] = q, v
  return Trajectories(t=dt * np.arange(T), q_cmd=q_cmd[None], v_cmd=v_cmd[None], mask=np.ones((1, T), bool),
                      duration=np.array([dt * (T - 1)]), apples=np.zeros((1, 3)), targets=q_cmd[None, -1].copy())


def trajectory_yaml(arm, joints, traj: Trajectories, every: int = 10) -> str:
  """The motion as a FollowJointTrajectory goal (MJCF joint names, every `every`-th sample)."""
  cols = [arm.index(j) for j in joints]
  names = [arm.joint_names[c] for c in cols]
  lines = ["# pidtune excite: ros2 action send_goal <controller>/follow_joint_trajectory",
           "#   control_msgs/action/FollowJointTrajectory \"$(cat this_file)\"",
           "trajectory:", f"  joint_names: [{', '.join(names)}]", "  points:"]
  for k in range(0, traj.q_cmd.shape[1], every):
    t = float(traj.t[k])
    sec, ns = int(t), int(round((t - int(t)) * 1e9))
    pos = ", ".join(f"{traj.q_cmd[0, k, c]:.6f}" for c in cols)
    vel = ", ".join(f"{traj.v_cmd[0, k, c]:.6f}" for c in cols)
    lines.append(f"    - {{positions: [{pos}], velocities: [{vel}], time_from_start: {{sec: {sec}, nanosec: {ns}}}}}")
  return "\n".join(lines) + "\n"
