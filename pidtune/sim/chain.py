"""MuJoCo's Euler step for a contact-free tree of hinge and slide joints, in pidtune's own JAX.

`mjx.step` is generic: it scans the body tree level by level, places every body, joint, site and
inertia in `Data`, and the rollout carries the whole `Data` from step to step. A PID-controlled arm
with its contacts and constraints off needs less: the state is `(qpos, qvel)` and a step is

  kinematics    every body's rotation R_b, origin p_b and centre of mass c_b from its parent's,
                each dof's axis w_j and anchor a_j (world frame); a hinge turns its body by
                (qpos - qpos0) about w_j at a_j, a slide moves it along w_j
  bias          qfrc_bias = C(q, v) v + g(q): Newton-Euler with qacc = 0, the base accelerating at
                -gravity, each body's velocity, acceleration, force and torque at its own centre of
                mass, the subtrees' totals carried down by relative vectors only (float32 keeps the
                small distal bodies' terms, which spatial quantities about the world origin would
                cancel: 3e-5 against 1e-3 relative in qvel's change, thesis arm, against C)
  mass matrix   M = sum_b m_b Jv_b^T Jv_b + Jw_b^T I_b Jw_b, the Jacobians at c_b (Jv: w_j x (c_b
                - a_j) for a hinge, w_j for a slide; Jw: w_j for a hinge), on the tree's sparsity
                only (dof j on dof i's path to the root), plus the armature
  forces        qfrc = actuators (gain x clamped ctrl (+ affine bias), clamped, x gear) + applied
                - damping x qvel - stiffness x (qpos - qpos_spring) - qfrc_bias
  Euler         (M + h D) qacc = qfrc, D the dof damping unless `eulerdamp` is disabled (MuJoCo's
                implicit damping), factored M = L^T D L from the leaves up as `mj_factorM` does (no
                fill-in on a tree); qvel += h qacc; qpos += h qvel (semi-implicit)

unrolled over the model's static body order (the tree is known on the host). Every mass, inertia,
damping and armature is read from the `mjx.Model` given to `step`, so plant parameters replaced
per rollout (`pidtune.sim.plant`) apply as they do to MJX.

`why_not(model)` names what in a model this step does not compute (then the rollout steps MJX);
the tests hold it to `mujoco.mj_step` on every arm the suite builds (`tests/sim/test_chain.py`).
Measured against `mjx.step` in `pidtune.studies.bench` (README, Benchmark).
"""

from __future__ import annotations

import jax.numpy as jnp
import mujoco
import numpy as np

_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
_D = mujoco.mjtDisableBit


def why_not(model: mujoco.MjModel) -> str | None:
  """What in `model` this step does not compute (the first found), or None: it steps `model` as
  `mj_step` does. Checked on the host, once."""
  o = model.opt
  if o.integrator != int(mujoco.mjtIntegrator.mjINT_EULER):
    return "an integrator other than Euler"
  if not set(model.jnt_type.tolist()) <= {_HINGE, _SLIDE}:
    return "a free or ball joint"
  constraints_off = bool(o.disableflags & _D.mjDSBL_CONSTRAINT)
  if not constraints_off:
    limits = model.jnt_limited.any() and not o.disableflags & _D.mjDSBL_LIMIT
    friction = (model.dof_frictionloss > 0).any() and not o.disableflags & _D.mjDSBL_FRICTIONLOSS
    contacts = model.ngeom > 0 and not o.disableflags & _D.mjDSBL_CONTACT
    if limits or friction or contacts or (model.neq and not o.disableflags & _D.mjDSBL_EQUALITY):
      return "constraints (limits, friction loss, contacts or equalities) enabled"
  if model.ntendon:
    return "tendons"
  if model.na:
    return "actuators with activation state"
  for a in range(model.nu):
    if int(model.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT):
      return f"actuator {a} does not act on a joint directly"
    if int(model.actuator_gaintype[a]) != int(mujoco.mjtGain.mjGAIN_FIXED):
      return f"actuator {a} has a gain other than fixed"
    if int(model.actuator_biastype[a]) not in (int(mujoco.mjtBias.mjBIAS_NONE), int(mujoco.mjtBias.mjBIAS_AFFINE)):
      return f"actuator {a} has a bias other than none or affine"
  if model.body_gravcomp.any():
    return "gravity compensation"
  if o.density > 0 or o.viscosity > 0:
    return "fluid forces"
  if model.nmocap:
    return "mocap bodies"
  if o.disableflags & _D.mjDSBL_DAMPER and (model.dof_damping > 0).any():
    return "damping disabled (the implicit Euler damping's flag then differs between MuJoCo versions)"
  return None


