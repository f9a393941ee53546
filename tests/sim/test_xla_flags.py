"""The XLA flags pidtune's entry points set (`pidtune.xla`): composed without overriding the
user's, and, in a process that runs under them, a rollout driven to a non-finite state and one
driven out of a joint's range are still flagged as crashes, with the rewards of the default flags."""

import json
import os
import subprocess
import sys

import numpy as np

from pidtune import xla

from helpers import GAINS

CHILD = r"""
import json, sys
import numpy as np
from pidtune.cache import enable_compilation_cache
enable_compilation_cache()
sys.path.insert(0, "tests")
from helpers import GAINS
from pidtune.robots.apple_arm import constants as AA
from pidtune.sim.rollout import Simulator
from pidtune.sim.trajectory import plan
from pidtune import settings as S

sim = Simulator(S.SimSettings(plant="ideal"))
traj = plan(sim.arm, AA.THESIS_APPLE).head(400)
q = traj.q_cmd.copy()
bad = np.repeat(q, 3, axis=0)
bad[1, 200:, sim.arm.index("J2")] = np.nan  # a NaN command: torque, then state, go non-finite
bad[2, 100:, sim.arm.index("J2")] = -0.3  # J2's range starts at 0; the error stays < crash_error
import dataclasses
t3 = dataclasses.replace(traj, q_cmd=bad, v_cmd=np.repeat(traj.v_cmd, 3, axis=0),
                         mask=np.repeat(traj.mask, 3, axis=0), duration=np.repeat(traj.duration, 3),
                         apples=np.repeat(traj.apples, 3, axis=0), targets=np.repeat(traj.targets, 3, axis=0),
                         grasp=np.repeat(traj.grasp, 3))
res = sim.rollout(np.repeat(GAINS[1:2], 3, axis=0), t3, record=S.Record(traces=True))
ok = sim.rollout(GAINS, traj)
print(json.dumps({"crashed": res.crashed.tolist(), "finite_end": np.isfinite(res.traces.qpos[:, -1]).all(-1).tolist(),
                  "min_J2": float(res.traces.q[2, :, sim.arm.index("J2")].min()),
                  "reward": ok.reward.tolist()}))
"""


def test_flags_are_added_without_overriding_the_users():
  assert xla.flags_for("", 2) == ("--xla_force_host_platform_device_count=2 "
                                  "--xla_cpu_use_fusion_emitters=false")
  mine = "--xla_cpu_use_fusion_emitters=true --xla_force_host_platform_device_count=1"
  assert xla.flags_for(mine, 2) == mine
  assert xla.flags_for("", None, tuned=False) == ""


def test_record_names_a_tuned_flag_only_as_set(monkeypatch):
  monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=true")  # the user's own value
  assert xla.record()["tuned_cpu_flags"] == []
  monkeypatch.setenv("XLA_FLAGS", xla.flags_for("", 2))
  assert xla.record()["tuned_cpu_flags"] == ["--xla_cpu_use_fusion_emitters=false"]


def test_crashes_are_flagged_under_the_tuned_flags(simulator):
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.sim.trajectory import plan

  env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
  env["XLA_FLAGS"] = xla.flags_for("", None)
  p = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=600)
  assert p.returncode == 0, p.stderr[-2000:]
  out = json.loads(p.stdout.strip().splitlines()[-1])
  assert out["crashed"] == [False, True, True]
  assert out["finite_end"] == [True, False, True]  # NaN really reached the state
  assert out["min_J2"] < 0.0  # the range violation really happened
  # the same rewards as the default flags (this process), to float32 rounding
  default = simulator.rollout(GAINS, plan(simulator.arm, AA.THESIS_APPLE).head(400)).reward
  np.testing.assert_allclose(out["reward"], default, rtol=1e-5)
