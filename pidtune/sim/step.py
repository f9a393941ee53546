"""The closed-loop control step, composed once from the law (`pidtune.sim.law`) over an array module
`xp`: every MJX kernel (`pidtune.sim.rollout`) and every C MuJoCo loop (`pidtune.sim.reference`)
calls these two functions around its own physics step, so no engine composes the loop itself.

    tau, f, sat, state = control(xp, plant, gains, state, law.Track(q, v, q_cmd, v_cmd), noise, hook)
    ... the engine applies tau (ctrl) and f (qfrc_applied) over its physics substeps ...
    state = account(xp, plant, state, q, q_cmd, inside, w, (tau, sat) if metrics else None)

`control`: sense (the realistic plant's encoder, velocity estimate and sensor delay; the ideal
plant's exact state plus optional noise) -> PID (with the controller's terms, `law.Terms`: the
anti-windup strategy, the feed-forwards, the derivative filter) -> an optional `hook` (a tuner's law override, e.g.
the relay experiment) -> drive (the realistic plant's actuator delay, torque lag and speed-torque
line; the ideal plant's clamp) -> friction. A joint whose loop runs on its drive (a drives file's
`[drive.hebi]`: `pidtune.sim.hebi`) skips the host PID: its set-points go through the bus to the
module's cascade, which reads the module's own encoder and spring, and its link gets the spring's
torque. `account`: the crash test, the error integral and the per-joint figures, on the true state
read before the physics step.

Adding a plant effect (say backlash) means: its law in `law.py`, its number in `Plant` (and, if it
varies per rollout, in `pidtune.sim.plant.PlantParams` and the drives file), its memory in `State`,
and its line in `control` — the engines do not change.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

from pidtune.sim import hebi, law


class Plant(NamedTuple):
  """One rollout's constants of the control step, `[J]` per controlled joint (scalars where
  shown). The realistic plant's fields are None on the ideal plant (`realistic` False)."""

  i_clamp: Any  # bound on the integral term (Nm or N)
  u_max: Any  # torque limit
  friction: Any  # Coulomb friction (Nm or N)
  lo: Any  # joint range
  hi: Any
  dt: float  # the control period (s)
  friction_velocity: float  # v_s of the smooth friction (rad/s or m/s)
  crash_error: float  # |e| above this is a crash (rad or m)
  lsb: Any = None  # the encoder's resolution
  a_v: Any = None  # velocity filter coefficient
  a_t: Any = None  # torque lag coefficient
  w0: Any = None  # no-load speed
  sensor_delay: Any = 0  # control periods
  actuator_delay: Any = 0
  through: Any = None  # straight-through rounding mask (a gradient rollout; `law.quantize`)
  # Series-elastic drives (`law.series_elastic`): `spring` the static numpy indices `[Js]` of the
  # joints that have one (None: none has), the fields below `[Js]`, over those joints only.
  spring: Any = None
  k0: Any = None  # stiffness at rest (Nm/rad)
  c: Any = None  # the hardening spring's cubic coefficient (`law.spring_cubic`)
  b_s: Any = None  # the spring's damping (Nm s/rad)
  J_m: Any = None  # the motor side's inertia (the MJCF armature)
  w_c: Any = None  # the torque loop's bandwidth (rad/s)
  zeta: Any = None  # its damping ratio
  u_peak: Any = None  # the motor's peak torque (its speed-torque line)
  inner: int = 1  # the drive's integration steps per control step
  # Drives that run the joint's loop themselves (`pidtune.sim.hebi`; a drives file's `[drive.hebi]`):
  # `on_drive` the static numpy indices `[Jh]` of those joints (None: none), `hebi` their `hebi.Drive`.
  # Such a joint's gains (Kp, Ki, Kd) are the module's position gains; the host PID does not act on it.
  on_drive: Any = None
  hebi: Any = None
  # Host PIDs on a velocity command interface (a drives file's `[drive.velocity]`): `on_velocity` the
  # static numpy indices `[Jv]` (None: none), the drive's velocity PI `kv`, `kvi` and the command's
  # bound `v_lim` `[Jv]`. Such a joint's PID output is a velocity (rad/s), clamped at `v_lim`.
  on_velocity: Any = None
  kv: Any = None
  kvi: Any = None
  v_lim: Any = None
  terms: Any = None  # the controller's terms beyond the legacy PID (`law.Terms`), or None

  @property
  def realistic(self) -> bool:
    return self.lsb is not None


