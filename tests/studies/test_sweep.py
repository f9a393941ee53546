"""Sweeps: designs, the ground-truth check, streaming/resume, bad input."""

import csv
import json

import numpy as np
import pytest

from pidtune import cli, gains as G
from pidtune.problem import on_simulator
from pidtune.robots.apple_arm import constants as AA
from pidtune.sim.evaluate import evaluate
from pidtune.studies import sweep as SW


def test_grid_design_holds_unswept_gains_at_baseline():
  g = SW.grid_design(["J1.Kp=0:1000:3", "J2.Kd=0:100:2"], ("J1", "J2"))
  assert g.shape == (6, 2, 3)
  np.testing.assert_array_equal(np.unique(g[:, 0, 0]), [0, 500, 1000])
  np.testing.assert_array_equal(np.unique(g[:, 1, 2]), [0, 100])
  np.testing.assert_array_equal(g[:, 0, 1:], np.broadcast_to([0.0, 1.0], (6, 2)))  # J1 Ki, Kd baseline
  np.testing.assert_array_equal(g[:, 1, :2], np.broadcast_to([30.0, 0.0], (6, 2)))


def test_sobol_design_fills_the_ranges():
  g = SW.sobol_design(256, ("J1", "J2"), seed=1)
  flat = g.reshape(256, 2, 3)
  low, high = (b[0] for b in G.bounds(("J1",)))
  assert np.all(flat >= low) and np.all(flat <= high)
  for k in range(3):  # every eighth of each range is visited
    h, _ = np.histogram(flat[:, 0, k], bins=8, range=(low[k], high[k]))
    assert h.min() > 0


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, simulator):
  """A 2 x 2 grid of J1 gains at two apples, streamed to CSV."""
  out = tmp_path_factory.mktemp("sweep") / "s.csv"
  gains = SW.grid_design(["J1.Kp=100:800:2", "J1.Kd=1:20:2"], ("J1", "J2"))
  apples = np.array([AA.THESIS_APPLE, (0.2, 0.6, 0.5)])
  stats = SW.run_sweep(on_simulator(simulator, apples), gains, out, chunk=3, progress=False)
  return out, gains, apples, stats


def test_sweep_best_is_the_best_of_each_point_alone(tiny, simulator):
  out, gains, apples, stats = tiny
  assert stats["rows"] == 8
  best = SW.best_per_apple(SW.load(out, ("J1", "J2")), ("J1", "J2"))
  for apple, b in zip(apples, best):
    alone = [evaluate(apple, g[None], ("J1", "J2"), simulator).result.reward[0] for g in gains]
    i = int(np.argmax(alone))
    assert b["gains"]["J1"] == gains[i, 0].tolist()
    np.testing.assert_allclose(b["reward"], alone[i], rtol=1e-5)


def test_sweep_csv_columns(tiny):
  out = tiny[0]
  with open(out) as f:
    rows = list(csv.DictReader(f))
  assert list(rows[0]) == ["x", "y", "z", "J1.Kp", "J1.Ki", "J1.Kd", "J2.Kp", "J2.Ki", "J2.Kd",
                           "reward", "crashed", "J1.error", "J2.error"]
  assert len(rows) == 8


def test_interrupted_sweep_resumes_without_lost_or_repeated_rows(tiny, tmp_path, simulator):
  out, gains, apples, _ = tiny
  full = out.read_bytes()
  assert full.count(b"\r\n") == 9  # csv.writer's CRLF: header + 8 rows
  lines = full.split(b"\r\n")
  part = tmp_path / "part.csv"
  part.write_bytes(b"\r\n".join(lines[:4]) + b"\r\n" + lines[4][:10])  # 3 rows and a torn fourth
  stats = SW.run_sweep(on_simulator(simulator, apples), gains, part, chunk=3, progress=False)
  assert stats["new_rows"] == 5
  assert part.read_bytes() == full  # the repair keeps the file's line endings


def test_output_that_is_not_a_sweep_is_refused_untouched(tiny, tmp_path, simulator):
  _, gains, apples, _ = tiny
  for name, content in (("result.json", b'{\n  "reward": -1.0\n}'), ("note.txt", b"one line"),
                        ("bin.csv", b"\xff\xfe\x00\n\x01"), ("short.csv", b"x,y,z\n1,2\n")):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(ValueError, match="not a sweep CSV|another sweep's rows|not .* numbers"):
      SW.check_sweep(on_simulator(simulator, apples), gains, p)
    assert p.read_bytes() == content, name


