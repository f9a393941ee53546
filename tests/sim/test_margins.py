"""The margins (`pidtune.sim.margins`) against oracles from outside it: the link against MuJoCo's own
step, the linearised loop against a transfer function written by hand from the law's equations
(pidtune.sim.law's docstring) in python-control, the margins against python-control's
`stability_margins` on that transfer function, and their verdict against the nonlinear rollout
(`reference.closed_loop`, C MuJoCo): a loop the margins call unstable keeps oscillating, one with
30 deg or more settles; a delay past the delay margin turns a stable loop into an oscillating one.

The toy joint: the three-link test arm's yaw (tests/robots/three_link, vertical axis: no gravity
stiffness), on its stiff torque drives (the host PID on the effort interface, 1 + 1 periods of
delay, a 100 Hz torque lag, a 50 Hz velocity filter)."""

import copy
import dataclasses
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest

from pidtune import settings as S
from pidtune.robots.robot import load_robot
from pidtune.sim import law, margins as MG
from pidtune.sim.plant import PlantParams
from pidtune.sim.reference import closed_loop

control = pytest.importorskip("control")

ROBOT = Path(__file__).parents[1] / "robots" / "three_link" / "torque.toml"
#: (Kp, Ki, Kd) on the yaw: margins from 55 deg down to below 0 (measured on this plant)
SETS = [(30.0, 0.0, 1.0), (30.0, 5.0, 2.0), (100.0, 2.0, 0.5), (60.0, 0.0, 4.0), (150.0, 0.0, 0.2),
        (200.0, 0.0, 0.3)]


def _setup(plant):
  rob = load_robot(ROBOT)
  sim = S.SimSettings(plant=plant)
  arm = rob.load(sim.sim_dt)
  d = mujoco.MjData(arm.model)
  mujoco.mj_resetDataKeyframe(arm.model, d, arm.model.key(arm.robot.home).id)
  pose = d.qpos[arm.qpos_adr].copy()
  j = arm.index("yaw")
  G = np.repeat(sim.pid.gain_array(arm)[None], len(SETS), 0)
  G[:, j] = SETS
  return rob, sim, arm, pose, j, G


@pytest.fixture(scope="module")
def realistic():
  return _setup("realistic")


@pytest.fixture(scope="module")
def ideal():
  return _setup("ideal")


def test_the_link_is_mujocos_euler_step(realistic):
  """Phi, Gam against mj_step itself on the same model, the other joints held by a huge armature
  (1e12 kg m^2: their motion over a period is ~1e-12 of the joint's), from a 1e-6 rad, 1e-6 rad/s
  and 1e-6 Nm perturbation of rest at the pose: equal to 1e-6 relative (the pitch joint, whose
  gravity slope the finite difference holds to ~eps^2)."""
  rob, sim, arm, pose, _, _ = realistic
  j = arm.index("pitch")
  Phi, Gam = MG.link(MG.link_constants(arm, arm.model, pose), j, arm.model.opt.timestep, sim.substeps)
  m = copy.deepcopy(arm.model)
  dof = arm.dof_adr[j]
  for k in range(m.nv):
    if k != dof:
      m.dof_armature[k] = 1e12
  d = mujoco.MjData(m)

  def period(q, v, tau):
    mujoco.mj_resetDataKeyframe(m, d, m.key(arm.robot.home).id)
    d.qpos[arm.qpos_adr] = pose
    d.qpos[arm.qpos_adr[j]] += q
    d.qvel[:] = 0.0
    d.qvel[dof] = v
    d.ctrl[:] = 0.0
    d.qfrc_applied[:] = 0.0
    d.qfrc_applied[dof] = tau
    for _ in range(sim.substeps):
      mujoco.mj_step(m, d)
    return np.array([d.qpos[arm.qpos_adr[j]] - pose[j], d.qvel[dof]])

  eps = 1e-6
  x0 = period(0.0, 0.0, 0.0)
  got = np.stack([(period(eps, 0, 0) - x0) / eps, (period(0, eps, 0) - x0) / eps], axis=1)
  np.testing.assert_allclose(got, Phi, rtol=1e-5, atol=1e-9)
  np.testing.assert_allclose((period(0, 0, eps) - x0) / eps, Gam, rtol=1e-5, atol=1e-12)


