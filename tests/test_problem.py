"""The Problem layer and every command on another robot (the three-link test arm): the contact probe
against MuJoCo's own collision detection, a class default's torque limit named, user errors as one
line (exit 2, before JAX), and evaluate / sweep / robustness / export / render / bench end to end
with --robot / --task."""

import json
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from pidtune import cli, settings as S
from pidtune.files import InputError
from pidtune.problem import load_problem

HERE = Path(__file__).resolve().parent / "robots" / "three_link"
ROBOT, POINTS, REACH = (str(HERE / f) for f in ("three_link.toml", "points.toml", "reach.toml"))
IDEAL = S.SimSettings(plant="ideal")


def _variant(tmp_path, xml_edit=lambda s: s, toml_edit=lambda s: s) -> str:
  """A copy of the test arm with its MJCF / robot file edited; returns the robot file."""
  for f in HERE.iterdir():
    shutil.copy(f, tmp_path / f.name)
  xml = tmp_path / "three_link.xml"
  xml.write_text(xml_edit(xml.read_text()))
  toml = tmp_path / "three_link.toml"
  toml.write_text(toml_edit(toml.read_text()))
  return str(toml)


CONTACTS_ON = lambda s: s.replace('<flag contact="disable" constraint="disable"/>', "")


def test_contact_free_motions_turn_contacts_off_and_leave_the_reward_unchanged(tmp_path):
  """The MJCF with contacts on: no geom pair comes near along the task's motions, so pidtune's copy
  turns contacts and the solver off, and the rollout is the one of the MJCF that disables them
  itself (the same compiled model: the same reward to the bit)."""
  robot = _variant(tmp_path, CONTACTS_ON)
  assert not mujoco.MjModel.from_xml_path(str(tmp_path / "three_link.xml")).opt.disableflags & 1 << 5  # on in the file
  p = load_problem(robot=robot, task=REACH, sim=IDEAL)
  bits = mujoco.mjtDisableBit
  assert p.arm.model.opt.disableflags & bits.mjDSBL_CONTACT and p.arm.model.opt.disableflags & bits.mjDSBL_CONSTRAINT
  assert any("contacts and the constraint solver are off" in n for n in p.notes)
  ref = load_problem(robot=ROBOT, task=REACH, sim=IDEAL)
  assert not ref.notes  # the file's own flags: nothing to say
  g = np.repeat(p.baseline()[None], 2, axis=0)
  np.testing.assert_array_equal(p.rollout(g).reward, ref.rollout(g).reward)


def test_a_pose_near_an_obstacle_keeps_contacts_on(tmp_path):
  """A post at the first site target, which the tool reaches by IK: MuJoCo finds a contact there,
  so contacts stay on, named in the note; `contacts = false` turns them off all the same."""
  post = '<geom name="post" type="sphere" size="0.02" pos="0.35 0.15 0.25" contype="1" conaffinity="1"/>'
  edit = lambda s: CONTACTS_ON(s).replace("<worldbody>", "<worldbody>\n    " + post)
  robot = _variant(tmp_path, edit)
  p = load_problem(robot=robot, task=POINTS, sim=IDEAL)
  assert not p.arm.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
  assert any(n.startswith("contacts stay on") and "post" in n for n in p.notes), p.notes
  forced = _variant(tmp_path, edit, lambda s: s.replace('site = "tool"', 'site = "tool"\ncontacts = false'))
  q = load_problem(robot=forced, task=POINTS, sim=IDEAL)
  assert q.arm.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
  assert any("robot file: contacts = false" in n for n in q.notes)


def test_a_torque_limit_from_a_class_default_is_named(tmp_path):
  """A plain <motor> in a file whose <position> default sets ctrlrange: MuJoCo gives the motor that
  range, and pidtune says where its torque limit came from."""
  def edit(s):
    s = s.replace("<default>", '<default>\n    <position ctrlrange="-6.28 6.28"/>')
    s = s.replace('<position name="pitch" joint="pitch" kp="60" forcerange="-12 12"/>', '<motor name="pitch" joint="pitch"/>')
    return s.replace('<position name="yaw" joint="yaw" kp="40"/>', '<motor name="yaw" joint="yaw"/>')
  robot = _variant(tmp_path, edit)
  p = load_problem(robot=robot, task=REACH, sim=IDEAL)
  assert p.arm.torque_limit[0] == pytest.approx(6.28) and p.arm.torque_limit[1] == pytest.approx(6.28)
  default = [n for n in p.notes if "<default>" in n]
  assert len(default) == 1, p.notes  # one line for every such joint
  assert default[0].startswith("torque limits from a <default> class") and "joint 'yaw' 6.28 (ctrlrange" in default[0]
  assert "joint 'pitch' 6.28 (ctrlrange" in default[0]
  ref = load_problem(robot=ROBOT, task=REACH, sim=IDEAL)
  assert not any("<default>" in n for n in ref.notes)  # the file's own forcerange / actuatorfrcrange


