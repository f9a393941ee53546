"""`pidtune export` end to end (in process, small gates): each format written after the gate,
read back, and `pidtune evaluate --gains-file` giving the very reward of the gains it came from;
the gate refusing J2 Kd at its maximum with its report (exit 1, nothing written) and `--force`
writing it with the refusal in its header; and every input checked before any work."""

import json
import sys
from pathlib import Path

import pytest

from pidtune import cli
from pidtune.export import gainset, read
from pidtune.files import write_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from helpers import config  # noqa: E402

GATE = ["--gate-targets", "2", "--gate-plants", "2"]
J1 = [600.0, 0.5, 30.0]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
  """A finished single-apple run as export reads it (settings.json, result.json): the tiny test
  run's settings (ideal plant, J1, a 1 s motion), its recommendation J1 = 600/0.5/30."""
  d = tmp_path_factory.mktemp("run")
  write_json(d / "settings.json", {**config().to_json(), "environment": {}})
  write_json(d / "result.json", {"policy": {"gains": {"J1": J1}}, "best_sample": {"gains": {"J1": J1}}})
  return d


def _evaluate(capsys, *flags) -> dict:
  assert cli.main(["evaluate", "--json", "--plant", "ideal", "--apple", "0.2,0.6,0.5", *flags]) == 0
  return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def direct() -> dict:
  """The gains' own evaluation (`--gains`), once for every format of the round trip."""
  import contextlib
  import io

  buf = io.StringIO()
  with contextlib.redirect_stdout(buf):
    assert cli.main(["evaluate", "--json", "--plant", "ideal", "--apple", "0.2,0.6,0.5",
                     "--gains", "J1=" + ",".join(repr(x) for x in J1)]) == 0
  return json.loads(buf.getvalue())


def test_host_gains_as_a_hebi_file_are_refused_before_the_gate(run_dir, tmp_path, capsys):
  """The run tuned J1 on the ideal plant (the host's PID): a HEBI gains file would hand the module
  Nm/rad of another loop. One line, exit 2, nothing written, no gate run."""
  out = tmp_path / "gains.xml"
  assert cli.main(["export", "--run", str(run_dir), "--format", "hebi", "--out", str(out), *GATE]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and "tuned on the host's PID (ideal plant)" in err[0]
  assert not out.exists() and not Path(f"{out}.gate.json").exists()


@pytest.mark.parametrize("fmt, suffix, extra", [("ros2", ".yaml", []), ("ros2", ".yaml", ["--ros-distro", "humble"]),
                                                ("json", ".json", []), ("yaml", ".yml", [])])
def test_export_reads_back_and_evaluates_bit_for_bit(run_dir, direct, fmt, suffix, extra, tmp_path, capsys):
  out = tmp_path / f"gains{suffix}"
  assert cli.main(["export", "--run", str(run_dir), "--format", fmt, "--out", str(out), *GATE, *extra]) == 0
  assert "gate     PASSED" in capsys.readouterr().out
  gf = read(out)
  assert gf.gains().tolist() == [J1] and gf.tuned_names == ("J1",)
  meta = gf.meta
  assert meta["gate"]["passed"] and not meta["forced"] and meta["source"] == {"kind": "run", "path": str(run_dir),
                                                                                "which": "policy"}
  assert meta["plant"] == "ideal" and meta["fallback"] == {"J1": [15.0, 0.0, 1.0]}
  report = json.loads(Path(f"{out}.gate.json").read_text())
  assert report["passed"] and report["targets"] == 2 and report["plants"] == 2
  from_file = _evaluate(capsys, "--gains-file", str(out))
  assert from_file == direct  # the same reward, error and gains, bit for bit
  # what the gate verified is what the file carries: the tolerances, and for ros2 the
  # controller's constraints block, every key one the controller's definition declares
  tol = report["tolerances"]
  assert meta["constraints"] == tol and report["seeds"] == [0, 1]
  if fmt == "ros2":
    import tomllib

    import yaml

    distro = "humble" if "humble" in extra else "jazzy"
    d = tomllib.loads((Path(__file__).resolve().parents[2] / "pidtune/export/jtc_keys.toml").read_text())[distro]
    (params,) = [v["ros__parameters"] for k, v in yaml.safe_load(out.read_text()).items() if k != "controller_manager"]
    c = params["constraints"]
    assert c["goal_time"] == tol["goal_time"] == 0.25 and c["stopped_velocity_tolerance"] == tol["stopped_velocity_tolerance"]
    assert c["shoulder"] == {"trajectory": tol["joints"]["J1"]["trajectory"], "goal": tol["joints"]["J1"]["goal"]}
    assert set(c) - set(d["constraints"]) <= set(params["joints"])
    assert all(set(v) <= set(d["constraints_joint"]) for k, v in c.items() if k in params["joints"])


def test_the_gate_refuses_j2_kd_at_its_maximum_with_its_report(tmp_path, capsys):
  out = tmp_path / "bad.yaml"
  flags = ["export", "--gains", "J2=30,0,100", "--plant", "ideal", "--format", "ros2", "--out", str(out), *GATE]
  assert cli.main(flags) == 1
  errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("pidtune: error")]
  assert len(errors) == 1 and errors[0].startswith("pidtune: error: export refused: the safety gate failed: ")
  assert not out.exists()
  report = json.loads(Path(f"{out}.gate.json").read_text())
  failed = {c["figure"] for c in report["checks"] if not c["passed"]}
  assert not report["passed"] and "J2 time at the torque bound" in failed
  sat = next(c for c in report["checks"] if c["figure"] == "J2 time at the torque bound")
  assert sat["value"] > 0.1 and sat["baseline"] == 0.0  # the baseline's J2 (Kd 1) never saturates

  assert cli.main(flags + ["--force", "--overwrite"]) == 0  # written anyway, and saying so
  text = out.read_text()
  assert "safety gate: FAILED" in text and "WRITTEN ANYWAY (--force)" in text
  meta = gainset.parse_meta(text, out)
  assert meta["forced"] and not meta["gate"]["passed"] and meta["gate"]["failed"]
  assert read(out).gains().tolist() == [[30.0, 0.0, 100.0]]


