"""The closed-loop law (`pidtune.law`) against plain Python loops written from its docstring, in
both array modules it runs on (jax.numpy in MJX, numpy in the C reference)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pidtune.sim import law

DT = 0.002


def python_pid(gains, i_clamp, u_max, e_seq, de_seq):
  """Scalar loop: I += Ki e dt, clamped; u = Kp e + I + Kd de, saturated."""
  J = gains.shape[0]
  I = [0.0] * J
  out = []
  for e, de in zip(e_seq, de_seq):
    row = []
    for j in range(J):
      kp, ki, kd = gains[j]
      I[j] = min(max(I[j] + ki * e[j] * DT, -i_clamp[j]), i_clamp[j])
      row.append(min(max(kp * e[j] + I[j] + kd * de[j], -u_max[j]), u_max[j]))
    out.append(row)
  return np.array(out)


def test_pid_matches_python_loop_with_clamp_and_saturation():
  rng = np.random.default_rng(0)
  J, T = 3, 400
  gains = np.array([[15.0, 0.0, 1.0], [800.0, 1.0, 5.0], [100.0, 500.0, 0.5]])
  i_clamp = np.array([2.0, 0.05, 0.5])
  u_max = np.array([16.0, 9.0, 4.0])
  q, v = rng.normal(0, 0.05, (T, J)), rng.normal(0, 0.5, (T, J))
  q_cmd = np.cumsum(rng.normal(0, 0.02, (T, J)), axis=0) + 0.3  # a drifting error -> windup
  v_cmd = rng.normal(0, 0.5, (T, J))

  step = jax.jit(lambda s, x: law.pid(jnp, gains, law.Bounds(i_clamp, u_max), s, law.Track(*x), DT)[::-1])
  _, u = jax.lax.scan(step, jnp.zeros(J), (q, v, q_cmd, v_cmd))
  ref = python_pid(gains, i_clamp, u_max, q_cmd - q, v_cmd - v)
  # float32 against float64: relative 1e-5 of torques up to 16 Nm
  np.testing.assert_allclose(np.asarray(u), ref, rtol=1e-5, atol=1e-4, err_msg="PID torque (jax)")
  i_np, u_np = np.zeros(J), []
  for k in range(T):
    uk, i_np = law.pid(np, gains, law.Bounds(i_clamp, u_max), i_np, law.Track(q[k], v[k], q_cmd[k], v_cmd[k]), DT)
    u_np.append(uk)
  np.testing.assert_allclose(np.array(u_np), ref, rtol=1e-12, atol=1e-12, err_msg="PID torque (numpy)")
  # the test exercised what it claims to
  assert np.any(np.abs(ref) == u_max), "saturation never reached"
  integral = np.cumsum(gains[:, 1] * (q_cmd - q) * DT, axis=0)
  assert np.any(np.abs(integral[:, 2]) > i_clamp[2]), "anti-windup clamp never reached"


@pytest.mark.parametrize("xp", [np, jnp], ids=["numpy", "jax"])
def test_friction_crash_and_error_against_scalar_code(xp):
  rng = np.random.default_rng(1)
  v = rng.normal(0, 0.05, 5)
  f = np.asarray(law.friction(xp, np.full(5, 0.4), v, 0.01))
  np.testing.assert_allclose(f, [-0.4 * np.tanh(x / 0.01) for x in v], rtol=1e-6)
  lo, hi = np.zeros(3), np.ones(3)
  cases = [([0.5, 0.5, 0.5], [0.5, 0.6, 0.5], False), ([0.5, 1.2, 0.5], [0.5, 1.0, 0.5], True),
           ([0.5, np.nan, 0.5], [0.5, 0.5, 0.5], True), ([0.1, 0.5, 0.5], [0.7, 0.5, 0.5], True)]
  for q, qc, want in cases:
    assert bool(law.crash(xp, np.array(q), np.array(qc), lo, hi, 0.5)) is want, (q, qc)
  err = np.asarray(law.accumulate(xp, np.ones(3), np.array(False), np.array(True), np.array(0.5),
                                  np.array([0.0, 1.0, 2.0]), np.array([1.0, 1.0, 1.0])))
  np.testing.assert_allclose(err, [1.5, 1.0, 1.5])
  frozen = law.accumulate(xp, np.ones(3), np.array(True), np.array(True), np.array(0.5),
                          np.zeros(3), np.ones(3))
  np.testing.assert_array_equal(np.asarray(frozen), np.ones(3))  # after a crash nothing is added