def _cross(a, b):
  return jnp.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _quat_mat(q):
  """The rotation matrix of a unit quaternion (w, x, y, z)."""
  w, x, y, z = q[0], q[1], q[2], q[3]
  return jnp.stack([jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
                    jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
                    jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])])


def _turn(axis: np.ndarray, angle):
  """The rotation by `angle` about the unit `axis` (a host constant): Rodrigues' formula."""
  K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
  return np.eye(3) + jnp.sin(angle) * K + (1 - jnp.cos(angle)) * (K @ K)


class Chain:
  """The step of one model's tree (host side: its static structure, once). `why_not(model)` must
  be None."""

  def __init__(self, model: mujoco.MjModel):
    reason = why_not(model)
    if reason is not None:
      raise ValueError(f"pidtune's chain step cannot step this model: {reason}")
    self.nbody, self.nv, self.nu = model.nbody, model.nv, model.nu
    self.parent = model.body_parentid.astype(int).tolist()
    self.jnts = [list(range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))
                 for b in range(model.nbody)]
    self.jnt_type = model.jnt_type.astype(int).tolist()
    self.jnt_qadr = model.jnt_qposadr.astype(int).tolist()
    self.jnt_dof = model.jnt_dofadr.astype(int).tolist()
    self.jnt_axis = model.jnt_axis.copy()  # the turn's axis is a constant of the tree (the frame's, not the world's)
    self.qpos0 = model.qpos0.copy()
    self.dof_parent = model.dof_parentid.astype(int).tolist()
    self.dof_hinge = [self.jnt_type[j] == _HINGE for j in model.dof_jntid.astype(int).tolist()]
    # the dofs on the path from the root to each dof, itself first: the mass matrix's sparsity
    self.path = []
    for i in range(model.nv):
      p, j = [], i
      while j >= 0:
        p.append(j)
        j = self.dof_parent[j]
      self.path.append(p)
    # the dofs that move each body (its own and its ancestors')
    self.body_path = [[] for _ in range(model.nbody)]
    for b in range(1, model.nbody):
      self.body_path[b] = self.body_path[self.parent[b]] + [self.jnt_dof[j] for j in self.jnts[b]]
    self.act_dof = [int(model.jnt_dofadr[model.actuator_trnid[a, 0]]) for a in range(model.nu)]
    self.act_affine = [int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_AFFINE) for a in range(model.nu)]
    self.act_qadr = [int(model.jnt_qposadr[model.actuator_trnid[a, 0]]) for a in range(model.nu)]  # affine bias's length
    self.act_ctrl_lim = model.actuator_ctrllimited.astype(bool).tolist()
    self.act_force_lim = model.actuator_forcelimited.astype(bool).tolist()
    self.jnt_actfrc_lim = [bool(x) for x in getattr(model, "jnt_actfrclimited", np.zeros(model.njnt))]
    flags = int(model.opt.disableflags)
    self.gravity_on = not flags & _D.mjDSBL_GRAVITY
    self.actuation_on = bool(model.nu) and not flags & _D.mjDSBL_ACTUATION
    self.clamp_ctrl = not flags & _D.mjDSBL_CLAMPCTRL
    self.spring_on = not flags & _D.mjDSBL_SPRING and bool((model.jnt_stiffness > 0).any())
    self.damper_on = not flags & _D.mjDSBL_DAMPER
    self.eulerdamp = not flags & _D.mjDSBL_EULERDAMP

  def step(self, m, qpos, qvel, ctrl, qfrc_applied):
    """`(qpos [nq], qvel [nv])` after one `m.opt.timestep`, from `qpos`, `qvel`, `ctrl [nu]` and
    `qfrc_applied [nv]` (held over the step), on the MJX model `m` (its fields traced or constant;
    one rollout: `vmap` it)."""
    h = m.opt.timestep
    zero = jnp.zeros(3)
    # kinematics: rotations, origins, centres of mass; per dof its axis and anchor (world frame)
    R, p, com, inertia = [jnp.eye(3)], [zero], [zero], [None]
    axis, anchor = [None] * self.nv, [None] * self.nv
    for b in range(1, self.nbody):
      up = self.parent[b]
      Rb, pb = R[up] @ _quat_mat(m.body_quat[b]), p[up] + R[up] @ m.body_pos[b]
      for j in self.jnts[b]:
        dof, q = self.jnt_dof[j], qpos[self.jnt_qadr[j]] - self.qpos0[self.jnt_qadr[j]]
        anchor[dof], axis[dof] = Rb @ m.jnt_pos[j] + pb, Rb @ m.jnt_axis[j]
        if self.jnt_type[j] == _HINGE:
          Rb = Rb @ _turn(self.jnt_axis[j], q)
          pb = anchor[dof] - Rb @ m.jnt_pos[j]
        else:
          pb = pb + axis[dof] * q
      R.append(Rb)
      p.append(pb)
      Ri = Rb @ _quat_mat(m.body_iquat[b])
      com.append(Rb @ m.body_ipos[b] + pb)
      inertia.append((Ri * m.body_inertia[b]) @ Ri.T)  # about the body's centre of mass
    # Newton-Euler with qacc = 0 at each body's centre of mass (relative vectors only: float32
    # keeps the small distal bodies' terms, which a frame at the world origin cancels away)
    w, dw, dv = [zero], [zero], [-m.opt.gravity if self.gravity_on else zero]  # the base accelerates at -g
    force, torque = [None] * self.nbody, [None] * self.nbody
    for b in range(1, self.nbody):
      up = self.parent[b]
      wb, dwb, at, pt = w[up], dw[up], dv[up], com[up]  # angular velocity, its rate, the point's acceleration
      for j in self.jnts[b]:
        dof, qd = self.jnt_dof[j], qvel[self.jnt_dof[j]]
        x = (anchor[dof] if self.jnt_type[j] == _HINGE else com[b]) - pt
        at, pt = at + _cross(dwb, x) + _cross(wb, _cross(wb, x)), pt + x  # carried to the joint's point
        if self.jnt_type[j] == _HINGE:
          dwb, wb = dwb + _cross(wb, axis[dof] * qd), wb + axis[dof] * qd
        else:  # Coriolis of the sliding point; its velocity enters through wb only below
          at = at + 2 * _cross(wb, axis[dof] * qd)
      x = com[b] - pt
      at = at + _cross(dwb, x) + _cross(wb, _cross(wb, x))
      w.append(wb)
      dw.append(dwb)
      dv.append(at)
      force[b] = m.body_mass[b] * at
      torque[b] = inertia[b] @ dwb + _cross(wb, inertia[b] @ wb)
    bias = [None] * self.nv
    for b in range(self.nbody - 1, 0, -1):  # subtree totals, torques about each body's centre of mass
      for j in self.jnts[b]:
        dof = self.jnt_dof[j]
        if self.jnt_type[j] == _HINGE:
          bias[dof] = jnp.dot(axis[dof], torque[b] + _cross(com[b] - anchor[dof], force[b]))
        else:
          bias[dof] = jnp.dot(axis[dof], force[b])
      up = self.parent[b]
      if up > 0:
        force[up] = force[up] + force[b]
        torque[up] = torque[up] + torque[b] + _cross(com[b] - com[up], force[b])
    # the mass matrix from each body's Jacobian at its centre of mass: M = sum_b m Jv^T Jv + Jw^T I Jw
    # (measured faster here than composite rigid bodies: fewer 3x3 products per step)
    M = [dict.fromkeys(self.path[i], 0.0) for i in range(self.nv)]
    for b in range(1, self.nbody):
      dofs = self.body_path[b]
      Jv = {i: _cross(axis[i], com[b] - anchor[i]) if self.dof_hinge[i] else axis[i] for i in dofs}
      Iw = {i: inertia[b] @ axis[i] for i in dofs if self.dof_hinge[i]}
      for i in dofs:
        for j in self.path[i]:
          e = m.body_mass[b] * jnp.dot(Jv[i], Jv[j])
          if i in Iw and j in Iw:
            e = e + jnp.dot(axis[j], Iw[i])
          M[i][j] = M[i][j] + e
    qfrc = [qfrc_applied[i] - bias[i] for i in range(self.nv)]
    damping = m.dof_damping
    if self.damper_on:
      qfrc = [qfrc[i] - damping[i] * qvel[i] for i in range(self.nv)]
    if self.spring_on:
      for j, dof in enumerate(self.jnt_dof):
        a = self.jnt_qadr[j]
        qfrc[dof] = qfrc[dof] - m.jnt_stiffness[j] * (qpos[a] - m.qpos_spring[a])
    if self.actuation_on:
      qfrc = self._actuate(m, qpos, qvel, ctrl, qfrc)
    for i in range(self.nv):
      M[i][i] = M[i][i] + m.dof_armature[i] + (h * damping[i] if self.eulerdamp else 0.0)
    qacc = self._solve(M, qfrc)
    qvel = qvel + h * jnp.stack(qacc)
    return qpos + h * qvel, qvel

  def _actuate(self, m, qpos, qvel, ctrl, qfrc):
    """`qfrc` plus the actuators' generalized forces (joint transmission, fixed gain, no or affine
    bias), as `mjx.forward.fwd_actuation` computes them."""
    out = [jnp.zeros(()) for _ in range(self.nv)]
    for a in range(self.nu):
      u = ctrl[a]
      if self.clamp_ctrl and self.act_ctrl_lim[a]:
        u = jnp.clip(u, m.actuator_ctrlrange[a, 0], m.actuator_ctrlrange[a, 1])
      gear, dof = m.actuator_gear[a, 0], self.act_dof[a]
      force = m.actuator_gainprm[a, 0] * u
      if self.act_affine[a]:
        length, vel = gear * qpos[self.act_qadr[a]], gear * qvel[dof]
        force = force + m.actuator_biasprm[a, 0] + m.actuator_biasprm[a, 1] * length + m.actuator_biasprm[a, 2] * vel
      if self.act_force_lim[a]:
        force = jnp.clip(force, m.actuator_forcerange[a, 0], m.actuator_forcerange[a, 1])
      out[dof] = out[dof] + gear * force
    for j, dof in enumerate(self.jnt_dof):
      if self.jnt_actfrc_lim[j]:
        out[dof] = jnp.clip(out[dof], m.jnt_actfrcrange[j, 0], m.jnt_actfrcrange[j, 1])
    return [qfrc[i] + out[i] for i in range(self.nv)]

  def _solve(self, M, b):
    """`M x = b` for the tree-sparse symmetric M (lower triangle `M[i][j]`, j on i's path), by
    MuJoCo's M = L^T D L factorisation from the leaves up (`mj_factorM`, `mj_solveM`)."""
    M = [dict(r) for r in M]
    for k in range(self.nv - 1, -1, -1):
      anc = self.path[k][1:]
      for i in anc:
        t = M[k][i] / M[k][k]
        for j in self.path[i]:
          M[i][j] = M[i][j] - t * M[k][j]
        M[k][i] = t
    x = list(b)
    for i in range(self.nv - 1, -1, -1):
      for j in self.path[i][1:]:
        x[j] = x[j] - M[i][j] * x[i]
    x = [x[i] / M[i][i] for i in range(self.nv)]
    for i in range(self.nv):
      for j in self.path[i][1:]:
        x[i] = x[i] - M[i][j] * x[j]
    return x
