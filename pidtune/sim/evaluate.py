"""One-call evaluation of gain sets at apples, and the replayable trace file."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import numpy as np

from pidtune import gains as G, settings as S
from pidtune.files import write_atomic
from pidtune.sim.rollout import RolloutResult, Simulator
from pidtune.sim.trajectory import Trajectories, plan


@dataclasses.dataclass
class Evaluation:
  joints: tuple[str, ...]
  gains: np.ndarray  # [B, J, 3]
  traj: Trajectories
  result: RolloutResult

  def summary(self, i: int = 0) -> dict:
    """The JSON object of `pidtune evaluate --json` for gain set / apple i."""
    r = self.result
    return {
        "apple": self.traj.apples[min(i, len(self.traj) - 1)].tolist(),
        "reward": float(r.reward[i]),
        "crashed": bool(r.crashed[i]),
        "joint_error": {j: float(e) for j, e in zip(self.joints, r.joint_error[i])},
        "gains": G.as_dict(self.gains[i], self.joints),
    }


def evaluate(apples, gains=None, joints=("J1", "J2"), simulator: Simulator | None = None,
             traj_settings: S.TrajectorySettings = S.TrajectorySettings(), traces: bool = False
             ) -> Evaluation:
  """Rolls out `gains` `[B, J, 3]` (baseline when None) at `apples` `[1 or B, 3]`."""
  joints = G.check_joints(joints)
  g = G.check_gains(G.baseline(joints) if gains is None else gains, joints)
  sim = simulator if simulator is not None else Simulator()
  traj = plan(sim.arm, apples, traj_settings, sim.sim.ctrl_dt)
  res = sim.rollout(g, traj, joints, record=S.Record(traces=traces))
  return Evaluation(joints=joints, gains=g, traj=traj, result=res)


def save_trace(path: str | Path, sim: Simulator, ev: Evaluation, i: int = 0) -> None:
  """Writes what is needed to replay rollout i open loop in C MuJoCo (keys: see README)."""
  tr = ev.result.traces
  if tr is None:
    raise ValueError("evaluate(..., traces=True) is needed for a trace")
  n = int(ev.traj.mask[min(i, len(ev.traj) - 1)].sum())
  gains_all = sim.default_gains.copy()
  gains_all[[sim.arm.index(j) for j in ev.joints]] = ev.gains[i]
  buf = io.BytesIO()
  np.savez(
      buf,
      model_path=str(sim.arm.path),
      joint_names=np.array(sim.arm.joint_names),
      qpos0=sim.qpos0, qvel0=sim.qvel0,
      substeps=sim.substeps,
      t=ev.traj.t[:n],
      ctrl=tr.ctrl[i, :n], qfrc_applied=tr.qfrc_applied[i, :n], qpos=tr.qpos[i, :n],
      q=tr.q[i, :n], q_cmd=tr.q_cmd[i, :n], v=tr.v[i, :n], v_cmd=tr.v_cmd[i, :n],
      gains=gains_all,
      # the realistic plant: ctrl is the drive's torque; the payload (kg, at the robot's site)
      # rides from step `grasp` on, so an open-loop replay must add it there
      plant=sim.sim.plant, payload=float(sim.nominal_params().payload), grasp=int(ev.traj.grasp[min(i, len(ev.traj) - 1)]),
  )
  write_atomic(path, buf.getvalue())
