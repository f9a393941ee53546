"""The robustness report: the plants it draws, its figures against C MuJoCo and numpy, and the
`pidtune robustness` command (files checked before work, one-line errors)."""

import json

import jax
import numpy as np
import pytest

from pidtune import cli, settings as S
from pidtune.sim.plant import draw_plants
from pidtune.sim.reference import Options, closed_loop
from pidtune.sim.reward import trapezoid_weights
from pidtune.studies import robustness as R

from helpers import gains_all as _gains_all

BASE = np.array([[15.0, 0.0, 1.0], [30.0, 0.0, 1.0]])
MID = np.array([[100.0, 0.5, 5.0], [100.0, 0.2, 2.0]])


# `realistic` (the simulator) and `motion` (600 steps, grasp at 250): tests/conftest.py


@pytest.fixture(scope="module")
def rep(realistic, motion):
  return R.report(realistic, {"baseline": BASE, "mid": MID}, motion, ("J1", "J2"), n=6, seed=4)


def test_plants_are_drawn_inside_the_ranges(realistic):
  p, _ = draw_plants(realistic, 64, S.Perturbations(), seed=0)
  assert np.all((p.mass_scale >= 0.8) & (p.mass_scale <= 1.2))
  assert np.all((p.friction_scale >= 0.5) & (p.friction_scale <= 2.0))
  assert np.all((p.payload >= 0.1) & (p.payload <= 0.3))
  assert set(np.unique(p.sensor_delay).tolist()) == {0, 1, 2}  # nominal 1 +- 1
  assert np.all(p.actuator_delay == 1)
  again, _ = draw_plants(realistic, 64, S.Perturbations(), seed=0)
  np.testing.assert_array_equal(again.mass_scale, p.mass_scale)


def test_report_figures_are_the_plants_rewards(rep):
  for s in rep["gain_sets"].values():
    r = np.array(s["rewards"])
    assert r.shape == (6,)
    np.testing.assert_allclose([s["reward_p5"], s["reward_p50"], s["reward_p95"]], np.percentile(r, [5, 50, 95]))
    assert s["worst_reward"] == r.min()
  assert rep["plant"] == "realistic" and rep["plants"] == 6


def test_report_plant_matches_c_mujoco(realistic, motion, rep):
  """Plant 2 of the report, rebuilt and run in C MuJoCo with the same noise: the same reward."""
  params, key = draw_plants(realistic, 6, S.Perturbations(), seed=4)
  one = jax.tree.map(lambda a: a[2], params)
  keys = jax.random.split(key, 6)
  T, J = motion.q_cmd.shape[1], 7
  noise = np.asarray(jax.vmap(lambda k: jax.random.normal(jax.random.fold_in(keys[2], k), (J,)))(np.arange(T)),
                     np.float64) * np.asarray(one.q_noise_std)
  ref = closed_loop(realistic.arm, realistic.sim, _gains_all(realistic, BASE), motion.q_cmd[0], motion.v_cmd[0],
                    params=one, q_noise=noise,
                    opts=Options(w=trapezoid_weights(motion.mask, motion.dt)[0], mask=motion.mask[0],
                                 grasp=int(motion.grasp[0]), metrics=True))
  s = rep["gain_sets"]["baseline"]
  np.testing.assert_allclose(s["rewards"][2], -ref["joint_error"][1:3].sum(), rtol=1e-2)


def test_robustness_command_writes_report_and_figure(tmp_path, capsys):
  out = tmp_path / "r.json"
  args = ["robustness", "--plants", "4", "--baseline", "--gains", "J1=100,0.5,5", "--label", "mid",
          "--out", str(out), "--mass", "0.1", "--latency", "0"]
  assert cli.main(args) == 0
  text = capsys.readouterr().out
  assert "baseline" in text and "mid" in text
  rep = json.loads(out.read_text())
  assert set(rep["gain_sets"]) == {"baseline", "mid"}
  assert rep["perturbations"]["mass"] == 0.1
  assert out.with_suffix(".png").stat().st_size > 10_000
  before = out.read_bytes()
  assert cli.main(args) == 2  # refuses to overwrite, before any work
  assert "already exists" in capsys.readouterr().err
  assert out.read_bytes() == before


@pytest.mark.parametrize("result, needle", [
    ("{not json", "run result"),
    ('{"policy": {}}', "has no policy gains"),
])
def test_robustness_of_a_broken_run_is_one_line(tmp_path, capsys, result, needle):
  run = tmp_path / "run"
  run.mkdir()
  (run / "result.json").write_text(result)
  assert cli.main(["robustness", "--run", str(run), "--out", str(tmp_path / "r.json")]) == 2
  err = capsys.readouterr().err
  assert needle in err and err.count("\n") == 1
  assert not (tmp_path / "r.json").exists()


def test_the_ideal_plant_of_the_thesis_arm_perturbs_the_payload_too(simulator):
  assert simulator.sim.plant == "ideal" and simulator.drives is None
  assert simulator.payload_range(S.Perturbations()) == (0.1, 0.3)  # the drives file's range
  assert simulator.payload_range(S.Perturbations(payload=(0.0, 0.05))) == (0.0, 0.05)
