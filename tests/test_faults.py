"""Fault injection: runs killed with SIGKILL and resumed, files truncated or garbled, bad input.

What a user gets is checked from outside: exit status, the one line on stderr, and the bytes of
every file. The training kill runs the real script on its default batch shape (B = 64) over two
XLA host devices, the case that failed before (issue 7).
"""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

# orbax's async readers report the failed restores of garbled checkpoints as unraisable
# exceptions after the test has handled them; they are expected here.
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")

ROOT = Path(__file__).resolve().parent.parent
TWO_DEVICES = {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"}


def start(args, env_extra=None, **kw):
  env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
  env.update(env_extra or {})
  return subprocess.Popen([sys.executable, *map(str, args)], cwd=ROOT, env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def run(args, env_extra=None, timeout=900):
  p = start(args, env_extra)
  out, err = p.communicate(timeout=timeout)
  return p.returncode, out, err


def kill_when(p, ready, timeout=600):
  """SIGKILLs `p` as soon as `ready()` holds; fails if `p` ended first."""
  t0 = time.monotonic()
  while not ready():
    assert p.poll() is None, f"ended before the kill: {p.communicate()[1][-2000:]}"
    assert time.monotonic() - t0 < timeout
    time.sleep(0.02)
  p.send_signal(signal.SIGKILL)
  p.communicate()
  assert p.returncode == -signal.SIGKILL


def metrics_rows(d):
  with open(d / "metrics.csv", newline="") as f:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


def samples(d):
  blocks = [np.load(p) for p in sorted((d / "samples").glob("*.npz"))]
  return {k: np.concatenate([b[k] for b in blocks]) for k in ("step", "gains", "reward", "crashed", "idx")}


def last_checkpoint(d):
  """The newest checkpoint's arrays, restored onto this process's first device (the run saved
  them replicated over two)."""
  import jax
  import orbax.checkpoint as ocp

  path = sorted((d / "checkpoints").glob("[0-9]*"))[-1].resolve()
  ckpt = ocp.StandardCheckpointer()
  dev = jax.sharding.SingleDeviceSharding(jax.devices()[0])
  target = jax.tree.map(lambda m: jax.ShapeDtypeStruct(m.shape, m.dtype, sharding=dev),
                        ckpt.metadata(path).item_metadata)
  return path.name, ckpt.restore(path, target)


def without_wall(result):
  return {k: v for k, v in result.items() if k != "wall_s"}


# ---- training: SIGKILL after a checkpoint, then --resume ----------------------------------------

# default preset (B = 64, both joints, the realistic plant), on the fast motion: half the rollout's steps
TRAIN = ["--updates", "12", "--log-every", "2", "--no-progress", "--motion", "fast"]


def test_killed_training_resumes_to_the_uninterrupted_run_bit_for_bit(tmp_path):
  script = ROOT / "experiments" / "single_apple.py"
  ref, killed = tmp_path / "ref", tmp_path / "killed"
  rc, _, err = run([script, *TRAIN, "--run-dir", ref], TWO_DEVICES)
  assert rc == 0, err[-3000:]

  p = start([script, *TRAIN, "--run-dir", killed], TWO_DEVICES)
  kill_when(p, lambda: any((killed / "checkpoints").glob("*/pidtune.json")))
  assert not (killed / "result.json").exists()
  assert len(metrics_rows(killed)) < 12

  rc, out, err = run([script, "--resume", killed, "--no-progress"], TWO_DEVICES)
  assert rc == 0, err[-3000:]
  rows = metrics_rows(killed)
  assert [int(r["step"]) for r in rows] == list(range(1, 13))  # every update exactly once
  assert rows == metrics_rows(ref)
  a, b = samples(killed), samples(ref)
  np.testing.assert_array_equal(a["step"], np.arange(1, 13))
  for k in a:
    np.testing.assert_array_equal(a[k], b[k], err_msg=k)
  (na, sa), (nb, sb) = last_checkpoint(killed), last_checkpoint(ref)
  assert na == nb == "00000012"
  import jax

  for x, y in zip(jax.tree.leaves(sa), jax.tree.leaves(sb)):
    np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
  ra = json.loads((killed / "result.json").read_text())
  rb = json.loads((ref / "result.json").read_text())
  assert without_wall(ra) == without_wall(rb)


# ---- sweeps: SIGKILL mid-chunk, a torn last row --------------------------------------------------

SWEEP = ["-m", "pidtune.cli", "sweep", "--joints", "J1", "--samples", "384", "--chunk", "64",
         "--no-plots", "--no-progress"]


def test_killed_sweep_reruns_to_the_uninterrupted_csv(tmp_path):
  ref, killed = tmp_path / "ref.csv", tmp_path / "killed.csv"
  rc, _, err = run([*SWEEP, "--out", ref])
  assert rc == 0, err[-3000:]
  full = ref.read_bytes()
  assert full.count(b"\r\n") == 385  # csv's own line ending, header + rows

  p = start([*SWEEP, "--out", killed])
  kill_when(p, lambda: killed.is_file() and killed.read_bytes().count(b"\n") > 1)
  part = killed.read_bytes()
  kept = part.count(b"\n") - 1  # complete rows at the kill
  assert 0 < kept < 384 and full.startswith(part)
  with open(killed, "ab") as f:  # as if killed mid-row as well
    f.write(full[len(part):len(part) + 30])
  torn = killed.read_bytes()
  kept = torn.count(b"\n") - 1
  assert not torn.endswith(b"\n")

  rc, _, err = run([*SWEEP, "--out", killed])
  assert rc == 0, err[-3000:]
  assert f"{kept} already in" in err
  assert killed.read_bytes() == full  # no row lost or repeated, CRLF endings kept


# ---- checkpoints and run-directory files, corrupted in place -------------------------------------

@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
  """A finished tiny run (8 updates, checkpoints at 4 and 8) and its final state."""
  from pidtune.run.experiment import Run

  from helpers import config

  d = tmp_path_factory.mktemp("faults") / "run"
  run = Run(config(updates=8), d)
  run.train(progress=False)
  run.finish()
  return d, run.state


def _key_data(state):
  import jax

  return state.replace(key=jax.random.key_data(state.key))


def copy_run(src, dst):
  shutil.copytree(src, dst)
  return dst


def garble(path: Path) -> None:
  """Overwrites the middle of a file with bytes that are neither valid UTF-8 nor its format."""
  data = bytearray(path.read_bytes())
  mid = len(data) // 2
  junk = b"\xff\x00{garbled\xfe"
  data[mid:mid + len(junk)] = junk
  path.write_bytes(bytes(data))


def test_corrupt_newest_checkpoint_falls_back_to_the_previous_one(tiny_run, tmp_path, capfd):
  import jax

  from pidtune.run.experiment import Run

  src, final = tiny_run
  d = copy_run(src, tmp_path / "run")
  biggest = max((p for p in (d / "checkpoints" / "00000008").rglob("*") if p.is_file()),
                key=lambda p: p.stat().st_size)
  with open(biggest, "r+b") as f:  # truncated, as a full disk or a kill mid-copy leaves it
    f.truncate(biggest.stat().st_size // 2)
  capfd.readouterr()
  run = Run.resume(d)
  err = capfd.readouterr().err
  assert int(run.state.step) == 4
  assert "pidtune: note:" in err and "00000008" in err and "previous checkpoint (step 4)" in err
  assert len(err.strip().splitlines()) == 1
  assert [int(r["step"]) for r in metrics_rows(d)] == [1, 2, 3, 4]
  assert not (d / "checkpoints" / "00000008").exists() and any((d / "corrupt").iterdir())
  run.train(progress=False)  # the four updates are redone, identically
  for a, b in zip(jax.tree.leaves(run.state.actor), jax.tree.leaves(final.actor)):
    np.testing.assert_array_equal(a, b)
  assert metrics_rows(d) == metrics_rows(src)


def test_every_garbled_file_is_named_or_harmless(tiny_run, tmp_path, capfd):
  """Each file of a run directory garbled in turn: the resume either refuses with one line that
  names the file, or falls back with a one-line note that names it, or (a file that resume does
  not read: figures, results, the older checkpoint) goes on unaffected."""
  import jax

  from pidtune.files import InputError
  from pidtune.run.experiment import Run

  src, final = tiny_run
  files = sorted(p.relative_to(src) for p in src.rglob("*") if p.is_file())
  assert len(files) > 15
  outcomes = {}
  for i, rel in enumerate(files):
    d = copy_run(src, tmp_path / f"r{i}")
    garble(d / rel)
    capfd.readouterr()
    try:
      run = Run.resume(d)
    except InputError as err:
      msg = str(err)
      assert "\n" not in msg and (rel.name in msg or rel.parent.name in msg), (rel, msg)
      outcomes[str(rel)] = "refused"
      continue
    note = capfd.readouterr().err
    if note:
      assert len(note.strip().splitlines()) == 1 and rel.name in note, (rel, note)
      outcomes[str(rel)] = "fell back"
      assert int(run.state.step) == 4
    else:  # not read, or not needed: the state is the final one
      outcomes[str(rel)] = "unaffected"
      assert int(run.state.step) == 8, rel
      same = jax.tree.map(lambda a, b: bool(np.array_equal(a, b)),
                          _key_data(run.state), _key_data(final))
      assert all(jax.tree.leaves(same)), (rel, same)  # every array: params, optimisers, key
    shutil.rmtree(d)
  assert outcomes["settings.json"] == outcomes["metrics.csv"] == "refused"
  assert all(outcomes[str(f)] == "refused" for f in files if f.parts[0] == "samples")
  newest = [str(f) for f in files if f.parts[:2] == ("checkpoints", "00000008")]
  assert all(outcomes[f] == "fell back" for f in newest), outcomes  # each damaged file named
  print(json.dumps(outcomes, indent=1))


# ---- bad input: one line, exit 2, nothing written, JAX never imported ----------------------------

PROBE = """
import runpy, sys
sys.argv = sys.argv[1:]
try:
  if sys.argv[0] == "pidtune":
    from pidtune.cli import main
    code = main(sys.argv[1:])
  else:
    runpy.run_path(sys.argv[0], run_name="__main__")
    code = 0
except SystemExit as e:
  code = e.code
print("JAX_IMPORTED" if "jax" in sys.modules else "NO_JAX", file=sys.stderr)
sys.exit(code)
"""


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
  d = tmp_path_factory.mktemp("inputs")
  (d / "empty").mkdir()
  (d / "full").mkdir()
  (d / "full" / "x.txt").write_text("x")
  (d / "two_cells.csv").write_text("J1.Kp,J1.Ki,J1.Kd\n100,0\n")
  (d / "result.json").write_text('{"reward": -1}')
  (d / "garbled").mkdir()
  (d / "garbled" / "settings.json").write_text('{"experiment": "single_apple-both", "agent": {')
  # a multi-apple run directory, as far as a resume reads it first
  from pidtune.run.presets import MultiApple, multi_config

  (d / "multi").mkdir()
  (d / "multi" / "settings.json").write_text(json.dumps(multi_config(MultiApple(n_train=2, n_test=2)).to_json()))
  return d


SINGLE = str(ROOT / "experiments" / "single_apple.py")
MULTI = str(ROOT / "experiments" / "multi_apple.py")
CASES = [
    ([SINGLE, "--resume", "{d}/missing"], "no such directory"),
    ([SINGLE, "--resume", "{d}/empty"], "the directory is empty"),
    ([SINGLE, "--run-dir", "{d}/full"], "is not empty"),
    ([SINGLE, "--batch", "0"], "batch must be an integer >= 1, got 0"),
    ([SINGLE, "--batch", "many"], "argument --batch: invalid int value: 'many'"),
    ([SINGLE, "--apple", "0", "0.9", "0.5"], "y=0.9 is outside the workspace"),
    ([SINGLE, "--resume", "{d}/multi"], "it is a multi_apple run"),
    ([SINGLE, "--resume", "{d}/garbled"], "garbled/settings.json' is not valid JSON"),
    ([SINGLE, "--resume", "{d}/multi", "--batch", "4"], "drop --batch"),
    ([MULTI, "--n-train", "0"], "the apple set is empty"),
    (["pidtune", "evaluate", "--sim-dt", "0"], "sim_dt must be a finite number > 0"),
    (["pidtune", "evaluate", "--gains", "J1=1,0,0", "--gains", "J1=2,0,0"], "names J1 twice"),
    (["pidtune", "evaluate", "--apple", "-0.9,0.6,0.5"], "x=-0.9 is outside the workspace"),
    (["pidtune", "sweep", "--samples", "4", "--chunk", "-1", "--out", "{d}/new.csv"], "--chunk must be"),
    (["pidtune", "sweep", "--gains-csv", "{d}/two_cells.csv", "--joints", "J1", "--out", "{d}/new.csv"],
     "line 2: J1.Kp, J1.Ki, J1.Kd must all be numbers"),
    (["pidtune", "sweep", "--grid", "J1.Kp=0:1000:100000", "J1.Kd=0:100:100000", "--out", "{d}/new.csv"],
     "10,000,000,000 rows, more than"),
    (["pidtune", "sweep", "--samples", "0", "--out", "{d}/new.csv"], "--samples must be >= 1, got 0"),
    (["pidtune", "sweep", "--samples", "4", "--out", "{d}/result.json"], "is not a sweep CSV"),
    (["pidtune", "sweep", "--samples", "4", "--heatmap", "J1.Kq,J1.Kd", "--out", "{d}/new.csv"],
     "--heatmap 'J1.Kq,J1.Kd' must name two"),
    ([str(ROOT / "experiments" / "benchmark.py"), "--steps", "0", "--out", "{d}/bench"], "--steps must be"),
    ([str(ROOT / "experiments" / "sweep.py"), "--samples", "0", "--out", "{d}/new.csv"], "--samples must be"),
    (["pidtune", "train", "--run-dir", "{d}/t"], "--task FILE is required"),
    (["pidtune", "train", "--experiment", "dance"], "--experiment must be one of single_apple, multi_apple, task"),
    (["pidtune", "train", "--task", "{d}/missing.toml", "--run-dir", "{d}/t"], "missing.toml"),
    (["pidtune", "train", "--task", "{d}/two_cells.csv", "--robot", "{d}/missing_robot.toml"], "missing_robot.toml' does not exist"),
    (["pidtune", "train", "--resume", "{d}/multi"], "it is a multi_apple run"),
]


def snapshot(d):
  return {str(p.relative_to(d)): p.read_bytes() if p.is_file() else None for p in d.rglob("*")}


@pytest.mark.parametrize("args, needle", CASES, ids=[" ".join(c[0][1:]) for c in CASES])
def test_bad_input_one_line_exit_2_nothing_written_before_jax(inputs, args, needle):
  before = snapshot(inputs)
  rc, out, err = run(["-c", PROBE, *[a.format(d=inputs) for a in args]], timeout=120)
  lines = err.strip().splitlines()
  assert rc == 2, err
  assert lines[-1] == "NO_JAX", err
  assert len(lines) == 2 and lines[0].startswith("pidtune: error: ") and needle in lines[0], err
  assert snapshot(inputs) == before  # nothing created, nothing touched


@pytest.mark.parametrize("args", [[SINGLE, "--help"], [MULTI, "--help"], ["pidtune", "sweep", "--help"],
                                  ["pidtune", "evaluate", "--help"]])
def test_help_before_jax(args):
  rc, out, err = run(["-c", PROBE, *args], timeout=120)
  assert rc == 0 and "usage:" in out and err.strip() == "NO_JAX", err


def test_a_study_stream_torn_by_a_kill_keeps_its_complete_rows(tmp_path):
  """The studies' JSON-lines streams (calibration, sensitivity): a kill mid-write leaves a torn
  last line; the resume keeps the complete rows of the same settings, drops the rest from the
  file, and the next row appends after them."""
  from pidtune.files import append_jsonl, resume_jsonl

  p = tmp_path / "rows.jsonl"
  rows = [{"seed": 0, "n": 3, "x": 1.5}, {"seed": 1, "n": 4, "x": 2.0}, {"seed": 2, "n": 3, "x": 0.25}]
  text = "".join(json.dumps(r) + "\n" for r in rows) + json.dumps({"seed": 3, "n": 3})[:9]  # torn
  p.write_text(text)
  done = resume_jsonl(p, {"n": 3}, "seed")
  assert sorted(done) == [0, 2] and done[2]["x"] == 0.25
  assert [json.loads(line)["seed"] for line in p.read_text().splitlines()] == [0, 2]
  append_jsonl(p, {"seed": 3, "n": 3})
  assert sorted(resume_jsonl(p, {"n": 3}, "seed")) == [0, 2, 3]
  assert resume_jsonl(tmp_path / "none.jsonl", {"n": 3}, "seed") == {}


def test_a_killed_calibrate_goes_on_from_its_journal_to_the_unbroken_fit(tmp_path):
  """`pidtune calibrate` SIGKILLed after its first iteration leaves its --out holding only the
  journal (the state after that iteration, written atomically, the parameters so far by name); the
  same command run again goes on from it (says so) to the unbroken fit's parameters and delay, bit
  for bit (the iterations are deterministic; the unbroken fit runs in this process, the resumed
  one too). A garbled journal, or one of other settings, is one line and exit 2 before any work.
  The three-link arm's yaw on its torque drives, a 2.2 s excitation log (the shortest calibrate takes is 2 s): a small, fast fit."""
  from pidtune import settings as S
  from pidtune.cli import main
  from pidtune.identify import excite as X
  from pidtune.identify.commands import JOURNAL, CalibrateSettings, calibrate_plant
  from pidtune.identify.fit import simulate_log
  from pidtune.identify.logs import write_log
  from pidtune.robots.robot import load_robot

  robot = ROOT / "tests" / "robots" / "three_link" / "torque.toml"
  sim = S.SimSettings(plant="realistic")
  arm = load_robot(robot).load(sim.sim_dt)
  traj = X.excitation(arm, ("yaw",), sim.ctrl_dt).head(1100)
  gains = arm.default_gains[[arm.index("yaw")]]
  log = write_log(tmp_path / "log.csv", simulate_log(arm, sim, traj, ("yaw",), gains, key=1))
  # the drives file's structure kept (`--structure file`): the structure stage is the same in both
  # runs and tested on its own (tests/identify/test_structure.py); here it would only double the fits
  flags = ["--robot", str(robot), "--log", str(log), "--iterations", "3", "--structure", "file"]
  whole = calibrate_plant(CalibrateSettings(log=str(log), out=str(tmp_path / "whole"), robot=str(robot), iterations=3,
                                            structure="file"))

  out = tmp_path / "killed"
  journal = out / JOURNAL

  def one_iteration_done():
    try:
      return json.loads(journal.read_text())["state"]["it"] >= 1
    except (OSError, ValueError, KeyError):  # not written yet (the rename is atomic: never torn)
      return False

  kill_when(start(["-m", "pidtune.cli", "calibrate", *flags, "--out", out]), one_iteration_done)
  assert [f.name for f in out.iterdir()] == [JOURNAL]
  state = json.loads(journal.read_text())["state"]
  assert 1 <= state["it"] < 3 and set(state["values"]) == {p.name for p in whole.fit.pars}
  said = []
  resumed = calibrate_plant(CalibrateSettings(log=str(log), out=str(out), robot=str(robot), iterations=3,
                                              structure="file"), log=said.append)
  assert any("resumed from" in s for s in said), said
  np.testing.assert_array_equal(resumed.fit.values, whole.fit.values)
  assert resumed.fit.delay == whole.fit.delay and not journal.exists()
  # a garbled journal; a journal of other gains: one line each, exit 2, nothing else touched
  bad = tmp_path / "bad"
  bad.mkdir()
  (bad / JOURNAL).write_text('{"version": 1, "tag"')
  code, _, err = run(["-m", "pidtune.cli", "calibrate", *flags, "--out", bad])
  assert code == 2 and len(err.strip().splitlines()) == 1 and JOURNAL in err, err
  other = tmp_path / "other"
  other.mkdir()
  (other / JOURNAL).write_text(json.dumps(dict(json.loads(json.dumps({"version": 1, "tag": {"gains": [[1, 2, 3]]},
                                                                   "state": state})))))
  code, _, err = run(["-m", "pidtune.cli", "calibrate", *flags, "--out", other])
  assert code == 2 and "other settings" in err and len(err.strip().splitlines()) == 1, err
