"""A HEBI X-Series module's own controller, as HEBI's simulation computes it: the three PID loops
(position, velocity, effort), the control strategy that connects them to the motor's PWM, and the
PWM -> torque law of a voltage-driven motor with back-EMF. Pure functions over an array module
`xp` (numpy or jax.numpy), `[..., J]` per drive.

Transcribed from HEBI's Gazebo plugin (HebiRobotics/HEBI-ROS-DEPRECATED, branch `develop`,
`hebiros_gazebo_plugin/sim/pid_controller.cpp`, `sim/joint.cpp`: `PidController::update`,
`Joint::computePwm`, `Joint::generateForce`, `getVelocityFF`, `getEffortFF`), which runs once per
simulator tick:

    PID       e_k = target - feedback;  E_k = E_{k-1} + e_k  (a sum of errors: ki is per tick)
              d_k = (e_k - e_{k-1}) / dt                     (e_{-1} = 0; d = 0 where dt <= 0)
              out = kp e_k + ki E_k + kd d_k + feed_forward * ff_scale * target
    scales    position 1; velocity N / (K_s 2 pi / 60 V) (the PWM whose back-EMF the target speed
              cancels); effort R / (N V K_t eta) (the PWM whose stall torque is the target)
    strategy  1 (direct PWM): pwm = clip(effort target, -1, 1)
              2: pwm = clip(effort_pid(tau* + pos_pid + vel_pid, tau), -1, 1)
              3: pwm = clip(clip(pos_pid) + clip(vel_pid) + clip(effort_pid(tau*, tau)))
              4: pwm = clip(clip(vel_pid) + clip(effort_pid(tau* + pos_pid, tau)))
    motor     tau_out = ((pwm V - omega N k_e) / R) K_t N eta,  0 where pwm = 0
              (omega the output velocity, N the gear ratio, eta the gearbox efficiency)

in PWM in [-1, 1] and Nm. Beyond the plugin, HEBI's gains files carry per loop `min_output`,
`max_output`, `output_lowpass` and `d_on_error` (HebiRobotics/hebi-python-examples,
`kits/arms/config/gains/*.xml`); the plugin ignores them ("TODO: support remaining items"). Here
each loop's output is clipped to [min_output, max_output] and then low-passed,
y_k = a x_k + (1 - a) y_{k-1} (the form of the plugin's commented-out force filter, `alpha = 0.1`),
and with `d_on_error` 0 the derivative acts on -feedback instead of the error. With the plugin's
values (no bounds, a = 1, d_on_error 1) the law is the plugin's, term for term
(tests/sim/test_hebi.py transcribes the plugin as the oracle).

Not modelled: the plugin's thermal model and its safety limit on the PWM, |pwm| <= 1 - 1 /
(155 C - T_winding) (0.992 at 25 C; it only bites as the winding nears 155 C), and the gains
fields `dead_zone`, `punch`, `target_lowpass`, `min/max_target` (each 0 / off / 1 / unbounded in
HEBI's kit files for the position loop the thesis used).

Where the plugin's constants disagree with each other or with HEBI's datasheet, the drives file
says which value pidtune takes and why (`pidtune/robots/apple_arm/drives.toml`, [HEBI-SIM]).
"""

from __future__ import annotations

from typing import Any, NamedTuple

from pidtune.robots.drives import HEBI_LOOP_DEFAULTS, HEBI_LOOPS as LOOPS

#: A loop's fields, as the gains XML names them (the ones this law computes), in `Loop`'s order.
LOOP_FIELDS = tuple(HEBI_LOOP_DEFAULTS)


class Loop(NamedTuple):
  """One PID loop's gains `[..., J]` (the gains XML's fields; `d_on_error` 1.0 or 0.0)."""

  kp: Any
  ki: Any
  kd: Any
  feed_forward: Any
  min_output: Any
  max_output: Any
  output_lowpass: Any
  d_on_error: Any


class PidState(NamedTuple):
  """A loop's memory `[..., J]`: the previous derivative signal (the error, or -feedback), the
  sum of errors, the previous output (the low-pass's)."""

  prev: Any
  elapsed: Any
  out: Any


