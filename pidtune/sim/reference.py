"""Plain numpy + C MuJoCo implementation of the closed loop: the oracle for tests and the CPU
baseline of the benchmark. Written without JAX, step by step: it shares with `pidtune.rollout`
only the model file, the settings and the law of `pidtune.law` (tested on its own against a
plain Python loop), so a parity test checks MJX's physics and the rollout's plumbing."""

from __future__ import annotations

import mujoco
import numpy as np

from pidtune import settings as S
from pidtune.robots.arm import Arm
from pidtune.sim import step
from pidtune.sim.plant import PlantParams, apply_mujoco, has_payload, perturbed_model


def closed_loop(arm: Arm, sim: S.SimSettings, gains_all: np.ndarray, q_cmd: np.ndarray,
                v_cmd: np.ndarray, params: PlantParams | None = None, q_noise: np.ndarray | None = None,
                w: np.ndarray | None = None, mask: np.ndarray | None = None, grasp: int | None = None,
                metrics: bool = False) -> dict[str, np.ndarray]:
  """One rollout with `mujoco.mj_step`: gains_all `[J_all, 3]`, q_cmd/v_cmd `[T, J_all]`, on
  `sim.plant` (the realistic plant's drives from `arm.robot.load_drives()`; `pidtune.sim.law`).

  `params`: one rollout's `PlantParams` (unbatched), applied to a copy of the model as
  `pidtune.plant` does for MJX (default: the ideal model as it is, or the realistic plant's
  nominal one); `q_noise [T, J_all]`: the encoder noise added to the measured position at each
  step (draw it as the MJX rollout does to compare them); `grasp`: the step the payload is picked
  up at (default: never); `w`, `mask` `[T]`: trapezoid weights and the motion mask for the error
  integral (default: every step, w = dt).

  Returns the true q `[T, J_all]` before each control step, qpos `[T, nq]` after it,
  `crashed` (bool) and `joint_error [J_all]` (the integral of |e| dt, frozen at a crash); with
  `metrics`, `peak_torque` and `saturation` `[J_all]` as `RolloutResult`'s.
  """
  realistic = sim.plant == "realistic"
  dr = arm.robot.load_drives() if realistic else None
  if params is None and realistic:
    params = PlantParams.nominal_realistic(arm.model, dr)
  if params is None and sim.payload:
    params = PlantParams.nominal(arm.model, len(arm.names))
  if params is not None and sim.payload is not None:
    params = params.replace(payload=np.array(float(sim.payload)))
  if params is None:
    m = m_free = arm.model
  else:  # perturbed as pidtune.sim.plant does for MJX (the payload body only with a payload)
    pm, lay = perturbed_model(arm, has_payload(params))
    m = apply_mujoco(pm, params, lay)
    m_free = apply_mujoco(pm, params.replace(payload=np.zeros(())), lay)
  d = mujoco.MjData(m)
  mujoco.mj_resetDataKeyframe(m, d, m.key(arm.robot.home).id)
  mujoco.mj_forward(m, d)
  J = len(arm.qpos_adr)
  fric = arm.friction if params is None else arm.friction * np.asarray(params.friction_scale)
  dt = sim.ctrl_dt
  T = q_cmd.shape[0]
  w = np.full(T, dt) if w is None else w
  mask = np.ones(T, bool) if mask is None else mask
  grasp = T if grasp is None else grasp
  drive = {}
  if realistic:
    (a_v, a_t) = dr.alphas(dt)
    drive = dict(lsb=dr.lsb(), a_v=a_v, a_t=a_t, w0=dr.no_load_speed, sensor_delay=int(params.sensor_delay),
                 actuator_delay=int(params.actuator_delay))
  pl = step.constants(np, arm, sim, fric, **drive)
  lines = (pl.sensor_delay + 1, pl.actuator_delay + 1)
  s = step.init(np, pl, d.qpos[arm.qpos_adr].copy(), lines)
  qs, qpos = np.empty((T, J)), np.empty((T, m.nq))
  for k in range(T):
    q, v = d.qpos[arm.qpos_adr].copy(), d.qvel[arm.dof_adr].copy()
    n_k = 0.0 if q_noise is None else q_noise[k]
    tau, f, sat, s = step.control(np, pl, gains_all, s, q, v, q_cmd[k], v_cmd[k], n_k, k)
    d.ctrl[arm.act_id] = tau
    d.qfrc_applied[:] = 0.0
    d.qfrc_applied[arm.dof_adr] = f
    model = m if k >= grasp else m_free
    for _ in range(sim.substeps):
      mujoco.mj_step(model, d)
    s = step.account(np, pl, s, q, q_cmd[k], np.array(mask[k]), np.array(w[k]), tau, sat, metrics)
    qs[k], qpos[k] = q, d.qpos
  crashed, err, peak, nsat = bool(s.crashed), s.err, s.peak, s.nsat
  out = {"q": qs, "qpos": qpos, "crashed": crashed, "joint_error": err}
  if metrics:
    out.update(peak_torque=peak, saturation=nsat / max(int(mask.sum()), 1))
  return out


