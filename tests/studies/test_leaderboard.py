"""experiments/leaderboard.py --quick: the rows, tables and figure it writes, the scores against
an independent evaluation of a run's recommendation, a SIGKILLed leaderboard resumed to the same
rows, and a folder of another leaderboard refused."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
ARGS = ["--quick", "--tuners", "a2c", "cmaes"]
STABLE = ("plant", "task", "tuner", "seed", "budget", "updates", "rollouts", "reward", "best_sample", "crash_rate")


def _run(out, *extra, wait=True):
  cmd = [sys.executable, str(ROOT / "experiments" / "leaderboard.py"), *ARGS, "--out-dir", str(out), *extra]
  if not wait:
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
  return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=1500)


def _rows(out, task=None, tuner=None):
  with open(out / "leaderboard.csv", newline="") as f:
    return sorted(tuple(r[k] for k in STABLE) for r in csv.DictReader(f)
                  if task in (None, r["task"]) and tuner in (None, r["tuner"]))


@pytest.fixture(scope="module")
def board(tmp_path_factory):
  out = tmp_path_factory.mktemp("lb") / "board"
  res = _run(out)
  assert res.returncode == 0, res.stdout + res.stderr
  return out


def test_quick_leaderboard_writes_every_row_table_and_figure(board):
  rows = _rows(board)
  # 2 tasks x 3 labels (a2c, cmaes, cmaes+c: the quick plan's constrained one) x 2 seeds x 2
  # budgets, and 2 relay rules x 2 tasks
  assert len(rows) == 2 * 3 * 2 * 2 + 4
  with open(board / "leaderboard.csv", newline="") as f:
    full = list(csv.DictReader(f))
  for r in full:  # every score has its interval; every thesis recommendation went through the gate
    assert float(r["reward_lo"]) <= float(r["reward"]) <= float(r["reward_hi"])
    assert (r["gate"] in ("passed", "refused")) == (r["task"] == "thesis")
    assert np.isfinite(float(r["best_rescored"])) == (r["tuner"] == "a2c")
  gates = [json.loads(x) for x in (board / "gate.jsonl").read_text().splitlines()]
  assert len(gates) == 3 * 2 * 2 and all("margins" in g for g in gates)
  summary = json.loads((board / "leaderboard.json").read_text())
  assert {r["tuner"] for r in summary["table"]} == {"a2c", "cmaes", "cmaes+c", "relay-zn", "relay-tl"}
  assert all(r["seeds"] == 2 for r in summary["table"] if not r["tuner"].startswith("relay"))
  assert all(r["q25"] <= r["median"] <= r["q75"] for r in summary["table"])
  assert {r["tuner"] for r in summary["regret"]} == {"a2c", "cmaes", "cmaes+c", "relay-zn", "relay-tl"}
  assert all(r["median"] >= 0 for r in summary["regret"])  # against the best set known per apple
  md = (board / "leaderboard.md").read_text()
  assert "| ideal | multi | cmaes | 32 | 2 |" in md and "Held-out regret" in md and "*The gate*" in md
  assert (board / "leaderboard.png").stat().st_size > 10_000


def test_scores_match_an_independent_evaluation_of_the_recommendation(board):
  """The final-budget row of a thesis run: its recommendation (the best sample) re-simulated
  with `pidtune evaluate`'s code path (one rollout) gives the row's reward (the mean over the
  score's keys: the ideal plant has no noise, so every key gives that rollout's reward)."""
  from pidtune.run.experiment import Run

  run = Run.resume(board / "runs" / "ideal-thesis-cmaes-s1")
  g = np.asarray(run.tuner.recommend(run.state, np.array(run.cfg.train_apples)))[0]
  with open(board / "leaderboard.csv", newline="") as f:
    row = [r for r in csv.DictReader(f) if (r["task"], r["tuner"], r["seed"], r["budget"]) == ("thesis", "cmaes", "1", "32")][0]
  assert float(row["reward"]) == pytest.approx(run._eval(run.train_traj, 0, g), rel=1e-6)
  held = [json.loads(x) for x in (board / "heldout.jsonl").read_text().splitlines()]
  a2c = [h for h in held if h["tuner"] == "a2c"]
  assert len(a2c) == 2 and len(a2c[0]["reward"]) == 4  # per held-out apple, the policy's own gains
  assert np.ptp(np.array(a2c[0]["gains"])[:, 0, 0]) > 0


#: the killed board: one task and one tuner (a shorter run; its rows do not depend on the others')
CUT = ("--tasks", "thesis", "--tuners", "cmaes", "--constrained", "--no-relay")


def test_sigkilled_leaderboard_resumes_to_the_same_rows(board, tmp_path):
  """The thesis task's cmaes alone: killed after its first row, re-run, the rows of the uninterrupted board."""
  out = tmp_path / "cut"
  p = _run(out, *CUT, wait=False)
  deadline = time.time() + 1200
  while time.time() < deadline:  # kill it once a row is in
    if (out / "leaderboard.csv").is_file() and len((out / "leaderboard.csv").read_text().splitlines()) >= 2:
      break
    time.sleep(0.2)
  os.kill(p.pid, signal.SIGKILL)
  p.wait()
  n_before = len((out / "leaderboard.csv").read_text().splitlines())
  want = _rows(board, "thesis", "cmaes")
  assert len(want) == 4 and n_before < 1 + len(want)  # 2 seeds x 2 budgets; it was stopped before the end
  res = _run(out, *CUT)
  assert res.returncode == 0, res.stdout + res.stderr
  assert _rows(out) == want


