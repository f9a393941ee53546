"""The thesis arm: its MJCF (`apple_arm.xml`, every number with its source), its controller
description (`robot.toml`) and its closed-form IK (`kinematics.py`), shipped as package data."""

from __future__ import annotations

import functools
from pathlib import Path

ROBOT_FILE = Path(__file__).resolve().parent / "robot.toml"


@functools.lru_cache(maxsize=1)
def robot():
  """The thesis arm's `Robot` (read once; frozen)."""
  from pidtune.robots.robot import load_robot

  return load_robot(ROBOT_FILE)


def load_arm(path=None, sim_dt: float | None = None):
  """The compiled `Arm` of a robot description (TOML; default: the thesis arm shipped with
  pidtune), at `sim_dt` (default `SimSettings.sim_dt`)."""
  from pidtune import settings as S
  from pidtune.robots.robot import load_robot

  rob = robot() if path is None else load_robot(path)
  return rob.load(S.SimSettings.sim_dt if sim_dt is None else sim_dt)
