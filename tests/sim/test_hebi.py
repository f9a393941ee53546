"""HEBI's module controller (`pidtune.sim.hebi`) against HEBI's own simulation of it.

The oracle is a plain-Python transcription of HEBI's Gazebo plugin (HebiRobotics/HEBI-ROS-DEPRECATED,
branch `develop`, `hebiros_gazebo_plugin/sim/pid_controller.cpp` `PidController::update`,
`sim/joint.cpp` `Joint::computePwm`, `Joint::generateForce`, `getVelocityFF`, `getEffortFF`, and the
X8-16 defaults of `Joint::Joint`), line by line with the plugin's own constants, written from the C++
and not from pidtune's law. Both drive the same one-joint plant the plugin drives in Gazebo (a link
of inertia I, the force applied each 1 ms tick, semi-implicit Euler, the effort feedback the
previous tick's force): each strategy 1-4 for 2 s, the PWM and force traces within 1e-6 relative.
"""

import math

import numpy as np
import pytest

from pidtune.sim import hebi

# ---- the oracle: HEBI's plugin, transcribed -------------------------------------------------------

GEAR_X8_16 = 1462.222  # sim/joint.cpp gear_ratios
MAX_PWM, MIN_PWM = 1.0, -1.0


def velocity_ff(gear_ratio, is_x8):  # getVelocityFF
  voltage = 48
  speed_constant = 1360 if is_x8 else 1530
  return gear_ratio / (speed_constant * (2.0 * math.pi / 60.0) * voltage)


def effort_ff(gear_ratio, is_x8):  # getEffortFF, as written (its "term_resistance" is the speed constant)
  voltage = 48
  term_resistance = 1360 if is_x8 else 1530
  torque_constant = (9.32 / 1000.0) if is_x8 else (6.26 / 1000.0)
  return term_resistance / (gear_ratio * voltage * torque_constant * 0.65)


class PidController:  # sim/pid_controller.{h,cpp}
  def __init__(self, ff_scale, kp, ki, kd, ff):
    self.ff_scale, self.kp, self.ki, self.kd, self.ff = ff_scale, kp, ki, kd, ff
    self.elapsed_error = 0.0
    self.prev_error = 0.0

  def update(self, target, feedback, dt):
    error_p = target - feedback
    error_i = self.elapsed_error + error_p
    error_d = 0.0 if dt <= 0 else (error_p - self.prev_error) / dt
    self.prev_error = error_p
    self.elapsed_error = error_i
    return self.kp * error_p + self.ki * error_i + self.kd * error_d + self.ff * self.ff_scale * target


def clip(x, lo, hi):
  return min(max(x, lo), hi)


