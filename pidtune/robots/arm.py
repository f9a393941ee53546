"""A robot's compiled model and every index pidtune needs, looked up by name (host side, once)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np



@dataclasses.dataclass(frozen=True)
class Arm:
  """The loaded model and per-joint arrays, all in the robot's joint order (`[J_all]`)."""

  model: mujoco.MjModel
  path: Path
  robot: "Robot"  # pidtune.robots.robot.Robot (not imported: robot.py builds arms, never the reverse)
  qpos_adr: np.ndarray  # [J_all] int, index into qpos
  dof_adr: np.ndarray  # [J_all] int, index into qvel / qfrc
  act_id: np.ndarray  # [J_all] int, index into ctrl
  torque_limit: np.ndarray  # [J_all] peak torque / force pidtune's PID may command
  joint_range: np.ndarray  # [J_all, 2]
  friction: np.ndarray  # [J_all] Coulomb friction (the MJCF frictionloss, applied smoothly)
  home_qpos: np.ndarray  # [nq] the home keyframe
  welded: tuple[tuple[str, float], ...] = ()  # joints fixed in place (`build_arm(weld=...)`), by name
  notes: tuple[str, ...] = ()  # what the user should know of how the model was read (entry points print them)
  #: `model` compiled without its geoms, lights and cameras, the same dynamics (`_without_visuals`),
  #: or None where it has none of them or the copy would differ; MJX steps it while contacts are off
  dynamics: mujoco.MjModel | None = None

  def stepped(self) -> mujoco.MjModel:
    """The model the MJX rollout steps: `dynamics` while `model`'s contacts are off (the geoms'
    poses are then read by nothing a step computes, and cost MJX's kinematics 1.11x per step,
    measured on the thesis arm, B = 1024), with `model`'s current options (the contact probe turns
    contacts off in `model` after it is built), as a copy; else `model` itself."""
    off = mujoco.mjtDisableBit.mjDSBL_CONTACT
    if self.dynamics is None or not self.model.opt.disableflags & off:
      return self.model
    dyn = self.dynamics.__copy__()  # a copy: arms made by `dataclasses.replace` share `dynamics`
    copy_options(self.model, dyn)
    return dyn

  @property
  def names(self) -> tuple[str, ...]:
    """Names of the controlled joints as given on the command line (`J1`, ...)."""
    return self.robot.names

  @property
  def joint_names(self) -> list[str]:
    """MJCF names of the PID-controlled joints."""
    return [j.mjcf for j in self.robot.joints]

  def index(self, name: str) -> int:
    """Position of a joint name (`"J1"`) in the `[.., J_all]` arrays."""
    if name not in self.names:
      raise ValueError(f"unknown joint {name!r}; known joints: {', '.join(self.names)}")
    return self.names.index(name)

  @property
  def home(self) -> np.ndarray:
    """`[J_all]` home positions of the controlled joints."""
    return self.home_qpos[self.qpos_adr]

  @property
  def default_gains(self) -> np.ndarray:
    """`[J_all, 3]` the description's default gains."""
    return np.array([j.gains for j in self.robot.joints], dtype=np.float64)

  @property
  def i_clamp(self) -> np.ndarray:
    return np.array([j.i_clamp for j in self.robot.joints], dtype=np.float64)

  def check_targets(self, targets, what: str) -> None:
    """Raises ValueError naming the first of `targets [N, J_all]` with a joint outside its range."""
    lo, hi = self.joint_range[:, 0], self.joint_range[:, 1]
    for i, q in enumerate(targets):
      bad = np.flatnonzero(~np.isfinite(q) | (q < lo) | (q > hi))
      if bad.size:
        j = bad[0]
        raise ValueError(f"{what} {i}: joint {self.names[j]} target {q[j]:.4f} is outside its "
                         f"range [{lo[j]:g}, {hi[j]:g}]")

  def trajectory_limits(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ruckig's max velocity, acceleration, jerk `[J_all]` each."""
    js = self.robot.joints
    return tuple(np.array([getattr(j, k) for j in js]) for k in ("max_velocity", "max_acceleration", "max_jerk"))


def _is_motor(m: mujoco.MjModel, a: int) -> bool:
  return (int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED) and m.actuator_gainprm[a, 0] == 1.0
          and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
          and int(m.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE))


