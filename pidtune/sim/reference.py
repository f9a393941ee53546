"""Plain numpy + C MuJoCo implementation of the closed loop: the oracle for tests and the CPU
baseline of the benchmark. Written without JAX, step by step: it shares with `pidtune.rollout`
only the model file, the settings and the law of `pidtune.law` (tested on its own against a
plain Python loop), so a parity test checks MJX's physics and the rollout's plumbing."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from pidtune import settings as S
from pidtune.robots.arm import Arm, as_motor
from pidtune.sim import law, step
from pidtune.sim.plant import PlantParams, apply_mujoco, has_payload, perturbed_model

PLANT_FIELDS = tuple(f.name for f in dataclasses.fields(PlantParams))


@dataclasses.dataclass(frozen=True)
class Options:
  """`closed_loop`'s inputs beyond the commands and the plant (see there): the error integral's
  trapezoid weights `w` and motion `mask` `[T]`, the `grasp` step, whether to keep the `metrics`,
  and the joints `tuned` the controller's terms apply to."""

  w: np.ndarray | None = None
  mask: np.ndarray | None = None
  grasp: int | None = None
  metrics: bool = False
  tuned: tuple = ()


def closed_loop(arm: Arm, sim: S.SimSettings, gains_all: np.ndarray, q_cmd: np.ndarray, v_cmd: np.ndarray,
                params: PlantParams | None = None, q_noise: np.ndarray | None = None,
                opts: Options = Options()) -> dict[str, np.ndarray]:
  """One rollout with `mujoco.mj_step`: gains_all `[J_all, G]`, q_cmd/v_cmd `[T, J_all]`, on
  `sim.plant` (the realistic plant's drives from `arm.robot.load_drives()`; `pidtune.sim.law`).

  `params`: one rollout's `PlantParams` (unbatched), applied to a copy of the model as
  `pidtune.plant` does for MJX (default: the ideal model as it is, or the realistic plant's
  nominal one); `q_noise [T, J_all]`: the encoder noise added to the measured position at each
  step (draw it as the MJX rollout does to compare them). `opts` (`Options`): `grasp` the step the
  payload is picked up at (default: never); `w`, `mask` `[T]`: trapezoid weights and the motion mask
  for the error integral (default: every step, w = dt); `tuned`: the indices of the joints the controller's
  terms (`sim.antiwindup`, `sim.terms`) apply to, the gravity feed-forward from `mj_forward` at
  each command on the nominal model (`arm.model`, zero velocity).

  Returns the true q `[T, J_all]` before each control step, qpos `[T, nq]` after it,
  `crashed` (bool) and `joint_error [J_all]` (the integral of |e| dt, frozen at a crash); with
  `metrics`, `peak_torque` and `saturation` `[J_all]` as `RolloutResult`'s.
  """
  w, mask, grasp, metrics, tuned = opts.w, opts.mask, opts.grasp, opts.metrics, opts.tuned
  m, m_free, pl, lines = plant_setup(arm, sim, params, tuned)
  d = mujoco.MjData(m)
  d_g = None
  if pl.terms is not None and pl.terms.gravity is not None:  # the controller's model: nominal, at home
    d_g = mujoco.MjData(arm.model)
    mujoco.mj_resetDataKeyframe(arm.model, d_g, arm.model.key(arm.robot.home).id)
  mujoco.mj_resetDataKeyframe(m, d, m.key(arm.robot.home).id)
  mujoco.mj_forward(m, d)
  J = len(arm.qpos_adr)
  dt = sim.ctrl_dt
  T = q_cmd.shape[0]
  w = np.full(T, dt) if w is None else w
  mask = np.ones(T, bool) if mask is None else mask
  grasp = T if grasp is None else grasp
  s = step.init(np, pl, d.qpos[arm.qpos_adr].copy(), lines)
  qs, qpos = np.empty((T, J)), np.empty((T, m.nq))
  for k in range(T):
    q, v = d.qpos[arm.qpos_adr].copy(), d.qvel[arm.dof_adr].copy()
    n_k = 0.0 if q_noise is None else q_noise[k]
    u_ff = None
    if d_g is not None:  # gravity at the command: qfrc_bias at zero velocity
      d_g.qpos[arm.qpos_adr], d_g.qvel[:] = q_cmd[k], 0.0
      mujoco.mj_forward(arm.model, d_g)
      u_ff = d_g.qfrc_bias[arm.dof_adr].copy()
    tau, f, sat, s = step.control(np, pl, gains_all, s, law.Track(q, v, q_cmd[k], v_cmd[k]), n_k, u_ff=u_ff)
    d.ctrl[arm.act_id] = tau
    d.qfrc_applied[:] = 0.0
    d.qfrc_applied[arm.dof_adr] = f
    model = m if k >= grasp else m_free
    for _ in range(sim.substeps):
      mujoco.mj_step(model, d)
    s = step.account(np, pl, s, q, q_cmd[k], np.array(mask[k]), np.array(w[k]), (tau, sat) if metrics else None)
    qs[k], qpos[k] = q, d.qpos
  crashed, err, peak, nsat = bool(s.crashed), s.err, s.peak, s.nsat
  out = {"q": qs, "qpos": qpos, "crashed": crashed, "joint_error": err}
  if metrics:
    n = max(int(mask.sum()), 1)
    out.update(peak_torque=peak, saturation=nsat / n,
               drive_saturation=np.zeros(J) if s.ndrive is None else s.ndrive / n)
  return out


