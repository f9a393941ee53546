"""The closed-loop law, written once: measured state -> PID -> saturated torque -> friction ->
crash test -> error accumulation. Pure functions over an array module `xp` (`jax.numpy` in the
MJX rollout, `numpy` in the C MuJoCo reference), so the two engines cannot drift apart.

PID: ros_control's `joint_trajectory_controller` law (effort interface). Per joint and control
step k, with period dt, commanded position/velocity (q*_k, v*_k) and measured (q_k, v_k):

    e_k   = q*_k - q_k
    I_k   = clip(I_{k-1} + Ki * e_k * dt, -i_clamp, i_clamp)     I_{-1} = 0   (anti-windup)
    u_k   = clip(Kp * e_k + I_k + Kd * (v*_k - v_k), -u_max, u_max)           (saturation)

`I` is the integral *term* (torque), as ros_control's `i_clamp` bounds the term, not the
accumulated error; the derivative acts on the velocity error (commanded minus measured velocity),
not on a differenced position, so it needs no filter. `u_k` is held over the control step.

The controller's other terms (`SimSettings.antiwindup`, `SimSettings.terms`; `pid` below, each as
control_toolbox / the JTC compute it): the anti-windup strategies none, back_calculation (with its
tracking time constant T_t) and conditional_integration, which form u_k from I_{k-1}; the JTC's
velocity feed-forward k_ff v*_k added past the clamp; a first-order filter on the derivative's
measured velocity (cutoff f_d; pidtune's, not the JTC's); gravity compensation g(q*_k), the
model's inverse dynamics at the commanded pose and zero velocity (`mj_rne`), added past the clamp
as the JTC adds a trajectory point's effort. The drive's own limit then clips the sum.

Friction: the joints' Coulomb friction (MJCF `frictionloss`, applied here because the constraint
solver is off) as the smooth force f_k = -F_c * tanh(v_k / v_s), held over the step.

Crash: a non-finite position, a joint outside its range, or |e_k| above `crash_error` on any
controlled joint, inside the motion (mask). Error: sum_k w_k |e_k| (trapezoid weights w), frozen
from the crash step on and outside the motion.

Units: Kp Nm/rad, Ki Nm/(rad s), Kd Nm s/rad for hinges; N/m, N/(m s), N s/m for slides.

The realistic plant (`SimSettings.plant = "realistic"`; numbers: the robot's drives file,
`pidtune.robots.drives`) puts the drive between the physics and the PID, per control step k:

    sensing   q^s_k = lsb * round((q_k + n_k) / lsb)            n_k ~ N(0, s^2), from the rollout's key
              v^s_k = v^s_{k-1} + a_v ((q^s_k - q^s_{k-1}) / dt - v^s_{k-1})    (differenced, low-pass)
    latency   the PID reads (q^s, v^s) of step k - d_s; its torque u reaches the drive at k + d_a
    drive     tau_k = clip(tau_{k-1} + a_t (u_{k-d_a} - tau_{k-1}), lo(v_k), hi(v_k))     (lag, then
              the speed-torque line: hi(v) = u_max clip(1 - max(v, 0) / w_0, 0, 1), lo(v) = -hi(-v))

with a = 1 - exp(-2 pi f dt) for the filter's cutoff and the drive's bandwidth f, and w_0 the
no-load speed.

A series-elastic drive (a drives file's `spring_stiffness`; the thesis arm's X-Series J1 and J2)
replaces the lag by the drive's own physics, per joint, with the motor-side inertia J_m (the MJCF
armature, which then leaves the link), the spring's deflection delta = theta_m - q and the drive's
on-board torque loop, integrated `n` times per control step (h = dt / n, the link's q advancing at
its velocity v over the step):

    spring    tau_s = k0 delta + c delta^3 + b (omega_m - v)       (hardening: tangent k0 at rest,
              k_full at the peak torque: c = (k_full - k0) / (3 delta_f^2), delta_f = 3 tau_f / (2 k0 + k_full))
    loop      tau_m = clip(u + K (u - tau_el) - D (omega_m - v), lo(omega_m), hi(omega_m))
              K = J_m w_c^2 / k0 - 1, D = 2 zeta w_c J_m - b   (w_c = 2 pi f: with the link held, the
              spring torque follows u as a second-order system of natural frequency w_c, damping zeta)
    motor     omega_m += h (tau_m - tau_s) / J_m,  theta_m += h omega_m     (semi-implicit Euler)

with tau_el the spring's elastic torque (what the drive measures from its deflection sensor), the
motor's speed-torque line at the drive's peak torque, and the link given the mean of tau_s over
the step (held over the physics substeps). The error and the crash test use the true q_k (the reward is the true tracking
error), the friction the true v_k. The buffers start at rest at home: every delayed reading the
home position, every delayed command 0.
"""