def test_one_gain_set_over_several_apples_finishes(tmp_path, capsys):
  """Scoring one tuned gain set on a task's apples: no gain varies, the figures are skipped with
  a note and the sweep succeeds (issue 7, case 8)."""
  g = tmp_path / "one.csv"
  g.write_text("J1.Kp,J1.Ki,J1.Kd,J2.Kp,J2.Ki,J2.Kd\n800,0.5,5,800,0.2,5\n")
  out = tmp_path / "f.csv"
  args = ["sweep", "--joints", "J1", "J2", "--gains-csv", str(g), "--apple", "0.1,0.6,0.5",
          "--apple", "-0.2,0.7,0.5", "--out", str(out), "--no-progress"]
  assert cli.main(args) == 0
  err = capsys.readouterr().err
  assert "pidtune: note: no gain varies" in err
  best = json.loads((tmp_path / "f.csv.best.json").read_text())
  assert [b["apple"] for b in best] == [[0.1, 0.6, 0.5], [-0.2, 0.7, 0.5]]


def test_output_with_another_sweeps_rows_is_refused(tiny, tmp_path, simulator):
  out, gains, apples, _ = tiny
  before = out.read_bytes()
  with pytest.raises(ValueError, match="another sweep's rows"):
    SW.check_sweep(on_simulator(simulator, apples), gains[::-1], out)
  other = tmp_path / "other.csv"
  other.write_text("a,b,c\n1,2,3\n")
  with pytest.raises(ValueError, match="another sweep's rows"):
    SW.check_sweep(on_simulator(simulator, apples), gains, other)
  assert out.read_bytes() == before


@pytest.mark.parametrize("specs, needle", [
    (["J1.Kp=0:1000:0"], "has no points"),
    (["J1.Kp=0:1200:5"], "J1.Kp = 1200 is outside its range [0, 1000]"),
    (["J3.Kp=0:10:2"], "joint 'J3' is not among the swept joints"),
    (["J1.Kx=0:10:2"], "gain 'Kx' must be one of Kp, Ki, Kd"),
    (["J1.Kp=0:10"], "must read JOINT.GAIN=START:STOP:POINTS"),
])
def test_bad_grid_refused(specs, needle):
  with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
    SW.grid_design(specs, ("J1", "J2"))


def test_gains_csv_missing_columns_refused(tmp_path):
  p = tmp_path / "g.csv"
  p.write_text("J1.Kp,J1.Ki\n1,0\n")
  with pytest.raises(ValueError, match="lacks the columns J1.Kd, J2.Kp, J2.Ki, J2.Kd"):
    SW.read_gains_csv(p, ("J1", "J2"))
  p.write_text("J1.Kp,J1.Ki,J1.Kd\n1,0,-1\n")
  with pytest.raises(ValueError, match=r"J1.Kd of set 0 is -1.0; allowed range \[0, 100\]"):
    SW.read_gains_csv(p, ("J1",))


def test_cli_sweep_refuses_bad_input_before_work(tmp_path, capsys):
  out = tmp_path / "x.csv"
  assert cli.main(["sweep", "--grid", "J1.Kp=0:1000:0", "--out", str(out)]) == 2
  assert "has no points" in capsys.readouterr().err
  assert cli.main(["sweep", "--samples", "4", "--grid", "J1.Kp=0:1:2", "--out", str(out)]) == 2
  assert "exactly one of" in capsys.readouterr().err
  assert not out.exists()


