"""Per-rollout plant parameters: a pytree that enters the jitted rollout as an argument and is
vmapped with the gains, so every copy of the arm can carry its own physics and sensor noise.

The model's structure stays a compile-time constant (measured 1.55x faster than a traced model);
only the fields below are replaced, per rollout, by `apply_mjx` (MJX) or `apply_mujoco` (C), the
same arithmetic in both, on a copy of the model with a massless `payload` body at the robot's
site. A rollout given no `PlantParams` runs the nominal model (no payload body) as a constant.

    mass_scale      [nbody]  body mass and rotational inertia x s (same shape, other density), per
                             body of the nominal model
    payload         []       kg at the `payload` body (site `grip`): a solid sphere of radius
                             PAYLOAD_RADIUS, as a picked apple, carried from the motion's grasp
                             step (`Trajectories.grasp`) to its end
    friction_scale  [J_all]  Coulomb friction (MJCF frictionloss) of each controlled joint x s
    damping_scale   [nv]     joint damping x s
    armature_scale  [J_all]  each controlled joint's armature (the MJCF's reflected rotor inertia) x s;
                             behind a series-elastic drive's spring it is the motor side's inertia
                             and the link's dof keeps none (`pidtune.sim.law`, "series-elastic")
    stiffness       [J_all]  a series-elastic drive's spring stiffness at rest, Nm/rad (its
                             stiffness at the peak torque scales with it); unused elsewhere
    torque_bandwidth [J_all] Hz: the drive's torque lag, or a series-elastic drive's torque loop
                             (realistic plant only)
    q_noise_std     [J_all]  std of white noise on each measured position (rad or m), drawn per
                             control step from the rollout's PRNG key; 0 = a perfect encoder
    sensor_delay    [] int   control periods between a sample and the PID reading it (realistic
                             plant only; `pidtune.sim.law`)
    actuator_delay  [] int   control periods between the PID's torque and the drive receiving it

A rollout of the realistic plant given no `PlantParams` runs `nominal_realistic` (the drives
file's noise, payload and delays). `sample` draws perturbed plants (domain randomisation, the
robustness report) from a key, in JAX, so a jitted trainer draws them too.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from flax import struct

#: An apple of about 8 cm diameter (the thesis' harvest target): inertia 2/5 m r^2 of a sphere.
PAYLOAD_RADIUS = 0.04  # m
PAYLOAD_BODY = "payload"  # the body `build_arm(..., payload=True)` adds


@struct.dataclass
class PlantParams:
  mass_scale: np.ndarray
  payload: np.ndarray
  friction_scale: np.ndarray
  damping_scale: np.ndarray
  q_noise_std: np.ndarray
  sensor_delay: np.ndarray = struct.field(default_factory=lambda: np.zeros((), np.int32))
  actuator_delay: np.ndarray = struct.field(default_factory=lambda: np.zeros((), np.int32))
  armature_scale: np.ndarray | None = None
  stiffness: np.ndarray | None = None
  torque_bandwidth: np.ndarray | None = None

  @classmethod
  def nominal(cls, model, n_joints: int) -> "PlantParams":
    """The MJCF's own plant: every scale 1, no payload, no sensor noise, no delay (and no drive:
    stiffness and torque bandwidth 0, which only the realistic plant reads)."""
    return cls(mass_scale=np.ones(model.nbody), payload=np.zeros(()),
               friction_scale=np.ones(n_joints), damping_scale=np.ones(model.nv),
               q_noise_std=np.zeros(n_joints), armature_scale=np.ones(n_joints),
               stiffness=np.zeros(n_joints), torque_bandwidth=np.zeros(n_joints))

  @classmethod
  def nominal_realistic(cls, model, drives, arm=None) -> "PlantParams":
    """The realistic plant's nominal rollout: the MJCF's bodies, the drives file's encoder noise,
    payload, delays, springs and torque bandwidths (`pidtune.robots.drives.Drives`), and where
    the file gives them (`arm`, the full arm, needed then), its joints' friction, damping and
    armature in place of the MJCF's."""
    n = len(drives.noise_counts)
    p = cls.nominal(model, n)
    over = {f: getattr(drives, f) for f in ("friction", "damping", "armature")
            if getattr(drives, f) is not None and np.any(np.isfinite(getattr(drives, f)))}
    if over:
      if arm is None:
        raise ValueError("the drives file sets friction / damping / armature: nominal_realistic needs the arm")
      dofs = np.asarray(arm.dof_adr)
      base = {"friction": np.asarray(arm.friction, float), "damping": model.dof_damping[dofs],
              "armature": model.dof_armature[dofs]}
      scales = {}
      for f, v in over.items():
        given = np.isfinite(v)
        if np.any(given & (base[f] <= 0)):
          j = int(np.flatnonzero(given & (base[f] <= 0))[0])
          raise ValueError(f"drives file {str(drives.source)!r}: joint {j + 1} sets {f}, which its MJCF has as 0; "
                           f"set a nonzero {f} in the MJCF (pidtune scales the MJCF's)")
        scales[f] = np.where(given, v / np.where(base[f] > 0, base[f], 1.0), 1.0)
      damping = p.damping_scale.copy()
      damping[dofs] = scales.get("damping", np.ones(n))
      p = dataclasses.replace(p, friction_scale=scales.get("friction", np.ones(n)), damping_scale=damping,
                              armature_scale=scales.get("armature", np.ones(n)))
    if drives.body_mass_scale:
      from pidtune.robots.drives import body_ids

      ms = p.mass_scale.copy()
      for b, scale in body_ids(drives, model):
        ms[b] = scale
      p = dataclasses.replace(p, mass_scale=ms)
    return dataclasses.replace(p, payload=np.array(drives.payload), q_noise_std=drives.noise_std(),
                               sensor_delay=np.array(drives.sensor_delay, np.int32),
                               actuator_delay=np.array(drives.actuator_delay, np.int32),
                               stiffness=np.asarray(drives.spring_stiffness, float),
                               torque_bandwidth=np.asarray(drives.torque_bandwidth, float))

  def check(self, model, n_joints: int) -> "PlantParams":
    """As float64 arrays with a leading batch axis `[B, ...]`; raises ValueError naming the field,
    the shape or the bad value."""
    want = {"mass_scale": (model.nbody,), "payload": (), "friction_scale": (n_joints,),
            "damping_scale": (model.nv,), "q_noise_std": (n_joints,), "sensor_delay": (), "actuator_delay": (),
            "armature_scale": (n_joints,), "stiffness": (n_joints,), "torque_bandwidth": (n_joints,)}
    default = {"armature_scale": 1.0, "stiffness": 0.0, "torque_bandwidth": 0.0}  # a PlantParams built without them
    out = {}
    batch = None
    for name, shape in want.items():
      raw = getattr(self, name)
      raw = np.full(shape, default[name]) if raw is None else np.asarray(raw)
      if name.endswith("_delay"):
        if raw.dtype.kind not in "iu" or np.any(raw < 0):
          raise ValueError(f"plant parameter {name} must be integers >= 0 (control periods), got {raw.tolist()!r}")
      a = raw.astype(np.int32 if name.endswith("_delay") else np.float64)
      if a.shape == shape:
        a = a[None]
      if a.shape[1:] != shape:
        raise ValueError(f"plant parameter {name} must have shape [B, {', '.join(map(str, shape))}] "
                         f"or [{', '.join(map(str, shape))}], got {a.shape}")
      if batch not in (None, 1) and a.shape[0] not in (1, batch):
        raise ValueError(f"plant parameter {name} has batch {a.shape[0]}, others {batch}")
      batch = max(batch or 1, a.shape[0])
      low = 0.0 if name != "mass_scale" else 1e-6
      bad = ~np.isfinite(a) | (a < low)
      if bad.any():
        raise ValueError(f"plant parameter {name} has {float(a[bad][0])!r}; allowed: finite and >= {low:g}")
      out[name] = a
    return PlantParams(**{k: np.broadcast_to(v, (batch,) + v.shape[1:]) for k, v in out.items()})


