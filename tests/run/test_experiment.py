"""Tiny end-to-end training runs on the simulator: learning, resume, checkpoints, results."""

import csv
import dataclasses
import json

import jax
import numpy as np
import pytest

from pidtune import cli
from pidtune.run.experiment import Run, RunConfig

from helpers import APPLE, FAST, config  # noqa: F401


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
  d = tmp_path_factory.mktemp("run") / "tiny"
  run = Run(config(), d)
  run.train(progress=False)
  return run, run.finish()


def test_training_improves_over_a_bad_start(trained):
  run, result = trained
  with open(run.dir / "metrics.csv") as f:
    rows = list(csv.DictReader(f))
  assert [int(r["step"]) for r in rows] == list(range(1, 25))
  first = np.mean([float(r["reward_mean"]) for r in rows[:4]])
  last = np.mean([float(r["reward_mean"]) for r in rows[-4:]])
  assert last > first + 0.2 * abs(first), (first, last)  # loose: 20 % less tracking error
  assert result["policy"]["reward"] > result["baseline"]["reward"] or result["policy"]["reward"] > first


def test_run_directory_contents(trained):
  run, result = trained
  for name in ("settings.json", "metrics.csv", "result.json", "reward_over_steps.png",
               "gains_over_steps_J1.png", "gains_vs_reward_J1.png", "coefficients.csv",
               "coefficients.md"):
    assert (run.dir / name).is_file(), name
  for key in ("baseline", "policy", "best_sample"):
    assert set(result[key]) >= {"gains", "reward"} and list(result[key]["gains"]) == ["J1"]
  assert result["wall_s"] > 0
  smp = run.samples()
  assert smp["gains"].shape == (24 * 8, 1, 3) and smp["step"].shape == (24 * 8,)
  best = smp["reward"][~smp["crashed"]].max()
  np.testing.assert_allclose(result["best_sample"]["reward"], best, rtol=1e-4)


def test_result_rewards_are_what_evaluate_gives(trained, capsys):
  run, result = trained
  g = result["policy"]["gains"]["J1"]
  args = ["evaluate", "--json", "--apple", ",".join(map(str, APPLE)), "--joints", "J1",
          "--gains", "J1=" + ",".join(repr(v) for v in g)]
  # the run used FAST limits; the CLI's default limits differ, so compare through evaluate()
  from pidtune.sim.evaluate import evaluate

  ev = evaluate(APPLE, np.array([[g]]), ("J1",), run.sim, FAST)
  assert float(ev.result.reward[0]) == result["policy"]["reward"]
  assert cli.main(args) == 0  # and the CLI accepts exactly these gains and joints
  assert json.loads(capsys.readouterr().out)["gains"] == {"J1": g}


def test_resume_gives_the_same_updates(tmp_path, trained):
  ref_run, _ = trained
  d = tmp_path / "resumed"
  run = Run(config(), d)
  run.train(progress=False, until=8)  # "interrupted" after two blocks
  del run
  resumed = Run.resume(d)  # from the run's own settings.json
  assert int(resumed.state.step) == 8
  resumed.train(progress=False)
  for a, b in zip(jax.tree.leaves(ref_run.state.actor), jax.tree.leaves(resumed.state.actor)):
    np.testing.assert_array_equal(a, b)
  def rows(p):
    with open(p / "metrics.csv") as f:
      return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]
  assert rows(d) == rows(ref_run.dir)