def _hand(lin, sets, plant, rob, j, dt):
  """The loop gain written from the law's equations with python-control's transfer functions."""
  z = control.tf([1, 0], [1], dt)
  zi = 1 / z
  out = []
  # state space, where sums and products are exact (a sum of transfer functions multiplies their
  # denominators, and minreal's cancellation then errs by 1e-4 at low frequency)
  Pq = control.ss(lin.Phi[0], lin.Gam[0].reshape(2, 1), [[1, 0]], 0, dt)
  Pv = control.ss(lin.Phi[0], lin.Gam[0].reshape(2, 1), [[0, 1]], 0, dt)
  dr = rob.load_drives()
  for kp, ki, kd in sets:
    Ce = control.ss(kp + ki * dt / (1 - zi) if ki else control.tf([kp], [1], dt))  # legacy: I_k = I_k-1 + Ki e_k dt
    if plant == "ideal":  # the exact state read: u = Ce e - Kd v, broken at the torque
      out.append(Ce * Pq + kd * Pv)
      continue
    a_v = law.lowpass(np, dr.velocity_cutoff[j], dt)
    a_t = law.lowpass(np, dr.torque_bandwidth[j], dt)
    Fv = a_v * (1 - zi) / dt / (1 - (1 - a_v) * zi)  # the velocity estimate from the readings
    At = a_t / (1 - (1 - a_t) * zi)  # the drive's torque lag
    ds, da = int(dr.sensor_delay), int(dr.actuator_delay)
    out.append(control.ss(zi**(ds + da) * At) * (Ce + control.ss(kd * Fv)) * Pq)
  return out


@pytest.mark.parametrize("plant", ["realistic", "ideal"])
def test_the_loop_and_its_margins_against_python_control(plant, request):
  """The linearised loop's response equals the hand-written transfer function's to 1e-5 relative
  (the linearisation is exact: the law is linear at rest; measured 1e-9), and the margins python-control's
  `stability_margins` to 0.5 deg (the issue's bound; measured 1e-3 deg) and 0.05 dB."""
  rob, sim, arm, pose, j, G = request.getfixturevalue(plant)
  lin = MG.linear(MG.Loops(arm, sim, [j]), G, pose[None])[0][j][0]
  w = MG.frequencies(sim.ctrl_dt)
  L = MG.loop_gain(lin, w)[:, 0]
  mine = MG.from_response(L, w)
  for b, Lh in enumerate(_hand(lin, SETS, plant, rob, j, sim.ctrl_dt)):
    resp = np.squeeze(Lh(np.exp(1j * w * sim.ctrl_dt)))
    np.testing.assert_allclose(L[b], resp, rtol=1e-5, err_msg=str(SETS[b]))
    # python-control's margins of the hand-written loop's response on a 10x finer grid of its own
    # (its `stability_margins` on the state space falls back to an interpolated response of its
    # own choosing, which on these loops reports crossings where |L| is 0.7: checked, not used)
    wf = np.logspace(np.log10(w[0]), np.log10(w[-1]), 10 * len(w))
    frd = control.frd(np.squeeze(Lh(np.exp(1j * wf * sim.ctrl_dt))), wf)
    with warnings.catch_warnings():
      warnings.simplefilter("ignore", UserWarning)
      GM, PM, _, w180, wc, _ = control.stability_margins(frd, returnall=True)
    k = np.argmin(np.abs(PM))
    assert abs(mine["phase"][b] - PM[k]) < 0.5, (SETS[b], mine["phase"][b], PM)
    assert abs(mine["crossover"][b] - wc[k]) / wc[k] < 1e-3
    if GM.size:
      g = 20 * np.log10(GM[np.argmin(np.abs(np.log(GM)))])
      assert abs(mine["gain_db"][b] - g) < 0.05, (SETS[b], mine["gain_db"][b], g)
    else:
      assert not np.isfinite(mine["gain_db"][b])


def _oscillation(arm, sim, G, pose, j, params=None, T=1000):
  """The peak-to-peak of joint j's error over the last 0.6 s of a 0.05 rad step held for 2 s."""
  qc = np.repeat(pose[None], T, 0)
  qc[:, j] += 0.05
  out = [closed_loop(arm, sim, g, qc, np.zeros_like(qc), params=params) for g in G]
  return np.array([np.ptp(qc[-300:, j] - o["q"][-300:, j]) for o in out])