BAD = [
    (lambda t: _variant(t, toml_edit=lambda s: s.replace('mjcf = "elbow"', 'mjcf = "elbow_jiont"')), REACH,
     "joint 3 (elbow_jiont): mjcf 'elbow_jiont' is not a joint of three_link.xml; its joints: yaw, pitch, elbow"),
    (lambda t: _variant(t, lambda s: s.replace(' actuatorfrcrange="-8 8"', "")), REACH,
     "joint 'yaw' of"),
    (lambda t: ROBOT, "far", "is out of reach of site 'tool' (closest"),
    (lambda t: ROBOT, "typo", "target 0: unknown joint 'elbw'; the robot has yaw, pitch, elbow"),
    (lambda t: ROBOT, None, "needs a task: --task FILE"),
    (lambda t: _variant(t, toml_edit=lambda s: s.replace('site = "tool"', 'site = "tool"\ncontacts = "maybe"')),
     REACH, 'contacts must be "auto", true or false'),
]


def _task(tmp_path, which):
  if which == "far":
    (tmp_path / "far.toml").write_text('kind = "site"\n[[target]]\nxyz = [2.0, 0, 0]\n')
  elif which == "typo":
    (tmp_path / "typo.toml").write_text('kind = "joints"\n[[target]]\nyaw = 0.3\nelbw = 0.2\n')
  else:
    return which
  return str(tmp_path / f"{which}.toml")


@pytest.mark.parametrize("robot, task, needle", BAD)
def test_bad_robot_and_task_files_are_one_input_error(tmp_path, robot, task, needle):
  with pytest.raises(InputError, match=None) as err:
    load_problem(robot=robot(tmp_path), task=_task(tmp_path, task), sim=IDEAL)
  assert needle in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("command", [["evaluate"], ["sweep", "--samples", "2", "--out", "{t}/s.csv"],
                                     ["robustness", "--out", "{t}/r.json"], ["train", "--updates", "1"]])
def test_every_command_answers_a_bad_robot_file_in_one_line_before_jax(tmp_path, command):
  """The robot file's typo, through each command in a fresh process: exit 2, one `pidtune: error:`
  line, JAX never imported (well under the seconds an import takes)."""
  import subprocess
  import sys

  robot = BAD[0][0](tmp_path)
  args = [a.replace("{t}", str(tmp_path)) for a in command]
  code = ("import sys; from pidtune import cli; rc = cli.main(sys.argv[1:]); "
          "assert 'jax' not in sys.modules, 'jax imported'; sys.exit(rc)")
  p = subprocess.run([sys.executable, "-c", code, *args, "--robot", robot, "--task", REACH,
                      *(["--run-dir", str(tmp_path / "run")] if command[0] == "train" else [])],
                     capture_output=True, text=True, timeout=120)
  assert p.returncode == 2, p.stderr[-2000:]
  lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("pidtune: note:")]
  assert lines == [f"pidtune: error: robot file {robot!r}: {BAD[0][2]}"], p.stderr


def test_apple_with_another_robot_is_refused(capsys):
  assert cli.main(["evaluate", "--robot", ROBOT, "--apple", "0,0.6,0.5"]) == 2
  assert "--apple is for the thesis arm" in capsys.readouterr().err


@pytest.fixture(scope="module")
def reach():
  return load_problem(robot=ROBOT, task=REACH, sim=IDEAL)


def test_evaluate_on_a_task_scores_each_target_alone(reach, capsys):
  """`pidtune evaluate --robot --task`: the mean over the targets of each target's own rollout."""
  assert cli.main(["evaluate", "--robot", ROBOT, "--task", REACH, "--plant", "ideal", "--gains", "yaw=50,0,2",
                   "--json"]) == 0
  out = json.loads(capsys.readouterr().out)
  g = reach.gains_with({"yaw": (50.0, 0.0, 2.0)})
  alone = [float(reach.rollout(g[None], motions=[i]).reward[0]) for i in range(len(reach))]
  assert [t["reward"] for t in out["per_target"]] == alone
  assert out["reward"] == pytest.approx(np.mean(alone), rel=1e-12)
  assert out["gains"]["yaw"] == [50.0, 0.0, 2.0] and out["gains"]["pitch"] == [60.0, 1.0, 2.0]


def test_sweep_on_a_task_keys_rows_by_target_and_finds_each_targets_best(reach, tmp_path, capsys):
  out = tmp_path / "s.csv"
  assert cli.main(["sweep", "--robot", ROBOT, "--task", REACH, "--plant", "ideal", "--samples", "4",
                   "--out", str(out), "--no-progress", "--no-plots"]) == 0
  said = capsys.readouterr().out  # a few lines for a person: the best row, the files, the next command
  assert "best     reward" in said and f"pidtune export --sweep-best {out}.best.json" in said
  lines = out.read_text().splitlines()
  assert lines[0].startswith("target,yaw.Kp,") and len(lines) == 9
  best = json.loads((tmp_path / "s.csv.best.json").read_text())
  rows = np.loadtxt(out, delimiter=",", skiprows=1)
  for b in best:
    mine = rows[rows[:, 0] == b["target"]]
    g = mine[np.argmax(mine[:, 10]), 1:10].reshape(3, 3)
    assert b["gains"]["yaw"] == g[0].tolist()
    alone = reach.rollout(g[None], motions=[b["target"]]).reward[0]
    assert b["reward"] == pytest.approx(float(alone), rel=1e-5)  # batched vs alone: float32 reassociation