from __future__ import annotations

from typing import Any, NamedTuple


class Terms(NamedTuple):
  """The controller's configuration beyond the legacy PID, static (compile-time): the anti-windup
  strategy and the extra terms of the joints in `tuned` (numpy bool `[J]`; the others keep the
  legacy law and their own velocity feed-forward, its column's value in their default gains), each
  term's gain column (None: off), and `gravity` (numpy bool `[J]`: the joints given the gravity
  feed-forward `u_ff`), or None."""

  antiwindup: str = "legacy"
  tuned: Any = None
  ff: int | None = None  # column of ff_velocity_scale
  tt: int | None = None  # column of tracking_time_constant (back_calculation)
  fc: int | None = None  # column of derivative_cutoff (Hz)
  gravity: Any = None
  #: `{(loop index, field): column}` of a drive's own inner-loop gains (`velocity_loop`,
  #: `effort_loop`; `pidtune.sim.hebi`), as a tuple of pairs (static), or ()
  loops: tuple = ()


class Track(NamedTuple):
  """One control step's joint state as the PID reads it and its reference, each `[..., J]`."""

  q: Any
  v: Any
  q_cmd: Any
  v_cmd: Any


class Bounds(NamedTuple):
  """A PID's clamps `[J]`: on its integral term (`i_clamp`) and on its output (`u_max`)."""

  i_clamp: Any
  u_max: Any


def pid(xp, gains, bounds: Bounds, i_prev, x: Track, dt, terms: Terms | None = None, u_ff=None):
  """One PID step. gains `[..., J, G]` (Kp, Ki, Kd, then `terms`' columns); `bounds` `[J]`;
  `i_prev` and `x` `[..., J]`; `u_ff` `[..., J]` a feed-forward torque added after the clamp
  (gravity).

  Returns `(u [..., J], I_k [..., J])`: the command and the integral term after this step.

  "legacy" (ros_control, control_toolbox <= 4.x `LEGACY` with its clamp, Jazzy's JTC default):
  integrate, clamp the term, then u = clip(Kp e + I_k + Kd (v* - v)). The other strategies as
  control_toolbox's `Pid::compute_command` (Kilted / Rolling, read at e274281): the command from
  the *previous* term, u_unsat = Kp e + I_{k-1} + Kd (v* - v), u = clip(u_unsat, +-u_max), then

      none                     I_k = I_{k-1} + Ki e dt
      back_calculation         I_k = I_{k-1} + dt (Ki e + (u - u_unsat) / T_t)   (only if Ki != 0)
      conditional_integration  I_k = I_{k-1} + Ki e dt unless u != u_unsat and e u_unsat > 0

  and I_k clipped to +-i_clamp. The JTC then adds ff_velocity_scale v* (outside the `Pid`, so past
  its clamp) and, on the effort interface, the trajectory point's effort (`u_ff`). control_toolbox
  skips the integration where |e| <= error_deadband (default the double epsilon, 2.2e-16): an
  increment below Ki 2.2e-16 dt, under float32's resolution of any integral term, so not modelled."""
  (i_clamp, u_max), (q, v, q_cmd, v_cmd) = bounds, x
  e = q_cmd - q
  i_legacy = xp.clip(i_prev + gains[..., 1] * e * dt, -i_clamp, i_clamp)
  if terms is None or terms.antiwindup == "legacy":
    u, i_term = xp.clip(gains[..., 0] * e + i_legacy + gains[..., 2] * (v_cmd - v), -u_max, u_max), i_legacy
  else:
    u_unsat = gains[..., 0] * e + i_prev + gains[..., 2] * (v_cmd - v)
    u_new = xp.clip(u_unsat, -u_max, u_max)
    ki = gains[..., 1]
    if terms.antiwindup == "back_calculation":
      inc = xp.where(ki != 0, dt * (ki * e + (u_new - u_unsat) / gains[..., terms.tt]), 0.0)
    elif terms.antiwindup == "conditional_integration":
      inc = xp.where((u_new != u_unsat) & (e * u_unsat > 0), 0.0, ki * e * dt)
    else:
      inc = ki * e * dt
    i_new = xp.clip(i_prev + inc, -i_clamp, i_clamp)
    u_legacy = xp.clip(gains[..., 0] * e + i_legacy + gains[..., 2] * (v_cmd - v), -u_max, u_max)
    u, i_term = xp.where(terms.tuned, u_new, u_legacy), xp.where(terms.tuned, i_new, i_legacy)
  if terms is not None and terms.ff is not None:  # every joint's: a held joint's own (its baseline; 0 unless set)
    u = u + gains[..., terms.ff] * v_cmd
  if u_ff is not None:
    u = u + u_ff
  return u, i_term