def test_the_rollout_agrees_in_sign(realistic):
  """Sets the margins call unstable (phase margin < 0, an eigenvalue outside the circle) keep an
  oscillation of over 40 % of the step two seconds on (the torque limit bounds it: a limit
  cycle); sets above 30 deg settle to under 2 % of it."""
  rob, sim, arm, pose, j, G = realistic
  m = MG.margins(arm, sim, G, ("yaw",), pose[None])
  p2p = _oscillation(arm, sim, G, pose, j) / 0.05
  assert (m.phase[:, 0] < 0).sum() >= 2 and (m.phase[:, 0] > 30).sum() >= 3, m.phase[:, 0]
  for b in range(len(SETS)):
    if m.phase[b, 0] < 0:
      assert not m.stable[b, 0] and p2p[b] > 0.4, (SETS[b], m.phase[b, 0], p2p[b])
    if m.phase[b, 0] > 30:
      assert m.stable[b, 0] and p2p[b] < 0.02, (SETS[b], m.phase[b, 0], p2p[b])


def test_the_step_response_is_the_rollouts(realistic):
  """The linear set-point step (`Response.step`, the figures `Margins.overshoot` / `settle`) against
  the nonlinear C rollout of the same 0.05 rad step, frictionless as the margins model it: on
  every set the margins call stable with 30 deg or more, the two curves agree to 3 % of the step at
  every period for 2 s (one encoder count of the drive, 1.5 mrad, is 3 % of the step: the rollout
  reads the rounded encoder, the linear loop does not), and so do the overshoots."""
  rob, sim, arm, pose, j, G = realistic
  nominal = PlantParams.nominal_realistic(arm.model, rob.load_drives(), arm)
  fr = dataclasses.replace(nominal, friction_scale=np.zeros_like(np.asarray(nominal.friction_scale, float)))
  m, r = MG.margins(arm, sim, G, ("yaw",), pose[None], params=fr, response=True)
  assert r.t[-1] == pytest.approx(MG.STEP_TIME) and (m.phase[:, 0] > 30).sum() >= 3
  step = 0.05
  qc = np.repeat(pose[None], len(r.t), 0)
  qc[:, j] += step
  for b in np.flatnonzero(m.phase[:, 0] > 30):
    y = (closed_loop(arm, sim, G[b], qc, np.zeros_like(qc), params=fr)["q"][:, j] - pose[j]) / step
    np.testing.assert_allclose(y, r.step["yaw"][b, 0], atol=0.03, err_msg=str(SETS[b]))
    assert abs(max(y.max() - 1, 0) - m.overshoot[b, 0]) < 0.03, (SETS[b], y.max(), m.overshoot[b, 0])
    assert np.isfinite(m.settle[b, 0]) and m.settle[b, 0] < MG.STEP_TIME
  assert np.all(np.isnan(m.overshoot[~m.stable[:, 0], 0]))


def test_margins_worst_over_plants_are_each_plants_worst(realistic):
  """Over a list of plants (the nominal and perturbed ones, of two delay structures: two compiled
  linearisations) each figure is the worst of the plants' own, taken one plant at a time."""
  rob, sim, arm, pose, j, G = realistic
  nominal = PlantParams.nominal_realistic(arm.model, rob.load_drives(), arm)
  heavy = dataclasses.replace(nominal, mass_scale=np.asarray(nominal.mass_scale, float) * 1.2)
  late = dataclasses.replace(nominal, sensor_delay=np.array(int(nominal.sensor_delay) + 2, np.int32))
  cache = {}
  both = MG.margins(arm, sim, G, ("yaw",), pose[None], params=[None, heavy, late], loops=cache)
  assert len(cache) == 2  # the nominal's structure (heavy shares it) and the later delay's
  each = [MG.margins(arm, sim, G, ("yaw",), pose[None], params=p) for p in (None, heavy, late)]
  np.testing.assert_allclose(both.phase, np.min([e.phase for e in each], 0), rtol=1e-9)
  np.testing.assert_allclose(both.delay, np.min([e.delay for e in each], 0), rtol=1e-9)
  np.testing.assert_array_equal(both.stable, np.all([e.stable for e in each], 0))
  assert np.any(each[2].phase < each[0].phase)  # the delay costs phase: the worst is not always the nominal


