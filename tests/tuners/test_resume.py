"""Every black-box tuner behind the run directory: a run killed after 4 of 8 updates and resumed
ends with the uninterrupted run's state and metrics, bit for bit, and recommends its best sample.
The stabilised actor-critic too (its kept best policy and validation counters in the checkpoint)."""

import csv

import jax
import numpy as np
import pytest

from helpers import config


def _leaves(state):
  return [np.asarray(jax.random.key_data(x) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key) else x)
          for x in jax.tree.leaves(state)]


KEEP_BEST = {"keep_best": True, "validation": 4, "advantage": "normalized"}


@pytest.mark.parametrize("tuner, agent", [("random", {}), ("sobol", {}), ("cmaes", {}), ("ccmaes", {}), ("grad", {}),
                                          ("relay", {}), ("a2c", KEEP_BEST)])
def test_tuner_run_directory_resumes_bit_for_bit(tmp_path, tuner, agent):
  from pidtune.run.experiment import Run

  ref = Run(config(updates=8, tuner=tuner, **agent), tmp_path / "ref")
  ref.train(progress=False)
  result = ref.finish()
  checks = 2 * 4 if agent else 0  # a check per logging block of 4 updates, 4 rollouts each
  assert result["tuner"] == tuner and result["rollouts"] == 64 + (1 if tuner == "relay" else 0) + checks
  d = tmp_path / "cut"
  Run(config(updates=8, tuner=tuner, **agent), d).train(progress=False, until=4)
  resumed = Run.resume(d)
  resumed.train(progress=False)
  for a, b in zip(_leaves(resumed.state), _leaves(ref.state)):
    np.testing.assert_array_equal(a, b)
  with open(d / "metrics.csv") as f, open(ref.dir / "metrics.csv") as g:
    rows = [[{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(h)] for h in (f, g)]
  assert rows[0] == rows[1] and len(rows[0]) == 8
  if tuner == "a2c":
    assert result["validation_checks"] == 2 and resumed.finish()["validation_best"] == result["validation_best"]
    return
  # its recommendation is the best sample of the run (one apple: rewards comparable)
  np.testing.assert_allclose(np.array(result["policy"]["gains"]["J1"]),
                             np.array(result["best_sample"]["gains"]["J1"]), rtol=1e-6)


def test_a_run_resumes_from_a_relative_path(tmp_path, monkeypatch):
  """`--resume runs/x` as a user types it: orbax restores absolute paths only (a relative run
  directory was refused as "no intact checkpoint" until 2026-12-17)."""
  from pathlib import Path

  from pidtune.run.experiment import Run

  monkeypatch.chdir(tmp_path)
  Run(config(updates=8, tuner="random"), Path("rel")).train(progress=False, until=4)
  resumed = Run.resume(Path("rel"))
  assert int(resumed.state.step) == 4
  resumed.train(progress=False)
  assert int(resumed.state.step) == 8
