"""A study's cells (`pidtune.studies.cells`): in order in this process; on a local Ray of 2
workers with one worker SIGKILLed mid-cell, the cell re-run and every result there once; a cell's
own error not retried; the workers at the driver's priority; `--ray` refused in one line where it cannot run; the folder lock's
read-modify-write against two processes. No JAX here."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pidtune.files import InputError, locked
from pidtune.studies.cells import Pool, check
from helpers import ray_workers_busy

ROOT = Path(__file__).resolve().parents[2]


def _square(i, folder):
  """A cell: records its start (its pid), waits for the test's go (once per cell), writes its result."""
  folder = Path(folder)
  with open(folder / f"start-{i}", "a") as f:
    f.write(f"{os.getpid()}\n")
  while not (folder / "go").exists():
    time.sleep(0.05)
  (folder / f"result-{i}").write_text(str(i * i))
  return i * i


def _niceness(i):
  return os.nice(0)


def _refuse(i):
  if i == 1:
    raise InputError("cell 1 is bad")
  return i


def test_in_process_cells_run_in_order_and_their_errors_reach_the_caller(tmp_path):
  (tmp_path / "go").touch()
  with Pool("off") as pool:
    assert [r for _, r in pool.run(_square, [(i, tmp_path) for i in range(4)])] == [0, 1, 4, 9]
    with pytest.raises(InputError, match="cell 1 is bad"):
      list(pool.run(_refuse, [(0,), (1,), (2,)]))


@pytest.mark.parametrize("mode, workers, words", [("off", 2, "give it with --ray local"), ("local", 0, ">= 1"),
                                                   ("auto", 2, "a cluster's workers")])
def test_a_ray_flag_that_cannot_run_is_one_line(mode, workers, words):
  with pytest.raises(InputError, match=words):
    check(mode, workers)


def test_without_ray_installed_the_flag_names_the_extra(tmp_path):
  """A Python that cannot import ray (a stub package raising ImportError on the path first is
  not what find_spec sees, so the check runs with ray's spec hidden): the script's one line."""
  code = ("import importlib.util, sys; real = importlib.util.find_spec; "
          "importlib.util.find_spec = lambda n, *a: None if n == 'ray' else real(n, *a); "
          "sys.argv = ['leaderboard.py', '--quick', '--ray', 'local', '--out-dir', sys.argv[1]]; "
          f"sys.path.insert(0, {str(ROOT / 'experiments')!r}); import leaderboard; sys.exit(leaderboard.main())")
  res = subprocess.run([sys.executable, "-c", code, str(tmp_path / "lb")], capture_output=True, text=True, timeout=60)
  assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
  assert "pip install 'pidtune[cluster]'" in res.stderr
  assert not (tmp_path / "lb").exists()  # refused before anything was made


#: A process adding n to the counter file of a folder, each add a read-modify-write under `locked`.
BUMP = """
import json, sys, time
from pathlib import Path
from pidtune.files import locked
folder, n = sys.argv[1], int(sys.argv[2])
for _ in range(n):
  with locked(folder):
    p = Path(folder) / "count.json"
    c = json.loads(p.read_text()) if p.is_file() else 0
    time.sleep(0.001)  # widen the read-modify-write window
    p.write_text(json.dumps(c + 1))
"""


def test_the_folder_lock_serialises_two_processes_read_modify_writes(tmp_path):
  """Two processes each add 100 to a counter file under `locked`: 200 (unlocked, measured: 106,
  each overwriting the other's updates between its read and its write, and one process died
  reading the other's half-written file)."""
  ps = [subprocess.Popen([sys.executable, "-c", BUMP, str(tmp_path), "100"]) for _ in range(2)]
  assert [p.wait(timeout=60) for p in ps] == [0, 0]
  assert json.loads((tmp_path / "count.json").read_text()) == 200
  with locked(tmp_path), locked(tmp_path):  # re-entrant in one process
    pass


def test_a_worker_killed_mid_cell_has_its_cell_rerun_on_a_local_ray(tmp_path):
  ray = pytest.importorskip("ray")
  ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test file
  cells = [(i, tmp_path) for i in range(3)]
  seen = {}
  with Pool("local", workers=2, say=lambda s: None) as pool:
    it = pool.run(_square, cells)
    deadline = time.time() + 120
    started = lambda: (tmp_path / "start-0").is_file() and (tmp_path / "start-0").read_text().endswith("\n")
    while not started() and time.time() < deadline:  # its line written, not just the file opened
      time.sleep(0.05)
    victim = int((tmp_path / "start-0").read_text().split()[0])
    assert victim in ray_workers_busy()  # a Ray worker running its cell, not this process
    os.kill(victim, signal.SIGKILL)  # mid-cell: it is waiting for the go
    (tmp_path / "go").touch()  # (cells 1 and 2 may hold both workers until then: Ray re-runs cell 0 after)
    for c, r in it:
      seen[c[0]] = r
    with pytest.raises(InputError, match="cell 1 is bad"):  # the cell's own error: not retried
      list(pool.run(_refuse, [(0,), (1,), (2,)]))
    # the workers at this process's priority (cells.WORKER_NICENESS; Ray's own default is 15, at
    # which a cell got a few percent of a core beside the other test worker)
    assert [r for _, r in pool.run(_niceness, [(0,), (1,)])] == [os.nice(0)] * 2
  assert seen == {0: 0, 1: 1, 2: 4}
  starts = (tmp_path / "start-0").read_text().split()
  assert len(starts) == 2 and starts[0] == str(victim) != starts[1]
  assert [len((tmp_path / f"start-{i}").read_text().split()) for i in (1, 2)] == [1, 1]
