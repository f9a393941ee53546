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

Friction: the joints' Coulomb friction (MJCF `frictionloss`, applied here because the constraint
solver is off) as the smooth force f_k = -F_c * tanh(v_k / v_s), held over the step.

Crash: a non-finite position, a joint outside its range, or |e_k| above `crash_error` on any
controlled joint, inside the motion (mask). Error: sum_k w_k |e_k| (trapezoid weights w), frozen
from the crash step on and outside the motion.

Units: Kp Nm/rad, Ki Nm/(rad s), Kd Nm s/rad for hinges; N/m, N/(m s), N s/m for slides.
"""

from __future__ import annotations


def pid(xp, gains, i_clamp, u_max, i_prev, q, v, q_cmd, v_cmd, dt):
  """One PID step. gains `[..., J, 3]` (Kp, Ki, Kd); i_clamp, u_max `[J]`; the rest `[..., J]`.

  Returns `(u [..., J], I_k [..., J])`."""
  e = q_cmd - q
  i_term = xp.clip(i_prev + gains[..., 1] * e * dt, -i_clamp, i_clamp)
  u = xp.clip(gains[..., 0] * e + i_term + gains[..., 2] * (v_cmd - v), -u_max, u_max)
  return u, i_term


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
