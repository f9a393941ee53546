"""The three published ROS 2 arms (tests/robots/published) from description to gains file the way a
user goes, with no hand edit between the commands: `pidtune import` (the README's line of
tests/robots/published), `pidtune train` a few updates, `pidtune tune` on a tiny budget, `pidtune
export` of the trained run — on the fast motion and the realistic plant (the commands' default),
in this process (`cli.main`, the commands' own code). The budgets test the path, not the gains;
what the default budgets find on each arm is the README's table, with its commands. The oracles:
the files each command writes, read as their consumers read them — the ros2 file's controller,
joints and command interface against the robot's own ros2_control tags and controllers.yaml, the
HEBI file by HEBI's reader (hebi-py), the gate's verdict in the file against the gate's report."""

import json
import math
import shlex
import shutil
from pathlib import Path

import pytest
import yaml

from pidtune import cli
from pidtune.export import gainset

PUB = Path(__file__).parent / "published"

#: `pidtune import`'s arguments for each arm: tests/robots/published/README.md's lines.
IMPORT = {
    "ur5e": [f"{PUB}/ur_description/urdf/ur_mocked.urdf.xacro", "--xacro-arg", "ur_type:=ur5e",
             "--xacro-arg", "name:=ur5e", "--package", f"ur_description={PUB}/ur_description"],
    "fr3": [f"{PUB}/franka_description/robots/fr3/fr3.urdf.xacro", "--xacro-arg", "ros2_control:=true",
            "--xacro-arg", "hand:=false", "--package", f"franka_description={PUB}/franka_description",
            "--controllers", f"{PUB}/fr3_ros_controllers.yaml"],
    "a2085": [f"{PUB}/hebi_description/urdf/kits/ros2_control/A-2085-06.urdf.xacro",
              "--xacro-arg", "config_pkg:=hebi_description",
              "--xacro-arg", "config_file:=config/arms/A-2085-06.cfg.yaml",
              "--package", f"hebi_description={PUB}/hebi_description"],
}
#: what each arm's controller takes: (export format, controller name, command interface); the HEBI
#: kit's modules run their own cascade from a gains file (hebi_hardware loads it), not a host JTC.
TARGET = {"ur5e": ("ros2", "joint_trajectory_controller_velocity", "velocity"),
          "fr3": ("ros2", "fr3_arm_controller", "effort"),
          "a2085": ("hebi", None, None)}
#: the gate's smallest sample (one held-out motion, one plant, one seed) and the shorter motion
#: preset: the path, not the verdict. Measured (this 2-core CPU, one process, 2026-12-25): the three
#: arms 804 s with an empty compilation cache, the slow motion and two gate plants 968 s (500 s warm).
GATE = ["--gate-plants", "1", "--gate-seeds", "1", "--gate-targets", "1"]
MOTION = ["--motion", "fast"]


def _next(said: str) -> list[str]:
  """The `pidtune tune` line `pidtune import` ends with, as arguments (without `pidtune`)."""
  line = next(l for l in said.splitlines() if l.startswith("next     pidtune tune "))
  return shlex.split(line.removeprefix("next     pidtune "))


def _flag(args: list[str], name: str) -> list[str]:
  """`name` and the values after it in `args` (up to the next flag), or []."""
  if name not in args:
    return []
  i = args.index(name) + 1
  j = next((k for k in range(i, len(args)) if args[k].startswith("--")), len(args))
  return args[i - 1:j]


