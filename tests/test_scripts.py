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
  # J2 ran on its HEBI module (the realistic plant): its gains go in the module's gains file
  assert tail[-1].startswith(f"next     pidtune export --run {d} --format hebi --out gains.xml"), tail
  said = [ln for ln in tail if ln.startswith("margins  ")]
  assert [ln.split(":")[0] for ln in said] == ["margins  policy", "margins  best sample"], tail
  assert set(result["margins"]["policy"]) == {"J2"} and "phase_margin_deg" in result["margins"]["policy"]["J2"]
  # resuming a finished run adds nothing, keeps every row and reports its result.json as written
  # (not simulated again: the file untouched), ending with the same lines
  rows, res = (d / "metrics.csv").read_text(), (d / "result.json").stat()
  p = run_script("single_apple.py", "--resume", str(d), "--no-progress")
  assert p.returncode == 0, p.stderr[-3000:]
  assert (d / "metrics.csv").read_text() == rows and (d / "result.json").stat().st_mtime_ns == res.st_mtime_ns
  assert p.stdout.strip().splitlines()[-7:] == tail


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


def test_the_ending_names_the_modules_gains_file_where_the_joints_ran_on_their_modules():
  """The main job's joints run on their HEBI modules on the realistic plant: their gains are the
  modules' position gains, which a HEBI gains file holds (a ros2 file's JTC for them carries none),
  so the ending's next command is `--format hebi`; on the ideal plant (the host's PID) ros2."""
  from pidtune.run.runner import ending

  res = {"joints": ["J1", "J2"]}
  hebi, host = ending(res, "runs/x", ("J1", "J2"))[-1], ending(res, "runs/x")[-1]
  assert hebi.startswith("next     pidtune export --run runs/x --format hebi --out gains.xml") and "J1, J2" in hebi
  assert host.startswith("next     pidtune export --run runs/x --format ros2 --out gains.yaml")
  mixed = ending({"joints": ["J1", "wrist"]}, "runs/x", ("J1",))[-1]
  assert "--format ros2 the host's wrist" in mixed