def plant_setup(arm: Arm, sim: S.SimSettings, params: PlantParams | None = None, tuned=()):
  """`(model with the payload, model without, Plant, delay-line lengths)` of one plant in C: the
  ideal model as it is, or `params` (default: the realistic plant's nominal one) applied to a copy
  of the model as `pidtune.plant` does for MJX, with the realistic plant's drive fields."""
  realistic = sim.plant == "realistic"
  dr = arm.robot.load_drives() if realistic else None
  if params is None and realistic:
    params = PlantParams.nominal_realistic(arm.model, dr, arm)
  if params is None and sim.payload:
    params = PlantParams.nominal(arm.model, len(arm.names))
  if params is not None and sim.payload is not None:
    params = params.replace(payload=np.array(float(sim.payload)))
  if params is not None:  # checked (every field, defaults filled), one rollout's
    checked = params.check(arm.model, len(arm.names))
    params = PlantParams(**{f: getattr(checked, f)[0] for f in PLANT_FIELDS})
  if params is None:  # the model MJX steps (`Arm.stepped`: the same dynamics, without visuals)
    m = m_free = arm.stepped()
  else:  # perturbed as pidtune.sim.plant does for MJX (the payload body only with a payload)
    spring = dr.series_elastic if realistic and dr.series_elastic.any() else None
    pm, lay = perturbed_model(arm, has_payload(params), behind_spring=spring)
    m = apply_mujoco(pm, params, lay)
    m_free = apply_mujoco(pm, params.replace(payload=np.zeros(())), lay)
  J = len(arm.qpos_adr)
  fric = arm.friction if params is None else arm.friction * np.asarray(params.friction_scale)
  drive = {}
  if realistic:
    drive = dict(step.drive_fields(np, arm, dr, sim.ctrl_dt, np.arange(J), params), sensor_delay=int(params.sensor_delay),
                 actuator_delay=int(params.actuator_delay))
  pl = step.constants(np, arm, sim, fric, terms=step.controller_terms(sim, arm, tuned), **drive)
  return m, m_free, pl, (pl.sensor_delay + 1, pl.actuator_delay + 1)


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
  m = arm.stepped()
  batch = mujoco.batch.Batch(m, nsim=B, nthread=nthread)
  batch.reset(keyframe=m.key(arm.robot.home).id)
  qpos, qvel = batch.bind("qpos"), batch.bind("qvel")
  ctrl, qfrc = batch.bind("ctrl"), batch.bind("qfrc_applied")
  pl = step.constants(np, arm, sim)
  s = step.init(np, pl, np.zeros((B, len(arm.qpos_adr))))
  qs = np.empty((B, T, len(arm.qpos_adr)))
  for k in range(T):
    q, v = qpos[:, arm.qpos_adr], qvel[:, arm.dof_adr]
    ctrl[:, arm.act_id], f_j, _, s = step.control(np, pl, gains_all, s, law.Track(q, v, q_cmd[:, k], v_cmd[:, k]))
    f = np.zeros_like(qfrc)
    f[:, arm.dof_adr] = f_j
    qfrc[:] = f
    qs[:, k] = q
    batch.step(nstep=sim.substeps)
    if w is not None:
      s = step.account(np, pl, s, q, q_cmd[:, k], mask[:, k], w[:, k])
  return qs if w is None else (qs, s.crashed, s.err)