def controller_terms(sim, arm, tuned) -> "law.Terms | None":
  """The `law.Terms` of `SimSettings` `sim` on `arm`'s controlled joints for the tuned joint
  indices `tuned` (static), or None for the legacy PID alone; the gravity feed-forward on the
  tuned joints whose robot file allows it (`JointSpec.gravity`)."""
  import numpy as np

  if sim.antiwindup == "legacy" and not sim.terms:
    return None
  mask = np.zeros(len(arm.names), bool)
  mask[np.asarray(tuned, int)] = True
  cols = {c: 3 + i for i, c in enumerate(sim.term_columns)}
  grav = None
  if "gravity" in sim.terms:
    grav = mask & np.array([arm.robot.joint(n).gravity for n in arm.names])
  from pidtune.robots.drives import HEBI_LOOPS

  from pidtune.settings import LOOP_FIELDS

  loops = tuple(((HEBI_LOOPS.index(LOOP_FIELDS[c][0]), LOOP_FIELDS[c][1]), cols[c]) for c in sim.term_columns
                if c in LOOP_FIELDS)
  return law.Terms(antiwindup=sim.antiwindup, tuned=mask, ff=cols.get("ff_velocity_scale"),
                   tt=cols.get("tracking_time_constant"), fc=cols.get("derivative_cutoff"), gravity=grav, loops=loops)


def constants(xp, arm, sim, friction=None, **drive) -> Plant:
  """The `Plant` of `arm` under `SimSettings` `sim` as `xp` arrays (numpy for the C loops,
  jax.numpy for MJX): its clamps, limits, ranges and friction (default the MJCF's; a perturbed
  plant's scaled one), and `drive` (the realistic plant's fields, the delays) as given."""
  return Plant(i_clamp=xp.asarray(sim.pid.clamp_array(arm)), u_max=xp.asarray(arm.torque_limit),
               friction=xp.asarray(arm.friction) if friction is None else friction,
               lo=xp.asarray(arm.joint_range[:, 0]), hi=xp.asarray(arm.joint_range[:, 1]), dt=sim.ctrl_dt,
               friction_velocity=sim.friction_velocity, crash_error=sim.crash_error, **drive)


#: The largest integration step of a series-elastic drive's motor and torque loop (s): 8 steps per
#: 2 ms control period. Its stiffest mode (J2 at full load, ~680 rad/s) then gets h w = 0.17; the
#: mean spring torque of a step moves by 0.75 % of the command at most against 4x finer steps
#: (measured, J1 saturating on its peak torque; tests/sim/test_spring.py).
DRIVE_STEP = 0.25e-3


def drive_fields(xp, arm, drives, dt: float, cols, params) -> dict:
  """The realistic plant's drive fields of `Plant` for `arm` (the simulator's, possibly welded)
  from the full arm's `drives` at columns `cols`, and one rollout's (or the nominal) `params`
  (`PlantParams` over `arm`'s joints: armature_scale, stiffness, torque_bandwidth `[..., J]`)."""
  import numpy as np

  bw = params.torque_bandwidth
  out = dict(lsb=xp.asarray(drives.lsb()[cols]), a_v=xp.asarray(law.lowpass(np, drives.velocity_cutoff[cols], dt)),
             a_t=law.lowpass(xp, bw, dt),
             w0=xp.asarray(drives.no_load_speed[cols]))
  on = drives.on_drive[cols]
  sp = np.flatnonzero(drives.series_elastic[cols] & ~on)
  hb = np.flatnonzero(on)
  vl = np.flatnonzero(drives.on_velocity[cols])
  if vl.size:
    col = lambda f: xp.asarray(np.array([drives.velocity[cols[i]][f] for i in vl]))
    out.update(on_velocity=vl, kv=col("kp"), kvi=col("ki"), v_lim=col("limit"))
  if hb.size:
    out.update(on_drive=hb, hebi=hebi_drive(xp, arm, drives, dt, cols, hb, params))
  if sp.size:
    k0, c, b_s, J_m = _spring(xp, arm, drives, cols, sp, params)
    out.update(spring=sp, k0=k0, c=c, b_s=b_s, J_m=J_m, w_c=2 * np.pi * bw[..., sp],
               zeta=xp.asarray(drives.torque_loop_damping[cols][sp]), u_peak=xp.asarray(drives.peak_torque[cols][sp]),
               inner=max(1, int(np.ceil(dt / DRIVE_STEP - 1e-9))))
  return out