@dataclasses.dataclass(frozen=True)
class Layout:
  """How `PlantParams` (over the nominal model's bodies) land in the perturbed model, which is
  the nominal one plus a massless `payload` body at the robot's site (`build_arm(payload=True)`).

  body_ids `[nbody]`: each nominal body's id in the perturbed model; payload: the payload body's
  id; subtree `[nbody_p, nbody_p]`: 1 where a body lies in another's subtree."""

  body_ids: np.ndarray
  payload: int | None  # None: a model without the payload body (a batch with no payload)
  subtree: np.ndarray
  #: `[J]` the controlled joints' dof addresses (the payload body adds none), and whether each
  #: joint's rotor sits behind a series-elastic drive's spring (then its dof keeps no armature)
  joint_dofs: np.ndarray | None = None
  behind_spring: np.ndarray | None = None
  #: the payload carried without a body of its own (`perturbed_model(composite=True)`): the id of
  #: the robot site's body and the site's position in that body's frame; None: none, or a body
  carrier: tuple[int, np.ndarray] | None = None


def layout(nominal_model, perturbed_model, joint_dofs=None, behind_spring=None, carrier=None) -> Layout:
  names = [perturbed_model.body(i).name for i in range(perturbed_model.nbody)]
  ids = np.array([names.index(nominal_model.body(i).name) for i in range(nominal_model.nbody)])
  return Layout(body_ids=ids, payload=names.index(PAYLOAD_BODY) if PAYLOAD_BODY in names else None,
                subtree=subtree_matrix(perturbed_model), joint_dofs=joint_dofs, behind_spring=behind_spring,
                carrier=carrier)