def rollout_closed_loop(arm: Arm, sim: S.SimSettings, gains_all: np.ndarray, q_cmd: np.ndarray,
                        v_cmd: np.ndarray, nthread: int = 0, grasp: int | None = None) -> np.ndarray:
  """The same closed loop for B arms with `mujoco.rollout`: one `Rollout.rollout(nstep=substeps)`
  call per control step on a thread pool kept for the whole motion, the PID in numpy between the
  calls. The fastest closed loop a CPU user has in C MuJoCo's Python bindings (README, "Speed").
  On `sim.plant` (`plant_setup`: the realistic plant's nominal drives and payload from step
  `grasp` on, no encoder noise), every arm the same plant.

  gains_all `[B, J_all, 3]`, q_cmd / v_cmd `[B, T, J_all]`. Returns q `[B, T, J_all]` read before
  each control step, as `batch_closed_loop`.
  """
  from mujoco import rollout as mj_rollout

  B, T, J = q_cmd.shape
  m, m_free, pl, lines = plant_setup(arm, sim)
  grasp = T if grasp is None else grasp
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
  s = step.init(np, pl, np.repeat(d.qpos[arm.qpos_adr][None], B, 0), lines)
  qs = np.empty((T, B, J))
  q_cmd, v_cmd = np.ascontiguousarray(q_cmd.transpose(1, 0, 2)), np.ascontiguousarray(v_cmd.transpose(1, 0, 2))
  out = np.empty((B, sim.substeps, state.shape[1]))
  chunk = max(1, B // max(1, nthread))  # one chunk a thread: the pool's per-call cost once
  with mj_rollout.Rollout(nthread=nthread or None) as pool:
    datas = [mujoco.MjData(m) for _ in range(max(1, nthread))]
    models, free = [m] * B, [m_free] * B  # skip_checks takes the per-rollout model list as given
    for k in range(T):
      q, v = state[:, qpos], state[:, qvel]
      u, f, _, s = step.control(np, pl, gains_all, s, law.Track(q, v, q_cmd[k], v_cmd[k]), 0.0)
      control[:, 0, arm.act_id] = u
      control[:, 0, m.nu + arm.dof_adr] = f
      qs[k] = q
      pool.rollout(models if k >= grasp else free, datas, state, control, control_spec=spec, nstep=sim.substeps,
                   state=out, skip_checks=True, chunk_size=chunk)
      state = out[:, -1].copy()
  return qs.transpose(1, 0, 2)


def rotor_model(arm: Arm, joints, fine_dt: float) -> tuple[mujoco.MjModel, np.ndarray]:
  """`(model, rotor dofs [Js])`: `arm`'s model with a rotor joint per joint of `joints` (indices
  into the arm's joints), coaxial with it on the parent body, carrying the joint's armature (which
  leaves the link), at timestep `fine_dt`: a series-elastic drive as an extra joint per drive
  (MjSpec), the oracle `series_elastic_closed_loop` runs its spring and torque loop on."""
  spec = mujoco.MjSpec.from_file(str(arm.robot.mjcf))
  m = arm.model
  for i, a in enumerate(arm.act_id):  # the arm's drives as pidtune compiles them: plain motors (`build_arm`)
    as_motor(spec, m, int(a), float(arm.torque_limit[i]))
  for i in joints:
    name = arm.joint_names[i]
    jid = m.joint(name).id
    bid = int(m.jnt_bodyid[jid])
    anchor = np.zeros(3)
    mujoco.mju_rotVecQuat(anchor, m.jnt_pos[jid], m.body_quat[bid])
    parent = spec.body(m.body(int(m.body_parentid[bid])).name)
    rotor = parent.add_body(name=f"rotor_{name}", pos=m.body_pos[bid] + anchor, quat=m.body_quat[bid].copy(),
                            mass=1e-6, inertia=[1e-10] * 3, explicitinertial=True)
    rotor.add_joint(name=f"rotor_{name}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=m.jnt_axis[jid].copy(),
                    armature=float(m.dof_armature[m.jnt_dofadr[jid]]))
    spec.joint(name).armature = 0.0
  for key in spec.keys:  # sized here, set below by name (the rotors' place in qpos is the compiler's)
    k = m.key(key.name).id
    key.qpos, key.qvel = list(m.key_qpos[k]) + [0.0] * len(joints), list(m.key_qvel[k]) + [0.0] * len(joints)
  spec.option.timestep = fine_dt
  model = spec.compile()
  for k in range(model.nkey):  # each rotor starts where its link is (the spring at rest)
    qpos = np.zeros(model.nq)
    for j in range(m.njnt):
      a, b = m.jnt_qposadr[j], model.jnt_qposadr[model.joint(m.joint(j).name).id]
      width = {0: 7, 1: 4}.get(int(m.jnt_type[j]), 1)
      qpos[b:b + width] = m.key_qpos[k][a:a + width]
    for i in joints:
      name = arm.joint_names[i]
      qpos[model.jnt_qposadr[model.joint(f"rotor_{name}").id]] = qpos[model.jnt_qposadr[model.joint(name).id]]
    model.key_qpos[k] = qpos
    model.key_qvel[k] = 0.0
  return model, np.array([model.jnt_dofadr[model.joint(f"rotor_{arm.joint_names[i]}").id] for i in joints])


def series_elastic_closed_loop(arm: Arm, sim: S.SimSettings, gains_all: np.ndarray, q_cmd: np.ndarray,
                               v_cmd: np.ndarray, fine_dt: float = 0.25e-3, modules=None,
                               effort_ff: np.ndarray | None = None) -> np.ndarray:
  """The realistic plant's closed loop with each series-elastic drive as a rotor joint of its own
  (`rotor_model`), integrated by C MuJoCo at `fine_dt`: the spring's and the motor's torques are
  applied to the link and the rotor at every physics step, the drive's torque loop runs at every
  one, the PID, the velocity estimate, the delays and the other drives' lag every control period.
  The oracle of the law's two-mass drive (`pidtune.sim.law.series_elastic`), written from the
  law's module docstring, not from `step.control`; the encoders do not round and add no noise.
  `modules`: `{joint index: controller}` for the drives that run their own loop (a drives file's
  `[drive.hebi]`), each an object given by the caller (the test's transcription of HEBI's plugin)
  with `pwm(q_target, v_target, q, v, effort, dt, effort_target)` and `torque(pwm, omega)`: every
  `rate` tick it gets the set-points one control period late (the bus), the exact link position,
  the module's velocity estimate (the differenced position through the drives file's low-pass at
  the tick) and the spring's elastic torque; its torque drives the rotor. `effort_ff [T, J_all]`:
  the effort target the host sends with step k's set-points (default 0). Returns the controlled
  joints' q `[T, J_all]` before each control step."""
  dr = arm.robot.load_drives()
  sp = np.flatnonzero(dr.series_elastic)
  model, rdof = rotor_model(arm, sp, fine_dt)
  d = mujoco.MjData(model)
  mujoco.mj_resetDataKeyframe(model, d, model.key(arm.robot.home).id)
  mujoco.mj_forward(model, d)
  qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in arm.joint_names])
  dadr = np.array([model.jnt_dofadr[model.joint(n).id] for n in arm.joint_names])
  aid = np.array([model.actuator(arm.model.actuator(int(a)).name).id for a in arm.act_id])
  rq = np.array([model.jnt_qposadr[model.joint(f"rotor_{arm.joint_names[i]}").id] for i in sp])
  dt, n = sim.ctrl_dt, int(round(sim.ctrl_dt / fine_dt))
  a_t = 1.0 - np.exp(-2 * np.pi * dr.torque_bandwidth * dt)
  i_clamp, u_max = sim.pid.clamp_array(arm), arm.torque_limit
  k0, kf, b = dr.spring_stiffness[sp], dr.spring_stiffness_full[sp], dr.spring_damping[sp]
  u_pk, zeta, w0 = dr.peak_torque[sp], dr.torque_loop_damping[sp], dr.no_load_speed
  J_m = arm.model.dof_armature[arm.dof_adr[sp]]
  w_c = 2 * np.pi * dr.torque_bandwidth[sp]
  c = (kf - k0) / (3 * (3 * u_pk / (2 * k0 + kf)) ** 2)
  K, D = J_m * w_c**2 / k0 - 1, 2 * zeta * w_c * J_m - b
  a_v = 1.0 - np.exp(-2 * np.pi * dr.velocity_cutoff * dt)
  T = q_cmd.shape[0]
  i_term, tau = np.zeros(len(qadr)), np.zeros(len(qadr))
  out = np.empty((T, len(qadr)))
  q_prev, v_s = d.qpos[qadr].copy(), np.zeros(len(qadr))
  modules = modules or {}
  if modules:
    rate = {dr.hebi[i]["rate"] for i in modules}
    per_tick = int(round(1.0 / (rate.pop() * fine_dt)))
    mq = {i: d.qpos[qadr[i]] for i in modules}  # the module's last reading and velocity estimate
    mv = {i: 0.0 for i in modules}
    m_av = {i: 1.0 - np.exp(-2 * np.pi * dr.velocity_cutoff[i] * per_tick * fine_dt) for i in modules}
    set_points = [{i: (d.qpos[qadr[i]], 0.0, 0.0) for i in modules}] * (dr.actuator_delay + 1)
    pwm = {i: 0.0 for i in modules}
    col = {int(i): c for c, i in enumerate(sp)}
  readings = [(q_prev, v_s)] * (dr.sensor_delay + 1)
  commands = [np.zeros(len(qadr))] * (dr.actuator_delay + 1)
  for k in range(T):
    q, v = d.qpos[qadr].copy(), d.qvel[dadr].copy()
    out[k] = q
    v_s = v_s + a_v * ((q - q_prev) / dt - v_s)
    q_prev = q
    readings = readings[1:] + [(q, v_s)]
    q_m, v_m = readings[0]
    e = q_cmd[k] - q_m
    i_term = np.clip(i_term + gains_all[:, 1] * e * dt, -i_clamp, i_clamp)
    commands = commands[1:] + [np.clip(gains_all[:, 0] * e + i_term + gains_all[:, 2] * (v_cmd[k] - v_m), -u_max, u_max)]
    u = commands[0]
    hi = u_max * np.clip(1 - np.maximum(v, 0) / w0, 0, 1)
    lo = -u_max * np.clip(1 - np.maximum(-v, 0) / w0, 0, 1)
    tau = np.clip(tau + a_t * (u - tau), lo, hi)
    ctrl = tau.copy()
    ctrl[sp] = 0.0
    d.ctrl[aid] = ctrl
    f = -arm.friction * np.tanh(v / sim.friction_velocity)
    if modules:
      e_t = np.zeros(len(qadr)) if effort_ff is None else effort_ff[k]
      set_points = set_points[1:] + [{i: (q_cmd[k][i], v_cmd[k][i], e_t[i]) for i in modules}]
    for step_i in range(n):
      th, om = d.qpos[rq], d.qvel[rdof]
      delta, rate = th - d.qpos[qadr[sp]], om - d.qvel[dadr[sp]]
      tau_el = k0 * delta + c * delta**3
      tau_s = tau_el + b * rate
      hi_m = u_pk * np.clip(1 - np.maximum(om, 0) / w0[sp], 0, 1)
      lo_m = -u_pk * np.clip(1 - np.maximum(-om, 0) / w0[sp], 0, 1)
      tau_m = np.clip(u[sp] + K * (u[sp] - tau_el) - D * rate, lo_m, hi_m)
      for i, ctl in modules.items():
        c_i = col[i]
        if step_i % per_tick == 0:
          h = per_tick * fine_dt
          q_i = d.qpos[qadr[i]]
          mv[i] = mv[i] + m_av[i] * ((q_i - mq[i]) / h - mv[i])
          mq[i] = q_i
          qt, vt, et = set_points[0][i]
          pwm[i] = ctl.pwm(qt, vt, q_i, mv[i], tau_el[c_i], h, et)
        tau_m[c_i] = ctl.torque(pwm[i], om[c_i])
      d.qfrc_applied[:] = 0.0
      d.qfrc_applied[dadr] = f
      d.qfrc_applied[dadr[sp]] += tau_s
      d.qfrc_applied[rdof] = tau_m - tau_s
      mujoco.mj_step(model, d)
  return out
