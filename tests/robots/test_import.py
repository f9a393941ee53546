"""`pidtune import`: published ROS 2 descriptions (tests/robots/published, copied from their public
repositories, meshes stripped, licences kept: its README) to robot directories pidtune reads, each
number checked against the description's own files (the YAML the xacro read its limits from, the
ros2_control tags, the controllers.yaml); bad inputs one line each, before any JAX work. No JAX in
these tests: the import is host-side."""

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from pidtune.files import InputError
from pidtune.robots import ros2
from pidtune.robots.robot import load_robot

PUB = Path(__file__).parent / "published"
UR, FR = PUB / "ur_description", PUB / "franka_description"
UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def _ur(out, **kw):
  st = ros2.ImportSettings(description=str(UR / "urdf/ur_mocked.urdf.xacro"), out=str(out),
                           xacro_args=("ur_type:=ur5e", "name:=ur5e"), packages=(f"ur_description={UR}",), **kw)
  return ros2.write(st)


def _fr3(out, **kw):
  st = ros2.ImportSettings(description=str(FR / "robots/fr3/fr3.urdf.xacro"), out=str(out),
                           xacro_args=("ros2_control:=true", "hand:=false"), packages=(f"franka_description={FR}",), **kw)
  return ros2.write(st)


def _fr3_with(tmp_path, params: str):
  """`(written, robot)`: the FR3 imported with franka_ros2's controllers.yaml and a second `/**:`
  block of its JTC's parameters `params` (YAML, from its `ros__parameters`), merged as ROS 2 merges them."""
  block = "".join(f"      {line}\n" for line in params.splitlines())
  c = tmp_path / "controllers.yaml"
  c.write_text((PUB / "fr3_ros_controllers.yaml").read_text()
               + "\n/**:\n  fr3_arm_controller:\n    ros__parameters:\n" + block)
  r = _fr3(tmp_path / "fr3", controllers=str(c))
  return r, load_robot(r["robot"])


def _degrees_yaml(path):
  """ur_description's YAML, its `!degrees` tag read as the xacro reads it (radians)."""
  loader = type("L", (yaml.SafeLoader,), {})
  loader.add_constructor("!degrees", lambda l, n: np.radians(float(l.construct_scalar(n))))
  return yaml.load(path.read_text(), Loader=loader)


@pytest.fixture(scope="module")
def ur5e(tmp_path_factory):
  return _ur(tmp_path_factory.mktemp("ur") / "ur5e")


def test_the_ur5e_imports_with_its_descriptions_own_figures(ur5e):
  """Oracles: config/ur5e/joint_limits.yaml (what the xacro read the URDF's limits from) for each
  torque limit and velocity (UR's manual figures, the file says), config/initial_positions.yaml for
  home, and the ros2_control tags (position and velocity command interfaces: the velocity one is
  pidtune's, a host PID whose output is the velocity command)."""
  lim = _degrees_yaml(UR / "config/ur5e/joint_limits.yaml")["joint_limits"]
  init = yaml.safe_load((UR / "config/initial_positions.yaml").read_text())
  assert ur5e["joints"] == {j: "velocity" for j in UR_JOINTS}
  robot = load_robot(ur5e["robot"])
  drives = robot.load_drives()
  arm = robot.load(0.002)
  for i, j in enumerate(robot.joints):
    L = lim[j.mjcf]
    assert j.tuned and j.torque_limit == pytest.approx(L["max_effort"])
    assert j.max_velocity == pytest.approx(ros2.SLOW * L["max_velocity"], rel=1e-3)  # 4 digits written
    assert drives.no_load_speed[i] == pytest.approx(L["max_velocity"], rel=1e-3)
    assert drives.velocity[i]["limit"] == pytest.approx(L["max_velocity"], rel=1e-3)
  m = arm.model
  q = m.key("home").qpos
  for j in UR_JOINTS:
    assert q[m.jnt_qposadr[m.joint(j).id]] == pytest.approx(init[j])
  assert m.nu == 6 and m.site("tool").id >= 0
  assert np.allclose(m.actuator_ctrlrange[:, 1], [lim[j]["max_effort"] for j in UR_JOINTS])
  assert robot.ros2_controller is None  # no controllers.yaml: the export's default name
  # wrist 3 turns the tool site about itself (no lever): the assumed tolerances, the others the site's
  assert [j.tolerance for j in robot.joints] == [None] * 5 + [(0.05, 0.01, 0.01)]