def _own_attributes(path) -> list[set[str]] | None:
  """The attributes each actuator element of the MJCF sets itself, in model order (None where the
  file cannot be read that way, e.g. actuators in an included file): a limit not among them came
  from a `<default>` class."""
  import xml.etree.ElementTree as ET

  try:
    root = ET.parse(path).getroot()
  except (ET.ParseError, OSError):
    return None
  if root.find(".//include") is not None:
    return None
  return [set(e.attrib) for sec in root.iter("actuator") for e in sec]


def _torque_limit(m: mujoco.MjModel, spec_limit, a: int, jid: int, name: str, path,
                  own: list[set[str]] | None = None, notes: list | None = None) -> float:
  """The rule of `pidtune.robots.robot`: description, motor ctrlrange x gear, forcerange,
  the joint's actuatorfrcrange. A limit that comes from a `<default>` class, not from the
  actuator's own element, is put in `notes` as `(joint, limit, attribute, actuator)`."""
  if spec_limit is not None:
    return float(spec_limit)
  gear = abs(m.actuator_gear[a, 0])

  def inherited(attr, value):
    if notes is not None and own is not None and len(own) == m.nu and attr not in own[a]:
      notes.append((name, value, attr, m.actuator(a).name or a))
    return value

  if _is_motor(m, a) and m.actuator_ctrllimited[a]:
    return inherited("ctrlrange", float(np.max(np.abs(m.actuator_ctrlrange[a])) * gear))
  if m.actuator_forcelimited[a]:
    return inherited("forcerange", float(np.max(np.abs(m.actuator_forcerange[a])) * gear))
  if m.jnt_actfrclimited[jid]:
    return float(np.max(np.abs(m.jnt_actfrcrange[jid])))
  raise ValueError(f"joint {name!r} of {str(path)!r} has no torque limit: give the robot file a "
                   f"torque_limit for it, or its actuator a forcerange / ctrlrange, or the joint an "
                   f"actuatorfrcrange")


#: Name of the body `build_arm(..., payload=True)` adds at the robot's site.
PAYLOAD_BODY = "payload"

#: The `MjOption` fields `Arm.stepped` copies onto the dynamics copy (what pidtune or a user's
#: edit of the compiled model may change after it is built); the others are the MJCF's on both.
_OPTIONS = ("timestep", "disableflags", "enableflags", "integrator", "gravity", "iterations", "tolerance")

#: The compiled arrays a step reads, compared between a model and its copy without visuals: any
#: difference and the copy is not used (`_without_visuals`).
_DYNAMICS = ("body_parentid", "body_rootid", "body_weldid", "body_jntnum", "body_jntadr", "body_dofnum",
             "body_dofadr", "body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass", "body_subtreemass",
             "body_inertia", "body_gravcomp", "jnt_type", "jnt_qposadr", "jnt_dofadr", "jnt_bodyid", "jnt_pos",
             "jnt_axis", "jnt_stiffness", "jnt_range", "jnt_limited", "dof_bodyid", "dof_jntid", "dof_parentid",
             "dof_armature", "dof_damping", "dof_frictionloss", "actuator_trntype", "actuator_dyntype",
             "actuator_gaintype", "actuator_biastype", "actuator_trnid", "actuator_gear", "actuator_ctrlrange",
             "actuator_ctrllimited", "actuator_forcerange", "actuator_forcelimited", "actuator_gainprm",
             "actuator_biasprm", "actuator_dynprm", "qpos0", "qpos_spring", "key_qpos", "key_qvel", "key_ctrl",
             "site_bodyid", "site_pos", "site_quat")


def copy_options(src: mujoco.MjModel, dst: mujoco.MjModel) -> None:
  """`dst`'s `MjOption` fields that pidtune or a user may change after a build (`_OPTIONS`: the
  contact probe's flags, the timestep) set to `src`'s."""
  for name in _OPTIONS:
    setattr(dst.opt, name, getattr(src.opt, name))


