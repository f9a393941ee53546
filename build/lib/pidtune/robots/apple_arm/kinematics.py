"""Closed-form inverse and forward kinematics of the arm (thesis 3.1 geometry).

Geometry (from models/apple_arm.xml): the grasp point lies on the gripper roll axis at the
carriage height, `L1 = 0.45` m shoulder to elbow, `L2 = 0.35` m elbow to wrist, `L3 = 0.20` m wrist
to grasp point. The gripper's heading is held at +y (facing the tree row).

Elbow branch: the elbow angle is taken in (0, pi) (the forearm turns counter-clockwise from the
upper arm seen from above), the branch the elbow's range `[0, pi]` allows.
"""

from __future__ import annotations

import numpy as np

from pidtune.robots.apple_arm import constants as AA

L1, L2, L3 = 0.45, 0.35, 0.20
HEADING = np.pi / 2  # gripper heading in the horizontal plane: +y


def _wrap(a):
  return (a + np.pi) % (2 * np.pi) - np.pi


def check_apples(apples, workspace: bool = True) -> np.ndarray:
  """Returns `apples` as `[N, 3]` float64 or raises ValueError naming the bad coordinate."""
  a = np.asarray(apples, dtype=np.float64)
  if a.ndim == 1:
    a = a[None]
  if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] == 0:
    raise ValueError(f"apples must have shape [N, 3] with N >= 1, got {np.shape(apples)}")
  for i, p in enumerate(a):
    for k, axis in enumerate("xyz"):
      if not np.isfinite(p[k]):
        raise ValueError(f"apple {i}: {axis}={p[k]} is not finite")
      if workspace and not AA.WORKSPACE_LOW[k] <= p[k] <= AA.WORKSPACE_HIGH[k]:
        raise ValueError(
            f"apple {i}: {axis}={p[k]:g} is outside the workspace "
            f"[{AA.WORKSPACE_LOW[k]:g}, {AA.WORKSPACE_HIGH[k]:g}] (thesis 5.1.2)"
        )
  return a


def inverse_kinematics(apples, workspace: bool = True) -> np.ndarray:
  """Joint targets `[N, 4]` (rail m, shoulder, elbow, wrist rad) putting the grasp point on each apple.

  Args:
    apples: `[N, 3]` or `[3]` grasp-point positions in metres (world frame).
    workspace: also require the apple to lie in the thesis workspace (set False for the basket).

  Raises:
    ValueError: an apple outside the workspace, or out of the arm's reach, naming the coordinate.
  """
  a = check_apples(apples, workspace)
  wx, wy = a[:, 0] - L3 * np.cos(HEADING), a[:, 1] - L3 * np.sin(HEADING)
  r2 = wx**2 + wy**2
  c2 = (r2 - L1**2 - L2**2) / (2 * L1 * L2)
  for i in np.flatnonzero((c2 > 1) | (c2 < -1)):
    raise ValueError(
        f"apple {i} at {a[i].tolist()} is out of reach: the wrist would be {np.sqrt(r2[i]):.3f} m "
        f"from the shoulder axis, the arm reaches [{abs(L1 - L2):.2f}, {L1 + L2:.2f}] m"
    )
  q2 = np.arccos(c2)
  q1 = np.arctan2(wy, wx) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
  q3 = _wrap(HEADING - q1 - q2)
  return np.stack([a[:, 2], q1, q2, q3], axis=-1)


def forward_kinematics(q: np.ndarray) -> np.ndarray:
  """Grasp point `[N, 3]` from `[N, 4]` (rail, shoulder, elbow, wrist); the closed form of the MJCF."""
  q = np.atleast_2d(q)
  a1, a12, a123 = q[:, 1], q[:, 1] + q[:, 2], q[:, 1] + q[:, 2] + q[:, 3]
  x = L1 * np.cos(a1) + L2 * np.cos(a12) + L3 * np.cos(a123)
  y = L1 * np.sin(a1) + L2 * np.sin(a12) + L3 * np.sin(a123)
  return np.stack([x, y, q[:, 0]], axis=-1)