class Joint:  # sim/joint.cpp, an X8-16 (gains: Joint::Joint's X8_16 rows, { kp, ki, kd, feed forward })
  DEFAULTS = {2: ((5, 0, 0, 0), (0.1, 0, 0, 0), (0.1, 0, 0.0001, 1)),
              3: ((3, 0, 0, 0), (0.03, 0, 0, 1), (0.1, 0, 0.0001, 1)),
              4: ((5, 0, 0, 0), (0.03, 0, 0, 1), (0.1, 0, 0.0001, 1))}

  def __init__(self, strategy, gains=None):
    self.strategy = strategy
    self.gear_ratio = GEAR_X8_16
    pg, vg, eg = gains or self.DEFAULTS.get(strategy, self.DEFAULTS[3])
    self.position_pid = PidController(1, *pg)
    self.velocity_pid = PidController(velocity_ff(self.gear_ratio, True), *vg)
    self.effort_pid = PidController(effort_ff(self.gear_ratio, True), *eg)
    self.pwm_cmd = 0.0

  def update(self, pos, vel, eff, pos_fbk, vel_fbk, eff_fbk):
    self.position_cmd, self.velocity_cmd, self.effort_cmd = pos, vel, eff
    self.position_fbk, self.velocity_fbk, self.effort_fbk = pos_fbk, vel_fbk, eff_fbk

  def compute_pwm(self, dt):
    s = self.strategy
    if s == 0:
      self.pwm_cmd = 0
    elif s == 1:
      self.pwm_cmd = clip(self.effort_cmd, MIN_PWM, MAX_PWM)
    elif s == 2:
      p = self.position_pid.update(self.position_cmd, self.position_fbk, dt)
      v = self.velocity_pid.update(self.velocity_cmd, self.velocity_fbk, dt)
      intermediate_effort = self.effort_cmd + p + v
      self.pwm_cmd = clip(self.effort_pid.update(intermediate_effort, self.effort_fbk, dt), MIN_PWM, MAX_PWM)
    elif s == 3:
      p = clip(self.position_pid.update(self.position_cmd, self.position_fbk, dt), MIN_PWM, MAX_PWM)
      v = clip(self.velocity_pid.update(self.velocity_cmd, self.velocity_fbk, dt), MIN_PWM, MAX_PWM)
      e = clip(self.effort_pid.update(self.effort_cmd, self.effort_fbk, dt), MIN_PWM, MAX_PWM)
      self.pwm_cmd = clip(p + v + e, MIN_PWM, MAX_PWM)
    elif s == 4:
      p = self.position_pid.update(self.position_cmd, self.position_fbk, dt)
      intermediate_effort = self.effort_cmd + p
      e = clip(self.effort_pid.update(intermediate_effort, self.effort_fbk, dt), MIN_PWM, MAX_PWM)
      v = clip(self.velocity_pid.update(self.velocity_cmd, self.velocity_fbk, dt), MIN_PWM, MAX_PWM)
      self.pwm_cmd = clip(v + e, MIN_PWM, MAX_PWM)
    # temperature_safety_.limit: inactive below its limit (asserted by the test, |pwm| < 0.99)

  def generate_force(self):
    voltage = 48.0
    motor_velocity = self.velocity_fbk * self.gear_ratio
    speed_constant, term_resist = 1360.0, 3.19  # isX8
    if self.pwm_cmd == 0:
      return 0.0
    return ((self.pwm_cmd * voltage - (motor_velocity / speed_constant)) / term_resist) * 0.00626 * self.gear_ratio * 0.65


# ---- the shared plant and the commands --------------------------------------------------------------

DT, T_END, INERTIA = 1e-3, 2.0, 0.6  # Gazebo's default 1 ms step; J1's largest link inertia (kg m^2)
AMP, FREQ = 0.004, 1.0  # a 4 mrad, 1 Hz sine: small enough that no strategy's PWM reaches the thermal limit


def gains(strategy):
  """The plugin's X8-16 defaults for `strategy`, but an effort kp of 0.002 and kd of 2e-6: with the
  plugin's 0.1 and 1e-4 the effort loop on this plant (its feedback the last tick's force, 89.5 Nm
  per unit PWM) has a loop gain of ~9 per tick and the plugin itself goes bang-bang, which would
  compare nothing but the clip. The position loop gets a ki of 0.002 per tick and a kd of 0.02 (the
  defaults have none), so every term of the PID is exercised."""
  pg, vg, eg = Joint.DEFAULTS.get(strategy, Joint.DEFAULTS[3])
  return (pg[0], 0.002, 0.02, pg[3]), vg, (0.002, eg[1], 2e-6, eg[3])


def commands(k, strategy):
  t = k * DT
  q = AMP * math.sin(2 * math.pi * FREQ * t)
  v = AMP * 2 * math.pi * FREQ * math.cos(2 * math.pi * FREQ * t)
  eff = 0.3 * math.sin(2 * math.pi * FREQ * t) if strategy == 1 else 0.01 * math.sin(2 * math.pi * 3 * t)
  return q, v, eff


def run_oracle(strategy):
  j = Joint(strategy, gains(strategy))
  q = v = force = 0.0
  pwms, forces = [], []
  for k in range(int(T_END / DT)):
    j.update(*commands(k, strategy), q, v, force)
    j.compute_pwm(DT)
    force = j.generate_force()
    pwms.append(j.pwm_cmd)
    forces.append(force)
    v += force / INERTIA * DT
    q += v * DT
  return np.array(pwms), np.array(forces)


