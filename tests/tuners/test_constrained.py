"""The constrained robust search (`pidtune tune`'s) on a toy problem with a known constrained
optimum, and `pidtune tune` end to end on the three-link test arm."""

import json

import numpy as np
import pytest

from pidtune.sim.feasibility import CRASH_VIOLATION, ROLLED_MARGIN_VIOLATION
from pidtune.tuners import constrained as C


def _toy(gains, stream, n):
  """reward = -|g - (0.8, 0.5, 0.5)|^2 plus one noise draw per plant shared by every candidate
  (common random numbers: the ranking is noise-free), constraint g_0 <= 0.6 (its figure g_0 / 0.6);
  the constrained optimum is g = (0.6, 0.5, 0.5), reward -0.04; the unconstrained one g_0 = 0.8."""
  g = gains.reshape(len(gains), 3)
  noise = np.random.default_rng(stream).normal(0, 1e-3, n)
  rewards = -np.sum((g - [0.8, 0.5, 0.5]) ** 2, axis=1)[:, None] + noise[None]
  ratio = g[:, 0] / 0.6
  return C.Scored(gains=np.asarray(gains), reward=rewards.mean(1), rewards=rewards,
                  violation=np.maximum(0.0, ratio - 1.0), ratios={"g0": ratio}, crashed=np.zeros(len(g), bool))


@pytest.mark.parametrize("constrained, g0", [(True, 0.6), (False, 0.8)])
def test_the_search_finds_the_toys_constrained_and_unconstrained_optimum(constrained, g0):
  r = C.search(_toy, np.zeros((1, 3)), np.ones((1, 3)),
               C.Search(generations=40, popsize=16, plants=4, score_plants=16, constrained=constrained, scale="linear"))
  g = r["gains"].reshape(3)
  # 0.02: measured within 0.0001 (g_0) and 0.003 (the others) on seeds 0-2 after 40 generations of 16; a feasible
  # candidate approaches the boundary from inside, so the constrained g_0 is at most 0.6
  assert abs(g[0] - g0) < 0.02 and np.allclose(g[1:], 0.5, atol=0.05)
  if constrained:
    assert r["feasible"] and g[0] <= 0.6
  assert r["rollouts"] == 40 * 16 * 4 + len(r["finalists"]) * 16


def _near(b, radius):
  """The toy's reward with a feasible region of `radius` about `b` alone (violation: the distance past it)."""
  def fn(gains, stream, n):
    s = _toy(gains, stream, n)
    d = np.linalg.norm(gains.reshape(len(gains), 3) - b, axis=1)
    return C.Scored(gains=s.gains, reward=s.reward, rewards=s.rewards, violation=np.maximum(0.0, d - radius),
                    ratios={"d": d / radius}, crashed=s.crashed)
  return fn


@pytest.mark.parametrize("radius, constrained, picked", [
    (0.01, True, "baseline"),  # only the baseline is feasible: a feasible set ranks before any infeasible one
    (-1e-3, True, "baseline"),  # none feasible: the baseline violates least (1e-3 against > 0.1)
    (0.01, False, 0),  # unconstrained: the reward decides, and the baseline's (-0.54) is the worst
])
def test_a_search_that_finds_nothing_better_recommends_the_baseline(radius, constrained, picked):
  """The pick's rule over the finalists and the robot's own gains, on the same plants: 2 generations
  of 4 from the box's centre (0.5, 0.5, 0.5) get nowhere near the baseline (0.2, 0.2, 0.2)."""
  b = np.full((1, 3), 0.2)
  r = C.search(_near(b[0], radius), np.zeros((1, 3)), np.ones((1, 3)),
               C.Search(generations=2, popsize=4, plants=2, score_plants=4, constrained=constrained, scale="linear"),
               baseline=b)
  if picked == "baseline":
    assert r["pick"] == "baseline" and np.array_equal(r["gains"], b) and r["vs_baseline"]["mean"] == 0.0
    assert r["feasible"] == (radius > 0) and r["reward"] == r["baseline"]["reward"]
    assert all(row["violation"] > 0 for row in r["finalists"])  # none of them was
  else:
    assert isinstance(r["pick"], int) and r["reward"] > r["baseline"]["reward"] and r["vs_baseline"]["mean"] > 0


def test_feasible_ranks_before_infeasible_and_less_violation_first():
  s = C.Scored(gains=np.zeros((3, 1, 3)), reward=np.array([-2.9, -0.01, -0.01]), rewards=np.zeros((3, 1)),
               violation=np.array([0.0, 0.5, 0.1]), ratios={}, crashed=np.zeros(3, bool))
  assert list(np.argsort(C.fitness(s))) == [0, 2, 1]