@pytest.mark.parametrize("arm", ["ur5e", "fr3", "a2085"])
def test_a_published_arm_imports_trains_tunes_and_exports_without_a_hand_edit(arm, tmp_path, capsys):
  """Each command as the previous one's last line gives it: the tune line `pidtune import` prints
  (its format and controller terms: the UR5e's velocity feed-forward, the HEBI kit's gravity
  compensation), the export line `pidtune train` prints, only the budgets and output paths added."""
  d = tmp_path / arm
  assert cli.main(["import", *IMPORT[arm], "--out", str(d / "robot")]) == 0
  tune = _next(capsys.readouterr().out)
  from pidtune.robots.robot import load_robot

  r = load_robot(tune[tune.index("--robot") + 1])
  tuned = [j.name for j in r.joints if j.tuned]
  fmt, controller, interface = TARGET[arm]
  assert (_flag(tune, "--format")[1:] or ["ros2"]) == [fmt]  # the import chose the controller's own file
  where = [*_flag(tune, "--robot"), *_flag(tune, "--task")]
  terms = _flag(tune, "--terms")

  # train: two updates of two motions, with the tune line's controller terms; its result names
  # every tuned joint, its gains finite; it ends with the export line
  assert cli.main(["train", *where, *terms, "--updates", "2", "--batch", "2", *MOTION, "--run-dir", str(d / "run"),
                   "--no-progress"]) == 0
  res = json.loads((d / "run/result.json").read_text())
  pol = res["policy"]["gains"]
  assert sorted(pol) == sorted(tuned) and all(math.isfinite(x) for g in pol.values() for x in g)
  export = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("next     pidtune export --run"))
  export = shlex.split(export.split("   (")[0].removeprefix("next     pidtune "))

  # tune: one generation of two candidates on one plant; written if and only if its gate passed
  # (exit 0), the report beside the file either way, its recommendation over the tuned joints
  out = d / f"tuned.{'xml' if fmt == 'hebi' else 'yaml'}"
  o = tune.index("--out")
  tune[o + 1] = str(out)
  code = cli.main([*tune, "--generations", "1", "--popsize", "2", "--plants", "1", "--score-plants", "1", *GATE, *MOTION])
  rep = json.loads(Path(f"{out}.tune.json").read_text())
  assert sorted(rep["gains"]) == sorted(tuned)
  assert code == (0 if rep["gate"]["passed"] else 1) and out.exists() == rep["gate"]["passed"] == rep["written"]
  said = capsys.readouterr().out
  assert f"the gate {'PASSED' if rep['gate']['passed'] else 'REFUSED'}" in said

  # export the trained run as train's line gives it, in the tune line's format (--force: written
  # whatever the gate says, and the file says which)
  gains = d / f"gains.{'xml' if fmt == 'hebi' else 'yaml'}"
  export[export.index("--out") + 1] = str(gains)
  export[export.index("--format") + 1] = fmt
  assert cli.main([*export, *GATE, "--force"]) == 0
  text = gains.read_text()
  verdict = json.loads(Path(f"{gains}.gate.json").read_text())["passed"]
  meta = gainset.parse_meta(text, gains)  # the pidtune-meta comment, YAML or XML
  assert meta["gate"]["passed"] == verdict and meta["source"] == {"kind": "run", "path": str(d / "run"), "which": "policy"}
  assert ("safety gate: PASSED" if verdict else "WRITTEN ANYWAY") in text  # (an XML comment spells -- "- -")
  if fmt == "ros2":
    doc = yaml.safe_load(text)
    p = doc[controller]["ros__parameters"]
    assert p["joints"] == [j.mjcf for j in r.joints if j.tuned] and p["command_interfaces"] == [interface]
    for j in r.joints:
      if j.tuned:
        assert [p["gains"][j.mjcf][k] for k in ("p", "i", "d")] == pytest.approx(pol[j.name][:3], rel=1e-3)
  else:
    from hebi import GroupCommand

    cmd = GroupCommand(len(tuned))
    cmd.read_gains(str(gains))  # HEBI's own reader of its gains files
    for i, name in enumerate(tuned):
      got = [float(getattr(cmd, f"position_{k}")[i]) for k in ("kp", "ki", "kd")]
      assert got == pytest.approx(pol[name][:3], rel=1e-3)
  shutil.rmtree(d / "run")  # the run's checkpoints: the largest files, no longer needed