def law_parts(xp, strategy):
  """The plugin's X8-16 in the law's terms: its loops, its feed-forward scales as the plugin
  computes them, and its motor (the back-EMF constant as the plugin writes it, 1 / K_s)."""
  pg, vg, eg = gains(strategy)
  inf = float("inf")
  loops = tuple(hebi.Loop(*(xp.asarray([float(x)]) for x in g), xp.asarray([-inf]), xp.asarray([inf]),
                          xp.asarray([1.0]), xp.asarray([1.0])) for g in (pg, vg, eg))
  scales = (1.0, velocity_ff(GEAR_X8_16, True), effort_ff(GEAR_X8_16, True))
  motor = hebi.Motor(voltage=48.0, gear=GEAR_X8_16, k_e=1.0 / 1360.0, resistance=3.19, k_t=0.00626, efficiency=0.65)
  return loops, scales, motor


def run_law(xp, strategy, pwm_fn=hebi.pwm, torque_fn=hebi.motor_torque):
  loops, scales, motor = law_parts(xp, strategy)
  states = tuple(hebi.zero_state(xp, (1,)) for _ in range(3))
  q = v = force = xp.zeros(1)
  pwms, forces = [], []
  for k in range(int(T_END / DT)):
    qt, vt, et = (xp.asarray([c]) for c in commands(k, strategy))
    p, states = pwm_fn((strategy,), loops, scales, states, (qt, vt, et), (q, v, force), DT)
    force = torque_fn(p, v, motor)
    pwms.append(float(p[0]))
    forces.append(float(force[0]))
    v = v + force / INERTIA * DT
    q = q + v * DT
  return np.array(pwms), np.array(forces)


@pytest.mark.parametrize("strategy", [1, 2, 3, 4])
def test_law_is_hebis_plugin(strategy):
  """numpy, float64: each strategy's PWM and force over 2 s within 1e-6 relative of the plugin
  (the same operations in the same order: the measured difference is ~1e-15; 1e-6 is the
  issue's bound, which a wrong sign, scale or ordering of any term breaks by orders of magnitude)."""
  pwm_o, f_o = run_oracle(strategy)
  assert np.abs(pwm_o).max() < 0.99  # the plugin's thermal limit (0.992 cold) never bites
  assert np.abs(pwm_o).max() > 0.01  # and the motion exercises the controller
  pwm_l, f_l = run_law(np, strategy, lambda *a: hebi.pwm(np, *a), lambda *a: hebi.motor_torque(np, *a))
  scale = np.abs(f_o).max()
  np.testing.assert_allclose(pwm_l, pwm_o, rtol=1e-6, atol=1e-6 * np.abs(pwm_o).max())
  np.testing.assert_allclose(f_l, f_o, rtol=1e-6, atol=1e-6 * scale)


@pytest.mark.parametrize("strategy", [2, 4])
def test_jax_law_is_hebis_plugin(strategy):
  """The same law under jax.numpy (float64 in this test: float32's 6e-8 epsilon, amplified by
  the loop over 2000 ticks, would not show a 1e-6 agreement that float64 does)."""
  import jax
  import jax.numpy as jnp

  with jax.enable_x64(True):
    pwm_o, f_o = run_oracle(strategy)

    def pwm_fn(st, loops, scales, states, targets, fb, dt):
      return hebi.pwm(jnp, st, loops, scales, states, targets, fb, dt)

    pwm_l, f_l = run_law(jnp, strategy, pwm_fn, lambda *a: hebi.motor_torque(jnp, *a))
  np.testing.assert_allclose(pwm_l, pwm_o, rtol=1e-6, atol=1e-6 * np.abs(pwm_o).max())
  np.testing.assert_allclose(f_l, f_o, rtol=1e-6, atol=1e-6 * np.abs(f_o).max())