def test_the_fr3_takes_its_controllers_yaml_and_exports_under_its_name(tmp_path):
  """franka_ros2's own controllers.yaml (copied unchanged: two `/**:` keys, merged as ROS 2 reads
  them): the effort JTC's gains become the baseline (p, i, d, i_clamp) and its name the ros2
  export's, with its joints and its command interface; the torque limits are
  robots/fr3/joint_limits.yaml's. The export's text is `pidtune.export.dumps`', what
  `pidtune export` writes after its gate."""
  r = _fr3(tmp_path / "fr3", controllers=str(PUB / "fr3_ros_controllers.yaml"))
  # the file's two `/**:` blocks apart (PyYAML alone keeps the last): the manager's, the controller's
  both = yaml.safe_load((PUB / "fr3_ros_controllers.yaml").read_text().replace("/**", "manager", 1))
  gains = both["/**"]["fr3_arm_controller"]["ros__parameters"]["gains"]
  rate = both["manager"]["controller_manager"]["ros__parameters"]["update_rate"]
  lim = yaml.safe_load((FR / "robots/fr3/joint_limits.yaml").read_text())
  robot = load_robot(r["robot"])
  assert robot.ros2_controller == "fr3_arm_controller"
  # its controller_manager's update_rate: the period pidtune simulates, unless the flags give another
  assert robot.control_rate == rate == 1000
  from pidtune import settings as S
  from pidtune.problem import load_problem

  assert load_problem(robot=r["robot"], task=r["task"]).sim.ctrl_dt == 0.001
  assert load_problem(robot=r["robot"], task=r["task"], sim=S.SimSettings(ctrl_dt=0.004)).sim.ctrl_dt == 0.004
  for j in robot.joints:
    g = gains[j.mjcf]
    assert j.gains == (g["p"], g["i"], g["d"]) and j.i_clamp == g["i_clamp"]
    assert j.torque_limit == lim[j.mjcf.removeprefix("fr3_")]["limit"]["effort"]
    # no constraints in the file: the site's tolerances, but for joint 7, which turns the flange about itself
    assert j.tolerance == (None if j.mjcf != "fr3_joint7" else (*ros2.NO_LEVER_TOLERANCE, ros2.NO_LEVER_TOLERANCE[1]))
  # nor a goal time or stopped velocity: the gate's own (said in the file)
  assert robot.goal_time is None and robot.stopped_velocity is None
  text = Path(r["robot"]).read_text()
  assert "# goal_time: fr3_arm_controller's constraints.goal_time is unset (0)" in text
  assert "# stopped_velocity_tolerance: unset in fr3_arm_controller's constraints" in text
  from pidtune.export import dumps, gainset

  arm = robot.load(0.002)
  gf = gainset.from_arm(arm, {j.name: list(j.gains) for j in robot.joints}, {"plant": "realistic", "ctrl_dt": 0.002})
  out = yaml.safe_load(dumps(gf, "ros2"))
  p = out["fr3_arm_controller"]["ros__parameters"]
  assert p["joints"] == [j.mjcf for j in robot.joints] and p["command_interfaces"] == ["effort"]
  assert p["gains"]["fr3_joint5"]["p"] == 250.0
  assert out["controller_manager"]["ros__parameters"]["fr3_arm_controller"]["type"] == ros2.JTC_TYPE