@pytest.mark.parametrize("flags, match", [
    (["--gains", "J1=1,0,0", "--run", "x"], "give exactly one of"),
    (["--gains", "J1=1,0,0", "--max-saturation", "2"], "max_crash_rate and max_saturation are fractions"),
    (["--gains", "J1=1,0,0", "--gate-plants", "-1"], "--gate-plants must be >= 0"),
    (["--gains", "J1=5000,0,0"], "allowed range"),
    (["--run", "/nonexistent/run"], "no such directory"),
    (["--sweep-best", "/nonexistent.best.json"], "does not exist"),
    (["--gains", "J1=1,0,0", "--gate-settle", "0.2"], "--gate-settle must exceed --goal-time"),
    (["--gains", "J1=1,0,0", "--joint-tolerance", "J2=1,1,1"], "not a tuned joint"),
    (["--gains", "J1=1,0,0", "--gate-seeds", "0"], "--gate-seeds must be >= 1"),
])
def test_bad_input_is_one_line_before_any_work(flags, match, tmp_path, capsys):
  out = tmp_path / "g.yaml"
  assert cli.main(["export", "--format", "ros2", "--out", str(out), *flags]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and match in err[0], err
  assert not out.exists() and not Path(f"{out}.gate.json").exists()


def test_an_existing_file_is_refused_before_the_gate(tmp_path, capsys):
  out = tmp_path / "g.yaml"
  out.write_text("mine")
  assert cli.main(["export", "--gains", "J1=1,0,0", "--format", "ros2", "--out", str(out)]) == 2
  assert "already exists" in capsys.readouterr().err and out.read_text() == "mine"
  assert not Path(f"{out}.gate.json").exists()


def test_a_sweeps_best_gains_file_is_a_source_with_its_plant(tmp_path):
  from pidtune.export import source

  best = tmp_path / "s.csv.best.json"
  write_json(best, [{"apple": [0.0, 0.625, 0.5], "rows": 4, "crashed": 4},
                    {"apple": [0.2, 0.6, 0.5], "rows": 4, "crashed": 0, "gains": {"J1": J1, "J2": [30.0, 0.0, 1.0]},
                     "reward": -0.01}])
  write_json(tmp_path / "s.csv.plant.json", {"plant": "realistic", "motion": "fast", "randomize": False})
  src = source.from_sweep(best, 1)
  assert src.gains == {"J1": J1, "J2": [30.0, 0.0, 1.0]} and (src.plant, src.motion) == ("realistic", "fast")
  with pytest.raises(ValueError, match="every row of its apple crashed"):
    source.from_sweep(best, 0)
  with pytest.raises(ValueError, match="has entries 0..1"):
    source.from_sweep(best, 2)


@pytest.mark.parametrize("damage", ["truncate result", "garble settings"])
def test_a_damaged_run_directory_is_one_line(run_dir, damage, tmp_path, capsys):
  import shutil

  d = tmp_path / "run"
  shutil.copytree(run_dir, d)
  name = "result.json" if damage == "truncate result" else "settings.json"
  text = (d / name).read_text()
  (d / name).write_text(text[: len(text) // 2] if damage == "truncate result" else text.replace("{", "[", 3))
  out = tmp_path / "g.yaml"
  assert cli.main(["export", "--run", str(d), "--format", "ros2", "--out", str(out)]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and name in err[0] and "cannot resume" not in err[0], err
  assert not out.exists()


def test_a_task_run_on_another_robot_is_gated_on_its_targets_and_exported(tmp_path, capsys):
  """Any robot: a three-joint arm with a task file (tests/robots/three_link), its run's gains
  gated on the task's targets, written under its MJCF joint names, and rendered."""
  import dataclasses

  from pidtune import settings as S
  from pidtune.run.config import AgentSettings, RunConfig

  robot = Path(__file__).resolve().parents[1] / "robots" / "three_link"
  cfg = RunConfig(experiment="train-three_link-points", agent=AgentSettings(joints=("yaw", "pitch", "elbow"), batch=8),
                  updates=6, log_every=3, robot=str(robot / "three_link.toml"), task=str(robot / "points.toml"),
                  sim=dataclasses.replace(S.SimSettings(), plant="ideal"))
  d = tmp_path / "run"
  d.mkdir()
  write_json(d / "settings.json", {**cfg.to_json(), "environment": {}})
  gains = {"yaw": [60.0, 0.5, 2.0], "pitch": [90.0, 1.0, 3.0], "elbow": [60.0, 0.5, 2.0]}
  write_json(d / "result.json", {"policy": {"gains": gains}})
  out = tmp_path / "arm.ros2.yaml"
  rc = cli.main(["export", "--run", str(d), "--format", "ros2", "--out", str(out), "--gate-plants", "2",
                 "--gate-targets", "4", "--force"])
  assert rc == 0
  report = json.loads(Path(f"{out}.gate.json").read_text())
  # held out: 4 targets near the task's 2, none of them a training target (Task.nearby)
  assert report["targets"] == 4 and "drawn near the 2 of task 'points'" in report["heldout"]
  gf = read(out)
  assert gf.robot == "three_link" and [j.mjcf for j in gf.joints] == ["yaw", "pitch", "elbow"]
  assert gf.gains().tolist() == list(gains.values())
  capsys.readouterr()
  from pidtune.export import video

  if video.gl_problem() is None:
    gif = tmp_path / "arm.gif"
    assert cli.main(["render", "--run", str(d), "--gif", str(gif), "--width", "64", "--height", "48", "--fps", "4"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] > 2


#: `pidtune tune --format hebi --generations 4 --popsize 8 --plants 4` on the thesis arm (seed 0,
#: the 45 deg margin's box): the modules' position gains, 49 / 52 deg of phase margin, passing this
#: file's small gate (the issue-36 recommendation that stood here is small-signal unstable on J2,
#: which the gate's margin check now refuses: docs/tune.md)
MODULE = {"J1": [31.13814805033, 0.0, 1.047429167628], "J2": [30.0, 0.0, 1.024435971918]}


@pytest.mark.parametrize("fmt, suffix", [("hebi", ".xml"), ("ros2", ".yaml")])
def test_module_gains_read_back_and_evaluate_bit_for_bit(fmt, suffix, tmp_path, capsys):
  """Gains of the realistic plant's HEBI modules: the HEBI file, and the ros2 file whose drive JTC
  has no gains (its metadata keeps them), read back by `pidtune evaluate --gains-file` to the very
  reward of `--gains` on the same plant."""
  out = tmp_path / f"gains{suffix}"
  flags = [f"--gains={j}=" + ",".join(repr(x) for x in g) for j, g in MODULE.items()]
  assert cli.main(["export", "--plant", "realistic", *flags, "--format", fmt, "--out", str(out), *GATE]) == 0
  assert "gate     PASSED" in capsys.readouterr().out
  assert read(out).gains().tolist() == [MODULE["J1"], MODULE["J2"]]
  assert cli.main(["evaluate", "--json", "--plant", "realistic", *flags]) == 0
  direct = json.loads(capsys.readouterr().out)
  assert cli.main(["evaluate", "--json", "--gains-file", str(out)]) == 0
  assert json.loads(capsys.readouterr().out) == direct


def test_the_modules_inner_loops_tune_export_and_read_back(tmp_path, capsys):
  """`--loops velocity effort`: the module's velocity kp and effort kp, kd as columns after Kd.
  At the drives file's own values the reward is that of the position gains alone, bit for bit; a
  changed inner loop changes it; the HEBI file writes the tuned inner gains (hebi-py reads them as
  written) and reads back to the same reward; on the ideal plant, or with a host joint, refused in
  one line before any work."""
  pos = ["--gains=J1=15,0,1", "--gains=J2=30,0,1"]
  same = ["--loops", "velocity", "effort", "--gains=J1=15,0,1,0.03,0.1,0.0001", "--gains=J2=30,0,1,0.03,0.1,0.0001"]
  moved = ["--loops", "velocity", "effort", "--gains=J1=15,0,1,0.06,0.2,0.0002", "--gains=J2=30,0,1,0.03,0.1,0.0001"]
  rewards = []
  for flags in (pos, same, moved):
    assert cli.main(["evaluate", "--json", "--plant", "realistic", *flags]) == 0
    rewards.append(json.loads(capsys.readouterr().out)["reward"])
  assert rewards[0] == rewards[1] and rewards[2] != rewards[0]
  out = tmp_path / "g.xml"
  assert cli.main(["export", "--plant", "realistic", *moved, "--format", "hebi", "--out", str(out), *GATE,
                   "--force"]) == 0
  capsys.readouterr()
  hebi_py = pytest.importorskip("hebi", reason="hebi-py (.ci/run installs it: pip install --no-deps hebi-py)")
  cmd = hebi_py.GroupCommand(2)
  cmd.read_gains(str(out))
  capsys.readouterr()  # hebi-py's import prints a line about pynput
  import numpy as np

  np.testing.assert_array_equal(cmd.velocity_kp, np.float32([0.06, 0.03]))
  np.testing.assert_array_equal(cmd.effort_kp, np.float32([0.2, 0.1]))
  np.testing.assert_array_equal(cmd.effort_kd, np.float32([0.0002, 0.0001]))
  assert cli.main(["evaluate", "--json", "--gains-file", str(out)]) == 0
  assert json.loads(capsys.readouterr().out)["reward"] == rewards[2]
  # an edited untuned loop is still refused; the tuned ones are the file's to hold
  bad = out.read_text().replace("<kp>0.06 0.03</kp>\n    <ki>0.0 0.0</ki>", "<kp>0.06 0.03</kp>\n    <ki>0.5 0.0</ki>")
  assert bad != out.read_text()  # the velocity loop's ki: not tuned
  (tmp_path / "bad.xml").write_text(bad)
  with pytest.raises(Exception, match="differs from what the gains were verified with"):
    read(tmp_path / "bad.xml")
  for flags, says in ((["--plant", "ideal", "--loops", "velocity", "--gains=J1=15,0,1,0.03"], "realistic plant only"),
                      (["--plant", "realistic", "--loops", "velocity", "--joints", "J1", "wrist", "--gains=J1=15,0,1,0.03"],
                       "wrist has no [drive.hebi]")):
    assert cli.main(["evaluate", *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err
