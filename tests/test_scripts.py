"""The experiment scripts as a user runs them: subprocesses with tiny budgets."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run_script(name, *args, timeout=600):
  env = dict(os.environ)
  env.pop("XLA_FLAGS", None)
  return subprocess.run([sys.executable, str(ROOT / "experiments" / name), *args], cwd=ROOT,
                        capture_output=True, text=True, timeout=timeout, env=env)


def test_single_apple_script(tmp_path):
  d = tmp_path / "single"
  p = run_script("single_apple.py", "--joints", "J2", "--updates", "4", "--batch", "4",
                 "--log-every", "2", "--run-dir", str(d), "--no-progress")
  assert p.returncode == 0, p.stderr[-3000:]
  result = json.loads((d / "result.json").read_text())
  assert list(result["policy"]["gains"]) == ["J2"] and result["updates"] == 4
  # it ends with a few lines a person reads: the result against the baseline, the next command
  # the policy's and the best sample's phase margins, each in result.json too
  tail = p.stdout.strip().splitlines()[-7:]
  assert tail[0].startswith("result   policy") and "against the baseline's" in tail[0], tail
  assert tail[-1].startswith(f"next     pidtune export --run {d} "), tail
  said = [ln for ln in tail if ln.startswith("margins  ")]
  assert [ln.split(":")[0] for ln in said] == ["margins  policy", "margins  best sample"], tail
  assert set(result["margins"]["policy"]) == {"J2"} and "phase_margin_deg" in result["margins"]["policy"]["J2"]
  # resuming a finished run adds nothing and keeps every row
  rows = (d / "metrics.csv").read_text()
  p = run_script("single_apple.py", "--resume", str(d), "--no-progress")
  assert p.returncode == 0, p.stderr[-3000:]
  assert (d / "metrics.csv").read_text() == rows


def test_multi_apple_script(tmp_path):
  d = tmp_path / "multi"
  p = run_script("multi_apple.py", "--n-train", "4", "--n-test", "3", "--epochs", "2", "--batch", "2",
                 "--run-dir", str(d), "--no-progress")
  assert p.returncode == 0, p.stderr[-3000:]
  result = json.loads((d / "result.json").read_text())
  assert result["test_total"] == 3 and len(result["test"]) == 3
  rows = result["test"]
  assert result["test_improved"] == sum(r["policy_reward"] > r["baseline_reward"] for r in rows)
  # a row's policy reward is what `pidtune evaluate` gives its apple and gains (one rollout, to the bit)
  r = rows[0]
  flags = [f"--gains={j}=" + ",".join(repr(x) for x in g) for j, g in r["gains"].items()]
  apple = ",".join(repr(x) for x in r["apple"])
  p = subprocess.run([sys.executable, "-m", "pidtune.cli", "evaluate", "--json", f"--apple={apple}", *flags],
                     capture_output=True, text=True, timeout=600, cwd=ROOT)
  assert p.returncode == 0, p.stderr[-3000:]
  assert json.loads(p.stdout)["reward"] == r["policy_reward"]
  assert (d / "reward_over_apples_test.png").is_file() and (d / "reward_over_apples_train.png").is_file()
  assert 0 <= result["train_improved"] <= 4


@pytest.mark.parametrize("args, needle", [
    (["--batch", "-2"], "batch must be an integer >= 1"),
    (["--apple", "0", "0.9", "0.5"], "y=0.9 is outside the workspace"),
    (["--plant-samples", "3"], "plant_samples > 1 scores each gain set on several perturbed plants: it needs randomize"),
    (["--motion", "quick"], "invalid choice: 'quick'"),
    (["--tuner", "cmaes", "--per-candidate", "3"], "per_candidate must be an integer >= 1 dividing the batch 64"),
    (["--per-candidate", "2"], "per_candidate is for the black-box and gradient tuners"),
    (["--tuner", "relay", "--relay-rule", "amigo"], "invalid choice: 'amigo'"),
])
def test_bad_settings_fail_fast(tmp_path, args, needle):
  p = run_script("single_apple.py", *args, "--run-dir", str(tmp_path / "x"), "--no-progress")
  assert p.returncode != 0 and needle in p.stderr
  assert not (tmp_path / "x").exists()


def test_plant_study_script(tmp_path):
  p = run_script("plant_study.py", "--samples", "4", "--apples", "2", "--regret-samples", "3",
                 "--out-dir", str(tmp_path / "study"), "--no-progress", "--motion", "fast")
  assert p.returncode == 0, p.stderr[-3000:]
  s = json.loads((tmp_path / "study" / "plant_study.json").read_text())
  assert s["plant"] == "realistic" and s["thesis_apple"]["rows"] == 4 and len(s["regret"]["apples"]) == 2
  assert s["regret"]["regret_median"] >= 0 and (tmp_path / "study" / "plant_study.md").is_file()
  # re-run: the sweeps resume from their CSVs (nothing new to simulate)
  p = run_script("plant_study.py", "--samples", "4", "--apples", "2", "--regret-samples", "3",
                 "--out-dir", str(tmp_path / "study"), "--no-progress", "--motion", "fast")
  assert p.returncode == 0 and "0 new" in p.stderr