def derivative_filter(xp, v_prev, v, gains, terms: Terms, dt):
  """The derivative's velocity `[..., J]` through the first-order filter of cutoff
  gains[..., terms.fc] (Hz), y += a (v - y) with a = 1 - exp(-2 pi f dt) (`lowpass`), on the tuned
  joints; the others' velocity passes unfiltered."""
  a = lowpass(xp, gains[..., terms.fc], dt)
  return xp.where(terms.tuned, v_prev + a * (v - v_prev), v)


def friction(xp, coulomb, v, v_s):
  """Smooth Coulomb friction force `[..., J]` (Nm or N) at joint velocity v."""
  return -coulomb * xp.tanh(v / v_s)


def crash(xp, q, q_cmd, lo, hi, crash_error):
  """True where the state `q [..., J]` is a crash (see the module docstring). Reduces over J."""
  e = xp.abs(q_cmd - q)
  return (~xp.all(xp.isfinite(q), axis=-1) | xp.any(q < lo, axis=-1) | xp.any(q > hi, axis=-1)
          | xp.any(e > crash_error, axis=-1))


def accumulate(xp, err, crashed, inside, w, q, q_cmd):
  """err + w |q_cmd - q| per joint, where not crashed and inside the motion.

  err, q, q_cmd `[..., J]`; crashed, inside `[...]` bool; w `[...]` the step's trapezoid weight."""
  add = xp.where((crashed | ~inside)[..., None], 0.0, w[..., None] * xp.abs(q_cmd - q))
  return err + add


def quantize(xp, q, lsb, through=None):
  """The encoder's reading of q: the nearest multiple of `lsb` `[J]` (round half to even).

  `through` (JAX only): a boolean mask `[J]` of joints whose reading gets a straight-through
  derivative (1 instead of rounding's 0, the value unchanged) for a gradient through the rollout
  (`--tuner grad`): the tuned joints, so the gradient keeps their feedback path. The others keep
  rounding's true zero derivative: their readings sit within an LSB for most of a motion, and a
  straight-through derivative there linearises a loop that the real, quantised one never closes
  (the gradient then grew to 1e15 at every gain set tried, measured)."""
  if through is None:
    return lsb * xp.round(q / lsb)
  x = q / lsb
  return lsb * xp.where(through, _round_straight_through()(x), xp.round(x))


_ROUND = []


def _round_straight_through():
  """`jnp.round` with the identity as its JVP (built on first use: no JAX import for numpy)."""
  if not _ROUND:
    import jax
    import jax.numpy as jnp

    @jax.custom_jvp
    def round_st(x):
      return jnp.round(x)

    round_st.defjvp(lambda primals, tangents: (jnp.round(primals[0]), tangents[0]))
    _ROUND.append(round_st)
  return _ROUND[0]


def sense(xp, q, noise, prev, lsb, a_v, dt, through=None):
  """One encoder sample and velocity estimate: `(q^s_k, v^s_k)` from the true q, this step's
  noise and `prev`, the previous `(reading, estimate)` (see the module docstring; `through`: see
  `quantize`)."""
  q_prev, v_prev = prev
  q_s = quantize(xp, q + noise, lsb, through)
  return q_s, v_prev + a_v * ((q_s - q_prev) / dt - v_prev)


def push(xp, buf, x):
  """A delay line `[L, J]` (oldest first) with x appended and the oldest entry dropped."""
  return xp.concatenate([buf[1:], x[None]], axis=0)