def test_two_processes_over_loopback_split_the_sweep(tmp_path, simulator):
  """jax.distributed with two local processes: each sweeps its block of rows into its own part;
  together they are the single-process sweep."""
  import os
  import socket
  import subprocess
  import sys

  with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
  out = tmp_path / "mh.csv"
  common = [sys.executable, "-m", "pidtune.cli", "sweep", "--joints", "J1", "--samples", "6",
            "--out", str(out), "--no-plots", "--no-progress", "--coordinator", f"127.0.0.1:{port}",
            "--num-processes", "2", "--plant", "ideal"]
  env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
  procs = [subprocess.Popen(common + ["--process-id", str(i)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True) for i in range(2)]
  outs = [p.communicate(timeout=600) for p in procs]
  for p, (_, err) in zip(procs, outs):
    assert p.returncode == 0, err[-3000:]
  parts = [SW.load(f"{out}.part{i}of2.csv", ("J1",)) for i in range(2)]
  assert [len(p["reward"]) for p in parts] == [3, 3]
  single = tmp_path / "single.csv"
  SW.run_sweep(on_simulator(simulator, [AA.THESIS_APPLE], joints=("J1",)), SW.sobol_design(6, ("J1",), 0), single,
               progress=False)
  ref = SW.load(single, ("J1",))
  np.testing.assert_array_equal(np.concatenate([p["gains"] for p in parts]), ref["gains"])
  np.testing.assert_allclose(np.concatenate([p["reward"] for p in parts]), ref["reward"], rtol=1e-5)


def test_a_sweep_on_a_local_ray_writes_the_in_process_rows(tmp_path):
  """`pidtune sweep --ray local --workers 2`: its chunks of 2 rows scored on two Ray workers (each
  its own simulator) and written in order; the CSV is the in-process sweep's,
  byte for byte (a row's noise comes from its index, not from where it ran)."""
  pytest.importorskip("ray")
  import subprocess
  import sys

  common = [sys.executable, "-m", "pidtune.cli", "sweep", "--joints", "J1", "--samples", "6", "--chunk", "2",
            "--no-plots", "--no-progress", "--plant", "ideal"]
  for name, extra in (("here.csv", []), ("ray.csv", ["--ray", "local", "--workers", "2"])):
    res = subprocess.run(common + ["--out", str(tmp_path / name), *extra], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
  assert "ray local: 2 workers" in res.stderr
  here, ray = ((tmp_path / n).read_bytes() for n in ("here.csv", "ray.csv"))
  assert len(here.splitlines()) == 7 and ray == here


@pytest.mark.parametrize("plant", ["ideal", "realistic"])
def test_perturbed_rows_do_not_depend_on_the_chunking(tmp_path, simulator, realistic, plant):
  """Each row's noise and plants come from its row index: chunks of 2 and of 5 give the same rows.

  On the ideal plant (perturbed masses, friction, payload; no noise) to 1e-3 relative: the two
  chunk sizes are two compiled batch shapes, whose float32 sums XLA may round apart in the last
  bits (seen 2026-12-17 on this kind of machine); a row drawing another row's plant moves its
  reward by percents. On the realistic plant (the fast motion, where the spring's loop chatters)
  those last bits grow through the chaotic loop (measured: 3 of 5 rows up to 9 % apart on one
  machine, equal to the bit on another), so there the row mapping rests on the ideal case and only
  the sweep's completeness is checked: five distinct rows."""
  from pidtune import settings as S

  sim = simulator if plant == "ideal" else realistic
  gains = SW.sobol_design(5, ("J1", "J2"), seed=3)
  apples = np.array([(0.1, 0.55, 0.5)])
  fast = S.TrajectorySettings(motion="fast")
  pert = S.Perturbations()
  rows = []
  for chunk in (2, 5):
    out = tmp_path / f"c{chunk}.csv"
    SW.run_sweep(on_simulator(sim, apples, traj=fast), gains, out, chunk=chunk, progress=False,
                 scoring=SW.Scoring(pert, samples=2, objective="p5", seed=9))
    rows.append(SW.load(out, ("J1", "J2")))
  if plant == "ideal":
    # measured 4.2e-4 on 1 of 5 rows since the apple sits at the site (2026-12-17; the composite's
    # fields are bitwise equal across the two batch shapes, the rollout's float32 sums are not):
    # still 10x below what a row drawing another row's plant moves
    np.testing.assert_allclose(rows[0]["reward"], rows[1]["reward"], rtol=1e-3)
  assert len(set(rows[0]["reward"].tolist())) == 5


def test_sweep_refuses_to_resume_on_another_plant(tmp_path, capsys):
  out = tmp_path / "s.csv"
  args = ["sweep", "--grid", "J1.Kp=100:800:2", "--out", str(out), "--no-plots", "--no-progress",
          "--motion", "fast", "--plant", "ideal"]
  assert cli.main(args) == 0
  record = json.loads((tmp_path / "s.csv.plant.json").read_text())
  assert record == {"plant": "ideal", "motion": "fast", "randomize": False}
  capsys.readouterr()
  before = out.read_bytes()
  assert cli.main(args[:-1] + ["realistic"]) == 2
  err = capsys.readouterr().err
  assert "plant = 'ideal', not 'realistic'" in err and err.count("\n") == 1
  assert out.read_bytes() == before
