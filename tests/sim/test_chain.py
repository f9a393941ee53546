"""pidtune's chain step (`pidtune.sim.chain`) against C MuJoCo's `mj_step`, one step from many
random states on every arm the suite builds and on a model made to reach every branch of the step
(a slide between hinges, a body with two joints, a branch, rotated frames, springs, MuJoCo's
implicit Euler damping, a position actuator's affine bias, gears, clamped controls and forces);
what it refuses; and the rollout on it against the rollout on `mjx.step`."""

from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from pidtune import settings as S
from pidtune.robots import apple_arm
from pidtune.robots.arm import build_arm
from pidtune.robots.robot import load_robot
from pidtune.sim import chain
from pidtune.sim import device
from pidtune.sim.rollout import TILE, Simulator

from helpers import GAINS

THREE_LINK = Path(__file__).resolve().parents[1] / "robots" / "three_link" / "three_link.toml"

#: One float32 step against float64 C, as the largest |qacc error| over |qacc| + 1 of any dof and
#: state: the arms' fingers (10 g, 1e-4 kg m^2 of armature) accelerate at up to 1e4 rad/s^2, the
#: rail at 1e-2, so the error is taken relative to each dof's own acceleration. Measured 2026-12-18:
#: 3.5e-5 on the thesis arm (MJX's own step 6.7e-5 on the same states), at most 4e-5 on the others.
QACC_RTOL = 3e-4
#: qpos after one step of 2 ms: float32's resolution of positions near 1 m (6e-8), with margin.
QPOS_ATOL = 1e-6

BRANCHES = """
<mujoco>
  <option timestep="0.002" gravity="0.3 -0.2 -9.81">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
    <body name="base" pos="0.1 0 0.2" quat="0.9 0.1 0.3 0.2">
      <joint name="yaw" type="hinge" axis="0 0 1" damping="0.4" stiffness="3" springref="0.2" armature="0.01"/>
      <inertial pos="0.01 0.02 0.05" mass="2" diaginertia="0.02 0.03 0.01"/>
      <body name="carriage" pos="0 0.05 0.1">
        <joint name="slide" type="slide" axis="0.6 0 0.8" damping="5" armature="0.2"/>
        <inertial pos="0 0 0.02" quat="0.7 0.7 0 0" mass="1" diaginertia="0.004 0.005 0.006"/>
        <body name="wrist" pos="0.2 0 0" euler="0.3 -0.2 0.5">
          <joint name="pitch" type="hinge" axis="0 1 0" pos="0 0 -0.02" damping="0.1"/>
          <joint name="roll" type="hinge" axis="1 0 0" damping="0.05" armature="1e-3" actuatorfrclimited="true" actuatorfrcrange="-0.3 0.3"/>
          <inertial pos="0.05 0 0" mass="0.3" diaginertia="1e-3 2e-3 2e-3"/>
          <body name="left" pos="0.1 0.02 0">
            <joint name="left" type="slide" axis="0 1 0" damping="0.01" armature="1e-4"/>
            <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
          </body>
          <body name="right" pos="0.1 -0.02 0">
            <joint name="right" type="hinge" axis="0 0 1" damping="0.01" armature="1e-4"/>
            <inertial pos="0.01 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="yaw" gear="3" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="slide" forcelimited="true" forcerange="-20 20"/>
    <position joint="pitch" kp="40" kv="2"/>
    <motor joint="roll" gear="0.5"/>
    <motor joint="left"/>
    <motor joint="right" gear="2" ctrllimited="true" ctrlrange="-0.5 0.5" forcelimited="true" forcerange="-0.6 0.6"/>
  </actuator>
</mujoco>
"""


def _models():
  thesis = apple_arm.robot()
  stepped = lambda arm: arm.stepped()
  return {"thesis": lambda: stepped(build_arm(thesis, 0.002)),
          "thesis welded": lambda: stepped(build_arm(thesis, 0.002, weld=(("rail", 0.5), ("gripper_roll", 0.0)))),
          "thesis payload body": lambda: stepped(build_arm(thesis, 0.002, payload=True)),
          "three_link": lambda: stepped(build_arm(load_robot(THREE_LINK), 0.002)),
          "branches": lambda: mujoco.MjModel.from_xml_string(BRANCHES)}


def _states(m, n, rng):
  """n random states and inputs: poses about qpos0, velocities, controls beyond their ranges."""
  q = m.qpos0 + rng.uniform(-0.6, 0.6, (n, m.nq))
  v = rng.uniform(-2, 2, (n, m.nv))
  u = rng.uniform(-2, 2, (n, m.nu)) * np.maximum(np.abs(m.actuator_ctrlrange).max(1), 1.0)
  f = rng.uniform(-1, 1, (n, m.nv))
  return q, v, u, f


def _c_step(m, q, v, u, f):
  d = mujoco.MjData(m)
  out = []
  for i in range(len(q)):
    d.qpos[:], d.qvel[:], d.ctrl[:], d.qfrc_applied[:] = q[i], v[i], u[i], f[i]
    mujoco.mj_step(m, d)
    out.append((d.qpos.copy(), d.qvel.copy()))
  return np.array([o[0] for o in out]), np.array([o[1] for o in out])


