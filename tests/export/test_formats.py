"""Every export format read back by its reader to the same gains, clamps, limits and metadata;
damaged files (truncated, garbled, wrong kind) give one line naming the file."""

import json

import numpy as np
from pathlib import Path

import pytest

from pidtune import cli
from pidtune.export import FORMATS, dumps, gainset, read
from pidtune.files import InputError
from pidtune.robots import apple_arm

TUNED = {"J1": [501.7005920410156, 0.21272821724414825, 38.769779205322266],
         "J2": [243.88636779785156, 0.8031120300292969, 3.472008228302002]}
META = {"plant": "realistic", "motion": "slow", "ctrl_dt": 0.002, "source": {"kind": "run", "path": "runs/x",
        "which": "policy"}, "fallback": {"J1": [15.0, 0.0, 1.0], "J2": [30.0, 0.0, 1.0]},
        "gate": {"passed": True, "failed": [], "targets": 4, "plants": 4}, "forced": False,
        "note": "a -- in a string (XML comments may not hold one)"}
SUFFIX = {"ros2": ".yaml", "hebi": ".xml", "json": ".json", "yaml": ".yml"}


@pytest.fixture(scope="module")
def gain_file():
  """Gains tuned on the realistic plant, where J1/J2 run HEBI's cascade (the metadata's on_drive)."""
  return gainset.from_arm(apple_arm.robot().load(), TUNED, {**META, **gainset.drive_meta(apple_arm.robot())})


@pytest.mark.parametrize("fmt,distro", [(f, "jazzy") for f in FORMATS] + [("ros2", "humble")])
def test_round_trip(gain_file, fmt, distro, tmp_path):
  path = tmp_path / f"g{SUFFIX[fmt]}"
  path.write_text(dumps(gain_file, fmt, distro))
  back = read(path)
  if fmt == "hebi":  # the HEBI file holds the HEBI modules only: the tuned joints
    assert back.joints == tuple(j for j in gain_file.joints if j.tuned)
  elif distro == "humble":  # no output clamp in Humble's keys: the limit comes from the metadata
    assert back.joints == gain_file.joints
  else:
    assert back.joints == gain_file.joints
  assert back.tuned_names == ("J1", "J2")
  assert back.gains().tolist() == [TUNED["J1"], TUNED["J2"]]  # bit for bit
  for k, v in META.items():
    assert back.meta[k] == v, k


