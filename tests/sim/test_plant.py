"""Plant parameters as rollout arguments: today's numbers pinned, MJX against C MuJoCo on perturbed
plants (the same perturbation applied by `pidtune.plant` to the C model), noise seeded by key."""

import dataclasses

import jax
import numpy as np
import pytest

from pidtune import settings as S
from pidtune.sim.plant import PlantParams
from pidtune.sim.reference import Options, closed_loop
from pidtune.sim.reward import trapezoid_weights

from helpers import GAINS, PARITY_ATOL, gains_all as _gains_all

# Measured on the code before plant parameters and the shared law existed (commit 726a705 plus
# the fault fixes, one XLA device, jax 0.10.2, mujoco-mjx 3.17.0), and unchanged to the last bit by
# every refactor since (the Problem, the step composed once). Held here to a tolerance, not to the
# bit: an XLA or CPU change may reassociate the float32 sums of ~2,700 steps; the bit-for-bit
# claim is the determinism test below, and the README's printed baseline is `tests/test_cli.py`'s.
# 1e-5 relative: a fresh install of the same versions on another machine of this kind (2026-12-17)
# gave one of the four B = 4 rewards 2.6e-6 off (its CPU's vector width reorders the sums; 1e-6
# had held on the machine that pinned them); about 80 float32 ulps, far below what a change of
# the model or the law moves.
# Batch shape matters in the last bits (README, "Use"), so each is pinned for the shape it was
# measured at.
PINNED_RTOL = 1e-5
PINNED_B1 = -0.2540268898010254  # baseline, B = 1 (what `pidtune evaluate` prints)
PINNED_B4 = [-0.254026859998703, -0.005182151682674885, -0.024090588092803955, -0.004147383384406567]
PINNED_B4_ERROR = [[0.2030373215675354, 0.0509895384311676], [0.003236432559788227, 0.0019457191228866577],
                   [0.008384205400943756, 0.0157063826918602], [0.0025978628545999527, 0.001549520529806614]]
MULTI_APPLES = np.array([[0.0, 0.625, 0.5], [-0.3, 0.6, 0.5], [0.4, 0.7, 0.5], [0.1, 0.55, 0.5]])
PINNED_MULTI = [-0.254026859998703, -0.006994438357651234, -0.01885794661939144, -0.0035155590157955885]


def test_todays_rewards_are_unchanged(simulator, thesis_traj, traced):
  from pidtune.sim.trajectory import plan

  np.testing.assert_allclose(traced.reward, PINNED_B4, rtol=PINNED_RTOL, err_msg="reward, B = 4")
  np.testing.assert_allclose(traced.joint_error, PINNED_B4_ERROR, rtol=PINNED_RTOL, err_msg="joint_error, B = 4")
  np.testing.assert_allclose(simulator.rollout(GAINS[:1], thesis_traj).reward, [PINNED_B1], rtol=PINNED_RTOL,
                             err_msg="reward, B = 1")
  np.testing.assert_allclose(simulator.rollout(GAINS, plan(simulator.arm, MULTI_APPLES)).reward, PINNED_MULTI,
                             rtol=PINNED_RTOL, err_msg="reward, 4 apples")


def test_a_rollout_is_deterministic(simulator, thesis_traj, traced):
  """The same call twice gives the same floats to the last bit (no hidden state, no race)."""
  again = simulator.rollout(GAINS, thesis_traj, ("J1", "J2"), record=S.Record(traces=True))
  np.testing.assert_array_equal(again.reward, traced.reward)
  np.testing.assert_array_equal(again.joint_error, traced.joint_error)
  np.testing.assert_array_equal(again.traces.qpos, traced.traces.qpos)


def perturbed(sim, n):
  """n different plants: heavier links, a payload, more friction and damping, encoder noise."""
  m = sim.arm.model
  J = len(sim.default_gains)
  rng = np.random.default_rng(3)
  return PlantParams(mass_scale=rng.uniform(0.8, 1.4, (n, m.nbody)), payload=np.array([0.25, 0.1])[:n],
                     friction_scale=rng.uniform(0.5, 2.0, (n, J)), damping_scale=rng.uniform(0.5, 2.0, (n, m.nv)),
                     q_noise_std=np.tile(np.where(np.arange(J) < 3, 2e-4, 0.0), (n, 1)))


