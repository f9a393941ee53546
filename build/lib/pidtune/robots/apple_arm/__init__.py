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