def test_the_controllers_constraints_are_the_gates_tolerances(tmp_path):
  """A controllers.yaml with `constraints` (franka_ros2's with a trajectory and goal tolerance added
  for two joints, 0 for a third: the JTC's "not checked"): those two joints carry them in the robot
  file and the gate's tolerances take them (`feasibility.tolerances`), the third the site's."""
  r, robot = _fr3_with(tmp_path, "constraints:\n  goal_time: 0.5\n  stopped_velocity_tolerance: 0.02\n"
                                  "  fr3_joint1: {trajectory: 0.1, goal: 0.02}\n"
                                  "  fr3_joint2: {trajectory: 0.2, goal: 0.03}\n  fr3_joint3: {trajectory: 0.0, goal: 0.03}\n")
  assert robot.joint("fr3_joint1").gains == (600.0, 0.0, 30.0)  # the merged file kept the gains
  assert robot.joint("fr3_joint1").tolerance == (0.1, 0.02, 0.02)
  assert robot.joint("fr3_joint2").tolerance == (0.2, 0.03, 0.03)
  assert robot.joint("fr3_joint3").tolerance is None
  from pidtune import settings as S
  from pidtune.sim import feasibility

  arm = robot.load(0.002)
  joints = ("fr3_joint1", "fr3_joint2", "fr3_joint3")
  tol = feasibility.tolerances(arm, joints, S.GateLimits(), arm.model.key("home").qpos[None, arm.qpos_adr])
  assert tol.path[:2].tolist() == [0.1, 0.2] and tol.goal[:2].tolist() == [0.02, 0.03] and tol.how[2] == "site"
  # the controller's goal_time and stopped_velocity_tolerance (joint units): the gate's, and the ros2
  # file's constraints it writes (`Tolerances.record`)
  assert (robot.goal_time, robot.stopped_velocity) == (0.5, 0.02)
  assert (tol.goal_time, tol.stopped_velocity) == (0.5, 0.02)
  assert tol.record()["goal_time"] == 0.5 and tol.record()["stopped_velocity_tolerance"] == 0.02
  cli = feasibility.tolerances(arm, joints, S.GateLimits(joint_tolerances=(("fr3_joint1", 0.5, 0.4, 0.3),),
                                                         goal_time=0.3, site_stopped_velocity=0.0),
                               arm.model.key("home").qpos[None, arm.qpos_adr])
  assert cli.path[0] == 0.5  # --joint-tolerance beats the file
  assert (cli.goal_time, cli.stopped_velocity) == (0.3, 0.0)  # --goal-time, --site-stopped-velocity beat it too
  # the gate's hold at home must outlast the controller's goal time: one line naming the robot file
  with pytest.raises(ValueError, match=r"--gate-settle must exceed --goal-time: the goal \(0.5 s \(robot file .*robot.toml'"):
    S.GateSettings(settle=0.5).on_robot(robot)
  assert S.GateSettings(settle=0.6).on_robot(robot).limits.goal_time == 0.5
  assert S.GateSettings(settle=0.6, limits=S.GateLimits(goal_time=0.1)).on_robot(robot).limits.goal_time == 0.1
  # the training's constrained objective reads it as well
  from pidtune.problem import load_problem
  from pidtune.run.training import constraints

  p = load_problem(robot=r["robot"], task=r["task"], joints=list(joints),
                   traj=S.TrajectorySettings(settle_time=0.4))
  with pytest.raises(ValueError, match="holds the goal from goal_time 0.5 s"):
    constraints(p)
  assert constraints(p, S.GateLimits(goal_time=0.2))[0].goal_time == 0.2