def test_none_feasible_the_fewest_crashed_plants_pick_first_then_the_least_violation():
  """The finalists' pick (`pick_of`) where none is feasible: a set that crashed on no plant beats
  any that crashed; of two crashed, the one on fewer plants, whatever their violations (a crashed
  rollout's clipped figures swamp the sum: the FR3's pick had crashed on all 64 plants, its
  baseline on some, and the sum ranked the pick first); ties in crashes go to the violation."""
  def scored(rate, violation):
    rate, violation = np.asarray(rate, float), np.asarray(violation, float)
    n = len(rate)
    return C.Scored(gains=np.zeros((n, 1, 3)), reward=np.full(n, -1.0), rewards=np.full((n, 4), -1.0),
                    violation=violation, ratios={}, crashed=rate > 0, crash_rate=rate)

  cv = CRASH_VIOLATION
  assert C.pick_of(scored([1.0, 0.25, 0.0], [cv + 1.0, cv + 5e6, 9e6])) == 2
  assert C.pick_of(scored([1.0, 0.25], [cv + 1.0, cv + 5e6])) == 1
  assert C.pick_of(scored([0.5, 0.5, 0.75], [cv + 3.0, cv + 2.0, cv])) == 1
  # the journal's replayed sets carry no fraction: a crash counts whole, the old order
  old = C.Scored(gains=np.zeros((2, 1, 3)), reward=np.full(2, -1.0), rewards=np.full((2, 1), -1.0),
                 violation=np.array([cv + 2.0, cv + 1.0]), ratios={}, crashed=np.array([True, True]))
  assert C.pick_of(old) == 1