def delayed(buf, d):
  """The entry of a delay line `[L, J]` pushed d steps before the newest (d = 0: the newest)."""
  return buf[buf.shape[0] - 1 - d]


def lowpass(xp, f, dt):
  """The coefficient a = 1 - exp(-2 pi f dt) of the exact first-order discrete filter of cutoff f
  (Hz) at period dt, y += a (x - y): the velocity filter's and the torque lag's."""
  return 1.0 - xp.exp(-2 * xp.pi * f * dt)


def torque_limits(xp, v, u_max, w0):
  """`(lo, hi)` `[J]`: the speed-torque line at joint velocity v (motoring falls to 0 at the
  no-load speed w0; braking keeps the stall torque u_max)."""
  hi = u_max * xp.clip(1.0 - xp.maximum(v, 0.0) / w0, 0.0, 1.0)
  lo = -u_max * xp.clip(1.0 - xp.maximum(-v, 0.0) / w0, 0.0, 1.0)
  return lo, hi


def drive(xp, tau_prev, u, a_t, v, u_max, w0):
  """`(tau_k, saturated)` `[J]`: the torque after the drive's first-order lag and its
  speed-torque line, and whether the line bounds it this step."""
  lo, hi = torque_limits(xp, v, u_max, w0)
  tau = tau_prev + a_t * (u - tau_prev)
  return xp.clip(tau, lo, hi), (tau >= hi) | (tau <= lo)


def spring_cubic(k0, k_full, tau_full):
  """`c` of the hardening spring tau_el = k0 delta + c delta^3 whose tangent stiffness is k_full
  at the torque tau_full (numpy or jax arrays; c = 0 where k_full = k0)."""
  d_f = 3.0 * tau_full / (2.0 * k0 + k_full)
  return (k_full - k0) / (3.0 * d_f**2)


class SeriesElastic(NamedTuple):
  """A series-elastic drive's constants (see the module docstring), each broadcasting over
  `[..., J]`: the spring's stiffness at rest `k0` (Nm/rad), its cubic `c` (`spring_cubic`) and
  damping `b` (Nm s/rad), the motor side's inertia `J_m`, the torque loop's bandwidth `w_c`
  (rad/s) and damping ratio `zeta`, the motor's peak torque `u_peak` and no-load speed `w0`."""

  k0: Any
  c: Any
  b: Any
  J_m: Any
  w_c: Any
  zeta: Any
  u_peak: Any
  w0: Any


def series_elastic(xp, drive: SeriesElastic, motor, u, q, v, dt, n):
  """One control step of a series-elastic drive (see the module docstring): `(tau_s, saturated,
  theta, omega)` `[..., J]`, the mean spring torque on the link over the step, whether the motor
  sat on its speed-torque line in any of the `n` (static) inner steps, and the motor's new
  position and velocity; `motor` its `(theta, omega)` before the step. Every argument broadcasts
  over `[..., J]`."""
  (k0, c, b, J_m, w_c, zeta, u_peak, w0), (theta, omega) = drive, motor
  h = dt / n
  K = J_m * w_c**2 / k0 - 1.0
  D = 2.0 * zeta * w_c * J_m - b
  # h / J_m once: `omega + h * x / J_m` compiled to different roundings for different batch sizes
  # (XLA folds the constant h in one program, not the other), and the loop amplifies an ulp.
  h_J = h / J_m
  tau_sum, sat = 0.0, False
  for i in range(n):
    delta, rate = theta - (q + v * (i * h)), omega - v
    tau_el = k0 * delta + c * delta**3
    tau_s = tau_el + b * rate
    lo, hi = torque_limits(xp, omega, u_peak, w0)
    tau_m = u + K * (u - tau_el) - D * rate
    sat = sat | (tau_m >= hi) | (tau_m <= lo)
    omega = omega + (xp.clip(tau_m, lo, hi) - tau_s) * h_J
    theta = theta + h * omega
    tau_sum = tau_sum + tau_s
  return tau_sum / n, sat, theta, omega


def relay(xp, e, hysteresis, r_prev):
  """A relay with hysteresis on the error e `[J]`: +1 above +hysteresis, -1 below -hysteresis,
  else its previous output `r_prev` (Astrom and Hagglund's relay-feedback test)."""
  return xp.where(e > hysteresis, 1.0, xp.where(e < -hysteresis, -1.0, r_prev))