def test_the_controllers_velocity_feed_forward_is_the_baseline_and_is_simulated(tmp_path):
  """A controllers.yaml whose JTC sets `gains.<joint>.ff_velocity_scale` (ros2_controllers'
  parameter file: the velocity feed-forward k_ff, default 0; franka_ros2's with two joints' added,
  one above its Kd's box): the robot file carries each, the term's baseline; a problem without the
  term is refused (it would simulate another loop than the one that runs); with it, a held joint's
  command carries its own k_ff v* (the JTC's law: u = clip(Kp e + I + Kd (v* - v)) + k_ff v*)."""
  r, robot = _fr3_with(tmp_path, "gains:\n  fr3_joint1: {ff_velocity_scale: 2.5}\n  fr3_joint2: {ff_velocity_scale: 1000.0}\n")
  j1, j2 = robot.joint("fr3_joint1"), robot.joint("fr3_joint2")
  assert j1.gains == (600.0, 0.0, 30.0) and j1.ff_velocity_scale == 2.5  # the merged file kept the gains
  assert j2.ff_velocity_scale == 1000.0 and j2.term_bounds("ff_velocity_scale") == (0.0, 1000.0)  # above Kd's 300
  assert robot.joint("fr3_joint3").ff_velocity_scale == 0.0
  from pidtune import settings as S
  from pidtune.problem import load_problem

  with pytest.raises((ValueError, InputError), match="give --terms ff_velocity_scale to simulate the loop that runs"):
    load_problem(robot=r["robot"], task=r["task"], joints=["fr3_joint3"])
  p = load_problem(robot=r["robot"], task=r["task"], joints=["fr3_joint3"],
                   sim=S.SimSettings(terms=("ff_velocity_scale",)))
  rows = p.simulator.default_gains  # [J, 4]: Kp, Ki, Kd, k_ff of every controlled joint
  assert rows[robot.names.index("fr3_joint1"), 3] == 2.5 and rows[robot.names.index("fr3_joint3"), 3] == 0.0
  from pidtune.sim import law, step

  terms = step.controller_terms(p.sim, p.simulator.arm, [robot.names.index("fr3_joint3")])
  J = len(robot.names)
  x = law.Track(q=np.zeros(J), v=np.zeros(J), q_cmd=np.zeros(J), v_cmd=np.full(J, 0.1))
  u, _ = law.pid(np, rows, law.Bounds(np.full(J, 1e9), np.full(J, 1e9)), np.zeros(J), x, 0.001, terms)
  want = rows[:, 2] * 0.1 + rows[:, 3] * 0.1  # Kd (v* - v) + k_ff v*, every joint, held ones too
  np.testing.assert_allclose(u, want, rtol=1e-12)
  # and the ros2 file of a tuned fr3_joint3 keeps the held joints' own k_ff as the JTC ran it
  from pidtune.export import dumps, gainset

  gf = gainset.from_arm(p.simulator.arm, {"fr3_joint3": [100.0, 0.0, 10.0, 0.3]}, {"plant": "realistic", "ctrl_dt": 0.001},
                        terms=("ff_velocity_scale",))
  out = yaml.safe_load(dumps(gf, "ros2"))["fr3_arm_controller"]["ros__parameters"]["gains"]
  assert [out[n].get("ff_velocity_scale", 0.0) for n in ("fr3_joint1", "fr3_joint2", "fr3_joint3", "fr3_joint4")] \
      == [2.5, 1000.0, 0.3, 0.0]


def _excluded(m) -> set:
  return {frozenset((m.body(int(x) >> 16).name, m.body(int(x) & 0xFFFF).name)) for x in m.exclude_signature}


def test_adjacent_links_and_the_srdfs_pairs_are_excluded_from_contact(ur5e, tmp_path):
  """A URDF's adjacent links touch by design, and MuJoCo filters a parent and its child but not a
  child of a body welded to the world: each joint's two links are excluded (the UR5e's base and
  shoulder). The FR3 with Franka's self-collision capsules (`with_sc:=true`): without its SRDF a
  pair the SRDF disables is within the probe's 1 cm at home, so contacts stay on; with it
  (`--srdf`, the xacro of franka_description) every `<disable_collisions>` pair of
  franka_arm.srdf.xacro is excluded, capsules on fixed child links included, and contacts go off."""
  import re

  from pidtune.problem import load_problem

  m = mujoco.MjModel.from_xml_path(ur5e["mjcf"])
  assert frozenset(("base_link_inertia", "shoulder_link")) in _excluded(m)
  kw = dict(xacro_args=("ros2_control:=true", "hand:=false", "with_sc:=true"))
  src = FR / "robots/fr3/fr3.urdf.xacro"
  common = dict(description=str(src), packages=(f"franka_description={FR}",), **kw)
  plain = ros2.write(ros2.ImportSettings(out=str(tmp_path / "a"), **common))
  assert any("contacts stay on" in n for n in load_problem(robot=plain["robot"], task=plain["task"]).notes)
  r = ros2.write(ros2.ImportSettings(out=str(tmp_path / "b"), srdf=str(FR / "robots/fr3/fr3.srdf.xacro"), **common))
  text = (FR / "robots/common/franka_arm.srdf.xacro").read_text()
  pairs = re.findall(r'disable_collisions link1="\$\{prefix\}(\w+)" link2="\$\{prefix\}(\w+)"', text)
  assert len(pairs) > 20
  ex = _excluded(mujoco.MjModel.from_xml_path(r["mjcf"]))
  assert all(frozenset((f"fr3_{a}", f"fr3_{b}")) in ex for a, b in pairs)
  assert frozenset(("fr3_link0_sc", "fr3_link2_sc")) in ex  # the capsules' fixed links, as their links
  assert any("contacts and the constraint solver are off" in n for n in load_problem(robot=r["robot"], task=r["task"]).notes)