def _without_visuals(path, edit, model: mujoco.MjModel) -> mujoco.MjModel | None:
  """`model` compiled again from `path` with pidtune's `edit`, without geoms, lights and cameras,
  each body's inertia given explicitly as `model` computed it (from its geoms, where the MJCF
  says so), so its dynamics are `model`'s while contacts are off; the sites stay (a task's IK and
  the payload read them). None where there is nothing to strip, where the MJCF needs its geoms
  (a tendon wrapping one, a sensor on one: the copy does not compile; a fluid, whose forces may
  come from the geoms' shapes), or where any of the
  arrays a step reads (`_DYNAMICS`) differs from `model`'s."""
  if model.ngeom == 0 and model.nlight == 0 and model.ncam == 0:
    return None
  if model.opt.density > 0 or model.opt.viscosity > 0:  # fluid forces may be the geoms' (fluidshape)
    return None
  spec = mujoco.MjSpec.from_file(str(path))
  edit(spec)
  for b in spec.bodies[1:]:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b.name) if b.name else -1
    if i < 0:
      return None
    b.explicitinertial = True
    b.mass, b.ipos, b.iquat = float(model.body_mass[i]), model.body_ipos[i].copy(), model.body_iquat[i].copy()
    b.inertia = model.body_inertia[i].copy()
  for kind in (spec.geoms, spec.lights, spec.cameras):
    for x in list(kind):
      spec.delete(x)
  try:
    dyn = spec.compile()
  except ValueError:
    return None
  same = (dyn.nq, dyn.nv, dyn.nu, dyn.nbody, dyn.nsite, dyn.nkey) == (model.nq, model.nv, model.nu, model.nbody,
                                                                      model.nsite, model.nkey)
  if not same or any(not np.array_equal(getattr(dyn, f), getattr(model, f)) for f in _DYNAMICS):
    return None
  return dyn