@pytest.mark.parametrize("name", list(_models()))
def test_one_step_is_c_mujocos(name):
  m = _models()[name]()
  assert chain.why_not(m) is None
  if name == "branches":  # the model reaches what it was made for
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP == 0 and (m.jnt_stiffness > 0).any()
    assert (m.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE).any() and (m.body_jntnum > 1).any()
    assert m.jnt_actfrclimited.any()
  step = chain.Chain(m)
  mx = mjx.put_model(m)
  q, v, u, f = _states(m, 32, np.random.default_rng(0))
  q2, v2 = jax.jit(jax.vmap(lambda *a: step.step(mx, *a)))(*(jnp.asarray(x, jnp.float32) for x in (q, v, u, f)))
  cq, cv = _c_step(m, q, v, u, f)
  h = m.opt.timestep
  acc, c_acc = (np.asarray(v2, np.float64) - v) / h, (cv - v) / h
  err = np.abs(acc - c_acc) / (np.abs(c_acc) + 1.0)
  assert err.max() < QACC_RTOL, f"{name}: dof {np.unravel_index(err.argmax(), err.shape)[1]} off by {err.max():.1e}"
  np.testing.assert_allclose(np.asarray(q2), cq, atol=QPOS_ATOL, err_msg=name)


def test_what_the_chain_step_does_not_compute_is_named():
  base = build_arm(apple_arm.robot(), 0.002).stepped()
  assert chain.why_not(base) is None
  cases = {"integrator": lambda m: setattr(m.opt, "integrator", int(mujoco.mjtIntegrator.mjINT_RK4)),
           "constraints": lambda m: setattr(m.opt, "disableflags", 0),
           "gravity compensation": lambda m: m.body_gravcomp.__setitem__(2, 1.0),
           "fluid": lambda m: setattr(m.opt, "density", 1.2)}
  for word, edit in cases.items():
    m = base.__copy__()
    edit(m)
    assert word in chain.why_not(m), word
    with pytest.raises(ValueError, match=word):
      chain.Chain(m)
  free = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
  assert "free or ball joint" in chain.why_not(free)


@pytest.fixture(scope="module")
def chain_sim(simulator):
  """The thesis arm's ideal plant on pidtune's chain step (`engine="auto"`, opt-in)."""
  return Simulator(S.SimSettings(plant="ideal", engine="auto"), arm=simulator.full_arm)


def test_the_simulator_steps_the_chain_where_it_can_and_says_why_not(chain_sim, simulator):
  assert chain_sim.physics.chain is not None and chain_sim.why_not_chain is None
  assert S.SimSettings().engine == "mjx"  # the default, by measurement (docs/benchmark.md)
  sim = simulator
  assert sim.physics.chain is None and sim.why_not_chain == "engine mjx"
  with pytest.raises(ValueError, match="engine must be one of"):
    S.SimSettings(engine="warp").validate()


def test_rollouts_on_the_chain_step_are_mjxs_on_the_ideal_plant(chain_sim, simulator, thesis_traj):
  """The ideal plant's loop is smooth, so two float32 engines stay together over the whole motion
  (measured: 3.5e-6 relative on the fourth gain set, whose reward is the smallest, 4e-3; 2e-7 on
  the other three)."""
  a, b = chain_sim.rollout(GAINS, thesis_traj), simulator.rollout(GAINS, thesis_traj)
  np.testing.assert_allclose(a.reward, b.reward, rtol=1e-5)
  np.testing.assert_array_equal(a.crashed, b.crashed)


def test_a_batch_in_tiles_is_the_batch_at_once(chain_sim, thesis_traj):
  """A batch of 2 TILE rollouts per device runs as `lax.map` over two tiles; each rollout's reward
  is the one it has in a batch of 4 (float32 results of one program per rollout, whatever its
  batch: equal to the bit, or to rounding where XLA vectorises another way)."""
  assert (2 * TILE) % len(chain_sim.devices) == 0
  traj = thesis_traj.head(150)
  rng = np.random.default_rng(1)
  g = np.repeat(GAINS, 2 * TILE // 4, axis=0) * rng.uniform(0.9, 1.0, (2 * TILE, 1, 3))
  big = Simulator(S.SimSettings(plant="ideal", chunk_size=2 * TILE, engine="auto"), arm=chain_sim.full_arm)
  tiled = big.rollout(g, traj).reward
  small = np.concatenate([chain_sim.rollout(g[i:i + 4], traj).reward for i in (0, TILE, 2 * TILE - 4)])
  np.testing.assert_allclose(tiled[np.r_[0:4, TILE:TILE + 4, 2 * TILE - 4:2 * TILE]], small, rtol=1e-6)


def test_tiles_take_every_rollout_once_and_put_it_back_in_place(chain_sim, monkeypatch):
  maps = []
  real_map = jax.lax.map
  monkeypatch.setattr(jax.lax, "map", lambda f, xs: maps.append(jax.tree.leaves(xs)[0].shape) or real_map(f, xs))
  B = 3 * TILE
  rows = jnp.arange(B * 2.0).reshape(B, 2)
  out = device.batched(jax.vmap(lambda r, i: (r * 10, i + 1)), chain_sim.physics, (rows, jnp.arange(B)),
                       chain_sim.devices)
  np.testing.assert_array_equal(out[0], rows * 10)
  np.testing.assert_array_equal(out[1], np.arange(B) + 1)
  assert maps == [(3, TILE, 2)]
  maps.clear()
  device.batched(jax.vmap(lambda r: r), chain_sim.physics, (rows[:TILE],), chain_sim.devices)  # one tile: no map
  assert maps == []