BROKEN_XACRO = '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="x"><xacro:nosuch_macro/></robot>'
NO_LIMIT = ('<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
            '<child link="b"/></joint><ros2_control name="s" type="system"><joint name="j">'
            '<command_interface name="effort"/></joint></ros2_control></robot>')
NO_PARENT = NO_LIMIT.replace('<parent link="a"/>', '<parent link="nowhere"/>').replace(
    '<child link="b"/>', '<child link="b"/><limit effort="1" velocity="1" lower="-1" upper="1"/>')


@pytest.mark.parametrize("case,match", [
    ("broken_xacro", "xacro could not expand .*nosuch_macro"),
    ("no_package", "needs the package 'ur_description': give --package ur_description=PATH"),
    ("other_robot", "names joint\\(s\\) fr3_joint1, .* which the URDF does not have .*another robot"),
    ("no_limit", "joint 'j' has no <limit effort velocity>"),
    ("mujoco", "MuJoCo cannot compile the URDF"),
    ("bad_flag", "--xacro-arg takes NAME:=VALUE"),
    ("no_arg", "needs the xacro argument 'name': give --xacro-arg name:=VALUE"),
    ("other_srdf", "disables collisions of link\\(s\\) fr3_.* which the URDF does not have; is it the SRDF of another"),
])
def test_a_bad_input_is_one_line_and_writes_nothing(tmp_path, case, match):
  out = tmp_path / "out"
  kw = dict(description=str(UR / "urdf/ur_mocked.urdf.xacro"), out=str(out),
            xacro_args=("ur_type:=ur5e", "name:=ur5e"), packages=(f"ur_description={UR}",))
  if case == "broken_xacro":
    (tmp_path / "b.urdf.xacro").write_text(BROKEN_XACRO)
    kw.update(description=str(tmp_path / "b.urdf.xacro"))
  elif case == "no_package":
    kw.update(packages=())
  elif case == "other_robot":
    kw.update(controllers=str(PUB / "fr3_ros_controllers.yaml"))
  elif case in ("no_limit", "mujoco"):
    (tmp_path / "x.urdf").write_text(NO_LIMIT if case == "no_limit" else NO_PARENT)
    kw.update(description=str(tmp_path / "x.urdf"))
  elif case == "other_srdf":
    kw.update(srdf=str(FR / "robots/fr3/fr3.srdf.xacro"), packages=(f"ur_description={UR}", f"franka_description={FR}"))
  elif case == "no_arg":
    kw.update(xacro_args=("ur_type:=ur5e",))
  else:
    kw.update(xacro_args=("ur_type=ur5e",))
  with pytest.raises(InputError, match=match) as e:
    ros2.write(ros2.ImportSettings(**kw))
  assert "\n" not in str(e.value) and not out.exists()


def test_the_command_refuses_before_jax_and_ends_with_the_next_command(tmp_path):
  """The CLI: a missing package is one line on stderr, exit 2, JAX never imported; a good import
  ends with the files and the next command."""
  code = ("import sys; from pidtune.cli import main; rc = main(sys.argv[1:]); "
          "print('JAX', 'jax' in sys.modules); sys.exit(rc)")
  base = [sys.executable, "-c", code, "import", str(UR / "urdf/ur_mocked.urdf.xacro"), "--xacro-arg", "ur_type:=ur5e",
          "--xacro-arg", "name:=ur5e"]
  bad = subprocess.run(base + ["--out", str(tmp_path / "a")], capture_output=True, text=True)
  assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--package ur_description=PATH" in bad.stderr
  assert "JAX False" in bad.stdout and not (tmp_path / "a").exists()
  good = subprocess.run(base + ["--package", f"ur_description={UR}", "--out", str(tmp_path / "b")],
                        capture_output=True, text=True)
  assert good.returncode == 0, good.stderr
  # the UR5e's joints are on the velocity interface: the JTC's velocity feed-forward is a term to tune
  assert (f"pidtune tune --robot {tmp_path / 'b' / 'robot.toml'} --task {tmp_path / 'b' / 'task.toml'} --out gains.yaml "
          f"--terms ff_velocity_scale") in good.stdout
  assert "JAX False" in good.stdout
  m = mujoco.MjModel.from_xml_path(str(tmp_path / "b" / "ur5e.xml"))  # the written MJCF stands alone
  assert m.nkey == 1


