"""The host controller kinds beside HEBI's module cascade (tests/sim/test_hebi.py), each on a test
arm (tests/robots/three_link): the JTC's PID on a velocity command interface into the drive's own
velocity loop (velocity.toml), and on the effort interface of stiff torque-source drives (torque.toml).

The velocity kind's oracle is a plain loop written here from the definitions, not from pidtune's
step: ros2_controllers' JTC law u = k_ff v* + k_p e + k_i sum(e dt) + k_d (v* - v) (its userdoc,
`gains`) with `u` the velocity command clamped at the hardware's velocity bound, one control period
of bus each way, the drive's PI on its own velocity estimate, its torque lag and speed-torque line
(velocity_drives.toml's header), stepped by the same C MuJoCo model as `pidtune.sim.reference`.
"""

import json
import sys
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from pidtune import cli, settings as S
from pidtune.export import read
from pidtune.robots.arm import build_arm
from pidtune.robots.drives import load_drives
from pidtune.robots.robot import load_robot
from pidtune.sim import reference

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

ARM = Path(__file__).resolve().parents[1] / "robots" / "three_link"
GATE = ["--gate-targets", "2", "--gate-plants", "2"]


def _oracle(arm, m, drv, gains, q_cmd, v_cmd, sim, own_estimate=True):
  """The loop from the definitions above: numpy and `mujoco.mj_step`, no pidtune law.
  `own_estimate` False: the mutation of a drive reading the host's delayed velocity."""
  d = mujoco.MjData(m)
  mujoco.mj_resetDataKeyframe(m, d, m.key(arm.robot.home).id)
  mujoco.mj_forward(m, d)
  dt, J = sim.ctrl_dt, len(arm.names)
  lsb = 1.0 / np.array([drv[n]["counts_per_unit"] for n in arm.names])
  a_v = 1 - np.exp(-2 * np.pi * np.array([drv[n]["velocity_cutoff"] for n in arm.names]) * dt)
  a_t = 1 - np.exp(-2 * np.pi * np.array([drv[n]["torque_bandwidth"] for n in arm.names]) * dt)
  w0 = np.array([drv[n]["no_load_speed"] for n in arm.names])
  vel = {i: drv[n]["velocity"] for i, n in enumerate(arm.names) if "velocity" in drv[n]}
  t_max, clamp = arm.torque_limit, sim.pid.clamp_array(arm)
  q0 = d.qpos[arm.qpos_adr].copy()
  q_s = lsb * np.round(q0 / lsb)
  v_s = np.zeros(J)
  read_q, read_v = q_s.copy(), np.zeros(J)  # what the host got last period (one period of bus)
  sent = np.zeros(J)  # the host's command on the bus
  i_term, vi, tau = np.zeros(J), np.zeros(J), np.zeros(J)
  qs = []
  for k in range(len(q_cmd)):
    q, v = d.qpos[arm.qpos_adr].copy(), d.qvel[arm.dof_adr].copy()
    qs.append(q)
    q_new = lsb * np.round(q / lsb)
    v_s = v_s + a_v * ((q_new - q_s) / dt - v_s)
    q_s = q_new
    host_q, host_v = read_q, read_v  # sensed one period ago
    read_q, read_v = q_s.copy(), v_s.copy()
    e = q_cmd[k] - host_q
    u = np.empty(J)
    for i in range(J):  # the JTC's Pid (legacy: integrate, clamp the term, then the command)
      i_term[i] = np.clip(i_term[i] + gains[i, 1] * e[i] * dt, -clamp[i], clamp[i])
      lim = vel[i]["limit"] if i in vel else t_max[i]
      u[i] = np.clip(gains[i, 0] * e[i] + i_term[i] + gains[i, 2] * (v_cmd[k, i] - host_v[i]), -lim, lim)
    arrived, sent = sent, u  # the command of one period ago reaches the drive
    cmd = arrived.copy()
    for i, t in vel.items():  # the drive's velocity PI on its own, undelayed estimate
      ev = arrived[i] - (v_s[i] if own_estimate else host_v[i])
      vi[i] = np.clip(vi[i] + t["ki"] * ev * dt, -t_max[i], t_max[i])
      cmd[i] = t["kp"] * ev + vi[i]
    tau = tau + a_t * (cmd - tau)
    hi = t_max * np.clip(1 - np.maximum(v, 0) / w0, 0, 1)
    lo = -t_max * np.clip(1 - np.maximum(-v, 0) / w0, 0, 1)
    tau = np.clip(tau, lo, hi)
    d.ctrl[arm.act_id] = tau
    d.qfrc_applied[:] = 0.0
    d.qfrc_applied[arm.dof_adr] = -arm.friction * np.tanh(v / sim.friction_velocity)
    for _ in range(sim.substeps):
      mujoco.mj_step(m, d)
  return np.array(qs)