def test_a_plant_a_period_later_shares_the_nominals_linearisation_to_the_bit(realistic, monkeypatch):
  """The gate's perturbed latency (+-1 period) linearises on the nominal's compiled program (its
  delay lines `SPARE_LINES` longer, the delays arguments): one `Loops` for the nominal, a period
  less and a period more, and every figure equal to the bit to each plant's own `Loops` with lines
  exactly as long as its delays (the unread older entries of a line are no state of the loop)."""
  rob, sim, arm, pose, j, G = realistic
  nominal = PlantParams.nominal_realistic(arm.model, rob.load_drives(), arm)
  d = int(nominal.sensor_delay)
  plants = [None] + [dataclasses.replace(nominal, sensor_delay=np.array(d + k, np.int32)) for k in (-1, 1) if d + k >= 0]
  cache = {}
  shared = [MG.margins(arm, sim, G, ("yaw",), pose[None], params=p, loops=cache) for p in plants]
  assert len(cache) == 1
  monkeypatch.setattr(MG, "SPARE_LINES", 0)
  for p, m in zip(plants, shared):
    own = MG.margins(arm, sim, G, ("yaw",), pose[None], params=p)
    for k in ("phase", "gain_db", "delay", "crossover_hz", "bandwidth_hz", "stable"):
      np.testing.assert_array_equal(getattr(m, k), getattr(own, k), err_msg=k)
  assert np.all(shared[-1].phase < shared[0].phase)  # a period more costs phase: the delay is read


