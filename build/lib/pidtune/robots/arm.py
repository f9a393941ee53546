"""The arm model: loading the MJCF and looking joints and actuators up by name (host side, once)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from pidtune import settings as S


@dataclasses.dataclass(frozen=True)
class Arm:
  """The loaded model and the indices pidtune needs, all looked up by name.

  Arrays are in `settings.CONTROLLED` order (J_all joints).
  """

  model: mujoco.MjModel
  path: Path
  qpos_adr: np.ndarray  # [J_all] int, index into qpos
  dof_adr: np.ndarray  # [J_all] int, index into qvel / qfrc
  act_id: np.ndarray  # [J_all] int, index into ctrl
  torque_limit: np.ndarray  # [J_all] actuator peak torque / force (ctrlrange)
  joint_range: np.ndarray  # [J_all, 2]
  friction: np.ndarray  # [J_all] Coulomb friction (the MJCF frictionloss, applied smoothly)
  home_qpos: np.ndarray  # [nq] the `home` keyframe

  @property
  def joint_names(self) -> list[str]:
    """MJCF names of the PID-controlled joints."""
    return [S.JOINTS[n] for n in S.CONTROLLED]

  def index(self, name: str) -> int:
    """Position of a thesis joint name (`"J1"`) in the `[.., J_all]` arrays."""
    if name not in S.JOINTS:
      raise ValueError(f"unknown joint {name!r}; known joints: {', '.join(S.JOINTS)}")
    return S.CONTROLLED.index(name)

  @property
  def home(self) -> np.ndarray:
    """`[J_all]` home positions of the controlled joints."""
    return self.home_qpos[self.qpos_adr]


def load_arm(path: str | Path = S.MODEL_PATH, sim_dt: float = S.SimSettings.sim_dt) -> Arm:
  """Loads the MJCF and sets its timestep to `sim_dt`.

  Raises:
    FileNotFoundError: the model file does not exist.
    ValueError: the model lacks a joint, actuator, site or keyframe pidtune needs.
  """
  path = Path(path)
  if not path.is_file():
    raise FileNotFoundError(f"model file {str(path)!r} does not exist")
  model = mujoco.MjModel.from_xml_path(str(path))
  model.opt.timestep = sim_dt

  def lookup(kind, name):
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
      raise ValueError(f"model {str(path)!r} has no {kind.name[5:].lower()} named {name!r}")
    return i

  jids = np.array([lookup(mujoco.mjtObj.mjOBJ_JOINT, S.JOINTS[n]) for n in S.CONTROLLED])
  act = np.array([lookup(mujoco.mjtObj.mjOBJ_ACTUATOR, S.JOINTS[n]) for n in S.CONTROLLED])
  for a, j in zip(act, jids):
    if model.actuator_trnid[a, 0] != j:
      raise ValueError(f"actuator {model.actuator(a).name!r} does not drive joint {model.joint(j).name!r}")
  lookup(mujoco.mjtObj.mjOBJ_SITE, "grip")
  key = lookup(mujoco.mjtObj.mjOBJ_KEY, "home")
  dof = model.jnt_dofadr[jids]
  return Arm(
      model=model,
      path=path,
      qpos_adr=model.jnt_qposadr[jids].copy(),
      dof_adr=dof.copy(),
      act_id=act,
      torque_limit=model.actuator_ctrlrange[act, 1].copy(),
      joint_range=model.jnt_range[jids].copy(),
      friction=model.dof_frictionloss[dof].copy(),
      home_qpos=model.key_qpos[key].copy(),
  )