def _spring(xp, arm, drives, cols, idx, params):
  """`(k0, c, b, J_m)` `[..., len(idx)]` of the series-elastic drives of joints `idx` (indices into
  `cols`): the rollout's stiffness at rest, the hardening cubic reaching the file's full-load
  stiffness at the peak torque, the spring's damping, the motor side's inertia (the MJCF
  armature x the rollout's scale). Both drive kinds with a spring share them."""
  k0 = params.stiffness[..., idx]
  ratio = xp.asarray(drives.spring_stiffness_full[cols][idx] / drives.spring_stiffness[cols][idx])
  c = law.spring_cubic(k0, k0 * ratio, xp.asarray(drives.peak_torque[cols][idx]))
  J_m = xp.asarray(arm.model.dof_armature[arm.dof_adr][idx]) * params.armature_scale[..., idx]
  return k0, c, xp.asarray(drives.spring_damping[cols][idx]), J_m


def hebi_drive(xp, arm, drives, dt: float, cols, hb, params):
  """The `hebi.Drive` of the (welded) arm's joints `hb` (indices into `cols`) from the drives
  file's `[drive.hebi]` tables and one rollout's `params` (stiffness, armature scale `[..., J]`).
  The back-EMF constant is the SI one of the speed constant, k_e = 60 / (2 pi K_s) V s/rad (HEBI's
  plugin divides rad/s by RPM/V: drives.toml, [HEBI-SIM]); the position loop's kp, ki, kd are
  placeholders here, the rollout's gains replace them (`control`)."""
  import numpy as np

  tabs = [drives.hebi[cols[i]] for i in hb]
  rate = np.array([t["rate"] for t in tabs])
  ticks = np.round(rate * dt)
  if np.any(np.abs(ticks - rate * dt) > 1e-9) or np.any(ticks < 1) or len(set(ticks.tolist())) != 1:
    raise ValueError(f"drives file {str(drives.source)!r}: every [drive.hebi] rate must be the same whole multiple "
                     f"of the control rate {1 / dt:g} Hz, got {sorted(set(rate.tolist()))}")
  col = lambda f: xp.asarray(np.array([t[f] for t in tabs]))
  motor = hebi.Motor(voltage=col("voltage"), gear=col("gear_ratio"),
                     k_e=xp.asarray(60.0 / (2 * np.pi * np.array([t["speed_constant"] for t in tabs]))),
                     resistance=col("terminal_resistance"), k_t=col("torque_constant"), efficiency=col("efficiency"))
  loops = tuple(hebi.Loop(*(xp.asarray(np.array([t["loops"][lp][f] for t in tabs])) for f in hebi.LOOP_FIELDS))
                for lp in hebi.LOOPS)
  k0, c, b, J_m = _spring(xp, arm, drives, cols, hb, params)
  n_tick = int(ticks[0])
  h_tick = dt / n_tick
  return hebi.Drive(strategy=tuple(int(t["strategy"]) for t in tabs), loops=loops, scales=hebi.ff_scales(motor),
                    motor=motor, k0=k0, c=c, b=b, J_m=J_m, lsb=xp.asarray(drives.lsb()[cols][hb]),
                    a_v=xp.asarray(law.lowpass(np, drives.velocity_cutoff[cols][hb], h_tick)), ticks=n_tick,
                    substeps=max(1, int(np.ceil(h_tick / DRIVE_STEP - 1e-9))))


