"""`pidtune train` on a robot that is not the thesis arm: a 3-joint MJCF with servo actuators and
a task file, tuned end to end on a tiny budget, then resumed."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROBOT = Path(__file__).resolve().parent / "robots" / "three_link"


def pidtune(*args):
  env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
  return subprocess.run([sys.executable, "-m", "pidtune.cli", *map(str, args)], capture_output=True,
                        text=True, timeout=900, env=env)


def test_train_any_robot_on_a_task_file(tmp_path):
  d = tmp_path / "run"
  p = pidtune("train", "--robot", ROBOT / "three_link.toml", "--task", ROBOT / "points.toml",
              "--updates", "6", "--batch", "8", "--log-every", "3", "--run-dir", d, "--no-progress")
  assert p.returncode == 0, p.stderr[-3000:]
  result = json.loads((d / "result.json").read_text())
  assert result["robot"] == "three_link" and result["updates"] == 6
  assert list(result["policy"]["gains"]) == ["yaw", "pitch", "elbow"]  # every tuned joint
  assert len(result["best_sample"]["per_target"]) == 2
  assert result["best_sample"]["reward"] >= max(result["baseline"]["reward"], -3.0) or result["crash_rate"] > 0
  settings = json.loads((d / "settings.json").read_text())
  assert settings["experiment"] == "train-three_link-points" and settings["task"].endswith("points.toml")
  rows = (d / "metrics.csv").read_text()
  p = pidtune("train", "--resume", d, "--no-progress")  # a finished run: nothing added
  assert p.returncode == 0, p.stderr[-3000:]
  assert (d / "metrics.csv").read_text() == rows