def has_payload(params: PlantParams) -> bool:
  """Whether any rollout of `params` carries a payload (and so needs the payload body)."""
  return bool(np.any(np.asarray(params.payload) > 0))


def perturbed_model(arm, payload: bool, robot=None, behind_spring=None, composite: bool = False):
  """`(MjModel, Layout)` that perturbed rollouts of `arm` run on: the nominal model, or with
  `payload` a copy with the payload body at the robot's site (welded as `arm` is: then `robot`
  must be the full robot description the weld was made from). `behind_spring [J]`: the arm's
  joints whose rotor sits behind a spring (the realistic plant's series-elastic drives).
  `composite`: with a payload, the nominal model all the same, the payload carried as the site's
  body's composite inertia from the grasp on (`composite_fields`; the MJX rollout: an extra body,
  even a massless one, cost a third of its speed); the C reference keeps the body (the oracle)."""
  if payload and composite:
    import mujoco

    sid = mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_SITE, arm.robot.site)
    carrier = (int(arm.model.site_bodyid[sid]), arm.model.site_pos[sid].copy())
    return arm.model, layout(arm.model, arm.model, np.asarray(arm.dof_adr), behind_spring, carrier)
  if payload:
    from pidtune.robots.arm import build_arm, copy_options

    pm = build_arm(robot or arm.robot, arm.model.opt.timestep, payload=True, weld=arm.welded).model
    copy_options(arm.model, pm)  # the MJCF's options, not the contact probe's: the arm's as they are now
  else:
    pm = arm.model
  return pm, layout(arm.model, pm, np.asarray(arm.dof_adr), behind_spring)


def _payload_inertia(xp, mass):
  return xp.stack([mass, mass, mass], axis=-1) * (0.4 * PAYLOAD_RADIUS**2)


def _quat_to_mat(xp, q):
  w, x, y, z = q[0], q[1], q[2], q[3]
  return xp.stack([xp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
                   xp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
                   xp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])])


