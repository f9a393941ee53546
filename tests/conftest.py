"""Shared fixtures: one simulator (one jitted rollout) and one trajectory for the whole suite.

The tests mirror the package (tests/sim, tests/robots, ...); shared constants and helpers live in
tests/helpers.py, importable from every folder because this file puts tests/ on the path."""

import os
import sys
from pathlib import Path

import pytest

# Offscreen OpenGL for the render tests: MuJoCo reads MUJOCO_GL when first imported (as
# `pidtune render` sets it before importing MuJoCo).
os.environ.setdefault("MUJOCO_GL", "egl")

sys.path.insert(0, str(Path(__file__).resolve().parent))

# The XLA flags every pidtune entry point sets (`pidtune.xla`), one host device per test worker
# (two workers share the two cores): the tests run the configuration users run, and the tuned
# flags compile the rollout about 30 % faster than XLA's defaults (measured: `python -m
# pidtune.studies.bench compile rollout 50 16`, empty cache, 6.6 s against 9.3 s). XLA reads
# XLA_FLAGS when JAX's backend starts: it is started here, then the variable is put back as the
# runner was given it, so the processes the tests start (the CLI, the scripts) set their own.
from pidtune import xla  # noqa: E402

_USER_XLA_FLAGS = os.environ.get("XLA_FLAGS")
xla.configure(devices=1)
import jax  # noqa: E402

jax.devices()
if _USER_XLA_FLAGS is None:
  del os.environ["XLA_FLAGS"]
else:
  os.environ["XLA_FLAGS"] = _USER_XLA_FLAGS

from pidtune import settings as S  # noqa: E402
from pidtune.cache import enable_compilation_cache  # noqa: E402
from pidtune.robots.apple_arm import constants as AA  # noqa: E402

from helpers import GAINS  # noqa: E402

enable_compilation_cache()

#: The files that take minutes cold (measured: `pytest --durations`, 2026-12-24/25), collected first, longest
#: first: pytest-xdist (`--dist loadfile`) hands files to its workers in collection order, so no
#: worker is left to run a long file alone at the end.
SLOW_FIRST = ("robots/test_published_flow.py", "studies/test_leaderboard.py", "test_faults.py",
              "export/test_export_cli.py", "test_benchmark.py", "test_scripts.py", "tuners/test_resume.py",
              "identify/test_bodies.py", "studies/test_sweep.py",
              "sim/test_realistic.py", "identify/test_calibrate.py", "export/test_schedule.py", "test_cli.py",
              "tuners/test_grad.py", "test_train.py", "sim/test_chain.py", "run/test_experiment.py", "test_readme.py",
              "studies/test_robustness.py", "test_problem.py")


def pytest_collection_modifyitems(config, items):
  root = Path(__file__).resolve().parent
  rank = {name: i for i, name in enumerate(SLOW_FIRST)}

  def key(item):
    rel = Path(str(item.fspath)).resolve().relative_to(root).as_posix()
    return rank.get(rel, len(SLOW_FIRST))

  items.sort(key=key)  # stable: the order within a file, and of the other files, is kept


@pytest.fixture(scope="session")
def simulator():
  from pidtune.sim.rollout import Simulator

  return Simulator(S.SimSettings(plant="ideal"))  # the thesis plant: the pinned numbers, the C oracles


@pytest.fixture(scope="session")
def realistic():
  """A realistic-plant simulator (the default plant), shared so its jitted rollouts compile once."""
  from pidtune.sim.rollout import Simulator

  return Simulator(S.SimSettings(plant="realistic"))


@pytest.fixture(scope="session")
def motion(thesis_traj):
  """600 steps of the thesis motion with the grasp moved to step 250, so the payload rides in it."""
  import dataclasses

  import numpy as np

  return dataclasses.replace(thesis_traj.head(600), grasp=np.array([250], np.int32))


@pytest.fixture(scope="session")
def arm(simulator):
  return simulator.arm


@pytest.fixture(scope="session")
def thesis_traj(arm):
  from pidtune.sim.trajectory import plan

  return plan(arm, AA.THESIS_APPLE)


@pytest.fixture(scope="session")
def traced(simulator, thesis_traj):
  """The four GAINS at the thesis apple, with traces."""
  return simulator.rollout(GAINS, thesis_traj, ("J1", "J2"), record=S.Record(traces=True))
