"""The series-elastic drive (`pidtune.sim.law.series_elastic`) against outside oracles: the
closed-form response of its torque loop with the link held, the sourced tangents of its spring,
and a C MuJoCo model with a rotor joint per drive at a finer step (`reference.series_elastic_closed_loop`)."""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from pidtune import settings as S
from pidtune.robots import apple_arm
from pidtune.robots.apple_arm import constants as AA
from pidtune.sim import law, step

DT = 0.002


def _held(u, k0, J_m, f, zeta, b=0.0, c=0.0, T=100, n=8, u_peak=1e9):
  """The drive's spring torque per control step with the link held at 0 (numpy)."""
  th, om, out = 0.0, 0.0, []
  for _ in range(T):
    sea = law.SeriesElastic(k0, c, b, J_m, 2 * np.pi * f, zeta, u_peak, 1e9)
    tau, _, th, om = law.series_elastic(np, sea, (th, om), u, 0.0, 0.0, DT, n)
    out.append(tau)
  return np.array(out)


def test_the_torque_loop_is_the_second_order_design_with_the_link_held():
  # X8-9's numbers (drives.toml), a linear spring, no spring damping: the spring torque follows a
  # step of u as the critically damped u (1 - (1 + w t) e^(-w t)) (the mean over each step here).
  u, k0, J_m, f = 0.5, 50.0, 0.04, 30.0
  tau = _held(u, k0, J_m, f, 1.0)
  w = 2 * np.pi * f
  t = np.linspace(0, 100 * DT, 100 * 64 + 1)
  exact = u * (1 - (1 + w * t) * np.exp(-w * t))
  mean = exact[:-1].reshape(100, 64).mean(1)  # the mean over each control step
  # Semi-implicit Euler at h = 0.25 ms (w h = 0.047), its left-point mean a quarter step early:
  # measured 3.6e-3 Nm (0.7 % of u) at most, on the rise.
  np.testing.assert_allclose(tau, mean, atol=1e-2 * u)
  assert abs(tau[-1] - u) < 1e-4 * u  # the loop's static gain is 1: the link gets the command


def test_the_spring_has_the_sourced_tangent_stiffness_at_rest_and_at_the_peak():
  k0, kf, tau_f = 50.0, 650.0, 38.0
  c = law.spring_cubic(k0, kf, tau_f)
  d_f = 3 * tau_f / (2 * k0 + kf)
  assert k0 * d_f + c * d_f**3 == pytest.approx(tau_f)
  assert k0 + 3 * c * d_f**2 == pytest.approx(kf)
  assert law.spring_cubic(k0, k0, tau_f) == 0.0


def test_eight_inner_steps_are_converged():
  # The claim of step.DRIVE_STEP: the mean spring torque against 4x finer steps, a J1 drive
  # saturating on its peak torque (the hardest case: bang-bang at the start): measured 0.75 % of u.
  a = _held(10.0, 50.0, 0.15, 30.0, 1.0, b=0.27, c=law.spring_cubic(50.0, 650.0, 38.0), n=8, u_peak=38.0)
  b = _held(10.0, 50.0, 0.15, 30.0, 1.0, b=0.27, c=law.spring_cubic(50.0, 650.0, 38.0), n=32, u_peak=38.0)
  assert np.max(np.abs(a - b)) < 1e-2 * 10.0
  # and the realistic plant integrates its drives in those 8 steps
  from pidtune.sim.plant import PlantParams

  arm = apple_arm.load_arm(sim_dt=DT)
  dr = arm.robot.load_drives()
  fields = step.drive_fields(np, arm, dr, DT, np.arange(len(arm.names)), PlantParams.nominal_realistic(arm.model, dr, arm))
  assert fields["hebi"].ticks * fields["hebi"].substeps == 8  # J1/J2 on HEBI's cascade: 2 ticks x 4 steps


@pytest.fixture(scope="module")
def smooth_arm(tmp_path_factory):
  """The thesis arm with encoders that do not round or add noise (the oracle's), its drives as shipped
  but J1/J2 on the host's PID into their torque loop (no `[drive.hebi]`: the law this file tests)."""
  from pidtune.robots.arm import build_arm

  from helpers import host_drives

  txt = host_drives((Path(apple_arm.__file__).parent / "drives.toml").read_text())
  txt = re.sub(r"counts_per_unit = [0-9.]+", "counts_per_unit = 1e12", txt)
  txt = re.sub(r"noise_counts = [0-9.]+", "noise_counts = 0.0", txt)
  p = tmp_path_factory.mktemp("drives") / "drives.toml"
  p.write_text(txt)
  return build_arm(dataclasses.replace(apple_arm.robot(), drives=p), DT)


@pytest.mark.parametrize("gains", [[[15.0, 0.0, 1.0], [30.0, 0.0, 1.0]], [[100.0, 0.5, 5.0], [100.0, 0.2, 2.0]]])
def test_the_two_mass_law_matches_a_rotor_joint_in_c_mujoco(smooth_arm, gains):
  from pidtune.sim.reference import closed_loop, series_elastic_closed_loop
  from pidtune.sim.trajectory import plan

  sim = S.SimSettings(plant="realistic")
  arm = smooth_arm
  traj = plan(arm, AA.THESIS_APPLE)
  qc, vc = traj.q_cmd[0][:1500], traj.v_cmd[0][:1500]
  tuned = [arm.index("J1"), arm.index("J2")]
  g = np.array(arm.default_gains)
  g[tuned] = gains
  law_q = closed_loop(arm, sim, g, qc, vc)["q"][:, tuned]
  oracle = series_elastic_closed_loop(arm, sim, g, qc, vc, fine_dt=0.25e-3)[:, tuned]
  finer = series_elastic_closed_loop(arm, sim, g, qc, vc, fine_dt=0.0625e-3)[:, tuned]
  # Measured (3 s of the thesis motion): the law at 2 ms parts from the 0.25 ms rotor joint by at
  # most 3.4e-4 / 1.7e-3 rad, of the order of the rotor joint's own change from 0.25 to 0.0625 ms
  # (3.6e-5 / 9.2e-4 rad): the link's 2 ms Euler step, which every pidtune rollout has. The
  # tracking error itself is 6 to 230 times larger.
  assert np.max(np.abs(law_q - oracle)) < 2.5e-3
  assert np.max(np.abs(law_q - oracle)) < 3 * np.max(np.abs(finer - oracle)) + 5e-4
  assert np.max(np.abs(qc[:, tuned] - oracle)) > 4e-3  # the motion is tracked, not trivially matched