def test_velocity_interface_matches_the_jtc_and_drive_written_from_their_definitions():
  """pidtune's C loop (`reference.closed_loop`, the step every engine shares) against the oracle
  above on the velocity arm (yaw, pitch on velocity; elbow on effort), 1.2 s of a sine. Tolerance
  1e-9 rad: both are float64 with the same model and mj_step; only the order of a few float
  operations differs (measured: equal to the last bits)."""
  robot = load_robot(ARM / "velocity.toml")
  arm = build_arm(robot, 0.002)
  sim = S.SimSettings(plant="realistic")
  drv = {d["name"]: d for d in tomllib.loads((ARM / "velocity_drives.toml").read_text())["drive"]}
  T = 600
  t = np.arange(T) * sim.ctrl_dt
  home = arm.model.key_qpos[0][arm.qpos_adr]
  q_cmd = home + 0.3 * np.sin(2 * np.pi * 0.8 * t)[:, None] * np.array([1.0, 0.5, 0.7])
  v_cmd = 0.3 * 2 * np.pi * 0.8 * np.cos(2 * np.pi * 0.8 * t)[:, None] * np.array([1.0, 0.5, 0.7])
  gains = np.array([[25.0, 2.0, 0.1], [30.0, 4.0, 0.0], [40.0, 0.0, 1.0]])
  m, _, _, _ = reference.plant_setup(arm, sim)
  want = _oracle(arm, m, drv, gains, q_cmd, v_cmd, sim)
  got = reference.closed_loop(arm, sim, gains, q_cmd, v_cmd)["q"]
  assert np.abs(want - home).max() > 0.1  # the arm moved
  np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
  # a mutation: the drive reading the host's delayed velocity instead of its own is caught
  wrong = _oracle(arm, m, drv, gains, q_cmd, v_cmd, sim, own_estimate=False)
  assert np.abs(wrong - got).max() > 1e-6