def _mat_to_quat(xp, R):
  """A unit quaternion (w, x, y, z) of the rotation matrix R, branch-free (the four candidates of
  Shepperd's method, the one with the largest pivot kept), so it traces under jit."""
  t = xp.stack([1 + R[0, 0] + R[1, 1] + R[2, 2], 1 + R[0, 0] - R[1, 1] - R[2, 2],
                1 - R[0, 0] + R[1, 1] - R[2, 2], 1 - R[0, 0] - R[1, 1] + R[2, 2]])
  cands = xp.stack([
      xp.stack([t[0], R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]),
      xp.stack([R[2, 1] - R[1, 2], t[1], R[0, 1] + R[1, 0], R[0, 2] + R[2, 0]]),
      xp.stack([R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], t[2], R[1, 2] + R[2, 1]]),
      xp.stack([R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], t[3]])])
  i = xp.argmax(t)
  q = cands[i] / (2 * xp.sqrt(xp.maximum(t[i], 1e-30)))
  return q * xp.where(q[0] < 0, -1.0, 1.0)


def composite_fields(xp, fields: dict, payload, lay: Layout) -> dict:
  """`body_mass`, `body_inertia`, `body_ipos`, `body_iquat`, `body_subtreemass` with `payload` kg
  (a sphere of `PAYLOAD_RADIUS`, as the payload body) held at the robot's site, folded into the
  site's body (`lay.carrier`): one rigid body of the summed mass, its centre of mass the
  mass-weighted mean, its inertia about that centre both parts' by the parallel-axis theorem, in
  its principal axes (an eigendecomposition). `fields`: the model's (perturbed) fields, unbatched."""
  b, p = lay.carrier
  m_b, c_b = fields["body_mass"][b], fields["body_ipos"][b]
  p = xp.asarray(p, c_b.dtype)
  M = m_b + payload
  c = (m_b * c_b + payload * p) / M
  shift = lambda m, d: m * (xp.dot(d, d) * xp.eye(3) - xp.outer(d, d))
  R = _quat_to_mat(xp, fields["body_iquat"][b])
  I = (R * fields["body_inertia"][b]) @ R.T + shift(m_b, c_b - c) + xp.eye(3) * (0.4 * PAYLOAD_RADIUS**2) * payload       + shift(payload, p - c)
  w, Q = xp.linalg.eigh(0.5 * (I + I.T))
  Q = Q * xp.where(xp.linalg.det(Q) < 0, xp.array([1.0, 1.0, -1.0]), 1.0)  # a rotation, not a reflection
  mass = _set(xp, fields["body_mass"], b, M)
  return {"body_mass": mass, "body_inertia": _set(xp, fields["body_inertia"], b, w),
          "body_ipos": _set(xp, fields["body_ipos"], b, c), "body_iquat": _set(xp, fields["body_iquat"], b, _mat_to_quat(xp, Q)),
          "body_subtreemass": xp.asarray(lay.subtree) @ mass}


def subtree_matrix(model) -> np.ndarray:
  """`[nbody, nbody]`: row i has a 1 for every body in the subtree of body i (itself included)."""
  A = np.eye(model.nbody)
  for b in range(model.nbody - 1, 0, -1):  # children have larger ids than their parents
    A[model.body_parentid[b]] += A[b]
  return A