def batch_closed_loop(arm: Arm, sim: S.SimSettings, gains_all: np.ndarray, q_cmd: np.ndarray,
                      v_cmd: np.ndarray, nthread: int = 0, w: np.ndarray | None = None,
                      mask: np.ndarray | None = None):
  """The same closed loop for B arms with `mujoco.batch` (C threads, GIL released per step).

  gains_all `[B, J_all, 3]`, q_cmd / v_cmd `[B, T, J_all]`. Returns q `[B, T, J_all]` read before
  each control step. Bit-identical to `closed_loop` per arm (mujoco.batch's own guarantee). With
  `w`, `mask` `[B, T]` (trapezoid weights, the motion): `(q, crashed [B], joint_error [B, J_all])`
  accounted per step as every rollout is (`step.account`).
  """
  import mujoco.batch

  B, T, _ = q_cmd.shape
  m = arm.model
  batch = mujoco.batch.Batch(m, nsim=B, nthread=nthread)
  batch.reset(keyframe=m.key(arm.robot.home).id)
  qpos, qvel = batch.bind("qpos"), batch.bind("qvel")
  ctrl, qfrc = batch.bind("ctrl"), batch.bind("qfrc_applied")
  pl = step.constants(np, arm, sim)
  s = step.init(np, pl, np.zeros((B, len(arm.qpos_adr))))
  qs = np.empty((B, T, len(arm.qpos_adr)))
  for k in range(T):
    q, v = qpos[:, arm.qpos_adr], qvel[:, arm.dof_adr]
    ctrl[:, arm.act_id], f_j, _, s = step.control(np, pl, gains_all, s, q, v, q_cmd[:, k], v_cmd[:, k])
    f = np.zeros_like(qfrc)
    f[:, arm.dof_adr] = f_j
    qfrc[:] = f
    qs[:, k] = q
    batch.step(nstep=sim.substeps)
    if w is not None:
      s = step.account(np, pl, s, q, q_cmd[:, k], mask[:, k], w[:, k])
  return qs if w is None else (qs, s.crashed, s.err)


def rollout_closed_loop(arm: Arm, sim: S.SimSettings, gains_all: np.ndarray, q_cmd: np.ndarray,
                        v_cmd: np.ndarray, nthread: int = 0) -> np.ndarray:
  """The same closed loop for B arms with `mujoco.rollout`: one `Rollout.rollout(nstep=substeps)`
  call per control step on a thread pool kept for the whole motion, the PID in numpy between the
  calls. The fastest closed loop a CPU user has in C MuJoCo's Python bindings (README, "Speed").

  gains_all `[B, J_all, 3]`, q_cmd / v_cmd `[B, T, J_all]`. Returns q `[B, T, J_all]` read before
  each control step, as `batch_closed_loop`.
  """
  from mujoco import rollout as mj_rollout

  B, T, J = q_cmd.shape
  m = arm.model
  d = mujoco.MjData(m)
  mujoco.mj_resetDataKeyframe(m, d, m.key(arm.robot.home).id)
  mujoco.mj_forward(m, d)
  full = mujoco.mjtState.mjSTATE_FULLPHYSICS
  state = np.empty(mujoco.mj_stateSize(m, full))
  mujoco.mj_getState(m, d, state, full)
  state = np.tile(state, (B, 1))
  qpos = 1 + arm.qpos_adr  # mjSTATE_FULLPHYSICS: time, qpos [nq], qvel [nv], ...
  qvel = 1 + m.nq + arm.dof_adr
  spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED
  control = np.zeros((B, 1, m.nu + m.nv))
  pl = step.constants(np, arm, sim)
  s = step.init(np, pl, np.zeros((B, J)))
  qs = np.empty((T, B, J))
  q_cmd, v_cmd = np.ascontiguousarray(q_cmd.transpose(1, 0, 2)), np.ascontiguousarray(v_cmd.transpose(1, 0, 2))
  out = np.empty((B, sim.substeps, state.shape[1]))
  chunk = max(1, B // max(1, nthread))  # one chunk a thread: the pool's per-call cost once
  with mj_rollout.Rollout(nthread=nthread or None) as pool:
    datas = [mujoco.MjData(m) for _ in range(max(1, nthread))]
    models = [m] * B  # skip_checks takes the per-rollout model list as given
    for k in range(T):
      q, v = state[:, qpos], state[:, qvel]
      u, f, _, s = step.control(np, pl, gains_all, s, q, v, q_cmd[k], v_cmd[k])
      control[:, 0, arm.act_id] = u
      control[:, 0, m.nu + arm.dof_adr] = f
      qs[k] = q
      pool.rollout(models, datas, state, control, control_spec=spec, nstep=sim.substeps, state=out,
                   skip_checks=True, chunk_size=chunk)
      state = out[:, -1].copy()
  return qs.transpose(1, 0, 2)
