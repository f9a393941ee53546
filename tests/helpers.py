"""Constants and helpers shared by tests in several folders."""

import dataclasses

import numpy as np

from pidtune import settings as S
from pidtune.run.config import AgentSettings, RunConfig

# The gain sets used across tests; one shape [4, 2, 3] so the rollout is compiled once.
GAINS = np.array([
    [[15.0, 0.0, 1.0], [30.0, 0.0, 1.0]],  # thesis baseline
    [[800.0, 0.5, 5.0], [800.0, 0.2, 5.0]],  # the thesis' "Kp high, Kd low" region
    [[300.0, 1.0, 20.0], [100.0, 0.0, 2.0]],
    [[1000.0, 1.0, 0.0], [1000.0, 1.0, 50.0]],
])


# float32 MJX against float64 C over a whole 5.5 s motion (2745 steps). Measured here: the tuned
# joints J1/J2 agree to ~3e-6 rad; the gripper roll (2e-3 kg m^2 held by Kp = 10) drifts most, to
# 2.5e-4 rad, as float32 rounding of its tiny accelerations accumulates. Hence 5e-4 rad.
PARITY_ATOL = 5e-4


def gains_all(sim, g):
  """`[J_all, 3]`: the simulator's defaults with J1, J2 set to `g [2, 3]`."""
  out = sim.default_gains.copy()
  out[[sim.arm.index("J1"), sim.arm.index("J2")]] = g
  return out



# A short motion (0.98 s: a near apple, fast limits, a short hold) keeps every rollout ~1000 steps.
FAST = dataclasses.replace(S.TrajectorySettings(), max_velocity=(1.0,) * 7,
                           max_acceleration=(4.0,) * 7, max_jerk=(40.0,) * 7, grasp_time=0.1)
APPLE = (0.5, 0.5, 0.5)
# A deliberately bad start: a soft Kp (the reward rises steeply with Kp there).
BAD = ((20.0, 0.5, 5.0),)


def config(updates=24, tuner="a2c", plant="ideal", **agent):
  """A tiny run. The ideal plant by default: these runs test the machinery (resume, files,
  learning on a smooth objective); tests/run covers the realistic plant on its own."""
  a = dict(joints=("J1",), batch=8, lr_actor=5e-2, lr_critic=1e-2, init_gains=BAD, init_sigma=0.5)
  a.update(agent)
  return RunConfig(experiment="tiny", agent=AgentSettings(**a), updates=updates, log_every=4,
                   train_apples=(APPLE,), traj=FAST, tuner=tuner, sim=S.SimSettings(plant=plant))




def host_drives(txt: str) -> str:
  """A drives file's text without its `[drive.hebi]` tables (`pidtune.robots.drives.without_modules`):
  those series-elastic drives then run the host's PID into their own torque loop, the kind the
  torque-loop oracles test."""
  from pidtune.robots.drives import without_modules

  return without_modules(txt)


def ray_workers_busy() -> list[int]:
  """The pids of this machine's Ray workers that are running a cell now (Ray titles a worker
  `ray::<function>` while it runs a task and `ray::IDLE` between tasks; a cell is `_call`)."""
  from pathlib import Path

  out = []
  for d in Path("/proc").iterdir():
    if d.name.isdigit():
      try:
        title = (d / "cmdline").read_bytes().split(b"\0")[0]
      except OSError:
        continue
      if title.startswith(b"ray::_call"):
        out.append(int(d.name))
  return out