class State(NamedTuple):
  """The loop's memory, `[..., J]` per joint: the integral term, the encoder's last reading and
  velocity estimate, the delay lines `[L, J]`, the drive's torque, crash flag, error integral,
  peak torque, steps at the bound, and the hook's state."""

  i_term: Any
  q_s: Any
  v_s: Any
  hq: Any
  hv: Any
  hu: Any
  tau: Any
  crashed: Any
  err: Any
  peak: Any
  nsat: Any
  hook: Any
  theta_m: Any = None  # a series-elastic drive's motor position and velocity (output side)
  omega_m: Any = None
  v_d: Any = None  # the derivative filter's velocity (`law.derivative_filter`), when it is on
  drive: Any = None  # the on-drive joints' `hebi.DriveState`
  hc: Any = None  # their set-points' delay line `[L, 2, Jh]` (position, velocity) through the bus
  vi: Any = None  # the velocity-interface drives' PI integral `[..., Jv]` (Nm)
  dsat: Any = None  # this step's flag `[..., J]`: the drive's own output at its limit (its motor's line)
  ndrive: Any = None  # steps so (`account`): reported beside the tuned loop's saturation, not gated


def init(xp, plant: Plant, q0, lines: tuple[int, int] = (1, 1), hook0=None) -> State:
  """The state at rest at home: readings of `q0 [..., J]`, every delayed command 0; `lines`: the
  delay lines' static lengths (the largest delay + 1)."""
  z = xp.zeros(q0.shape)
  q_s0 = law.quantize(xp, q0, plant.lsb) if plant.realistic else q0
  ls, la = lines
  hq = xp.broadcast_to(q_s0, (ls,) + q_s0.shape) if plant.realistic else None
  return State(i_term=z, q_s=q_s0, v_s=z, hq=hq, hv=xp.zeros((ls,) + q0.shape) if plant.realistic else None,
               hu=xp.zeros((la,) + q0.shape) if plant.realistic else None, tau=z,
               crashed=xp.zeros(q0.shape[:-1], bool), err=z, peak=z, nsat=xp.zeros(q0.shape, xp.int32),
               hook=xp.ones(q0.shape) if hook0 is None else hook0,
               theta_m=None if plant.spring is None else q0[..., plant.spring],
               omega_m=None if plant.spring is None else z[..., plant.spring],
               v_d=z if plant.terms is not None and plant.terms.fc is not None else None,
               drive=None if plant.on_drive is None else hebi.init(xp, q0[..., plant.on_drive]),
               hc=None if plant.on_drive is None else xp.broadcast_to(
                   xp.stack([q0[..., plant.on_drive], z[..., plant.on_drive], z[..., plant.on_drive]], axis=-2),
                   (la,) + q0.shape[:-1] + (3, len(plant.on_drive))),
               vi=None if plant.on_velocity is None else z[..., plant.on_velocity],
               dsat=xp.zeros(q0.shape, bool) if plant.realistic else None,
               ndrive=xp.zeros(q0.shape, xp.int32) if plant.realistic else None)