def test_velocity_ff_is_the_plugins():
  """The law's velocity feed-forward scale with the SI back-EMF constant, 60 / (2 pi K_s), is the
  plugin's getVelocityFF: the PWM whose back-EMF cancels the target speed."""
  m = hebi.Motor(voltage=48.0, gear=GEAR_X8_16, k_e=60 / (2 * math.pi * 1360), resistance=3.19, k_t=0.00626,
                 efficiency=0.65)
  assert hebi.ff_scales(m)[1] == pytest.approx(velocity_ff(GEAR_X8_16, True), rel=1e-12)


def test_output_limits_and_lowpass():
  """The gains file's fields beyond the plugin, against a hand computation: an output clipped
  to max_output, then y = a x + (1 - a) y_prev; d_on_error 0 differentiates -feedback."""
  one = lambda x: np.array([x])
  g = hebi.Loop(kp=one(10.0), ki=one(0.0), kd=one(1.0), feed_forward=one(0.0), min_output=one(-2.0),
                max_output=one(2.0), output_lowpass=one(0.5), d_on_error=one(0.0))
  s = hebi.PidState(prev=np.array([-0.1]), elapsed=np.array([0.0]), out=np.array([1.0]))
  out, s2 = hebi.pid(np, g, 1.0, np.array([0.5]), np.array([0.2]), s, 0.01)
  # raw = 10 * 0.3 + 1 * (-0.2 - -0.1) / 0.01 = 3 - 10 = -7 -> clipped -2 -> 0.5 * -2 + 0.5 * 1
  assert out[0] == pytest.approx(-0.5)
  assert s2.prev[0] == pytest.approx(-0.2) and s2.elapsed[0] == pytest.approx(0.3)


def test_strategy4_holds_a_load_at_kp():
  """The realistic drive (`control_step`: spring, motor side, the SI motor law) under strategy 4
  holding a link against a constant 5 Nm load: P only, so at rest the spring carries the load and
  the position error is load / kp (the effort loop's feed-forward is the motor law's inverse, so
  the PWM gives the effort target exactly at rest): the analytic equilibrium, to 0.5 %."""
  xp = np
  inf = float("inf")
  one = lambda x: np.array([float(x)])
  mk = lambda kp, kd, ff: hebi.Loop(one(kp), one(0), one(kd), one(ff), one(-inf), one(inf), one(1), one(1))
  kp = 30.0
  loops = (mk(kp, 0.5, 0), mk(0.03, 0, 1), mk(0.1, 0.0, 1))
  motor = hebi.Motor(one(24.0), one(762.22), one(60 / (2 * math.pi * 1360)), one(3.19), one(0.00626), one(0.65))
  d = hebi.Drive(strategy=(4,), loops=loops, scales=hebi.ff_scales(motor), motor=motor, k0=one(50.0), c=one(0.0),
                 b=one(0.14), J_m=one(0.04), lsb=one(0.0), a_v=one(1 - math.exp(-2 * math.pi * 50 * 1e-3)), ticks=2,
                 substeps=4)
  s = hebi.init(xp, one(0.0))
  q = v = one(0.0)
  load, I, dt = 5.0, 0.12, 2e-3
  for _ in range(3000):  # 6 s
    tau, sat, s = hebi.control_step(xp, d, s, (one(0), one(0), one(0)), (q, v), 0.0, dt, lambda x, lsb: x)
    v = v + (tau - load) / I * dt
    q = q + v * dt
  assert abs(v[0]) < 1e-4
  assert -q[0] == pytest.approx(load / kp, rel=5e-3)


# ---- the whole arm: the law's module against a rotor joint in C MuJoCo ------------------------------