HB = PUB / "hebi_description"
HEBI_ARGS = ("config_pkg:=hebi_description", "config_file:=config/arms/A-2085-06.cfg.yaml")
HEBI_JOINTS = ("J1_base", "J2_shoulder", "J3_elbow", "J4_wrist1", "J5_wrist2", "J6_wrist3")


def _hebi(out, **kw):
  st = ros2.ImportSettings(description=str(HB / "urdf/kits/ros2_control/A-2085-06.urdf.xacro"), out=str(out),
                           xacro_args=kw.pop("xacro_args", HEBI_ARGS), packages=(f"hebi_description={HB}",), **kw)
  return ros2.write(st)


def _gains_xml(path):
  """HEBI's gains file as columns: `{section: {field: [per module]}}` (read here with ElementTree)."""
  import xml.etree.ElementTree as ET

  root = ET.parse(path).getroot()
  out = {"control_strategy": [float(x) for x in root.findtext("control_strategy").split()]}
  for sec in ("position", "velocity", "effort"):
    out[sec] = {f.tag: [float(x) for x in f.text.split()] for f in root.find(sec)}
  return out


@pytest.fixture(scope="module")
def hebi_arm(tmp_path_factory):
  return _hebi(tmp_path_factory.mktemp("hebi") / "a2085")


def test_a_hebi_arm_imports_its_modules_own_cascade(hebi_arm):
  """hebi_description's A-2085-06 kit on hebi_hardware: the robot config the plugin's config_pkg /
  config_file name (as hebi_hardware resolves them), each module's type from the HRDF, its loops
  from the gains file (the oracle: that file's columns), the motor constants of HEBI's Gazebo plugin
  (the X8 ones against the thesis arm's drives file, transcribed separately from the same source),
  the URDF's effort limits as the peak torques. The wrist's last module, a light gripper on an
  X5-1, has a 563 Hz spring mode the realistic plant cannot integrate: held, said in a note."""
  from pidtune.robots import apple_arm

  assert hebi_arm["joints"] == {**{j: "hebi" for j in HEBI_JOINTS[:5]}, "J6_wrist3": "position"}
  assert any(n.startswith("J6_wrist3: held, not tuned: its spring's mode") and "563 Hz" in n for n in hebi_arm["notes"])
  assert hebi_arm["hebi_gravity"]  # the robot config enables GravityCompensationEffort
  robot = load_robot(hebi_arm["robot"])
  drives = robot.load_drives()
  xml = _gains_xml(HB / "config/arms/gains/A-2085-06.xml")
  types = ["X8-9", "X8-16", "X8-9", "X5-1", "X5-1"]  # the HRDF, in order
  thesis = {t["model"]: t for t in apple_arm.robot().load_drives().hebi if t}
  limits = {"X8-9": 20.0, "X8-16": 38.0, "X5-1": 2.5}  # hebi_description's actuator.xacro effort_limit
  arm = robot.load(0.002)
  for i, j in enumerate(robot.joints[:5]):
    h = drives.hebi[i]
    assert j.tuned and h["model"] == types[i] and h["strategy"] == xml["control_strategy"][i] == 4
    assert list(j.gains) == [xml["position"][k][i] for k in ("kp", "ki", "kd")]
    for sec in ("velocity", "effort"):
      for f, v in h["loops"][sec].items():
        assert v == xml[sec][f][i], (j.name, sec, f)
    assert h["loops"]["position"]["max_output"] == xml["position"]["max_output"][i]
    if types[i] in thesis:
      for f in ("gear_ratio", "speed_constant", "terminal_resistance", "torque_constant", "efficiency", "voltage", "rate"):
        assert h[f] == thesis[types[i]][f], (j.name, f)  # every digit the plugin gives
    assert drives.peak_torque[i] == j.torque_limit == limits[types[i]]
    m = arm.model
    jid = m.joint(j.mjcf).id
    assert m.dof_armature[m.jnt_dofadr[jid]] == pytest.approx(ros2.HEBI_ROTOR * h["gear_ratio"] ** 2, rel=1e-3)
    assert not m.jnt_limited[jid] and np.allclose(m.jnt_range[jid], [-np.pi, np.pi])  # continuous
  assert not robot.joints[5].tuned and drives.hebi[5] is None