def _actuators_of(m: mujoco.MjModel, jid: int) -> list[int]:
  """Ids of the actuators that act on joint `jid` directly."""
  return [a for a in range(m.nu) if int(m.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
          and m.actuator_trnid[a, 0] == jid]


def _weld(spec: mujoco.MjSpec, model: mujoco.MjModel, mjcf: str, q: float) -> None:
  """Removes joint `mjcf` and its actuators from `spec`; its body is fixed to the parent where the
  joint at position `q` puts it (masses and inertias unchanged; the joint's armature, damping and
  friction go with the joint)."""
  jid = model.joint(mjcf).id
  bid = int(model.jnt_bodyid[jid])
  if int(model.body_jntnum[bid]) != 1:
    raise ValueError(f"cannot weld joint {mjcf!r}: its body {model.body(bid).name!r} has "
                     f"{int(model.body_jntnum[bid])} joints")
  off = q - model.qpos0[model.jnt_qposadr[jid]]  # from the joint's reference position
  pos, quat = model.body_pos[bid].copy(), model.body_quat[bid].copy()
  axis, anchor = model.jnt_axis[jid], model.jnt_pos[jid]
  if int(model.jnt_type[jid]) == int(mujoco.mjtJoint.mjJNT_HINGE):
    rot = np.zeros(4)
    mujoco.mju_axisAngle2Quat(rot, axis, off)
    turned = np.zeros(3)
    mujoco.mju_rotVecQuat(turned, anchor, rot)
    shift, new = anchor - turned, np.zeros(4)  # the rotation is about the joint's anchor
    mujoco.mju_mulQuat(new, quat, rot)
    quat = new
  else:
    shift = axis * off
  moved = np.zeros(3)
  mujoco.mju_rotVecQuat(moved, shift, model.body_quat[bid])
  body = spec.body(model.body(bid).name)
  body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
  body.pos, body.quat = pos + moved, quat
  for a in _actuators_of(model, jid):
    spec.delete(spec.actuator(model.actuator(a).name))
  spec.delete(spec.joint(mjcf))


def as_motor(spec: mujoco.MjSpec, model: mujoco.MjModel, a: int, limit: float) -> None:
  """Actuator `a` of `model` (found by name in `spec`, else by index) as pidtune's torque drive
  in `spec`: a plain motor, gear 1, its control bounded at +-`limit` (Nm or N), the force unbounded."""
  name = model.actuator(a).name
  act = spec.actuator(name) if name else spec.actuators[a]
  act.set_to_motor()
  act.gear = [1.0, 0, 0, 0, 0, 0]
  act.ctrlrange = [-limit, limit]
  act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
  act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


def inertia_diagonal(model: mujoco.MjModel, data: mujoco.MjData, dofs) -> np.ndarray:
  """`[len(dofs)]` M[j, j] of the joint-space inertia at `data`'s pose (after `mj_forward`; the
  armature included): each dof's link inertia with the other joints held."""
  out = np.empty(len(dofs))
  unit, col = np.zeros(model.nv), np.zeros(model.nv)
  for i, dof in enumerate(dofs):
    unit[:] = 0.0
    unit[dof] = 1.0
    mujoco.mj_mulM(model, data, col, unit)  # M e_j (one signature across MuJoCo 3 and 4)
    out[i] = col[dof]
  return out


def site_levers(model: mujoco.MjModel, site: int, joints, qposes) -> np.ndarray:
  """`[len(joints)]` each joint's lever to site `site` (m per rad; 1 for a slide): its largest
  distance from the joint's axis over the full configurations `qposes` `[N, nq]` (`joints`: joint
  ids)."""
  d = mujoco.MjData(model)
  out = np.zeros(len(joints))
  for q in np.atleast_2d(qposes):
    d.qpos[:] = q
    mujoco.mj_kinematics(model, d)
    p = d.site_xpos[site]
    for a, jid in enumerate(joints):
      if model.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE:
        out[a] = 1.0
        continue
      n, r = d.xaxis[jid], p - d.xanchor[jid]
      out[a] = max(out[a], float(np.linalg.norm(r - (r @ n) * n)))
  return out


def build_arm(robot, sim_dt: float | None = None, payload: bool = False,
              weld: tuple[tuple[str, float], ...] = ()) -> Arm:
  """Compiles the robot's MJCF with pidtune's torque drive and looks every id up by name.

  `payload`: also add a massless, welded body named `payload` at the robot's site, for rollouts
  whose `PlantParams` give it a mass. Only those use it: measured here, the extra body alone
  slows the MJX rollout to 0.67x (B = 1024, one device), so the nominal model never has it.

  `weld`: `(joint name, position)` pairs of controlled joints to fix in place (`_weld`): the
  model has fewer degrees of freedom and the `Arm` controls only the others. For tuning on a
  model without the joints a task never moves (see `pidtune.sim.trajectory.constant_joints`).

  Raises:
    ValueError: the model lacks a joint, actuator, site or keyframe the description names, or a
      joint has no torque limit.
  """
  path = robot.mjcf
  model = mujoco.MjModel.from_xml_path(str(path))

  def lookup(m, kind, name):
    i = mujoco.mj_name2id(m, kind, name)
    if i < 0:
      raise ValueError(f"model {str(path)!r} has no {kind.name.split('_', 1)[1].lower()} named {name!r}")
    return i

  names = [model.joint(i).name for i in range(model.njnt)]
  for i, j in enumerate(robot.joints):
    if j.mjcf not in names:
      raise ValueError(f"joint {i + 1} ({j.name}): mjcf {j.mjcf!r} is not a joint of {path.name}; its joints: "
                       f"{', '.join(n for n in names if n) or 'none'}")
  jids = [lookup(model, mujoco.mjtObj.mjOBJ_JOINT, j.mjcf) for j in robot.joints]
  acts = []
  for j, jid in zip(robot.joints, jids):
    found = _actuators_of(model, jid)
    if not found:
      raise ValueError(f"joint {j.mjcf!r} of {str(path)!r} has no actuator; pidtune drives a joint "
                       f"through its actuator (add a <motor joint={j.mjcf!r} .../>)")
    acts.append(found[0])
  notes: list[str] = []
  own = _own_attributes(path)
  limits = [_torque_limit(model, j.torque_limit, a, jid, j.mjcf, path, own, notes)
            for j, a, jid in zip(robot.joints, acts, jids)]
  if notes:  # one line for every joint whose limit a <default> class gave
    notes[:] = [("torque limits from a <default> class, not from the actuators themselves: "
                 + ", ".join(f"joint {n!r} {v:g} ({attr} of actuator {act!r})" for n, v, attr, act in notes)
                 + "; give the robot file a torque_limit for any that is not the drive's limit")]
  convert = [i for i, a in enumerate(acts) if not (_is_motor(model, a) and model.actuator_gear[a, 0] == 1.0
                                                    and model.actuator_ctrllimited[a]
                                                    and np.allclose(np.abs(model.actuator_ctrlrange[a]), limits[i]))]
  source, src_acts, src_limits = model, list(acts), list(limits)
  welded = {robot.joint(n).mjcf: float(q) for n, q in weld}

  def edit(spec: mujoco.MjSpec) -> None:
    """pidtune's changes to its copy of the MJCF (`spec`, read from `path`)."""
    for i in convert:  # position / velocity / geared actuators -> plain motors
      as_motor(spec, source, src_acts[i], src_limits[i])
    if payload:
      sid = lookup(source, mujoco.mjtObj.mjOBJ_SITE, robot.site)
      parent = spec.body(source.body(source.site_bodyid[sid]).name)
      # its centre of mass at its own origin, the site (ipos given: MjSpec otherwise gave the body
      # ipos = pos, putting the apple's centre a second site offset beyond the site, fixed 2026-12-17)
      parent.add_body(name=PAYLOAD_BODY, pos=source.site_pos[sid].copy(), quat=source.site_quat[sid].copy(),
                      mass=0.0, ipos=[0.0, 0.0, 0.0], inertia=[0.0, 0.0, 0.0], explicitinertial=True)
    if welded:
      jw = [source.joint(n).id for n in welded]
      keep_q = np.setdiff1d(np.arange(source.nq), source.jnt_qposadr[jw])
      keep_v = np.setdiff1d(np.arange(source.nv), source.jnt_dofadr[jw])
      keep_u = np.setdiff1d(np.arange(source.nu), [a for j in jw for a in _actuators_of(source, j)])
      for key in spec.keys:  # the keyframes lose the welded joints' entries
        k = source.key(key.name).id if key.name else spec.keys.index(key)
        key.qpos, key.qvel = source.key_qpos[k][keep_q], source.key_qvel[k][keep_v]
        if len(key.ctrl):
          key.ctrl = source.key_ctrl[k][keep_u]
      for mjcf, q in welded.items():
        _weld(spec, source, mjcf, q)

  if payload and robot.site is None:
    raise ValueError(f"robot {robot.name!r} has no site for a payload (site = ... in its robot file)")
  if convert or payload or welded:
    spec = mujoco.MjSpec.from_file(str(path))
    edit(spec)
    model = spec.compile()
    if welded:
      robot = dataclasses.replace(robot, joints=tuple(j for j in robot.joints if j.mjcf not in welded))
      limits = [lim for lim, j in zip(limits, jids) if source.joint(j).name not in welded]
    # ids of the compiled copy (welding removes joints and actuators)
    jids = [lookup(model, mujoco.mjtObj.mjOBJ_JOINT, j.mjcf) for j in robot.joints]
    acts = [_actuators_of(model, jid)[0] for jid in jids]
  dynamics = _without_visuals(path, edit, model)
  if sim_dt is not None:  # (`Arm.stepped` gives the dynamics copy the model's options, this among them)
    model.opt.timestep = sim_dt
  for jid, j in zip(jids, robot.joints):
    if int(model.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
      raise ValueError(f"joint {j.mjcf!r} is not a hinge or slide; pidtune controls 1-DoF joints")
  if robot.site is not None:
    lookup(model, mujoco.mjtObj.mjOBJ_SITE, robot.site)
  key = lookup(model, mujoco.mjtObj.mjOBJ_KEY, robot.home)
  jids = np.array(jids)
  dof = model.jnt_dofadr[jids]
  return Arm(
      model=model, path=Path(path), robot=robot,
      qpos_adr=model.jnt_qposadr[jids].copy(), dof_adr=dof.copy(), act_id=np.array(acts),
      torque_limit=np.array(limits), joint_range=model.jnt_range[jids].copy(),
      friction=model.dof_frictionloss[dof].copy(), home_qpos=model.key_qpos[key].copy(),
      welded=tuple((n, float(q)) for n, q in weld), notes=tuple(notes), dynamics=dynamics)


def damping_note(arm: Arm, names) -> list[str]:
  """One note naming each joint of `names` (joints whose PID commands a torque: the host's PID on
  the effort interface) whose MJCF damping exceeds its default Kd: the model's damping, not the D
  term, damps it, and every tuned gain acts on top of it. Gains in other units (a velocity
  interface's, a drive's own loop's) are not compared."""
  heavy = []
  for n in names:
    j, d = arm.robot.joint(n), float(arm.model.dof_damping[arm.dof_adr[arm.index(n)]])
    if j.tuned and d > j.gains[2]:
      heavy.append((n, d, j.gains[2]))
  if not heavy:
    return []
  return ["the MJCF's own joint damping exceeds the default Kd of "
          + ", ".join(f"joint {n!r} ({d:g} against Kd {kd:g})" for n, d, kd in heavy)
          + ": that damping, not the D term, damps them, and the tuned gains act on top of it "
            "(a published model's damping is often its servo's, not the joint's: set the real one in the MJCF)"]