def control(xp, plant: Plant, gains, s: State, x: law.Track, noise=None, hook: Callable | None = None,
            u_ff=None):
  """`(tau, f, saturated, state)`: the drive's torque (ctrl) and the friction force `[..., J]` to
  hold over the physics substeps, whether the torque bound limits it, and the new state. A
  series-elastic joint's torque is its spring's, applied with the friction (its ctrl 0: the spring
  is a passive element, not bounded by the actuator's ctrlrange); `state.tau` is every joint's
  torque on its link. `x`: the true state (q, v) and the command (q_cmd, v_cmd); `noise`:
  this step's encoder noise (None: none added on the ideal plant; 0.0 is added as given);
  `hook(e_meas, u, hook_state) -> (u, hook_state)`: a law override inside the loop (bound to its
  step by the caller); `u_ff`: the gravity feed-forward `[..., J]` at this step's command
  (`plant.terms.gravity`), or None."""
  q, v, q_cmd, v_cmd = x
  if plant.realistic:
    q_s, v_s = law.sense(xp, q, noise, (s.q_s, s.v_s), plant.lsb, plant.a_v, plant.dt, plant.through)
    hq, hv = law.push(xp, s.hq, q_s), law.push(xp, s.hv, v_s)
    q_meas, v_meas = law.delayed(hq, plant.sensor_delay), law.delayed(hv, plant.sensor_delay)
    s = s._replace(q_s=q_s, v_s=v_s, hq=hq, hv=hv)
  else:
    q_meas, v_meas = (q if noise is None else q + noise), v
  tm = plant.terms
  if tm is not None and tm.fc is not None:
    v_meas = law.derivative_filter(xp, s.v_d, v_meas, gains, tm, plant.dt)
    s = s._replace(v_d=v_meas)
  if u_ff is not None:
    u_ff = xp.where(tm.gravity, u_ff, 0.0)
  vl = plant.on_velocity
  u_pid = plant.u_max if vl is None else _put(xp, plant.u_max, vl, plant.v_lim)  # a velocity command's bound
  u, i_term = law.pid(xp, gains, law.Bounds(plant.i_clamp, u_pid), s.i_term, law.Track(q_meas, v_meas, q_cmd, v_cmd),
                      plant.dt, tm, u_ff)
  s = s._replace(i_term=i_term)
  if hook is not None:
    u, h = hook(q_cmd - q_meas, u, s.hook)
    s = s._replace(hook=h)
  if plant.realistic:
    hu = law.push(xp, s.hu, u)
    u_d = law.delayed(hu, plant.actuator_delay)
    tau_cmd = u_d
    if vl is not None:  # the drive's velocity PI on its own estimate (no bus): its torque command
      tau_cmd, vi = velocity_loop(xp, u_d[..., vl], s.v_s[..., vl], s.vi, plant.kv, plant.kvi, plant.u_max[..., vl],
                                  plant.dt)
      tau_cmd = _put(xp, u_d, vl, tau_cmd)
      s = s._replace(vi=vi)
    tau, sat = law.drive(xp, s.tau, tau_cmd, plant.a_t, v, plant.u_max, plant.w0)
    dsat = sat
    if vl is not None:  # the tuned loop's own output at its limit: the PID's velocity clamp
      sat = _put(xp, sat, vl, xp.abs(u[..., vl]) >= plant.v_lim)
    s = s._replace(hu=hu, tau=tau)
  else:
    tau = u if tm is None else xp.clip(u, -plant.u_max, plant.u_max)  # the terms past the PID's clamp
    sat = xp.abs(tau) >= plant.u_max
  f = law.friction(xp, plant.friction, v, plant.friction_velocity)
  if plant.spring is not None:
    sp = plant.spring
    sea = law.SeriesElastic(plant.k0, plant.c, plant.b_s, plant.J_m, plant.w_c, plant.zeta, plant.u_peak,
                            plant.w0[..., sp])
    tau_s, sat_s, th, om = law.series_elastic(xp, sea, (s.theta_m, s.omega_m), u_d[..., sp], q[..., sp], v[..., sp],
                                              plant.dt, plant.inner)
    s = s._replace(tau=_put(xp, tau, sp, tau_s), theta_m=th, omega_m=om)
    f, tau, dsat = _put(xp, f, sp, f[..., sp] + tau_s), _put(xp, tau, sp, 0.0), _put(xp, dsat, sp, sat_s)
    sat = _put(xp, sat, sp, xp.abs(u[..., sp]) >= plant.u_max[..., sp])  # the host PID's own clamp
  if plant.on_drive is not None:
    hb, d = plant.on_drive, plant.hebi
    # the set-points the host sends the module over the bus: position, velocity and the effort
    # feed-forward (the gravity term's torque, as HEBI's Arm API sends its gravity compensation)
    e_ff = 0.0 * q_cmd[..., hb] if u_ff is None else u_ff[..., hb]
    hc = law.push(xp, s.hc, xp.stack([q_cmd[..., hb], v_cmd[..., hb], e_ff], axis=-2))
    sp_d = law.delayed(hc, plant.actuator_delay)
    loops = [d.loops[0]._replace(kp=gains[..., hb, 0], ki=gains[..., hb, 1], kd=gains[..., hb, 2]), *d.loops[1:]]
    for (lp, field), col in (() if tm is None else tm.loops):  # a tuned inner loop's gain (held: the file's)
      loops[lp] = loops[lp]._replace(**{field: xp.where(tm.tuned[hb], gains[..., hb, col], getattr(loops[lp], field))})
    through = None if plant.through is None else plant.through[hb]
    n_h = noise[..., hb] if getattr(noise, "ndim", 0) else noise  # the realistic plant's: an array or a float
    tau_h, sat_h, ds = hebi.control_step(xp, d._replace(loops=tuple(loops)), s.drive,
                                         (sp_d[..., 0, :], sp_d[..., 1, :], sp_d[..., 2, :]), (q[..., hb], v[..., hb]), n_h,
                                         plant.dt, lambda y, lsb: law.quantize(xp, y, lsb, through))
    s = s._replace(hc=hc, drive=ds, tau=_put(xp, s.tau, hb, tau_h))
    f, tau, sat = _put(xp, f, hb, f[..., hb] + tau_h), _put(xp, tau, hb, 0.0), _put(xp, sat, hb, sat_h)
    dsat = _put(xp, dsat, hb, sat_h)  # the module's PWM at +-1 is its motor on its speed-torque line
  if plant.realistic:
    s = s._replace(dsat=dsat)
  return tau, f, sat, s