def perturbed_fields(xp, model_fields: dict, params: PlantParams, lay: Layout) -> dict:
  """New `body_mass [nbody_p]`, `body_inertia [nbody_p, 3]`, `body_subtreemass [nbody_p]`,
  `dof_damping [nv]`, `dof_armature [nv]` of the perturbed model for one rollout's params
  (unbatched): the controlled joints' armature x armature_scale, none behind a spring."""
  n = model_fields["body_mass"].shape[0]
  scale = _set(xp, xp.ones(n), lay.body_ids, params.mass_scale)
  mass = model_fields["body_mass"] * scale
  inertia = model_fields["body_inertia"] * scale[:, None]
  if lay.payload is not None:
    mass = _set(xp, mass, lay.payload, mass[lay.payload] + params.payload)
    inertia = _set(xp, inertia, lay.payload, inertia[lay.payload] + _payload_inertia(xp, params.payload))
  arm_j = model_fields["dof_armature"][lay.joint_dofs] * params.armature_scale
  if lay.behind_spring is not None:
    arm_j = xp.where(lay.behind_spring, 0.0, arm_j)
  return {"body_mass": mass, "body_inertia": inertia, "body_subtreemass": xp.asarray(lay.subtree) @ mass,
          "dof_damping": model_fields["dof_damping"] * params.damping_scale,
          "dof_armature": _set(xp, model_fields["dof_armature"], lay.joint_dofs, arm_j)}


def _set(xp, a, i, v):
  if hasattr(a, "at"):  # jax
    return a.at[i].set(v)
  a = a.copy()
  a[i] = v
  return a


def apply_mjx(m, params: PlantParams, lay: Layout):
  """An MJX model (the perturbed one) with one rollout's fields (call inside the vmapped rollout)."""
  import jax.numpy as jnp

  nominal = {"body_mass": m.body_mass, "body_inertia": m.body_inertia, "dof_damping": m.dof_damping,
             "dof_armature": m.dof_armature}
  return m.replace(**perturbed_fields(jnp, nominal, params, lay))


def apply_mujoco(model, params: PlantParams, lay: Layout):
  """A copy of the perturbed C `MjModel` with one rollout's fields (params unbatched)."""
  import copy

  m = copy.copy(model)
  nominal = {"body_mass": model.body_mass.copy(), "body_inertia": model.body_inertia.copy(),
             "dof_damping": model.dof_damping.copy(), "dof_armature": model.dof_armature.copy()}
  for k, v in perturbed_fields(np, nominal, params, lay).items():
    getattr(m, k)[:] = v
  return m


def to_welded(params: PlantParams, full_model, welded_model, cols) -> PlantParams:
  """Batched `params` over the full model's bodies, dofs and joints as the welded model's: bodies
  and dofs by name (a welded joint's dof is dropped), per-joint fields at `cols`."""
  bodies = [full_model.body(welded_model.body(i).name).id for i in range(welded_model.nbody)]
  dofs = [int(full_model.jnt_dofadr[full_model.joint(welded_model.joint(j).name).id])
          for j in range(welded_model.njnt)]
  return params.replace(mass_scale=params.mass_scale[:, bodies], damping_scale=params.damping_scale[:, dofs],
                        friction_scale=params.friction_scale[:, cols], q_noise_std=params.q_noise_std[:, cols],
                        armature_scale=params.armature_scale[:, cols], stiffness=params.stiffness[:, cols],
                        torque_bandwidth=params.torque_bandwidth[:, cols])


def drive_field(arm, joint: str, kind: str) -> tuple[str, int, float]:
  """`(field, index, base)`: where a drive's absolute value of `kind` ("friction", "damping",
  "armature", "stiffness", "torque_bandwidth") of `joint` lives in `PlantParams`: `field[index]`
  holds value / base (a scale of the MJCF's friction, damping or armature; stiffness and torque
  bandwidth are absolute, base 1)."""
  j = arm.index(joint)
  dof = int(arm.dof_adr[j])
  return {"friction": ("friction_scale", j, float(arm.friction[j])),
          "damping": ("damping_scale", dof, float(arm.model.dof_damping[dof])),
          "armature": ("armature_scale", j, float(arm.model.dof_armature[dof])),
          "stiffness": ("stiffness", j, 1.0), "torque_bandwidth": ("torque_bandwidth", j, 1.0)}[kind]


#: The fields `sample`'s `intervals` may give (the drives file's `interval` tables, in the
#: fields' own units: scales of the MJCF's, or N m/rad and Hz).
INTERVAL_FIELDS = ("mass_scale", "friction_scale", "damping_scale", "armature_scale", "stiffness", "torque_bandwidth")


