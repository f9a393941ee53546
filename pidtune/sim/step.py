"""The closed-loop control step, composed once from the law (`pidtune.sim.law`) over an array module
`xp`: every MJX kernel (`pidtune.sim.rollout`) and every C MuJoCo loop (`pidtune.sim.reference`)
calls these two functions around its own physics step, so no engine composes the loop itself.

    tau, f, sat, state = control(xp, plant, gains, state, q, v, q_cmd, v_cmd, noise, k, hook)
    ... the engine applies tau (ctrl) and f (qfrc_applied) over its physics substeps ...
    state = account(xp, plant, state, q, q_cmd, inside, w, tau, sat, metrics)

`control`: sense (the realistic plant's encoder, velocity estimate and sensor delay; the ideal
plant's exact state plus optional noise) -> PID -> an optional `hook` (a tuner's law override, e.g.
the relay experiment) -> drive (the realistic plant's actuator delay, torque lag and speed-torque
line; the ideal plant's clamp) -> friction. `account`: the crash test, the error integral and the
per-joint figures, on the true state read before the physics step.

Adding a plant effect (say backlash) means: its law in `law.py`, its number in `Plant` (and, if it
varies per rollout, in `pidtune.sim.plant.PlantParams` and the drives file), its memory in `State`,
and its line in `control` — the engines do not change.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

from pidtune.sim import law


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

  @property
  def realistic(self) -> bool:
    return self.lsb is not None


def constants(xp, arm, sim, friction=None, **drive) -> Plant:
  """The `Plant` of `arm` under `SimSettings` `sim` as `xp` arrays (numpy for the C loops,
  jax.numpy for MJX): its clamps, limits, ranges and friction (default the MJCF's; a perturbed
  plant's scaled one), and `drive` (the realistic plant's fields, the delays) as given."""
  return Plant(i_clamp=xp.asarray(sim.pid.clamp_array(arm)), u_max=xp.asarray(arm.torque_limit),
               friction=xp.asarray(arm.friction) if friction is None else friction,
               lo=xp.asarray(arm.joint_range[:, 0]), hi=xp.asarray(arm.joint_range[:, 1]), dt=sim.ctrl_dt,
               friction_velocity=sim.friction_velocity, crash_error=sim.crash_error, **drive)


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
               hook=xp.ones(q0.shape) if hook0 is None else hook0)


def control(xp, plant: Plant, gains, s: State, q, v, q_cmd, v_cmd, noise=None, k=None,
            hook: Callable | None = None):
  """`(tau, f, saturated, state)`: the drive's torque and the friction force `[..., J]` to hold
  over the physics substeps, whether the torque bound limits it, and the new state. `noise`:
  this step's encoder noise (None: none added on the ideal plant; 0.0 is added as given);
  `hook(k, e_meas, u, hook_state) -> (u, hook_state)`: a law override inside the loop."""
  if plant.realistic:
    q_s, v_s = law.sense(xp, q, noise, s.q_s, s.v_s, plant.lsb, plant.a_v, plant.dt, plant.through)
    hq, hv = law.push(xp, s.hq, q_s), law.push(xp, s.hv, v_s)
    q_meas, v_meas = law.delayed(hq, plant.sensor_delay), law.delayed(hv, plant.sensor_delay)
    s = s._replace(q_s=q_s, v_s=v_s, hq=hq, hv=hv)
  else:
    q_meas, v_meas = (q if noise is None else q + noise), v
  u, i_term = law.pid(xp, gains, plant.i_clamp, plant.u_max, s.i_term, q_meas, v_meas, q_cmd, v_cmd, plant.dt)
  s = s._replace(i_term=i_term)
  if hook is not None:
    u, h = hook(k, q_cmd - q_meas, u, s.hook)
    s = s._replace(hook=h)
  if plant.realistic:
    hu = law.push(xp, s.hu, u)
    tau, sat = law.drive(xp, s.tau, law.delayed(hu, plant.actuator_delay), plant.a_t, v, plant.u_max, plant.w0)
    s = s._replace(hu=hu, tau=tau)
  else:
    tau, sat = u, xp.abs(u) >= plant.u_max
  f = law.friction(xp, plant.friction, v, plant.friction_velocity)
  return tau, f, sat, s


def account(xp, plant: Plant, s: State, q, q_cmd, inside, w, tau=None, sat=None, metrics: bool = False) -> State:
  """The state after a physics step: the crash test and the error integral on the true `q` read
  before it (`law.crash`, `law.accumulate`); with `metrics`, the peak |torque| and the steps at
  the bound, inside the motion and before a crash."""
  crashed = s.crashed | (law.crash(xp, q, q_cmd, plant.lo, plant.hi, plant.crash_error) & inside)
  err = law.accumulate(xp, s.err, crashed, inside, w, q, q_cmd)
  s = s._replace(crashed=crashed, err=err)
  if metrics:
    live = (inside & ~crashed)[..., None]
    s = s._replace(peak=xp.where(live, xp.maximum(s.peak, xp.abs(tau)), s.peak), nsat=s.nsat + (sat & live))
  return s