def test_every_file_says_where_it_comes_from_and_what_to_revert_to(gain_file, tmp_path):
  for fmt in FORMATS:
    text = dumps(gain_file, fmt)
    assert "safety gate: PASSED" in text and "fallback" in text and "shoulder Kp=15" in text, fmt
    assert "500 Hz" in text and "robot apple_arm" in text and "runs/x" in text, fmt


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_truncated_file_is_one_clear_error(gain_file, fmt, tmp_path):
  text = dumps(gain_file, fmt)
  path = tmp_path / f"g{SUFFIX[fmt]}"
  path.write_text(text[: len(text) // 2])
  with pytest.raises(InputError, match=str(path)):
    read(path)


@pytest.mark.parametrize("name, text, match", [
    ("g.json", '{"format": "pidtune-gains", "joints": {"J1": {"kp": 1}}}', "needs mjcf"),
    ("g.json", '{"format": "something else"}', "not a pidtune gain file"),
    ("g.xml", "<group_gains><position><kp>1 x</kp><ki>0</ki><kd>0</kd></position></group_gains>", "non-number"),
    ("g.xml", "<robot/>", "not a HEBI gains file"),
    ("g.yaml", "a: [1, 2\n", "not valid YAML"),
    ("g.yaml", "c:\n  ros__parameters:\n    gains: {j: {p: 1.0}}\n", "has no p, i, d"),
    ("g.toml", "x = 1", "unknown suffix"),
    ("g.yaml", "# pidtune-meta: {\"version\": 99}\nc:\n  ros__parameters:\n    gains: {}\n", "newer pidtune"),
])
def test_garbled_files(name, text, match, tmp_path):
  path = tmp_path / name
  path.write_text(text)
  with pytest.raises(InputError, match=match):
    read(path)


def test_evaluate_refuses_a_damaged_gain_file_with_one_line_before_any_work(gain_file, tmp_path, capsys):
  path = tmp_path / "g.json"
  path.write_text(dumps(gain_file, "json")[:100])
  assert cli.main(["evaluate", "--gains-file", str(path)]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and err[0].startswith("pidtune: error: gain file") and str(path) in err[0]


def test_evaluate_refuses_a_file_whose_held_joints_differ_from_the_arm(gain_file, tmp_path, capsys):
  doc = json.loads(dumps(gain_file, "json"))
  doc["joints"]["rail"]["kp"] = 1.0  # not tuned, yet not the arm's default: evaluate cannot simulate it
  path = tmp_path / "g.json"
  path.write_text(json.dumps(doc))
  assert cli.main(["evaluate", "--gains-file", str(path)]) == 2
  assert "rail is not marked tuned" in capsys.readouterr().err


def test_evaluate_refuses_a_file_whose_torque_limit_was_edited(tmp_path, capsys):
  # host-tuned J1/J2 (no on_drive): their JTC entries carry u_clamp_max
  gain_file = gainset.from_arm(apple_arm.robot().load(), TUNED, META)
  path = tmp_path / "g.yaml"
  path.write_text(dumps(gain_file, "ros2").replace("u_clamp_max: 16.0", "u_clamp_max: 20.0"))
  assert cli.main(["evaluate", "--gains-file", str(path)]) == 2
  assert "J1 torque limit 20 differs from the robot's 16" in capsys.readouterr().err


# ---- the controller's terms (issue 24) ----------------------------------------------------------

LAW = ("back_calculation", ("ff_velocity_scale", "derivative_cutoff", "gravity"))
#: J1, J2: Kp, Ki, Kd, ff_velocity_scale, tracking_time_constant, derivative_cutoff (float32 values,
#: as a tuner gives them)
TUNED_TERMS = {"J1": [501.7005920410156, 0.21272821724414825, 38.769779205322266, 0.30000001192092896,
                      0.009999999776482582, 78.9610824584961],
               "J2": [243.88636779785156, 0.8031120300292969, 3.472008228302002, 1.25, 6.066574573516846,
                      133.16873168945312]}


@pytest.fixture(scope="module")
def terms_file():
  return gainset.from_arm(apple_arm.robot().load(), TUNED_TERMS, META, antiwindup=LAW[0], terms=LAW[1])


@pytest.mark.parametrize("fmt", ["ros2", "json", "yaml"])
def test_every_term_round_trips_bit_for_bit(terms_file, fmt, tmp_path):
  """Every tuned term written under the format's keys (ros2: the JTC's ff_velocity_scale,
  antiwindup_strategy, tracking_time_constant, checked against its definition; the filter and
  gravity, which it has no key for, in the header's notes and the metadata) and read back exactly."""
  path = tmp_path / f"g{SUFFIX[fmt]}"
  text = dumps(terms_file, fmt, "jazzy")
  path.write_text(text)
  back = read(path)
  assert back.joints == terms_file.joints and back.law == LAW
  assert back.gains().tolist() == [TUNED_TERMS["J1"], TUNED_TERMS["J2"]]  # bit for bit
  if fmt == "ros2":
    import yaml

    shoulder = yaml.safe_load(text)["joint_trajectory_controller"]["ros__parameters"]["gains"]["shoulder"]
    assert (shoulder["ff_velocity_scale"], shoulder["antiwindup_strategy"], shoulder["tracking_time_constant"]) == (
        TUNED_TERMS["J1"][3], "back_calculation", TUNED_TERMS["J1"][4])
    rail = yaml.safe_load(text)["joint_trajectory_controller"]["ros__parameters"]["gains"]["rail"]
    assert rail["antiwindup_strategy"] == "legacy" and rail["ff_velocity_scale"] == 0.0  # a held joint: the legacy PID
    assert "# DERIVATIVE FILTER (shoulder 78.9611 Hz, elbow 133.169 Hz)" in text
    assert "# GRAVITY FEED-FORWARD (shoulder, elbow): the Jazzy JTC adds each trajectory point's effort" in text


@pytest.mark.parametrize("fmt, distro, needle", [
    ("hebi", "jazzy", "HEBI gains XML format cannot hold ff_velocity_scale \\(joint J1\\)"),
    ("ros2", "humble", "Humble's joint_trajectory_controller has no antiwindup_strategy"),
])
def test_a_format_that_cannot_hold_a_term_refuses_it_by_name(terms_file, fmt, distro, needle):
  with pytest.raises(InputError, match=needle):
    dumps(terms_file, fmt, distro)


def test_humble_holds_the_velocity_feed_forward(tmp_path):
  gf = gainset.from_arm(apple_arm.robot().load(), {j: g[:4] for j, g in TUNED_TERMS.items()}, META,
                        terms=("ff_velocity_scale",))
  (tmp_path / "g.yaml").write_text(dumps(gf, "ros2", "humble"))
  back = read(tmp_path / "g.yaml")
  assert back.gains().tolist() == [TUNED_TERMS["J1"][:4], TUNED_TERMS["J2"][:4]]


def test_a_read_back_file_scores_the_same_reward_bit_for_bit(tmp_path, capsys):
  """The round trip through the user's command: `pidtune evaluate --gains-file` simulates the
  file's own controller (its law block) and gets the reward of the gains it was written from,
  exactly (the ideal plant: a deterministic rollout). The ros2 file (the one format that spreads
  the terms over the controller's keys and the metadata); json and yaml read back the same rows
  bit for bit (above), so the same reward."""
  gf = gainset.from_arm(apple_arm.robot().load(), TUNED_TERMS, {**META, "plant": "ideal"}, antiwindup=LAW[0],
                        terms=LAW[1])
  rewards = []
  for fmt in ("ros2",):
    path = tmp_path / f"g{SUFFIX[fmt]}"
    path.write_text(dumps(gf, fmt, "jazzy"))
    assert cli.main(["evaluate", "--gains-file", str(path), "--plant", "ideal", "--json"]) == 0
    rewards.append(json.loads(capsys.readouterr().out.strip().splitlines()[-1])["reward"])
  from pidtune.problem import load_problem
  from pidtune import settings as S

  p = load_problem(sim=S.SimSettings(plant="ideal", antiwindup=LAW[0], terms=LAW[1]))
  want = float(p.rollout(np.array([TUNED_TERMS["J1"], TUNED_TERMS["J2"]])[None]).reward[0])
  assert rewards == [want]


# ---- the loop where it runs: HEBI modules and the JTC beside them ---------------------------------


def test_the_hebi_file_is_what_hebi_py_reads(gain_file, tmp_path):
  """HEBI's own reader (hebi-py's `GroupCommand.read_gains`) reads every value as written: the
  strategy the gains were simulated with (4), the tuned position gains, HEBI's defaults for the
  velocity and effort loops (drives.toml [HEBI-SIM])."""
  hebi_py = pytest.importorskip("hebi", reason="hebi-py (.ci/run installs it: pip install --no-deps hebi-py)")
  path = tmp_path / "g.xml"
  path.write_text(dumps(gain_file, "hebi"))
  cmd = hebi_py.GroupCommand(2)
  cmd.read_gains(str(path))
  assert cmd.control_strategy.tolist() == [4, 4]
  np.testing.assert_array_equal(cmd.position_kp, np.float32([TUNED["J1"][0], TUNED["J2"][0]]))
  np.testing.assert_array_equal(cmd.position_ki, np.float32([TUNED["J1"][1], TUNED["J2"][1]]))
  np.testing.assert_array_equal(cmd.position_kd, np.float32([TUNED["J1"][2], TUNED["J2"][2]]))
  np.testing.assert_array_equal(cmd.velocity_kp, np.float32([0.03, 0.03]))
  np.testing.assert_array_equal(cmd.velocity_feed_forward, np.float32([1, 1]))
  np.testing.assert_array_equal(cmd.effort_kp, np.float32([0.1, 0.1]))
  np.testing.assert_array_equal(cmd.effort_kd, np.float32([0.0001, 0.0001]))
  assert np.all(np.isinf(cmd.position_max_output)) and cmd.position_d_on_error.tolist() == [True, True]


def test_host_gains_are_refused_as_a_hebi_file(tmp_path):
  """Gains tuned on the host's PID (the ideal plant: the thesis' Gazebo) are not module gains."""
  host = gainset.from_arm(apple_arm.robot().load(), TUNED, {**META, "plant": "ideal"})
  with pytest.raises(InputError, match="tuned on the host's PID \\(ideal plant\\)"):
    dumps(host, "hebi")


def test_the_ros2_file_has_one_controller_per_kind(gain_file):
  """The JTC for the host joints (effort, gains) and one for the HEBI joints with hebi_hardware's
  command interfaces and no gains; every key checked against the JTC's definition (`check_params`
  runs in `dumps`) and the drive joints' constraints beside them."""
  import yaml

  from pidtune.export import ros2_control as R

  doc = yaml.safe_load(dumps(gain_file, "ros2"))
  host, drive = doc[R.DEFAULT_CONTROLLER]["ros__parameters"], doc[R.DEFAULT_CONTROLLER + R.DRIVE_SUFFIX]["ros__parameters"]
  assert "shoulder" not in host["joints"] and "shoulder" not in host["gains"] and host["command_interfaces"] == ["effort"]
  assert drive["joints"] == ["shoulder", "elbow"] and drive["command_interfaces"] == ["position", "velocity"]
  assert "gains" not in drive
  types = doc["controller_manager"]["ros__parameters"]
  assert types[R.DEFAULT_CONTROLLER + R.DRIVE_SUFFIX]["type"] == "joint_trajectory_controller/JointTrajectoryController"


def test_gravity_on_a_module_is_refused_where_hebi_hardware_runs_it(gain_file, tmp_path):
  """The gravity term on a HEBI joint is the module's effort command (`pidtune.sim.step`); hebi_hardware
  takes position and velocity commands only, so a ros2 file of such gains is refused in one line. A
  HEBI gains file is for HEBI's Arm API, which sends that command itself (its robot config's
  GravityCompensationEffort plugin): written, saying it was verified with it, and read back with the
  term on (the file's metadata). A gravity term on a host joint stays refused there."""
  import dataclasses

  def with_gravity(name):  # as from_arm writes a file of --terms gravity: the joints and the law block
    joints = [dataclasses.replace(j, gravity=j.name == name) for j in gain_file.joints]
    law = {"antiwindup": "legacy", "terms": ["gravity"],
           "joints": {j.name: {f: getattr(j, f) for f in gainset.TERM_FIELDS} for j in joints if j.tuned}}
    return dataclasses.replace(gain_file, joints=joints, meta={**gain_file.meta, "law": law})

  grav = with_gravity("J1")
  with pytest.raises(InputError, match="joint J1 runs its loop on its HEBI module.*position and velocity commands only"):
    dumps(grav, "ros2")
  text = dumps(grav, "hebi")
  assert "verified with gravity compensation on shoulder" in text and "GravityCompensationEffort" in text
  path = tmp_path / "g.xml"
  path.write_text(text)
  back = {j.name: j.gravity for j in read(path).joints}
  assert back == {"J1": True, "J2": False}
  host = with_gravity("wrist")
  with pytest.raises(InputError, match="cannot hold gravity \\(joint wrist\\)"):
    dumps(host, "hebi")


def test_an_edited_untuned_loop_is_refused(gain_file, tmp_path):
  """The HEBI file carries what was verified: a velocity kp changed after export is refused."""
  path = tmp_path / "g.xml"
  text = dumps(gain_file, "hebi")
  path.write_text(text.replace("<velocity>\n    <kp>0.03 0.03</kp>", "<velocity>\n    <kp>0.3 0.03</kp>"))
  assert path.read_text() != text
  with pytest.raises(InputError, match="velocity/kp"):
    read(path)


def test_the_header_names_where_the_gains_came_from():
  """A file's second header line: `pidtune tune`'s origin when tune wrote it, the command line for
  `--gains` (not "from gains None --gains"), a run's directory otherwise."""
  arm = apple_arm.robot().load()
  line = lambda meta: gainset.summary_lines(gainset.from_arm(arm, TUNED, {**META, **meta}))[1]
  assert line({"source": {"kind": "gains", "path": None, "which": "--gains"}}) == \
      "from the gains given on the command line (--gains)"
  assert line({"origin": "pidtune tune (seed 3; the search's report g.xml.tune.md)"}).startswith("from pidtune tune (seed 3")
  assert line({"source": {"kind": "run", "path": "runs/x", "which": "policy"}}) == "from run runs/x policy"
