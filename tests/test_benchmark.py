"""The benchmark harness in CI's quick mode, run as a user runs it (its own file: it takes minutes
cold, and pytest-xdist starts it first beside the rest)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_quick(tmp_path):
  """The harness in CI's quick mode: every stage but the script timings runs and the report has
  its ratios, the flags of each MJX stage recorded."""
  p = subprocess.run([sys.executable, str(ROOT / "experiments" / "benchmark.py"), "--quick",
                      "--steps", "50", "--no-scripts", "--out", str(tmp_path)], cwd=ROOT, capture_output=True,
                     text=True, timeout=900, env={k: v for k, v in os.environ.items() if k != "XLA_FLAGS"})
  assert p.returncode == 0, p.stderr[-3000:]
  report = json.loads((tmp_path / "bench.json").read_text())
  assert {"mjx_vs_mujoco_rollout", "mjx_frozen_vs_mujoco_rollout", "mjx_vs_c_closed_loop",
          "tuned_vs_default_flags", "plant_params_vs_constant_model"} <= set(report["ratios"])
  # each ratio is the quotient of the stages it names, as measured in this report
  rate, best = (lambda r: r["env_steps_per_s"]), (lambda rows: max(rows, key=lambda r: r["env_steps_per_s"]))
  full, ratios = best(report["mjx"]["tuned"]), report["ratios"]
  assert ratios["mjx_vs_mujoco_rollout"] == pytest.approx(rate(full) / rate(report["mujoco_rollout"][-1]))
  assert ratios["tuned_vs_default_flags"] == pytest.approx(rate(full) / rate(best(report["mjx"]["default"])))
  assert ratios["frozen_vs_full_model"] == pytest.approx(rate(best(report["mjx"]["frozen"])) / rate(full))
  # the realistic plant against its own C reference and open-loop ceiling (issue 23)
  real = best(report["mjx"]["realistic"])
  assert ratios["realistic_mjx_vs_c_closed_loop"] == pytest.approx(rate(real) / rate(report["c_closed_loop_realistic"]))
  assert ratios["realistic_mjx_vs_mujoco_rollout"] == pytest.approx(rate(real) / rate(report["mujoco_rollout_realistic"]))
  # every stage timed over repeated calls for at least 0.5 s, in quick mode too (issue 23)
  for stage in (report["c_closed_loop"], report["mujoco_batch"], report["python_loop"], report["c_closed_loop_realistic"]):
    assert stage["calls"] * stage["wall_s"] >= 0.5, stage
  assert {"rollout cold", "rollout warm", "train_update cold", "train_update warm"} <= set(report["compile"])
  assert report["training"]["after"]["updates_per_s"] > 0 and (tmp_path / "bench.md").is_file()
  flags = {k: {r["xla"]["XLA_FLAGS"] for r in rows} for k, rows in report["mjx"].items()}
  assert all("--xla_cpu_use_fusion_emitters=false" in f for f in flags["tuned"] | flags["frozen"])
  assert not any("fusion_emitters" in f for f in flags["default"])
  assert report["mjx"]["frozen"][0]["welded"] == ["rail", "gripper_roll", "finger_left", "finger_right"]
  assert report["freeze_error"]["thesis_apple"]["max"] < 2e-4