def test_a_finished_runs_result_is_read_back_only_where_whole_and_of_its_state(trained):
  """`Run.finished` (a resumed finished run reports its result.json without simulating again):
  the file as `finish` wrote it; None where it is truncated, garbled, of another step count or
  missing, so `finish` runs again."""
  run, result = trained
  f = run.dir / "result.json"
  text = f.read_text()
  try:
    assert run.finished() == json.loads(text) and run.finished()["policy"] == result["policy"]
    for bad in (text[: len(text) // 2], "\x00garbled", json.dumps({**json.loads(text), "updates": 3}), ""):
      f.write_text(bad)
      assert run.finished() is None, bad[:40]
    f.unlink()
    assert run.finished() is None
  finally:
    f.write_text(text)


def test_settings_json_round_trip():
  cfg = dataclasses.replace(config(), test_apples=((0.1, 0.6, 0.5),))
  assert RunConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg


def test_corrupt_checkpoint_refused(tmp_path):
  d = tmp_path / "corrupt"
  run = Run(config(updates=4), d)
  run.train(progress=False)
  for f in (d / "checkpoints").rglob("*"):
    if f.is_file() and f.name != "pidtune.json":
      f.write_bytes(b"garbage")
  with pytest.raises(ValueError, match="no intact checkpoint: checkpoint file .* is damaged"):
    Run(config(updates=4), d, resume=True)


def test_mismatched_settings_refused_and_nothing_overwritten(tmp_path):
  d = tmp_path / "mismatch"
  Run(config(updates=4), d).train(progress=False)
  before = (d / "metrics.csv").read_bytes()
  with pytest.raises(ValueError, match="settings.json differs"):
    Run(config(updates=4, lr_actor=0.5), d, resume=True)
  with pytest.raises(FileExistsError, match="is not empty"):
    Run(config(updates=4), d)
  assert (d / "metrics.csv").read_bytes() == before


@pytest.mark.parametrize("cfg, needle", [
    (lambda: config(batch=-3), "batch must be an integer >= 1"),
    (lambda: config(joints=("J5",), init_gains=None), "unknown joint 'J5'"),
    (lambda: dataclasses.replace(config(), train_apples=()), "training apple set is empty"),
    (lambda: dataclasses.replace(config(), train_apples=((0.0, 0.9, 0.5),)), "y=0.9 is outside"),
    (lambda: config(updates=0), "updates must be an integer >= 1"),
])
def test_bad_settings_refused_before_any_work(tmp_path, cfg, needle):
  with pytest.raises(ValueError, match=needle):
    Run(cfg(), tmp_path / "never")
  assert not (tmp_path / "never").exists()


def test_run_records_flags_and_welds_and_results_use_the_full_model(trained):
  run, result = trained
  env = json.loads((run.dir / "settings.json").read_text())["environment"]
  assert "XLA_FLAGS" in env and env["train_model_welded"] == [list(w) for w in run.train_sim.weld]
  assert [n for n, _ in run.train_sim.weld] == list(result["train_model_welded"])
  assert run.train_sim.weld and run.sim.weld == ()  # trained welded, scored on the full model
  full = run.sim.rollout(np.array([[list(result["policy"]["gains"]["J1"])]]), run.train_traj, ("J1",))
  assert result["policy"]["reward"] == float(full.reward[0])


def test_full_model_option(tmp_path):
  run = Run(dataclasses.replace(config(updates=1), freeze=False), tmp_path / "full")
  assert run.train_sim is run.sim and run.sim.weld == ()


@pytest.mark.parametrize("cfg, needle", [
    (lambda: dataclasses.replace(config(), plant_samples=3), "plant_samples > 1 .* needs randomize"),
    (lambda: dataclasses.replace(config(), randomize=True, objective="p9"), "objective must be mean or p5"),
    (lambda: dataclasses.replace(config(), randomize=True,
                                 perturb=dataclasses.replace(config().perturb, friction=(2.0, 0.5))),
     "perturbed friction must be 0 < low <= high"),
    (lambda: dataclasses.replace(config(), sim=dataclasses.replace(config().sim, plant="gazebo")),
     "plant must be one of ideal, realistic"),
])
def test_bad_plant_settings_refused_before_any_work(tmp_path, cfg, needle):
  with pytest.raises(ValueError, match=needle):
    Run(cfg(), tmp_path / "never")
  assert not (tmp_path / "never").exists()


def test_a_realistic_randomised_run_trains_and_records_its_plant(tmp_path):
  """Domain randomisation on the realistic plant, each gain set on two plants (p5): the run
  trains on the full model, records the plant, and its result is the nominal plant's reward."""
  cfg = dataclasses.replace(config(updates=4, plant="realistic"), randomize=True, plant_samples=2, objective="p5")
  run = Run(cfg, tmp_path / "real")
  run.train(progress=False)
  result = run.finish()
  saved = json.loads((run.dir / "settings.json").read_text())
  assert saved["sim"]["plant"] == "realistic" and saved["randomize"] and saved["plant_samples"] == 2
  assert saved["environment"]["weld_probe"] == {"skipped": "the realistic plant trains on the full model"}
  assert run.train_sim is run.sim and result["plant"] == "realistic" and result["randomize"]
  assert result["rollouts"] == 4 * 8 * 2  # each gain set on its two plants
  g = np.array([[result["policy"]["gains"]["J1"]]])
  assert result["policy"]["reward"] == float(run.sim.rollout(g, run.train_traj, ("J1",)).reward[0])
  resumed = Run.resume(run.dir)  # the same settings come back (sim.plant and perturbations included)
  assert resumed.cfg == cfg


def test_runs_from_before_the_realistic_plant_resume_on_the_ideal_one():
  d = config().to_json()
  del d["sim"]["plant"], d["randomize"], d["perturb"], d["plant_samples"], d["objective"]
  cfg = RunConfig.from_json(d)
  assert cfg.sim.plant == "ideal" and not cfg.randomize