class Module:
  """HEBI's plugin cascade (`Joint.compute_pwm`'s strategy 4, `PidController`, `generate_force`)
  with the drives file's constants (drives.toml [HEBI-SIM]: 24 V, the SI back-EMF constant, the
  effort feed-forward as the motor law's inverse) for `reference.series_elastic_closed_loop`."""

  def __init__(self, tab, kp, ki, kd):
    self.V, self.N, self.R = tab["voltage"], tab["gear_ratio"], tab["terminal_resistance"]
    self.kt, self.eta = tab["torque_constant"], tab["efficiency"]
    self.ke = 60.0 / (2 * math.pi * tab["speed_constant"])
    vel, eff = tab["loops"]["velocity"], tab["loops"]["effort"]
    self.position = PidController(1.0, kp, ki, kd, 0.0)
    self.velocity = PidController(self.N * self.ke / self.V, vel["kp"], vel["ki"], vel["kd"], vel["feed_forward"])
    self.effort = PidController(self.R / (self.N * self.V * self.kt * self.eta), eff["kp"], eff["ki"], eff["kd"],
                                eff["feed_forward"])

  def pwm(self, q_t, v_t, q, v, effort, dt, e_t=0.0):  # strategy 4, effort command e_t
    p = self.position.update(q_t, q, dt)
    e = clip(self.effort.update(e_t + p, effort, dt), MIN_PWM, MAX_PWM)
    w = clip(self.velocity.update(v_t, v, dt), MIN_PWM, MAX_PWM)
    return clip(w + e, MIN_PWM, MAX_PWM)

  def torque(self, pwm, omega):
    if pwm == 0:
      return 0.0
    return ((pwm * self.V - omega * self.N * self.ke) / self.R) * self.kt * self.N * self.eta


@pytest.fixture(scope="module")
def smooth_hebi_arm(tmp_path_factory):
  """The thesis arm as shipped (J1/J2 on HEBI's cascade) with encoders that do not round or add
  noise (the oracle reads the exact position)."""
  import dataclasses
  import re
  from pathlib import Path

  from pidtune.robots import apple_arm
  from pidtune.robots.arm import build_arm

  txt = (Path(apple_arm.__file__).parent / "drives.toml").read_text()
  txt = re.sub(r"counts_per_unit = [0-9.]+", "counts_per_unit = 1e12", txt)
  txt = re.sub(r"noise_counts = [0-9.]+", "noise_counts = 0.0", txt)
  p = tmp_path_factory.mktemp("drives") / "drives.toml"
  p.write_text(txt)
  return build_arm(dataclasses.replace(apple_arm.robot(), drives=p), 0.002)


@pytest.mark.parametrize("gains", [[[15.0, 0.0, 1.0], [30.0, 0.0, 1.0]], [[60.0, 0.002, 0.0], [60.0, 0.002, 0.0]]])
def test_the_module_on_the_arm_matches_a_rotor_joint_in_c_mujoco(smooth_hebi_arm, gains):
  """3 s of the thesis motion: the law (the module's 2 ticks x 4 Euler steps per 2 ms period, the
  link extrapolated inside it) against C MuJoCo with a rotor joint per module at 0.25 ms and the
  plugin's cascade every 1 ms tick on the exact state (`reference.series_elastic_closed_loop`).
  Bound: 2.5e-3 rad, the torque-loop drive's bound against the same oracle (tests/sim/test_spring.py:
  the link's 2 ms Euler step, which every pidtune rollout has). Measured 1.3e-4 rad (baseline
  gains) and 6.2e-4 rad (60, 0.002, 0), against tracking errors of 0.054 and 0.026 rad (an order
  larger: asserted)."""
  from pidtune import settings as S
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.sim.reference import closed_loop, series_elastic_closed_loop
  from pidtune.sim.trajectory import plan

  arm = smooth_hebi_arm
  sim = S.SimSettings(plant="realistic")
  traj = plan(arm, AA.THESIS_APPLE)
  qc, vc = traj.q_cmd[0][:1500], traj.v_cmd[0][:1500]
  tuned = [arm.index("J1"), arm.index("J2")]
  g = np.array(arm.default_gains)
  g[tuned] = gains
  dr = arm.robot.load_drives()
  modules = {i: Module(dr.hebi[i], *g[i]) for i in tuned}
  law_q = closed_loop(arm, sim, g, qc, vc)["q"][:, tuned]
  oracle = series_elastic_closed_loop(arm, sim, g, qc, vc, fine_dt=0.25e-3, modules=modules)[:, tuned]
  gap = np.max(np.abs(law_q - oracle))
  print("max |law - oracle| rad", gap, "max tracking error", np.max(np.abs(oracle - qc[:, tuned])))
  assert gap < 2.5e-3
  assert np.max(np.abs(oracle - qc[:, tuned])) > 10 * gap