def test_velocity_kind_exports_two_controllers_and_reads_back_bit_for_bit(tmp_path, capsys):
  """The velocity arm's gains, gated on its realistic plant: one JTC per command interface, each
  checked against the JTC's definition (`check_params`); the velocity JTC's u_clamp is the velocity
  bound; `evaluate --gains-file` gives the very reward of `--gains` (the MJX rollout of the kind)."""
  flags = ["--robot", str(ARM / "velocity.toml"), "--task", str(ARM / "reach.toml"), "--plant", "realistic",
           "--gains=yaw=25,2,0.1", "--gains=pitch=30,4,0", "--gains=elbow=40,0,1"]
  out = tmp_path / "arm.yaml"
  assert cli.main(["export", *flags, "--format", "ros2", "--out", str(out), *GATE, "--force"]) == 0
  printed = capsys.readouterr().out
  assert "drive at its motor's line" in printed and "reported" in printed
  rep = json.loads(Path(f"{out}.gate.json").read_text())
  assert "apples" not in rep and len(rep["reported"]) == 3  # joint targets: no apple to name
  import yaml

  doc = yaml.safe_load(out.read_text())
  eff, vel = (doc[n]["ros__parameters"] for n in ("joint_trajectory_controller", "joint_trajectory_controller_velocity"))
  assert eff["command_interfaces"] == ["effort"] and eff["joints"] == ["elbow"]
  assert vel["command_interfaces"] == ["velocity"] and vel["joints"] == ["yaw", "pitch"]
  assert vel["gains"]["yaw"]["p"] == 25.0 and vel["gains"]["yaw"]["u_clamp_max"] == 3.0
  assert eff["gains"]["elbow"]["u_clamp_max"] == 5.0
  assert set(doc["controller_manager"]["ros__parameters"]) >= {"joint_trajectory_controller_velocity"}
  gf = read(out)
  assert gf.gains(["yaw", "pitch", "elbow"]).tolist() == [[25, 2, 0.1], [30, 4, 0], [40, 0, 1]]
  assert cli.main(["evaluate", "--json", *flags]) == 0
  direct = json.loads(capsys.readouterr().out)
  assert cli.main(["evaluate", "--json", "--gains-file", str(out)]) == 0
  assert json.loads(capsys.readouterr().out)["reward"] == direct["reward"]
  # the velocity controller's interface edited to effort: refused, not converted
  bad = out.read_text().replace("    command_interfaces:\n    - velocity\n", "    command_interfaces:\n    - effort\n")
  (tmp_path / "bad.yaml").write_text(bad)
  with pytest.raises(Exception, match="simulated on the velocity interface"):
    read(tmp_path / "bad.yaml")
  # and a HEBI file for host-tuned velocity gains: refused in one line
  assert cli.main(["export", *flags, "--format", "hebi", "--out", str(tmp_path / "h.xml"), *GATE]) == 2
  assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_torque_source_kind_exports_one_effort_controller(tmp_path, capsys):
  """The stiff torque-source arm (torque.toml): the host PID on the effort interface through the
  drive's lag; one JTC, effort, the gains as given."""
  flags = ["--robot", str(ARM / "torque.toml"), "--task", str(ARM / "reach.toml"), "--plant", "realistic"]
  out = tmp_path / "arm.yaml"
  assert cli.main(["export", *flags, "--gains=yaw=30,0,1", "--format", "ros2", "--out", str(out), *GATE,
                   "--force"]) == 0
  capsys.readouterr()
  import yaml

  doc = yaml.safe_load(out.read_text())
  blocks = [k for k in doc if k != "controller_manager"]
  assert blocks == ["joint_trajectory_controller"]
  p = doc["joint_trajectory_controller"]["ros__parameters"]
  assert p["command_interfaces"] == ["effort"] and p["gains"]["yaw"]["p"] == 30.0


@pytest.mark.parametrize("edit, says", [
    ("limit = 3.0\n", "velocity must be a table of exactly kp, ki, limit"),
    ("kp = 12.3\n", "velocity must be a table of exactly kp, ki, limit"),
])
def test_velocity_table_errors_are_one_line(tmp_path, edit, says):
  txt = (ARM / "velocity_drives.toml").read_text().replace(edit, "", 1)
  p = tmp_path / "d.toml"
  p.write_text(txt)
  with pytest.raises(ValueError, match=says):
    load_drives(p, ["yaw", "pitch", "elbow"])


def test_velocity_table_on_a_spring_drive_is_refused(tmp_path):
  txt = (ARM / "velocity_drives.toml").read_text().replace(
      "\n[drive.velocity]\n", "spring_stiffness = 50.0\nspring_stiffness_full = 60.0\nspring_damping = 0.1\n"
      "peak_torque = 10.0\ntorque_loop_damping = 1.0\n\n[drive.velocity]\n", 1)
  p = tmp_path / "d.toml"
  p.write_text(txt)
  with pytest.raises(ValueError, match="is for a stiff drive"):
    load_drives(p, ["yaw", "pitch", "elbow"])
