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
  """The harness in CI's quick mode: every stage but the script timings runs (some at fewer
  settings than the full run: the plant stage, the welds' error, the training rate) and the
  report has its ratios, the flags of each MJX stage recorded."""
  p = subprocess.run([sys.executable, str(ROOT / "experiments" / "benchmark.py"), "--quick",
                      "--steps", "50", "--no-scripts", "--out", str(tmp_path)], cwd=ROOT, capture_output=True,
                     text=True, timeout=900, env={k: v for k, v in os.environ.items() if k != "XLA_FLAGS"})
  assert p.returncode == 0, p.stderr[-3000:]
  report = json.loads((tmp_path / "bench.json").read_text())
  assert {"mjx_vs_mujoco_rollout", "mjx_frozen_vs_mujoco_rollout", "mjx_vs_c_closed_loop",
          "tuned_vs_default_flags", "plant_params_vs_constant_model", "realistic_vs_ideal"} <= set(report["ratios"])
  # each ratio is the quotient of the stages it names, as measured in this report: MJX against C
  # from the engines stage only (one process, in alternation)
  rate, best = (lambda r: r["env_steps_per_s"]), (lambda rows: max(rows, key=lambda r: r["env_steps_per_s"]))
  eng, ratios = report["engines"]["stages"], report["ratios"]
  assert ratios["mjx_vs_mujoco_rollout"] == pytest.approx(rate(eng["mjx"]) / rate(eng["mujoco_rollout"]))
  c_best = max(rate(eng["c_closed_loop"]), rate(eng["mujoco_batch"]))
  assert ratios["mjx_vs_c_closed_loop"] == pytest.approx(rate(eng["mjx"]) / c_best)
  assert ratios["frozen_vs_full_model"] == pytest.approx(rate(eng["mjx_frozen"]) / rate(eng["mjx"]))
  assert ratios["realistic_vs_ideal"] == pytest.approx(rate(eng["mjx_realistic"]) / rate(eng["mjx"]))
  assert ratios["realistic_mjx_vs_c_closed_loop"] == pytest.approx(rate(eng["mjx_realistic"])
                                                                   / rate(eng["c_closed_loop_realistic"]))
  assert ratios["realistic_mjx_vs_mujoco_rollout"] == pytest.approx(rate(eng["mjx_realistic"])
                                                                    / rate(eng["mujoco_rollout_realistic"]))
  full = best(report["mjx"]["tuned"])
  assert ratios["tuned_vs_default_flags"] == pytest.approx(rate(full) / rate(best(report["mjx"]["default"])))
  assert "frozen" not in report["mjx"]  # quick: the welded and realistic models run in the engines stage only
  # every stage timed over repeated calls for at least 0.5 s, in quick mode too (issue 23)
  for stage in [report["python_loop"], *eng.values()]:
    assert stage["calls"] * stage["wall_s"] >= 0.5, stage
  assert eng["mjx_frozen"]["welded"] == ["rail", "gripper_roll", "finger_left", "finger_right"]
  assert eng["mjx"]["welded"] == [] and len({r["B"] for r in eng.values()}) == 1
  assert set(report["compile"]) == {"rollout cold", "rollout warm"}  # quick: the training update's in the full run
  # pidtune's chain step beside mjx.step (quick: without the two stages only the full run's figures need)
  assert ratios["chain_vs_mjx"] == pytest.approx(rate(eng["chain"]) / rate(eng["mjx"]))
  assert ratios["chain_vs_c_closed_loop"] == pytest.approx(rate(eng["chain"]) / c_best)
  assert ratios["realistic_chain_vs_c_closed_loop"] == pytest.approx(rate(eng["chain_realistic"])
                                                                     / rate(eng["c_closed_loop_realistic"]))
  assert not {"mjx_auto_welds", "chain_frozen"} & set(eng) and "auto_welds_vs_full_model" not in ratios
  assert {r["engine"] for r in report["mjx"]["tuned"]} == {"chain"}
  assert report["training"]["after"]["updates_per_s"] > 0 and (tmp_path / "bench.md").is_file()
  flags = {k: {r["xla"]["XLA_FLAGS"] for r in rows} for k, rows in report["mjx"].items()}
  assert all("--xla_cpu_use_fusion_emitters=false" in f for f in flags["tuned"])
  assert "--xla_cpu_use_fusion_emitters=false" in report["engines"]["xla"]["XLA_FLAGS"]
  assert not any("fusion_emitters" in f for f in flags["default"])
  assert report["freeze_error"]["thesis_apple"]["max"] < 2e-4
  # quick: the full run's other plant rows, workspace apples and training rate before the levers left out
  plant = report["mjx_plant_params"]
  assert set(plant) == {"constant", "params"}
  assert ratios["plant_params_vs_constant_model"] == pytest.approx(rate(plant["params"]) / rate(plant["constant"]))
  assert set(report["freeze_error"]) == {"gains", "thesis_apple"} and set(report["training"]) == {"after"}
  assert not {"plant_payload_vs_constant_model", "a2c_updates_after_vs_before"} & set(ratios)
