"""The thesis' apples as a task: closed-form IK (`kinematics.py`) to the arm's joint targets, the
apple's coordinates as the policy's features. One path for every task (`Task`, `plan_task`)."""

from __future__ import annotations

import numpy as np

from pidtune.robots.apple_arm import kinematics
from pidtune.robots.tasks import Task

#: The joints the closed-form IK solves, in its column order (`kinematics.inverse_kinematics`).
IK_JOINTS = ("rail", "J1", "J2", "wrist")


def joint_targets(arm, apples) -> np.ndarray:
  """`[N, J_all]` joint targets of the thesis arm: IK for rail/J1/J2/wrist, home for the gripper
  joints. Raises ValueError naming an apple outside the workspace or a joint out of its range."""
  ik = kinematics.inverse_kinematics(apples)
  tgt = np.repeat(arm.home[None], ik.shape[0], axis=0)
  for col, name in enumerate(IK_JOINTS):
    tgt[:, arm.index(name)] = ik[:, col]
  arm.check_targets(tgt, "apple")
  return tgt


def apple_task(arm, apples, name: str = "apples") -> Task:
  """The motions home -> apple -> hold -> home to each apple `[N, 3]` (m), holding
  `TrajectorySettings.grasp_time` at each (thesis 5.1)."""
  points = kinematics.check_apples(apples)
  return Task(name=name, targets=joint_targets(arm, points), holds=None, points=points, kind="apples")
