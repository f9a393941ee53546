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
  # result.json's figures as an outside evaluation gives them: each target's reward of the best
  # sample's gains, one rollout per target (B = 1), from `pidtune evaluate`, to the bit
  best = result["best_sample"]
  flags = [f"--gains={j}=" + ",".join(repr(x) for x in g) for j, g in best["gains"].items()]
  p = pidtune("evaluate", "--robot", ROBOT / "three_link.toml", "--task", ROBOT / "points.toml",
              "--plant", "ideal", "--json", *flags)
  assert p.returncode == 0, p.stderr[-3000:]
  assert [t["reward"] for t in json.loads(p.stdout)["per_target"]] == best["per_target"]
  # and the best sample is the best non-crashed sample the run drew
  import numpy as np

  blocks = [np.load(f) for f in sorted((d / "samples").glob("*.npz"))]
  reward = np.concatenate([b["reward"].reshape(-1) for b in blocks])
  crashed = np.concatenate([b["crashed"].reshape(-1) for b in blocks])
  gains = np.concatenate([b["gains"].reshape(-1, 3, 3) for b in blocks])
  i = int(np.argmax(np.where(crashed, -np.inf, reward)))
  assert gains[i].tolist() == list(best["gains"].values())
  settings = json.loads((d / "settings.json").read_text())
  assert settings["experiment"] == "train-three_link-points" and settings["task"].endswith("points.toml")
  rows = (d / "metrics.csv").read_text()
  p = pidtune("train", "--resume", d, "--no-progress")  # a finished run: nothing added
  assert p.returncode == 0, p.stderr[-3000:]
  assert (d / "metrics.csv").read_text() == rows
