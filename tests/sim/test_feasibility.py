"""The constrained objective every tuner can train on (`--objective constrained`): the gate's figures
kept as running maxima inside the jitted rollout, against the gate's own figures from per-step
traces on the host (`pidtune.export.gate`), and the objective's score, on its common plants,
against `pidtune tune`'s host-side scoring of the same plants and keys."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from helpers import APPLE, FAST
from pidtune import settings as S
from pidtune.run.config import AgentSettings, RunConfig
from pidtune.sim import feasibility

JOINTS = ("J1", "J2")
# a stiff set (inside the path tolerance, overshoots), a soft one (path and grasp errors), a
# middling one: the figures span feasible and not
GAINS = np.array([[[300.0, 1.0, 40.0], [175.0, 1.0, 4.5]], [[80.0, 0.2, 2.0], [60.0, 0.9, 1.0]],
                  [[500.0, 1.0, 10.0], [200.0, 0.5, 10.0]]], np.float32)
SAMPLES = S.MIN_CONSTRAINED_SAMPLES


def _setup(plant: str):
  """A run's set-up with the constrained objective (the motion held 0.5 s at home)."""
  from pidtune.run.training import prepare

  traj = dataclasses.replace(FAST, settle_time=S.GATE_SETTLE)
  cfg = RunConfig(experiment="c", agent=AgentSettings(joints=JOINTS, batch=3), updates=1, log_every=1,
                  train_apples=(APPLE,), traj=traj, tuner="random", sim=S.SimSettings(plant=plant),
                  randomize=True, plant_samples=SAMPLES, objective="constrained")
  cfg.validate()
  return prepare(cfg)


@pytest.fixture(scope="module")
def constrained_run():
  return _setup("realistic")


def test_in_scan_figures_are_the_gates_figures_from_traces(constrained_run):
  """Same rollouts, two computations: the carry's running maxima (masks from `windows`) and the
  gate's figures from the traces (`gate.rollout_figures`, its own loops). Identical but for float32
  rounding of the same subtractions (rtol 1e-6)."""
  from pidtune.export import gate

  t, sim = constrained_run, constrained_run.sim
  tol, limits = gate.tolerances(sim.arm, JOINTS, S.GateLimits(), gate.configurations(t.train_traj)), S.GateLimits()
  traj = t.train_traj.take(np.zeros(len(GAINS), int))
  res = sim.rollout(GAINS, traj, JOINTS, record=S.Record(traces=True, metrics=True, gate=tol.goal_time))
  host, _ = gate.rollout_figures(sim, res, traj, JOINTS, tol)
  for mine, theirs in (("path", "path_error"), ("grasp", "grasp_error"), ("held", "held_error"),
                       ("held_v", "held_velocity"), ("over", "overshoot")):
    np.testing.assert_allclose(res.figures[mine], host[theirs], rtol=1e-6, atol=1e-9, err_msg=mine)
  for k in ("overshoot", "path_error", "grasp_error", "held_error"):  # the masks are not empty
    assert np.all(host[k] > 0), k


def test_constrained_score_is_tunes_host_score_on_the_same_common_plants():
  """The jitted objective on P candidates draws `SAMPLES` plants and keys from its key and scores
  every candidate on all of them; `pidtune tune`'s host scorer (`constrained.score`, traces and
  the gate's figures) on those very plants and keys gives the same score: the mean reward where
  feasible, -(10 + violation) where not. On perturbed ideal plants (float32 sums in two programs:
  rtol 1e-5); the realistic plant's encoder rounding turns the two programs' float32 differences
  into different chattering (2 % apart in the violation, measured), so it is compared in one
  program above."""
  from pidtune.export import gate
  from pidtune.tuners import constrained

  t = _setup("ideal")
  sim = t.train_sim
  key = jax.random.key(7)
  score, crashed = jax.jit(t.reward_fn)(t.data, jnp.asarray(GAINS), jnp.zeros(len(GAINS), jnp.int32), key)
  k_plant, k_noise = jax.random.split(key)
  params = jax.tree.map(np.asarray, sim.sample_plants(k_plant, SAMPLES, t.cfg.perturb))
  limits = S.GateLimits()
  tol = gate.tolerances(t.sim.arm, JOINTS, limits, gate.configurations(t.train_traj))  # the full arm
  host = constrained.score(sim, JOINTS, GAINS, t.train_traj, params, jax.random.split(k_noise, SAMPLES), tol, limits)
  np.testing.assert_array_equal(np.asarray(crashed), host.crashed)
  # each candidate's share of crashed plants: its per-plant rewards at the crash reward
  np.testing.assert_array_equal(host.crash_rate, (host.rewards == sim.sim.crash_reward).mean(1))
  np.testing.assert_allclose(np.asarray(score), feasibility.score(np, host.reward, host.violation), rtol=1e-5)
  # the same candidate twice scores the same: the plants are common, not drawn per row
  twice, _ = jax.jit(t.reward_fn)(t.data, jnp.asarray(GAINS[[0, 0, 1]]), jnp.zeros(3, jnp.int32), key)
  assert float(twice[0]) == float(twice[1]) == pytest.approx(float(score[0]), rel=1e-6)


def test_ranking_puts_every_feasible_candidate_first():
  """Deb's rule in one number: any feasible score above any infeasible one, less violation above more."""
  reward = np.array([-2.9, -0.001, -0.5, -0.5])
  viol = np.array([0.0, 0.3, 2.0, np.inf])
  s = feasibility.score(np, reward, feasibility.violation(np, {"x": viol + 1.0}, np.array([False] * 3 + [True])))
  assert list(np.argsort(-s)) == [0, 1, 2, 3]


@pytest.mark.parametrize("randomize, samples, msg", [(False, 4, "needs randomize"), (True, 2, "plant_samples >= 4")])
def test_constrained_objective_needs_common_plants(randomize, samples, msg):
  with pytest.raises(ValueError, match=msg):
    S.check_scoring(randomize, samples, "constrained")


def test_every_crashed_candidate_ranks_after_every_one_that_did_not_crash():
  """The tiers are strict however far a candidate misses its tolerances: the imported HEBI arm's
  baseline missed by 203 in all (its grasp and settled errors 46x and 40x their tolerances, five
  joints), more than the 100 a crash was worth, so a search that crashed every candidate ranked them
  beside it. Ratios as large as a ratio can count (every one non-finite) still rank before a crash
  with no other figure over its limit, and a candidate under the margin floor after both."""
  worst = {"grasp_error": np.array([47.0, 1.0, np.inf]), "held_error": np.array([41.0, 1.0, np.inf]),
           "path_error": np.array([10.0, 1.0, 1e12])}
  crashed = np.array([False, True, False])
  v = feasibility.violation(np, {**worst, **{n: np.array([np.inf, 1.0, np.inf]) for n in feasibility.NAMES
                                             if n not in worst}}, crashed)
  assert v[0] < v[1] and v[2] < v[1]
  s = feasibility.score(np, np.array([-0.77, -3.0, -3.0]), v)
  assert s[0] > s[1] and s[2] > s[1]
  m = feasibility.margin_violation(np, np.array([[10.0]]), np.array([[True]]), 45.0)
  assert m[0] > v.max()
