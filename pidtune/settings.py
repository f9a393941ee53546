"""Every constant of pidtune in one place, each with where it comes from.

Settings are frozen dataclasses: pass a modified copy (``dataclasses.replace``), never mutate.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

#: The thesis arm, shipped inside the package (package data: a wheel carries it).
MODEL_PATH = Path(__file__).resolve().parent / "robots" / "apple_arm" / "apple_arm.xml"

# Thesis names of the actuators (3.1, 5.1.1) -> MJCF joint names. The only place the mapping lives.
JOINTS: dict[str, str] = {
    "rail": "rail",
    "J1": "shoulder",
    "J2": "elbow",
    "wrist": "wrist",
    "gripper_roll": "gripper_roll",
    "finger_left": "finger_left",
    "finger_right": "finger_right",
}
#: The joints under PID control, in this order in every `[.., J_all]` array.
CONTROLLED: tuple[str, ...] = tuple(JOINTS)

GAIN_NAMES = ("Kp", "Ki", "Kd")
#: Gain ranges, thesis 4.2 / 5.1: Kp in [0, 1000], Ki in [0, 1], Kd in [0, 100].
GAIN_LOW = np.array([0.0, 0.0, 0.0])
GAIN_HIGH = np.array([1000.0, 1.0, 100.0])

#: Thesis baseline (Table 5.2): J1 15/0/1, J2 30/0/1 (HEBI defaults, Kd improved by Ziegler-Nichols).
BASELINE_GAINS: dict[str, tuple[float, float, float]] = {"J1": (15.0, 0.0, 1.0), "J2": (30.0, 0.0, 1.0)}

#: The thesis' single apple (5.1.1).
THESIS_APPLE = (0.0, 0.625, 0.5)

#: Workspace of thesis 5.1.2: x in [-0.5, 0.5], y in [0.5, 0.75], z in [0.3, 1.5] m.
WORKSPACE_LOW = np.array([-0.5, 0.5, 0.3])
WORKSPACE_HIGH = np.array([0.5, 0.75, 1.5])

#: The basket under the home pose (grasp point, m); the `home` keyframe of the MJCF is IK of it.
BASKET = (0.6, 0.2, 0.5)


@dataclasses.dataclass(frozen=True)
class PIDDefaults:
  """Fixed gains of the joints that are not being tuned, `(Kp, Ki, Kd)` in SI units.

  Rotary joints: Nm/rad, Nm/(rad s), Nm s/rad; the rail: N/m, N/(m s), N s/m. The rail's integral
  carries the arm's weight (about 3.3 kg x 9.81 = 32 N), hence its clamp.
  """

  gains: tuple[tuple[str, tuple[float, float, float]], ...] = (
      ("rail", (4000.0, 4000.0, 300.0)),
      ("J1", BASELINE_GAINS["J1"]),
      ("J2", BASELINE_GAINS["J2"]),
      ("wrist", (20.0, 0.5, 0.2)),
      ("gripper_roll", (10.0, 0.5, 0.1)),
      ("finger_left", (2.0, 0.0, 0.02)),
      ("finger_right", (2.0, 0.0, 0.02)),
  )
  #: |Ki * integral| <= clamp (anti-windup, ros_control's i_clamp), per joint in N or Nm.
  i_clamp: tuple[tuple[str, float], ...] = (
      ("rail", 60.0),
      ("J1", 2.0),
      ("J2", 2.0),
      ("wrist", 1.0),
      ("gripper_roll", 1.0),
      ("finger_left", 0.1),
      ("finger_right", 0.1),
  )

  def gain_array(self) -> np.ndarray:
    """`[J_all, 3]` in `CONTROLLED` order."""
    d = dict(self.gains)
    return np.array([d[n] for n in CONTROLLED], dtype=np.float64)

  def clamp_array(self) -> np.ndarray:
    """`[J_all]` in `CONTROLLED` order."""
    d = dict(self.i_clamp)
    return np.array([d[n] for n in CONTROLLED], dtype=np.float64)


@dataclasses.dataclass(frozen=True)
class TrajectorySettings:
  """Ruckig limits per controlled joint (`CONTROLLED` order) and the motion's timing.

  Slow against the actuators' top speeds (X8-16 ~1.6 rad/s, X8-9 ~3.1 rad/s) so the thesis'
  baseline gains can follow, as the thesis chose "heavier limits" to avoid aborted motions (5.2.1).
  """

  max_velocity: tuple[float, ...] = (0.3, 0.8, 1.0, 1.5, 1.5, 1.0, 1.0)  # m/s or rad/s
  max_acceleration: tuple[float, ...] = (0.5, 1.5, 2.0, 3.0, 3.0, 2.0, 2.0)  # m/s^2 or rad/s^2
  max_jerk: tuple[float, ...] = (2.0, 6.0, 8.0, 12.0, 12.0, 8.0, 8.0)  # m/s^3 or rad/s^3
  grasp_time: float = 0.5  # s, hold at the apple
  settle_time: float = 0.0  # s, extra hold at home after the return (part of the reward window)


@dataclasses.dataclass(frozen=True)
class SimSettings:
  """Physics, control and crash settings of a rollout."""

  sim_dt: float = 0.002  # s, physics step (written into the model's opt.timestep)
  ctrl_dt: float = 0.002  # s, PID period; a multiple of sim_dt
  friction_velocity: float = 0.01  # rad/s or m/s, v_s of the smooth Coulomb law tanh(v / v_s)
  crash_error: float = 0.5  # rad or m; |q_cmd - q| above this on any controlled joint is a crash
  crash_reward: float = -3.0  # thesis 5.2.1
  chunk_size: int = 1024  # rollouts per jitted call; bounds memory for any batch
  unroll: int = 1  # lax.scan unroll of the control loop
  pid: PIDDefaults = PIDDefaults()

  def validate(self) -> None:
    """Raises ValueError naming the first bad setting (before any model is built)."""
    for name in ("sim_dt", "ctrl_dt", "friction_velocity", "crash_error"):
      v = getattr(self, name)
      if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a finite number > 0 (seconds, or rad / m), got {v!r}")
    if not np.isfinite(self.crash_reward):
      raise ValueError(f"crash_reward must be finite, got {self.crash_reward!r}")
    for name in ("chunk_size", "unroll"):
      v = getattr(self, name)
      if not isinstance(v, int) or isinstance(v, bool) or v < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    self.substeps  # noqa: B018  (the ctrl_dt / sim_dt pair)

  @property
  def substeps(self) -> int:
    if not (self.sim_dt > 0 and self.ctrl_dt > 0):
      raise ValueError(f"sim_dt={self.sim_dt} and ctrl_dt={self.ctrl_dt} must be > 0")
    n = round(self.ctrl_dt / self.sim_dt)
    if n < 1 or abs(n * self.sim_dt - self.ctrl_dt) > 1e-9:
      raise ValueError(
          f"ctrl_dt={self.ctrl_dt} must be a positive multiple of sim_dt={self.sim_dt}"
      )
    return n