def velocity_loop(xp, v_cmd, v_est, i_prev, kp, ki, t_max, dt):
  """`(torque command, integral)` `[..., Jv]` of a drive's velocity PI: the integral of ki times the
  velocity error, clamped at the torque limit `t_max` (the drive's anti-windup), plus kp times the
  error, at the control period `dt`."""
  ev = v_cmd - v_est
  i_new = xp.clip(i_prev + ki * ev * dt, -t_max, t_max)
  return kp * ev + i_new, i_new


def _put(xp, a, idx, v):
  """a with `a[..., idx] = v` (a copy; jax.numpy or numpy)."""
  if hasattr(a, "at"):
    return a.at[..., idx].set(v)
  a = a.copy()
  a[..., idx] = v
  return a


def reading(xp, plant: Plant, s: State, q, v, noise=0.0):
  """`(q, v)` the PID read at this step, after `control`: the realistic plant's delayed reading
  and velocity estimate (from the state's delay lines), or the true state plus the noise."""
  if plant.realistic:
    return law.delayed(s.hq, plant.sensor_delay), law.delayed(s.hv, plant.sensor_delay)
  return q + noise, v


def account(xp, plant: Plant, s: State, q, q_cmd, inside, w, metrics=None) -> State:
  """The state after a physics step: the crash test and the error integral on the true `q` read
  before it (`law.crash`, `law.accumulate`); with `metrics`, `control`'s `(tau, saturated)` of
  this step, the peak |torque| and the steps at the bound, inside the motion and before a crash
  (None: neither kept)."""
  crashed = s.crashed | (law.crash(xp, q, q_cmd, plant.lo, plant.hi, plant.crash_error) & inside)
  err = law.accumulate(xp, s.err, crashed, inside, w, q, q_cmd)
  s = s._replace(crashed=crashed, err=err)
  if metrics is not None:
    tau, sat = metrics
    live = (inside & ~crashed)[..., None]
    on_link = s.tau if plant.realistic else tau  # a spring's torque is not in ctrl (`control`)
    s = s._replace(peak=xp.where(live, xp.maximum(s.peak, xp.abs(on_link)), s.peak), nsat=s.nsat + (sat & live))
    if plant.realistic:
      s = s._replace(ndrive=s.ndrive + (s.dsat & live))
  return s