def test_a_candidate_met_again_is_computed_once_and_equal_to_the_bit(realistic):
  """The frequency response computes a controller once however often the batch and the poses repeat
  it (`controller_response`'s dedupe): a batch holding each gain set three times, at two poses
  (the yaw's loop is the same at both), gives each set's figures and curves exactly as the set
  alone does, and a repeated system's response is the undeduplicated computation's, bit for bit."""
  rob, sim, arm, pose, j, G = realistic
  poses = np.stack([pose, pose + 0.1])
  rep = np.concatenate([G, G[::-1], G])
  m, r = MG.margins(arm, sim, rep, ("yaw",), poses, response=True)
  for b in range(len(G)):
    one, r1 = MG.margins(arm, sim, G[b:b + 1], ("yaw",), poses, response=True)
    for at in (b, 2 * len(G) - 1 - b, 2 * len(G) + b):
      for k in ("phase", "gain_db", "delay", "crossover_hz", "bandwidth_hz", "stable"):
        np.testing.assert_array_equal(getattr(m, k)[at], getattr(one, k)[0], err_msg=f"{k} of set {b} at row {at}")
      # the step response is a time loop (`step_response`'s einsum over the batch, not deduplicated):
      # its sums' order follows the batch's size, so to float64 rounding
      np.testing.assert_allclose(m.overshoot[at], one.overshoot[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(r.L["yaw"][b], r1.L["yaw"][0])
  lin = MG.linear(MG.Loops(arm, sim, [j]), rep, poses)[0][j][0]
  z = np.exp(1j * MG.frequencies(sim.ctrl_dt) * sim.ctrl_dt)
  np.testing.assert_array_equal(MG.controller_response(lin.S_s, lin.S_u, lin.T_s, lin.T_u, z),
                                MG._controller_response(lin.S_s, lin.S_u, lin.T_s, lin.T_u, z))


def test_a_delay_past_the_delay_margin_destabilises(realistic):
  """(60, 0, 4): a 55 deg phase margin, a delay margin of ~37 ms (18 periods) on 1 + 1 periods of
  delay. Half the margin's periods more of sensor delay stay inside it (the margins: stable, about
  half the phase margin left; the rollout settles), two periods past it go outside (the margins:
  unstable, the phase margin negative; the rollout oscillates). A delay moves no gain crossover, so
  the delay margin predicts both exactly."""
  rob, sim, arm, pose, j, G = realistic
  g = G[3:4]
  dm = MG.margins(arm, sim, g, ("yaw",), pose[None]).delay[0, 0]
  periods = dm / sim.ctrl_dt
  assert 10 < periods < 30, periods
  nominal = PlantParams.nominal_realistic(arm.model, rob.load_drives(), arm)
  for extra, stable in ((int(periods / 2), True), (int(periods) + 2, False)):
    p = dataclasses.replace(nominal, sensor_delay=np.array(int(nominal.sensor_delay) + extra, np.int32))
    m = MG.margins(arm, sim, g, ("yaw",), pose[None], params=p)
    p2p = _oscillation(arm, sim, g, pose, j, params=p)[0] / 0.05
    assert bool(m.stable[0, 0]) is stable and bool(m.phase[0, 0] > 0) is stable, (extra, m.row(0))
    assert (p2p < 0.05) if stable else (p2p > 0.2), (extra, p2p)


def test_the_command_reports_each_joint_and_refuses_bad_flags(capsys, tmp_path):
  """`pidtune margins` on a robot file and task: the JSON's given set is the library's, the
  baseline beside it; `--plot` writes the Bode plot; a bad flag (or a plot file that exists) is
  one line, exit 2, before any JAX work."""
  import json

  from pidtune import cli

  task = str(ROBOT.parent / "reach.toml")
  args = ["margins", "--robot", str(ROBOT), "--task", task, "--plant", "realistic", "--gains", "yaw=60,0,4",
          "--joints", "yaw", "--poses", "2"]
  assert cli.main([*args, "--json"]) == 0
  out = json.loads(capsys.readouterr().out)
  assert out["break"] == "encoder" and out["poses"] == 4 and out["values"]["yaw"] == [60.0, 0.0, 4.0]
  assert 50 < out["gains"]["yaw"]["phase_margin_deg"] < 60 and out["gains"]["yaw"]["stable"]
  assert set(out["baseline"]) == {"yaw"} and out["plants"] == 1
  assert 0 <= out["gains"]["yaw"]["step_overshoot"] < 0.2 and 0 < out["gains"]["yaw"]["step_settle_s"] < 2
  assert cli.main([*args, "--json", "--plants", "2", "--seed", "3"]) == 0  # worst over the nominal and 2 more
  more = json.loads(capsys.readouterr().out)
  assert more["plants"] == 3 and more["gains"]["yaw"]["phase_margin_deg"] <= out["gains"]["yaw"]["phase_margin_deg"]
  png = tmp_path / "bode.png"
  assert cli.main([*args, "--plot", str(png)]) == 0
  assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"bode     {png}" in capsys.readouterr().out
  for bad, says in ((["--poses", "0"], "--poses 0"), (["--plants", "-1"], "--plants -1"),
                    (["--gains", "nope=1,2,3"], "unknown joint 'nope'"),
                    (["--plot", str(png)], "exists")):
    assert cli.main([*args, *bad]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err


def test_the_thesis_arms_modules_agree_in_sign_with_the_rollout():
  """The thesis arm's J1 / J2 (HEBI modules: the position loop on the module at 1 kHz, its
  velocity and effort loops, the series-elastic output, the motor's PWM law) at home: each joint
  whose margin is negative oscillates in the C rollout (over 20 % of a 0.02 rad step,
  peak-to-peak, two seconds on), each above 30 deg settles (under 10 %: the J2 encoder's one-count
  chatter is 2 % of the step). The rollout without Coulomb friction, as the margins model it: the
  drives' 0.4 / 0.3 Nm, smoothed over 0.01 rad/s, damp an oscillation of under one encoder count
  like a 40 Nm s/rad damper, and hold the 100,0,2 / 100,0,1 loop still (docs/margins.md)."""
  from pidtune.robots.apple_arm import load_arm

  sim = S.SimSettings(plant="realistic")
  arm = load_arm(sim_dt=sim.sim_dt)
  d = mujoco.MjData(arm.model)
  mujoco.mj_resetDataKeyframe(arm.model, d, arm.model.key(arm.robot.home).id)
  pose = d.qpos[arm.qpos_adr].copy()
  J1, J2 = arm.index("J1"), arm.index("J2")
  sets = [((15, 0, 1), (30, 0, 1)), ((676, 0.32, 47.6), (676, 0.32, 47.6)), ((100, 0, 2), (100, 0, 1))]
  G = np.repeat(sim.pid.gain_array(arm)[None], len(sets), 0)
  for b, (a, c) in enumerate(sets):
    G[b, J1], G[b, J2] = a, c
  m = MG.margins(arm, sim, G, ("J1", "J2"), pose[None])
  assert m.loaded.all()
  nominal = PlantParams.nominal_realistic(arm.model, arm.robot.load_drives(), arm)
  frictionless = dataclasses.replace(nominal, friction_scale=np.zeros_like(np.asarray(nominal.friction_scale, float)))
  T = 2000
  qc = np.repeat(pose[None], T, 0)
  qc[:, [J1, J2]] += 0.02
  checked = [0, 0]
  for b in range(len(sets)):
    out = closed_loop(arm, sim, G[b], qc, np.zeros_like(qc), params=frictionless)
    for i, j in enumerate((J1, J2)):
      p2p = np.ptp(qc[-300:, j] - out["q"][-300:, j]) / 0.02
      if m.phase[b, i] < 0:
        assert not m.stable[b, i] and p2p > 0.2, (sets[b], i, m.phase[b, i], p2p)
        checked[0] += 1
      if m.phase[b, i] > 30:
        assert m.stable[b, i] and p2p < 0.1, (sets[b], i, m.phase[b, i], p2p)
        checked[1] += 1
  assert checked[0] >= 3 and checked[1] >= 2, checked
