"""Every export format read back by its reader to the same gains, clamps, limits and metadata;
damaged files (truncated, garbled, wrong kind) give one line naming the file."""

import json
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
  return gainset.from_arm(apple_arm.robot().load(), TUNED, META)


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


def test_evaluate_refuses_a_file_whose_torque_limit_was_edited(gain_file, tmp_path, capsys):
  path = tmp_path / "g.yaml"
  path.write_text(dumps(gain_file, "ros2").replace("u_clamp_max: 16.0", "u_clamp_max: 20.0"))
  assert cli.main(["evaluate", "--gains-file", str(path)]) == 2
  assert "J1 torque limit 20 differs from the robot's 16" in capsys.readouterr().err