class Motor(NamedTuple):
  """The motor and gearbox `[..., J]`: supply voltage (V), gear ratio, back-EMF constant k_e (V per
  rad/s of the motor), terminal resistance R (ohm), torque constant K_t (Nm/A), efficiency."""

  voltage: Any
  gear: Any
  k_e: Any
  resistance: Any
  k_t: Any
  efficiency: Any


def zero_state(xp, shape) -> PidState:
  z = xp.zeros(shape)
  return PidState(z, z, z)


def ff_scales(motor: Motor, k_e_ff=None):
  """`(position, velocity, effort)` feed-forward scales (`getVelocityFF`, `getEffortFF`): 1; the
  PWM per rad/s of output target, N k_e / V; the PWM per Nm of target, R / (N V K_t eta).
  `k_e_ff`: the back-EMF constant the velocity scale uses (default the motor's)."""
  k_e = motor.k_e if k_e_ff is None else k_e_ff
  return (1.0, motor.gear * k_e / motor.voltage,
          motor.resistance / (motor.gear * motor.voltage * motor.k_t * motor.efficiency))


def pid(xp, g: Loop, ff_scale, target, feedback, s: PidState, dt):
  """`(output, state)`: one tick of a loop (the module docstring's PID, then the gains file's
  output clip and low-pass)."""
  e = target - feedback
  elapsed = s.elapsed + e
  sig = xp.where(g.d_on_error != 0, e, -feedback)
  d = (sig - s.prev) / dt if dt > 0 else 0.0 * e
  raw = g.kp * e + g.ki * elapsed + g.kd * d + g.feed_forward * ff_scale * target
  raw = xp.clip(raw, g.min_output, g.max_output)
  out = g.output_lowpass * raw + (1.0 - g.output_lowpass) * s.out
  return out, PidState(sig, elapsed, out)


def _clip1(xp, x):
  return xp.clip(x, -1.0, 1.0)


def pwm(xp, strategy, loops, scales, states, targets, feedback, dt):
  """`(pwm, states)`: one tick of the cascade. `strategy` a static tuple of ints `[J]` (numpy int
  array also fine); `loops`, `states`, `scales` per loop (position, velocity, effort);
  `targets`, `feedback` `(position, velocity, effort)` `[..., J]`. Every loop updates every tick,
  as in the plugin (its outputs only count where the strategy uses them)."""
  import numpy as np

  st = np.asarray(strategy)
  (gp, gv, ge), (sp, sv, se), (fp, fv, fe) = loops, states, scales
  (q_t, v_t, e_t), (q_f, v_f, e_f) = targets, feedback
  p, sp = pid(xp, gp, fp, q_t, q_f, sp, dt)
  v, sv = pid(xp, gv, fv, v_t, v_f, sv, dt)
  eff_target = xp.where(st == 2, e_t + p + v, xp.where(st == 4, e_t + p, e_t))
  e, se = pid(xp, ge, fe, eff_target, e_f, se, dt)
  out = xp.where(st == 1, _clip1(xp, e_t),
                 xp.where(st == 2, _clip1(xp, e),
                          xp.where(st == 3, _clip1(xp, _clip1(xp, p) + _clip1(xp, v) + _clip1(xp, e)),
                                   xp.where(st == 4, _clip1(xp, _clip1(xp, v) + _clip1(xp, e)), 0.0 * e))))
  return out, (sp, sv, se)


def motor_torque(xp, pwm_cmd, omega, m: Motor):
  """The output torque (Nm) of PWM `pwm_cmd` at output velocity `omega` (rad/s): the module
  docstring's motor law (`generateForce`)."""
  tau = ((pwm_cmd * m.voltage - omega * m.gear * m.k_e) / m.resistance) * m.k_t * m.gear * m.efficiency
  # At PWM 0 the bridge is off: 0 Nm, as `tau - tau` (the same value) so that the law's derivative
  # there is the motor's own rather than a constant's (a measure-zero point; the margins linearise
  # the module at rest, where the PWM is exactly 0: `pidtune.sim.margins`).
  return xp.where(pwm_cmd == 0, tau - _constant(xp, tau), tau)