def sample(key, n: int, nominal: PlantParams, perturb, payload_range, intervals: dict | None = None) -> PlantParams:
  """n plants drawn around `nominal` (unbatched) from `key` (`jax.numpy`; usable under jit):
  every body's mass and inertia x U[1 - perturb.mass, 1 + perturb.mass]; each joint's friction x
  log-uniform over perturb.friction; payload U[payload_range]; the sensor delay + a uniform
  integer in [-perturb.latency, perturb.latency], at least 0. The rest as `nominal`.
  `intervals`: `{field: (low, high)}` arrays of the field's shape (NaN: not given), from a
  calibration (`Simulator.plant_intervals`): where given, the field is drawn log-uniform over
  [low, high] in place of the above."""
  import jax
  import jax.numpy as jnp

  k_mass, k_fric, k_pay, k_lat = jax.random.split(key, 4)
  k_int = jax.random.fold_in(key, 1)  # the intervals' draws (the others as before intervals existed)
  m, (f_lo, f_hi), l = perturb.mass, perturb.friction, perturb.latency
  nb, J = np.shape(nominal.mass_scale)[-1], np.shape(nominal.friction_scale)[-1]
  tile = lambda a: jnp.broadcast_to(jnp.asarray(a), (n,) + np.shape(a))
  out = dict(
      mass_scale=tile(nominal.mass_scale) * jax.random.uniform(k_mass, (n, nb), minval=1 - m, maxval=1 + m),
      payload=jax.random.uniform(k_pay, (n,), minval=payload_range[0], maxval=payload_range[1]),
      friction_scale=tile(nominal.friction_scale) * jnp.exp(
          jax.random.uniform(k_fric, (n, J), minval=np.log(f_lo), maxval=np.log(f_hi))),
      damping_scale=tile(nominal.damping_scale), q_noise_std=tile(nominal.q_noise_std),
      sensor_delay=jnp.maximum(0, jnp.asarray(nominal.sensor_delay, jnp.int32)
                               + jax.random.randint(k_lat, (n,), -l, l + 1)).astype(jnp.int32),
      actuator_delay=tile(jnp.asarray(nominal.actuator_delay, jnp.int32)),
      armature_scale=tile(nominal.armature_scale), stiffness=tile(nominal.stiffness),
      torque_bandwidth=tile(nominal.torque_bandwidth))
  for f, k in zip(INTERVAL_FIELDS, jax.random.split(k_int, len(INTERVAL_FIELDS))):
    if intervals is None or f not in intervals:
      continue
    lo, hi = (np.asarray(a, float) for a in intervals[f])
    given = np.isfinite(lo)
    lo, hi = np.where(given, lo, 1.0), np.where(given, hi, 1.0)  # placeholders where not given
    drawn = jnp.exp(jax.random.uniform(k, (n,) + lo.shape, minval=np.log(lo), maxval=np.log(hi)))
    out[f] = jnp.where(given, drawn, out[f])
  return PlantParams(**out)


def carried(fields_free: dict, fields_load: dict, on):
  """The model fields of one control step: with the payload where `on` (a traced bool)."""
  import jax.numpy as jnp

  return {k: jnp.where(on, fields_load[k], fields_free[k]) for k in fields_free}


def draw_plants(sim, n: int, perturb, seed: int):
  """`(PlantParams [n, ...], noise key)`: n plants around the simulator's nominal one."""
  import jax

  k_plant, k_noise = jax.random.split(jax.random.key(seed))
  return jax.tree.map(np.asarray, sim.sample_plants(k_plant, n, perturb)), k_noise


def unstack(params: PlantParams, n: int) -> list[PlantParams]:
  """The first `n` plants of stacked `params` (`PlantParams [N, ...]`, `draw_plants`'), one each."""
  import jax

  return [jax.tree.map(lambda a, i=i: np.asarray(a)[i], params) for i in range(n)]
