"""The batch sharded over two XLA host devices gives the unsharded results, bit for bit, and a
large chunk is split so that it returns; the mujoco.batch and mujoco.rollout references agree with
the plain mj_step loop."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import GAINS

from pidtune import xla
from pidtune.sim.reference import Options, batch_closed_loop, closed_loop, rollout_closed_loop

SCRIPT = """
import json, sys
import numpy as np
import jax
sys.path.insert(0, "tests")
from helpers import GAINS
from pidtune.robots.apple_arm import constants as AA
from pidtune.sim.rollout import Simulator
from pidtune.sim.trajectory import plan
from pidtune import settings as S
sim = Simulator(S.SimSettings(plant="ideal"))
traj = plan(sim.arm, AA.THESIS_APPLE)
res = sim.rollout(GAINS, traj, ("J1", "J2"))
# 2048 rollouts per device in one call never return on 2 host devices (MAX_PER_DEVICE): split
from pidtune import settings as S
big = Simulator(S.SimSettings(chunk_size=4096, plant="ideal"))
# (and each device's 1024 in tiles of pidtune.sim.device.TILE: every row back in its place)
r_big = big.rollout(np.tile(GAINS, (1024, 1, 1)), traj.head(20)).reward
r_small = sim.rollout(GAINS, traj.head(20)).reward
print(json.dumps({"devices": len(jax.devices()), "reward": res.reward.tolist(),
                  "error": res.joint_error.tolist(), "big_chunk": big.chunk_size,
                  "big_off": float(np.max(np.abs(r_big.reshape(1024, 4) / r_small - 1)))}))
"""


def test_sharded_equals_unsharded(traced):
  env = dict(os.environ, XLA_FLAGS=xla.flags_for("", 2))  # the tuned flags, as this process (conftest)
  root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
  p = subprocess.run([sys.executable, "-c", SCRIPT], cwd=root, env=env, capture_output=True,
                     text=True, timeout=600)
  assert p.returncode == 0, p.stderr[-3000:]
  out = json.loads(p.stdout.strip().splitlines()[-1])
  assert out["devices"] == 2
  assert out["big_chunk"] == 2048 and out["big_off"] < 1e-6  # returned, every row its gain set's reward
  # to 1e-6 relative, not the bit: the two devices' halves are other compiled batch shapes, and on
  # one machine of this kind (2026-12-17) one of the four rewards came back 1 float32 ulp apart
  # (2.3e-7); it was equal to the bit on the machine that wrote this test
  np.testing.assert_allclose(np.float32(out["reward"]), traced.reward, rtol=1e-6)
  np.testing.assert_allclose(np.float32(out["error"]), traced.joint_error, rtol=1e-6)


@pytest.mark.parametrize("loop", [batch_closed_loop, rollout_closed_loop])
def test_c_closed_loops_match_the_mj_step_loop(simulator, thesis_traj, loop):
  """The benchmark's C closed loops (`mujoco.batch`; one `Rollout` call per control step), bit for bit."""
  T = 300
  g = np.repeat(simulator.default_gains[None], 3, axis=0)
  g[:, 1:3] = GAINS[:3]
  q_cmd = np.repeat(thesis_traj.q_cmd[:, :T], 3, axis=0)
  v_cmd = np.repeat(thesis_traj.v_cmd[:, :T], 3, axis=0)
  qs = loop(simulator.arm, simulator.sim, g, q_cmd, v_cmd, nthread=2)
  for i in range(3):
    ref = closed_loop(simulator.arm, simulator.sim, g[i], q_cmd[i], v_cmd[i])
    np.testing.assert_array_equal(qs[i], ref["q"])


def test_the_realistic_c_closed_loop_matches_the_mj_step_loop(arm, thesis_traj):
  """The benchmark's realistic C reference (`rollout_closed_loop` on the realistic plant: the
  series-elastic drives, delays, encoder, the payload from the grasp on; no noise) against the
  plain mj_step loop of the same plant, per arm, bit for bit."""
  from pidtune import settings as S

  sim = S.SimSettings(plant="realistic")
  T, grasp = 300, 120
  g = np.repeat(np.asarray(sim.pid.gain_array(arm))[None], 3, axis=0)
  g[:, [arm.index("J1"), arm.index("J2")]] = GAINS[:3]
  q_cmd = np.repeat(thesis_traj.q_cmd[:, :T], 3, axis=0)
  v_cmd = np.repeat(thesis_traj.v_cmd[:, :T], 3, axis=0)
  qs = rollout_closed_loop(arm, sim, g, q_cmd, v_cmd, nthread=2, grasp=grasp)
  for i in range(3):
    ref = closed_loop(arm, sim, g[i], q_cmd[i], v_cmd[i], opts=Options(grasp=grasp))
    np.testing.assert_array_equal(qs[i], ref["q"])
  assert not np.array_equal(qs[0], qs[1])  # the gains matter