def test_a_hebi_arms_baseline_exports_as_its_own_gains_file(hebi_arm, tmp_path):
  """Round trip: the imported baseline written by `pidtune export --format hebi`'s writer gives back
  the kit's gains file, module for module (strategy and every loop field pidtune simulates), read
  by HEBI's own reader (hebi-py's GroupCommand.read_gains), and says it was verified with the
  gravity compensation the kit's robot config runs."""
  from hebi import GroupCommand

  from pidtune.export import gainset
  from pidtune.export import dumps

  robot = load_robot(hebi_arm["robot"])
  arm = robot.load(0.002)
  base = {j.name: list(j.gains) for j in robot.joints if j.tuned}
  gf = gainset.from_arm(arm, base, {"plant": "realistic", **gainset.drive_meta(robot)}, terms=("gravity",))
  path = tmp_path / "gains.xml"
  path.write_text(dumps(gf, "hebi"))
  assert "verified with gravity compensation on J1_base J2_shoulder J3_elbow J4_wrist1 J5_wrist2" in path.read_text()
  cmd = GroupCommand(5)
  cmd.read_gains(str(path))
  xml = _gains_xml(HB / "config/arms/gains/A-2085-06.xml")
  np.testing.assert_array_equal(cmd.control_strategy, np.array(xml["control_strategy"][:5]))
  for sec in ("position", "velocity", "effort"):
    for f in ("kp", "ki", "kd", "feed_forward", "min_output", "max_output", "output_lowpass"):
      got = np.asarray(getattr(cmd, f"{sec}_{f}"), np.float64)
      np.testing.assert_allclose(got, np.float32(xml[sec][f][:5]), err_msg=f"{sec}/{f}")


def test_the_spring_mode_rule_holds_what_the_step_cannot_integrate():
  """`_unresolved_springs` on stated inertias: a link of 4e-6 kg m^2 (the kit's gripper on J6) at
  50 Nm/rad is 563 Hz, h w 7.1 at 2 ms: held; the thesis arm's J2 (0.105 kg m^2, h w 0.04) and
  the kit's J5 (1.63e-3: 0.35 at rest, 1.26 at full load) stay on their modules."""
  arm_ = {"a": 0.005, "b": 0.04, "c": 0.005}
  I = {"a": (0.005 + 4e-6, 1.0), "b": (0.04 + 0.105, 1.0), "c": (0.005 + 1.63e-3, 1.0)}
  held = ros2._unresolved_springs(I, arm_, dict.fromkeys(arm_), 0.002)
  assert list(held) == ["a"] and "563 Hz" in held["a"]


@pytest.mark.parametrize("case,match", [
    ("no_config", "whose config_pkg / config_file are empty: give --xacro-arg config_pkg:=PKG"),
    ("other_model", "joint 'J1_base' is a HEBI R8-9; HEBI's simulation .* gives motor constants for X5-1"),
    ("no_module", "joint 'J1_base' is none of the modules"),
])
def test_a_bad_hebi_config_is_one_line_and_writes_nothing(tmp_path, case, match):
  """The robot config hebi_hardware would read: unnamed, a module HEBI's plugin has no constants
  for (an R8-9 in a copy of the HRDF), a config whose names miss a joint."""
  import shutil

  pkg = tmp_path / "pkg"
  shutil.copytree(HB, pkg)
  cfg = pkg / "config/arms/A-2085-06.cfg.yaml"
  if case == "other_model":
    h = pkg / "config/arms/hrdf/A-2085-06.hrdf"
    h.write_text(h.read_text().replace('type="X8-9"', 'type="R8-9"', 1))
  elif case == "no_module":
    cfg.write_text(cfg.read_text().replace('"J1_base"', '"J1_other"'))
  out = tmp_path / "out"
  st = ros2.ImportSettings(description=str(pkg / "urdf/kits/ros2_control/A-2085-06.urdf.xacro"), out=str(out),
                           xacro_args=() if case == "no_config" else HEBI_ARGS, packages=(f"hebi_description={pkg}",))
  with pytest.raises(InputError, match=match) as e:
    ros2.write(st)
  assert "\n" not in str(e.value) and not out.exists()