def _constant(xp, x):
  """x, its derivative cut (jax.lax.stop_gradient; numpy: x)."""
  if xp.__name__ == "numpy":
    return x
  import jax

  return jax.lax.stop_gradient(x)


def stall_torque(m: Motor):
  """The torque at PWM 1 and rest (Nm): the motor law's peak."""
  return m.voltage / m.resistance * m.k_t * m.gear * m.efficiency


def no_load_speed(m: Motor):
  """The output speed (rad/s) at which PWM 1 gives no torque."""
  return m.voltage / (m.gear * m.k_e)


class Drive(NamedTuple):
  """One rollout's HEBI drives `[..., Jh]` (a realistic plant's `step.Plant.hebi`): the static
  strategy per drive, the three loops (the tuned joints' position loop replaced by the rollout's
  gains in `step.control`), the feed-forward scales, the motor, the spring (tangent stiffness k0,
  cubic c, damping b), the motor side's inertia J_m, the encoder's resolution and the velocity
  filter's coefficient at the drive's tick, the ticks per control step and the integration
  substeps per tick."""

  strategy: Any
  loops: Any
  scales: Any
  motor: Motor
  k0: Any
  c: Any
  b: Any
  J_m: Any
  lsb: Any
  a_v: Any
  ticks: int
  substeps: int


class DriveState(NamedTuple):
  """A HEBI drive's memory `[..., Jh]`: the motor side's position and velocity (output units), the
  drive's last encoder reading and velocity estimate, the three loops' states."""

  theta: Any
  omega: Any
  q_s: Any
  v_s: Any
  pids: Any


def init(xp, q0) -> DriveState:
  """At rest at home: the motor where its link is (the spring at rest), every loop zero."""
  z = xp.zeros(q0.shape)
  return DriveState(q0, z, q0, z, tuple(zero_state(xp, q0.shape) for _ in LOOPS))


def control_step(xp, d: Drive, s: DriveState, targets, link, noise, dt, quantize):
  """One control period `dt` of the drives: `(tau_link, saturated, state)`. `d.ticks` ticks of
  the cascade, each reading the drive's own encoder (the link at `q + v t`, plus this period's
  `noise`, rounded by `quantize(x, lsb)`), its velocity estimate (the differenced reading through
  the first-order filter `a_v`) and its effort sensor (the spring's elastic torque, as HEBI's
  series-elastic modules measure effort), then `d.substeps` semi-implicit Euler steps of the
  motor side against the spring under the motor law. `tau_link` is the mean spring torque on the
  link over the period; `saturated` where the PWM reached +-1 at any tick; `d.loops` the three
  loops (the position loop's gains from the rollout); `targets` the `(position, velocity,
  effort)` targets and `link` the link's `(q, v)` at the period's start."""
  n = d.ticks * d.substeps
  h_tick = dt / d.ticks
  h = dt / n
  h_J = h / d.J_m
  theta, omega, q_s, v_s, pids = s
  (q, v), loops = link, d.loops
  tau_sum, sat = 0.0, False
  for t in range(d.ticks):
    t0 = t * h_tick
    q_new = quantize(q + v * t0 + noise, d.lsb)
    v_s = v_s + d.a_v * ((q_new - q_s) / h_tick - v_s)
    q_s = q_new
    delta = theta - (q + v * t0)
    tau_el = d.k0 * delta + d.c * delta**3
    p, pids = pwm(xp, d.strategy, loops, d.scales, pids, targets, (q_s, v_s, tau_el), h_tick)
    sat = sat | (xp.abs(p) >= 1.0)
    for i in range(d.substeps):
      ts = t0 + i * h
      delta, rate = theta - (q + v * ts), omega - v
      tau_s = d.k0 * delta + d.c * delta**3 + d.b * rate
      omega = omega + (motor_torque(xp, p, omega, d.motor) - tau_s) * h_J
      theta = theta + h * omega
      tau_sum = tau_sum + tau_s
  return tau_sum / n, sat, DriveState(theta, omega, q_s, v_s, pids)