def test_robustness_export_and_the_exported_file_on_a_task(reach, tmp_path, capsys):
  rep = tmp_path / "r.json"
  assert cli.main(["robustness", "--robot", ROBOT, "--task", REACH, "--plant", "ideal", "--plants", "4",
                   "--gains", "yaw=50,0,2", "--out", str(rep)]) == 0
  r = json.loads(rep.read_text())
  assert r["robot"] == "three_link" and r["joints"] == ["yaw", "pitch", "elbow"] and r["plants"] == 4
  out = tmp_path / "g.yaml"
  assert cli.main(["export", "--robot", ROBOT, "--task", REACH, "--gains", "yaw=50,0,2", "--plant", "ideal",
                   "--format", "ros2", "--out", str(out), "--gate-targets", "3", "--gate-plants", "2",
                   "--force"]) == 0
  gate = json.loads(Path(f"{out}.gate.json").read_text())
  assert "drawn near the 2 of task 'reach'" in gate["heldout"] and gate["targets"] == 3
  capsys.readouterr()
  # the file names its robot and task: evaluate reads them back and reproduces the reward bit for bit
  assert cli.main(["evaluate", "--gains-file", str(out), "--plant", "ideal", "--json"]) == 0
  back = json.loads(capsys.readouterr().out)
  assert cli.main(["evaluate", "--robot", ROBOT, "--task", REACH, "--plant", "ideal", "--gains", "yaw=50,0,2",
                   "--json"]) == 0
  assert back == json.loads(capsys.readouterr().out)


def test_export_gains_for_another_robot_need_its_task(capsys):
  assert cli.main(["export", "--robot", ROBOT, "--gains", "yaw=50,0,2", "--format", "json", "--out", "x.json"]) == 2
  assert "need the task they are for: --task FILE" in capsys.readouterr().err


def test_bench_on_a_robot_times_every_stage_for_half_a_second(tmp_path, capsys):
  from pidtune.studies.report import main as bench_main

  assert bench_main(["--robot", ROBOT, "--task", REACH, "--quick", "--out", str(tmp_path)]) == 0
  rep = json.loads((tmp_path / "bench_robot.json").read_text())
  assert [r["B"] for r in rep["rows"]] == [16, 64]
  for r in rep["rows"]:
    assert r["wall_s"] * r["timed_calls"] >= 0.5 and r["env_steps_per_s"] > 0
  assert (tmp_path / "bench_robot.md").read_text().startswith("# three_link")
  out = capsys.readouterr().out
  assert "bench: stage 1/2: B=16 as pidtune runs it (contacts " in out and "s left" in out and "s in all" in out


def test_a_realistic_problem_reads_its_drives_file_once(monkeypatch):
  """The drives file is parsed once per Problem: its checks, the simulator's plant, the gains'
  controller check and the baselines all read the Robot's one `Drives` (read-only, shared)."""
  import pytest

  import pidtune.robots.drives as D
  from pidtune import settings as S
  from pidtune.problem import load_problem

  calls = []
  real = D.load_drives
  monkeypatch.setattr(D, "load_drives", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
  arm = Path(__file__).resolve().parent / "robots" / "three_link"  # a fresh Robot (the thesis arm's is cached)
  p = load_problem(robot=arm / "velocity.toml", task=arm / "points.toml", sim=S.SimSettings(plant="realistic"))
  p.gains_with({"yaw": (1.0, 0.0, 0.1)})
  p.with_joints(("yaw", "pitch")).baseline()
  drives = p.robot.load_drives()
  assert len(calls) == 1 and p.robot.load_drives() is drives
  with pytest.raises(ValueError, match="read-only"):  # shared, so no reader may change it
    drives.torque_bandwidth[0] = 1.0


def test_a_copy_of_the_thesis_arm_takes_its_apple(tmp_path):
  """A robot file named as the thesis arm (a drives variant, `pidtune calibrate`'s output) keeps the
  thesis arm's IK and apple: `--apple` and no task work, and the tuned joints are J1 J2."""
  import shutil

  from pidtune.problem import load_problem
  from pidtune.robots import apple_arm

  src = Path(apple_arm.__file__).parent
  for f in ("apple_arm.xml", "robot.toml", "drives.toml"):
    shutil.copy(src / f, tmp_path / f)
  p = load_problem(robot=tmp_path / "robot.toml", apples=[[0.0, 0.6, 0.5]])
  assert p.joints == ("J1", "J2") and p.task.kind == "apples" and len(p) == 1
  assert load_problem(robot=tmp_path / "robot.toml").task.points.tolist() == [[0.0, 0.625, 0.5]]