def noise_like_the_rollout(key, n, T, std):
  """The encoder noise the MJX rollout draws: per rollout key b, step k: normal(fold_in(key_b, k))."""
  keys = jax.random.split(key, n)
  z = jax.vmap(lambda kb: jax.vmap(lambda k: jax.random.normal(jax.random.fold_in(kb, k), (std.shape[-1],)))(
      np.arange(T)))(keys)
  return np.asarray(z, np.float64) * std[:, None, :]


@pytest.fixture(scope="module")
def short(thesis_traj):
  # the payload is picked up at step 200 (the thesis motion's own grasp lies past these 500 steps)
  return dataclasses.replace(thesis_traj.head(500), grasp=np.array([200], np.int32))


@pytest.fixture(scope="module")
def perturbed_run(simulator, short):
  params = perturbed(simulator, 2)
  res = simulator.rollout(GAINS[1:3], short, params=params, key=7, record=S.Record(traces=True))
  return params, res


def test_mjx_matches_c_on_perturbed_plants(simulator, short, perturbed_run):
  params, res = perturbed_run
  T = short.q_cmd.shape[1]
  noise = noise_like_the_rollout(jax.random.key(7), 2, T, params.q_noise_std)
  w = trapezoid_weights(short.mask, short.dt)[0]
  for b in range(2):
    one = jax.tree.map(lambda a: a[b] if np.ndim(a) else a, params)
    ref = closed_loop(simulator.arm, simulator.sim, _gains_all(simulator, GAINS[1 + b]), short.q_cmd[0],
                      short.v_cmd[0], params=one, q_noise=noise[b],
                      opts=Options(w=w, mask=short.mask[0], grasp=int(short.grasp[0])))
    np.testing.assert_allclose(res.traces.q[b], ref["q"], atol=PARITY_ATOL, err_msg=f"q, plant {b}")
    assert bool(res.crashed[b]) == ref["crashed"]
    np.testing.assert_allclose(res.joint_error[b], ref["joint_error"][1:3], rtol=2e-3, err_msg=f"error, plant {b}")


def test_perturbations_change_the_motion_and_nominal_params_do_not(simulator, short, perturbed_run):
  _, res = perturbed_run
  nominal = simulator.rollout(GAINS[1:3], short)
  assert np.all(np.abs(res.joint_error - nominal.joint_error) > 1e-3 * nominal.joint_error)
  J = len(simulator.default_gains)
  given = simulator.rollout(GAINS[1:3], short, params=PlantParams.nominal(simulator.arm.model, J))
  # the same physics, the model's fields traced instead of folded: float32 rounding only
  np.testing.assert_allclose(given.reward, nominal.reward, rtol=1e-5)


def test_noise_is_seeded_by_the_key(simulator, short, perturbed_run):
  params, res = perturbed_run
  again = simulator.rollout(GAINS[1:3], short, params=params, key=7)
  np.testing.assert_array_equal(again.reward, res.reward)
  other = simulator.rollout(GAINS[1:3], short, params=params, key=8)
  assert np.all(other.reward != res.reward)


@pytest.mark.parametrize("change, needle", [
    (lambda nb: {"mass_scale": np.ones(nb + 1)}, "mass_scale must have shape"),
    (lambda nb: {"payload": -1.0}, "payload has -1.0"),
    (lambda nb: {"friction_scale": np.full(7, np.nan)}, "friction_scale has nan"),
    (lambda nb: {"mass_scale": np.zeros(nb)}, "mass_scale has 0.0"),
])
def test_bad_plant_parameters_refused(simulator, change, needle):
  p = dataclasses.replace(PlantParams.nominal(simulator.arm.model, 7), **change(simulator.arm.model.nbody))
  with pytest.raises(ValueError, match=needle):
    p.check(simulator.arm.model, 7)
