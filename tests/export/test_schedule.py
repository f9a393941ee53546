"""`pidtune export --run DIR --schedule` (issue 22): a conditioned run's gain table beside the
ros2 file. Oracles from outside the writer: the tuner's own recommendation at the grid's points
(bit for bit after the file's round trip), a brute-force nearest-point rule in numpy, the
controller's parameter definition (`jtc_keys.toml`, read here, not through the writer), the
parameters file read back by pidtune's reader; refusals before any gate work."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from pidtune import cli
from pidtune.export import read, schedule
from pidtune.files import InputError

GATE = ["--gate-targets", "3", "--gate-plants", "1", "--gate-seeds", "1"]


def _run(tmp, tuner):
  from pidtune.run import presets as P
  from pidtune.run.experiment import Run

  cfg = P.multi_config(P.MultiApple(n_train=4, n_test=3, tuner=tuner, plant="ideal", batch=8, updates=2,
                                    log_every=2, per_candidate=2, motion="fast"))
  run = Run(cfg, tmp / tuner)
  run.train(progress=False)
  run.finish()
  return run


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
  tmp = tmp_path_factory.mktemp("schedule")
  run = _run(tmp, "ccmaes")
  out = tmp / "gains.yaml"
  rc = cli.main(["export", "--run", str(run.dir), "--format", "ros2", "--out", str(out), "--schedule",
                 "--schedule-grid", "2,1", *GATE, "--force"])
  return run, out, rc


def test_rows_are_the_tuners_gains_at_the_grid_and_round_trip(exported):
  run, out, rc = exported
  assert rc == 0
  s = schedule.load(Path(f"{out}{schedule.SUFFIX}"))
  pts = schedule.grid_points(np.array(run.cfg.train_apples), (2, 1))
  np.testing.assert_array_equal(s.points, pts)
  want = np.asarray(run.tuner.recommend(run.state, pts), np.float64)
  np.testing.assert_array_equal(s.gains, want)  # float32 -> float64 -> YAML -> float64: exact
  assert s.joints == tuple(run.joints) and not np.array_equal(s.gains[0], s.gains[1])
  # the parameters file holds the startup row, as pidtune's reader reads it back
  gf = read(out)
  np.testing.assert_array_equal(gf.gains(list(run.joints)), s.gains[s.startup_row])
  assert gf.meta["schedule"]["rows"] == 2 and gf.meta["schedule"]["startup_row"] == s.startup_row


def test_each_rows_params_are_controller_keys_with_the_rows_gains(exported):
  _, out, _ = exported
  s = schedule.load(Path(f"{out}{schedule.SUFFIX}"))
  jtc = tomllib.loads((Path(schedule.__file__).parent / "jtc_keys.toml").read_text())["jazzy"]
  mjcf = read(out).meta["joint_names"]
  for i, meta in enumerate(s.rows_meta):
    p = meta["params"]
    for j, g in zip(s.joints, s.gains[i]):
      assert [p[f"gains.{mjcf[j]}.{k}"] for k in "pid"] == list(g)
    for k in p:
      parts = k.split(".")
      if parts[0] == "gains":
        assert parts[2] in jtc["gains"], k
      elif len(parts) == 3:
        assert parts[0] == "constraints" and parts[2] in jtc["constraints_joint"], k
      else:
        assert parts[0] == "constraints" and parts[1] in jtc["constraints"], k
    assert meta["gate"]["passed"] in (True, False) and meta["gate"]["heldout_motions"] >= 0


def test_the_rule_is_the_nearest_row_and_every_heldout_motion_is_gated_once(exported):
  run, out, _ = exported
  s = schedule.load(Path(f"{out}{schedule.SUFFIX}"))
  held = np.array(run.cfg.test_apples)
  brute = [int(np.argmin([np.sqrt(((a - p) ** 2).sum()) for p in s.points])) for a in held]
  assert s.row_of(held).tolist() == brute
  counts = [m["gate"]["heldout_motions"] for m in s.rows_meta]
  assert counts == [brute.count(i) for i in range(len(s.points))]
  # a row the gate refused is announced in the header (written with --force)
  text = Path(f"{out}{schedule.SUFFIX}").read_text()
  assert ("WARNING" in text) == (not all(m["gate"]["passed"] for m in s.rows_meta))


def test_a_garbled_or_truncated_schedule_is_refused_naming_the_file(exported, tmp_path):
  _, out, _ = exported
  text = Path(f"{out}{schedule.SUFFIX}").read_text()
  for name, body in (("torn", text[: len(text) // 2]), ("garbled", "schedule: [\n"), ("empty", "")):
    p = tmp_path / f"{name}.schedule.yaml"
    p.write_text(body)
    try:
      schedule.load(p)
    except InputError as err:
      assert str(p) in str(err)
    else:  # a cut that still parses must still hold a whole table
      s = schedule.load(p)
      assert len(s.points) == len(s.gains) >= 1


def test_a_fixed_gain_run_and_a_format_without_rows_are_refused_in_one_line(exported, tmp_path, capsys):
  run, _, _ = exported
  rc = cli.main(["export", "--run", str(run.dir), "--format", "hebi", "--out", str(tmp_path / "g.xml"), "--schedule"])
  err = capsys.readouterr().err
  assert rc == 2 and err.count("\n") == 1 and "--format ros2" in err
  fixed = _run(tmp_path, "cmaes")
  rc = cli.main(["export", "--run", str(fixed.dir), "--format", "ros2", "--out", str(tmp_path / "f.yaml"),
                 "--schedule", *GATE])
  err = capsys.readouterr().err
  assert rc == 2 and "gives every target the same gains" in err.strip().splitlines()[-1]
  assert not (tmp_path / "f.yaml").exists() and not (tmp_path / f"f.yaml{schedule.SUFFIX}").exists()