@pytest.fixture(scope="module")
def wall_hebi_arm(smooth_hebi_arm, tmp_path_factory):
  """`smooth_hebi_arm` mounted on a wall: gravity along -y, so the shoulder and the elbow (vertical
  axes on the thesis arm, where gravity puts no torque on them) lift their links."""
  import dataclasses
  from pathlib import Path

  from pidtune.robots.arm import build_arm

  robot = smooth_hebi_arm.robot
  xml = Path(robot.mjcf).read_text()
  assert 'gravity="0 0 -9.81"' in xml
  p = tmp_path_factory.mktemp("wall") / Path(robot.mjcf).name
  p.write_text(xml.replace('gravity="0 0 -9.81"', 'gravity="0 -9.81 0"'))
  return build_arm(dataclasses.replace(robot, mjcf=p), 0.002)


def test_the_gravity_term_is_the_modules_effort_command(wall_hebi_arm):
  """`--terms gravity` on a HEBI joint: the model's gravity torque at the commanded pose is the
  effort command the host sends with the position and velocity set-points (HEBI's Arm API sends
  its gravity compensation so: hebi-cpp-api's `GravityCompensationEffort` plugin), through the
  bus, into strategy 4's effort target. Oracle: the plugin's cascade (`Module`) on a rotor joint in
  C MuJoCo, given the effort command from `mj_forward`'s bias force at each command (zero
  velocity, the nominal model); 3 s of the thesis motion with P-only position gains (the steady
  gravity error is all the feed-forward can take away). Bound 2.5e-3 rad, as the test above; and
  the feed-forward must matter: J1's worst tracking error with it at most half of without
  (measured below). The thesis arm's J1 and J2 turn about vertical axes (no gravity torque), so
  the arm is mounted on a wall here (`wall_hebi_arm`)."""
  import mujoco

  from pidtune import settings as S
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.sim.reference import Options, closed_loop, series_elastic_closed_loop
  from pidtune.sim.trajectory import plan

  arm = wall_hebi_arm
  sim = S.SimSettings(plant="realistic", terms=("gravity",))
  traj = plan(arm, AA.THESIS_APPLE)
  qc, vc = traj.q_cmd[0][:1500], traj.v_cmd[0][:1500]
  tuned = [arm.index("J1"), arm.index("J2")]
  g = np.array(arm.default_gains)
  g[tuned] = [[15.0, 0.0, 0.0], [30.0, 0.0, 0.0]]
  dr = arm.robot.load_drives()
  m = arm.model
  d = mujoco.MjData(m)
  mujoco.mj_resetDataKeyframe(m, d, m.key(arm.robot.home).id)
  ff = np.zeros_like(qc)
  for k in range(len(qc)):
    d.qpos[arm.qpos_adr] = qc[k]
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    ff[k, tuned] = d.qfrc_bias[arm.dof_adr[tuned]]
  law_q = closed_loop(arm, sim, g, qc, vc, opts=Options(tuned=tuned))["q"][:, tuned]
  modules = {i: Module(dr.hebi[i], *g[i]) for i in tuned}
  oracle = series_elastic_closed_loop(arm, sim, g, qc, vc, fine_dt=0.25e-3, modules=modules, effort_ff=ff)[:, tuned]
  modules = {i: Module(dr.hebi[i], *g[i]) for i in tuned}
  without = series_elastic_closed_loop(arm, sim, g, qc, vc, fine_dt=0.25e-3, modules=modules)[:, tuned]
  gap = np.max(np.abs(law_q - oracle))
  err_ff, err_0 = (np.max(np.abs(x - qc[:, tuned]), axis=0) for x in (oracle, without))
  print("max |law - oracle| rad", gap, "worst error with / without the feed-forward", err_ff, err_0)
  assert gap < 2.5e-3
  assert err_ff[0] < 0.5 * err_0[0]