def test_tune_end_to_end_on_the_test_arm(tmp_path, capsys):
  """`pidtune tune` on the three-link arm's task (ideal plant, a tiny budget): the gate runs on
  the recommendation with the tuner's own tolerances, the file is written if it passes (else exit
  1 and nothing written), the reports say which, and a second run refuses to overwrite them."""
  from pathlib import Path

  from pidtune import cli

  robot = Path(__file__).resolve().parents[1] / "robots" / "three_link"
  out = tmp_path / "arm.ros2.yaml"
  argv = ["tune", "--robot", str(robot / "three_link.toml"), "--task", str(robot / "points.toml"), "--plant", "ideal",
          "--out", str(out), "--generations", "2", "--popsize", "4", "--plants", "1", "--score-plants", "2",
          "--gate-targets", "2", "--gate-plants", "1", "--gate-seeds", "1"]
  rc = cli.main(argv)
  r = json.loads(Path(f"{out}.tune.json").read_text())
  gate = json.loads(Path(f"{out}.gate.json").read_text())
  assert rc == (0 if gate["passed"] else 1) and out.exists() == gate["passed"] == r["gate"]["passed"]
  assert gate["tolerances"] == r["tolerances"]  # tuned against exactly what the gate checked
  assert r["rollouts"] == 2 * 4 * 1 + len(r["finalists"]) * 2 and set(r["gains"]) == {"yaw", "pitch", "elbow"}
  md = Path(f"{out}.tune.md").read_text()
  assert "pidtune tune" in md and f"]({out.name}.tune.png)" in md  # the Bode and step plot beside the report
  assert Path(f"{out}.tune.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and r["plot"] == f"{out}.tune.png"
  assert set(r["margins"]) == set(r["margins_baseline"]) == {"yaw", "pitch", "elbow"}
  assert all("step_overshoot" in v for v in r["margins"].values())
  import shlex

  exp = shlex.split(r["export"])  # the reproducing command, quoted for a shell
  assert exp[0] == "export" and exp[exp.index("--origin") + 1].startswith("pidtune tune (seed 0")
  if out.exists():  # the file says where its gains came from
    assert "from pidtune tune (seed 0" in out.read_text()
  assert not Path(f"{out}.tune.journal.jsonl").exists()  # the report holds the record now
  capsys.readouterr()
  assert cli.main(argv) == 2  # the outputs exist: refused before any work
  assert "exists" in capsys.readouterr().err


_KILLABLE = """
import sys, time
import numpy as np
sys.path.insert(0, {tests!r})
from test_constrained import _toy
from pidtune.sim.feasibility import CRASH_VIOLATION, ROLLED_MARGIN_VIOLATION
from pidtune.tuners import constrained as C

def slow(g, stream, n):
  time.sleep(0.3)
  return _toy(g, stream, n)

C.search(slow, np.zeros((1, 3)), np.ones((1, 3)), C.Search(generations=12, popsize=8, plants=2, score_plants=4,
         scale="linear"), journal={journal!r})
"""


def test_a_killed_search_goes_on_from_its_journal_to_the_unbroken_result(tmp_path):
  """SIGKILL mid-search (a real process), a torn last line added, then the same search again:
  the journal's generations are replayed without scoring them, and the result is the unbroken
  run's, bit for bit."""
  import os
  import signal
  import subprocess
  import sys
  import time
  from pathlib import Path

  journal = tmp_path / "j.jsonl"
  src = _KILLABLE.format(tests=str(Path(__file__).parent), journal=str(journal))
  proc = subprocess.Popen([sys.executable, "-c", src], env={**os.environ, "JAX_PLATFORMS": "cpu"})
  deadline = time.time() + 120
  while time.time() < deadline and (not journal.exists() or len(journal.read_text().splitlines()) < 4):
    time.sleep(0.05)
  proc.send_signal(signal.SIGKILL)
  proc.wait()
  kept = len(journal.read_text().splitlines())
  assert 4 <= kept < 12
  with journal.open("a") as f:
    f.write('{"journal_of": {"generations": 12, "popsi')  # a write the kill tore
  scored = []
  count = lambda g, stream, n: scored.append(stream) or _toy(g, stream, n)
  kw = C.Search(generations=12, popsize=8, plants=2, score_plants=4, scale="linear")
  resumed = C.search(count, np.zeros((1, 3)), np.ones((1, 3)), kw, journal=journal)
  assert scored[0] == kept and 10_000 in scored  # only the generations the journal lacked, then the finalists
  unbroken = C.search(_toy, np.zeros((1, 3)), np.ones((1, 3)), kw)
  np.testing.assert_array_equal(resumed["gains"], unbroken["gains"])
  assert [h["best_fitness"] for h in resumed["history"]] == [h["best_fitness"] for h in unbroken["history"]]


@pytest.mark.parametrize("flags, needle", [(["--generations", "0"], "--generations must be >= 1"),
                                           (["--joint-tolerance", "J9=1,1,1"], "not a tuned joint"),
                                           (["--joint-tolerance", "J1=1,1"], "PATH,GOAL,GRASP"),
                                           (["--site-goal", "-1"], "site_goal"), (["--popsize", "1"], "--popsize"),
                                           (["--goal-time", "0.5"], "below the gate's 0.5 s hold")])
def test_tune_refuses_a_bad_flag_in_one_line_before_any_work(flags, needle, tmp_path, capsys):
  from pidtune import cli

  out = tmp_path / "g.yaml"
  assert cli.main(["tune", "--out", str(out), *flags]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and needle in err[0]
  assert not list(tmp_path.iterdir())


def test_tune_hands_its_loops_and_terms_to_export_as_export_parses_them(tmp_path, monkeypatch):
  """`pidtune tune --loops velocity effort --terms ff_velocity_scale` gates its gains with that
  controller, and the export command its report prints parses back to the same controller (a
  module's inner loops travel as `--loops`, not as terms export would refuse)."""
  import dataclasses
  import shlex

  from pidtune import api, cli
  from pidtune.export import commands, source

  seen = {}

  def capture_tune(st, ex, gs, log=None):
    seen["tuned"] = (st.sim.antiwindup, tuple(st.sim.terms))
    src = dataclasses.replace(source.from_cli({"J1": [15.0, 0.0, 1.0, 0.0, 0.03, 0.1, 0.0001]}, st.sim.plant,
                                              st.motion), sim=st.sim)
    seen["argv"] = shlex.split(commands.export_command(src, ex, gs))
    raise ValueError("captured")

  def capture_write(src, st, gs, log=None):
    seen["exported"] = (src.sim.antiwindup, tuple(src.sim.terms))
    raise ValueError("captured")

  monkeypatch.setattr(api, "tune", capture_tune)
  monkeypatch.setattr(commands, "write", capture_write)
  assert cli.main(["tune", "--out", str(tmp_path / "g.xml"), "--plant", "realistic", "--loops", "velocity", "effort",
                   "--terms", "ff_velocity_scale"]) == 2
  assert cli.main(seen["argv"]) == 2
  assert seen["exported"] == seen["tuned"] == ("legacy", ("ff_velocity_scale", "velocity_loop", "effort_loop"))


class _Margined:
  """A problem whose loop's phase margin is known: 60 - 100 Kp - 10 Kd deg, unstable past
  Kp = 0.5 (so its margin reads as it will, the eigenvalues decide)."""

  joints = ("A",)

  class sim:
    crash_reward = -3.0

  def margins(self, g, params=None):
    """The toy's margin; `params` a list of plants, each None (the nominal) or the degrees it
    takes off the nominal's phase: the worst over them, as `Problem.margins` takes it."""
    from types import SimpleNamespace

    g = np.asarray(g).reshape(len(g), 3)
    lost = max(p or 0.0 for p in (params or [None]))
    phase = (60.0 - 100.0 * g[:, 0] - 10.0 * g[:, 2] - lost)[:, None]
    return SimpleNamespace(phase=phase, stable=(g[:, 0] < 0.5)[:, None])


def test_the_margin_is_the_worst_over_the_plants_it_is_given():
  """`margins_over="plants"`: the floor holds on the worst plant. (0.1, 0, 0.5) has 45 deg on the
  toy's nominal, so it is rolled out; with a plant that takes 10 deg off it is under the floor and
  scored by its deficit alone (1 + (45 - 35) / 45); an unknown `margins_over` is refused."""
  prob, g = _Margined(), np.array([[[0.1, 0.0, 0.5]]])
  assert C.margin_first(prob, g, 45.0, lambda x: _toy(x, 0, 4)).feasible.all()
  s = C.margin_first(prob, g, 45.0, lambda x: pytest.fail("rolled out"), params=[None, 10.0])
  assert not s.feasible.any() and s.ratios["phase_margin"][0] == pytest.approx(1 + 10 / 45)
  with pytest.raises(ValueError, match="margins_over"):
    C.Search(margins_over="gate").validate()


def test_rolled_out_a_crash_ranks_after_a_set_under_the_margin_floor():
  """The finalists' re-score rolls every set out (`every=True`): there a set that crashed ranks
  after one under the floor that did not, so the pick never recommends a crash over a baseline
  short of the floor (with the floor's unrolled tier, twice a crash's, it could). Rows: (0.1, 0, 0.5) 45 deg, crashed; (0.2, 0, 0.5) 35 deg, ran; (0.1, 0,
  0.4) 46 deg, ran: feasible."""
  g = np.array([[[0.1, 0.0, 0.5]], [[0.2, 0.0, 0.5]], [[0.1, 0.0, 0.4]]])

  def rolled(x):
    s = _toy(x, 0, 4)
    crashed = np.array([True, False, False])
    return C.Scored(gains=s.gains, reward=np.where(crashed, -3.0, s.reward), rewards=s.rewards,
                    violation=np.where(crashed, CRASH_VIOLATION, 0.0), ratios=s.ratios, crashed=crashed)

  s = C.margin_first(_Margined(), g, 45.0, rolled, every=True)
  assert list(np.argsort(s.violation)) == [2, 1, 0] and s.violation[2] == 0.0
  assert C.pick_of(C.Scored(gains=s.gains[:2], reward=s.reward[:2], rewards=s.rewards[:2], violation=s.violation[:2],
                            ratios={}, crashed=s.crashed[:2])) == 1  # none feasible: the one that ran
  # not rolled out (a generation's candidates), the floor still ranks after a crash
  assert C.margin_first(_Margined(), g[1:2], 45.0, lambda x: pytest.fail("rolled out")).violation[0] > CRASH_VIOLATION


def test_the_margin_floor_is_a_constraint_scored_without_a_rollout():
  """The toy's reward -|g - (0.8, 0.5, 0.5)|^2 wants Kp = 0.8; a 45 deg floor allows
  100 Kp + 10 Kd <= 15, so the optimum is on that line where the reward's gradient is normal to it:
  Kp = 10.8 / 101 = 0.1069, Kd = 0.5 - (0.8 - Kp) / 10 = 0.4307. Candidates under the floor are
  never rolled out (the toy's scorer sees every candidate it is given), and a generation of them
  alone runs none."""
  seen = []

  def rolled(stream, n):
    def f(g):
      seen.append(np.asarray(g).reshape(len(g), 3))
      return _toy(g, stream, n)
    return f

  prob = _Margined()
  fn = lambda g, stream, n: C.margin_first(prob, g, 45.0, rolled(stream, n))
  r = C.search(fn, np.zeros((1, 3)), np.ones((1, 3)),
               C.Search(generations=40, popsize=16, plants=4, score_plants=16, scale="linear"))
  g = r["gains"].reshape(3)
  kp = 10.8 / 101
  # 0.01 / 0.02: measured 0.001 / 0.011 on seed 0 (from inside the floor, as a feasible candidate approaches it)
  assert r["feasible"] and abs(g[0] - kp) < 0.01 and abs(g[2] - (0.5 - (0.8 - kp) / 10)) < 0.02, g
  rolled_out = np.concatenate(seen)
  assert np.all(60 - 100 * rolled_out[:, 0] - 10 * rolled_out[:, 2] >= 45 - 1e-9)
  s = C.margin_first(prob, np.full((4, 1, 3), 0.9), 45.0, lambda g: pytest.fail("rolled out"))
  assert not s.feasible.any() and np.all(s.violation > C.margin_violation(np, np.zeros((1, 1)), np.ones((1, 1), bool), 45)[0] - 1)
  assert np.all(s.ratios["phase_margin"] >= 2.0)  # unstable: as bad as a margin of 0 or worse
  # the finalists' re-score: every candidate rolled out, the margin's shortfall added to its figures'
  both = np.array([[[0.1, 0.5, 0.5]], [[0.9, 0.5, 0.5]]])
  f = C.margin_first(prob, both, 45.0, lambda g: _toy(g, 0, 4), every=True)
  t = _toy(both, 0, 4)
  np.testing.assert_array_equal(f.reward, t.reward)
  # (rolled out, the floor's tier sits below a crash's: `feasibility.ROLLED_MARGIN_VIOLATION`)
  assert f.violation[0] == t.violation[0] == 0 and ROLLED_MARGIN_VIOLATION < f.violation[1] < CRASH_VIOLATION


def test_the_stable_box_cuts_each_top_where_the_margin_ends():
  """From the baseline (0.05, 0, 0.1): Kp alone keeps 45 deg up to 0.14, Ki has no say, Kd up to
  1.0 = the box's top. The cut lands on the last grid value inside (a geometric grid of 24 from
  1e-3 of the top: within one step of the grid, 35 % here)."""
  base = np.array([[0.05, 0.0, 0.1]])
  high, rec = C.stable_box(_Margined(), base, np.zeros((1, 3)), np.ones((1, 3)), 45.0)
  assert rec["baseline_ok"]
  assert 0.14 / 1.35 <= high[0, 0] <= 0.14 and high[0, 1] == 1.0 and high[0, 2] == 1.0, high
  assert [b["cut"] for b in rec["gains"]] == [True, False, False]
  e = C.edges(_Margined(), np.array([[high[0, 0], 0.3, 0.5]]), np.zeros((1, 3)), high, rec)
  assert e == [{"joint": "A", "gain": "Kp", "value": high[0, 0], "side": "top", "bound": high[0, 0], "from": "margin"}]


def test_a_gain_at_the_robot_box_top_is_named_with_the_margins_bound():
  """`box_edges` (what train and sweep end with): the toy at the robot box's Kp top (1.0) is named
  as the robot file's edge with the margin's bound for Kp (0.14 from the baseline, the stable box's
  cut), and `edge_line` says the margin ends below the box; at Kd's top, where the margin holds
  (the stable box keeps Kd's 1.0), it says so; a set inside the box names nothing and computes no
  margins."""
  class Boxed(_Margined):
    calls = 0

    def bounds(self):
      return np.zeros((1, 3)), np.ones((1, 3))

    def baseline(self):
      return np.array([[0.05, 0.0, 0.1]])

    def margins(self, g):
      Boxed.calls += 1
      return super().margins(g)

  e = C.box_edges(Boxed(), np.array([[1.0, 0.3, 1.0]]), floor=45.0)
  assert [(x["gain"], x["side"], x["from"]) for x in e] == [("Kp", "top", "box"), ("Kd", "top", "box")]
  assert 0.14 / 1.35 <= e[0]["margin_top"] <= 0.14 and e[1]["margin_top"] == 1.0
  kp, kd = C.edge_line(e[0]), C.edge_line(e[1])
  assert "A Kp 1 sits at the top of its search box (the robot file's gain box" in kp and "margin ends at" in kp
  assert "holds to the box's top" in kd
  Boxed.calls = 0
  assert C.box_edges(Boxed(), np.array([[0.1, 0.3, 0.5]]), floor=45.0) == [] and Boxed.calls == 0