def test_a_ray_leaderboard_with_a_worker_killed_mid_cell_writes_the_in_process_rows(board, tmp_path):
  """The cut board on a local Ray of 2 workers (one cell each: the two seeds), one worker SIGKILLed
  while its cell's run has a checkpoint and its rows are not all in: Ray re-runs that cell, which
  resumes from its checkpoint; the rows are the in-process board's, bit for bit, none twice."""
  pytest.importorskip("ray")
  from helpers import ray_workers_busy

  out = tmp_path / "ray"
  p = _run(out, *CUT, "--ray", "local", "--workers", "2", wait=False)
  deadline, victim = time.time() + 600, None
  while time.time() < deadline and p.poll() is None and victim is None:
    ckpt = any((d / "checkpoints").is_dir() and any((d / "checkpoints").iterdir())
               for d in (out / "runs").glob("*")) if (out / "runs").is_dir() else False
    rows = len((out / "leaderboard.csv").read_text().splitlines()) - 1 if (out / "leaderboard.csv").is_file() else 0
    busy = ray_workers_busy()
    if ckpt and rows < 4 and busy:
      victim = busy[0]
      os.kill(victim, signal.SIGKILL)
    time.sleep(0.1)
  log, _ = p.communicate(timeout=600)
  assert victim is not None, log[-3000:]
  assert p.returncode == 0, log[-3000:]
  assert _rows(out) == _rows(board, "thesis", "cmaes")  # every row once, the in-process values


def test_a_run_killed_in_its_first_save_has_no_checkpoint(tmp_path):
  """What the Ray test above first left (its worker killed while orbax wrote the first
  checkpoint): only orbax's temporary folder. That run starts again; a step folder counts once
  its pidtune.json is written (`Run._save` writes it last)."""
  from pidtune.run.experiment import has_checkpoint

  ck = tmp_path / "checkpoints"
  (ck / "00000002.orbax-checkpoint-tmp").mkdir(parents=True)
  (ck / "00000002.orbax-checkpoint-tmp" / "_CHECKPOINT_METADATA").write_text("{}")
  assert not has_checkpoint(tmp_path)
  (ck / "00000002").mkdir()
  assert not has_checkpoint(tmp_path)  # orbax's files without pidtune's metadata
  (ck / "00000002" / "pidtune.json").write_text("{}")
  assert has_checkpoint(tmp_path)


def test_a_folder_of_another_leaderboard_is_refused(board):
  before = (board / "leaderboard.csv").read_bytes()
  res = _run(board, "--seeds", "3")
  assert res.returncode == 2 and res.stderr.count("\n") == 1
  assert "holds a leaderboard of other settings" in res.stderr
  assert (board / "leaderboard.csv").read_bytes() == before


def test_the_oracle_finds_each_motions_own_optimum_side_by_side():
  """`oracle_cmaes` on a toy with a known optimum per motion (a point in the gain box): each motion's
  CMA-ES, run beside the others in one call, ends within 2 % of each range of its own motion's
  optimum (0.2 % measured at 40 generations of 16), and a motion's answer does not depend on which
  motions share its call (its own seed; the plant key of the first motion only reaches the toy's
  unused noise)."""
  import jax.numpy as jnp

  from pidtune import gains as G
  from pidtune.studies.leaderboard import oracle_cmaes

  low, high = (np.asarray(b, np.float64) for b in G.bounds(("J1", "J2")))
  span = high - low
  opt = low + span * np.random.default_rng(1).uniform(0.2, 0.8, (5, 2, 3))
  opt_j = jnp.asarray(opt, jnp.float32)

  def toy(data, gains, idx, key):
    r = -jnp.sum(((gains - opt_j[idx]) / jnp.asarray(span, jnp.float32)) ** 2, axis=(-1, -2))
    return r, jnp.zeros(r.shape, bool)

  search = oracle_cmaes(toy, low, high, pop=16, gens=40)
  g, r = search({}, np.arange(5), np.arange(5))
  err = np.abs(np.asarray(g, np.float64) - opt) / span
  assert err.max() < 0.02, err.max()
  g2, _ = search({}, np.array([3, 0, 1, 2, 4]), np.array([3, 0, 1, 2, 4]))
  np.testing.assert_array_equal(np.asarray(g2)[0], np.asarray(g)[3])
