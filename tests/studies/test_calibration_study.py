"""experiments/calibration_study.py's margins summary (`--margins`, what decides the gate): the
absolute errors against the truth's figures, their medians split by whether the fit's delay was
right, a figure the truth or a plant does not have (an infinite gain margin: None) left out of its
count; and the flag refused in one line where it has no meaning. No JAX here."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def study():
  spec = importlib.util.spec_from_file_location("calibration_study", ROOT / "experiments" / "calibration_study.py")
  mod = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(mod)
  return mod


def _row(study, seed, truth_pm, cal_pm, nom_pm, gm_cal=3.0):
  """A margins row as `host_margins` writes it: phase margins per joint (J1, J2), other figures fixed."""
  fig = lambda pm, gm: {"phase_margin_deg": pm, "gain_margin_db": gm, "delay_margin_ms": 10.0, "crossover_hz": 1.0}
  r = {"seed": seed, "truth": {j: fig(t, 2.0) for j, t in zip(study.JOINTS, truth_pm)},
       "calibrated": {j: fig(c, gm_cal) for j, c in zip(study.JOINTS, cal_pm)},
       "nominal": {j: fig(n, 2.0) for j, n in zip(study.JOINTS, nom_pm)}}
  return r | study.margin_errors(r)


def test_margin_errors_are_summarised_against_the_truth_and_split_by_the_delay(study):
  rows = [_row(study, 0, (20, 10), (21, 9), (24, 19)), _row(study, 1, (30, 5), (29.5, 7), (24, 19)),
          _row(study, 2, (15, 20), (17, 20), (24, 19), gm_cal=None)]
  fits = [{"seed": 0, "delay_true": 2, "delay_fit": 2}, {"seed": 1, "delay_true": 3, "delay_fit": 2},
          {"seed": 2, "delay_true": 1, "delay_fit": 0}]
  s = study.summarise_margins(rows, fits)
  pm = s["J1.phase_margin_deg"]
  assert {k: pm["calibrated"][k] for k in ("median", "worst", "plants")} == {"median": 1.0, "worst": 2.0, "plants": 3}
  lo, hi = pm["calibrated"]["ci95"]  # |1|, |-0.5|, |2|: every resample's median is one of them
  assert 0.5 <= lo <= 1.0 <= hi <= 2.0
  assert pm["calibrated_smaller"] == {"plants": 3, "of": 3}
  assert pm["nominal"]["median"] == 6.0 and pm["nominal"]["worst"] == 9.0  # |4|, |-6|, |9|
  assert pm["calibrated_delay_right"] == {"median": 1.0, "plants": 1}
  assert pm["calibrated_delay_wrong"] == {"median": 1.25, "plants": 2}
  assert s["J2.phase_margin_deg"]["calibrated"]["worst"] == 2.0
  # plant 2's calibrated gain margin is infinite (None): counted out, not as an error of 0
  assert s["J1.gain_margin_db"]["calibrated"]["plants"] == 2 and s["J1.gain_margin_db"]["calibrated"]["median"] == 1.0
  md = study.markdown({"plants": 3, "parameters": {}, "delay_exact": 1 / 3, "wall_s_median": 1.0, "wall_s_worst": 1.0,
                       "held_out_fit_over_floor_median": [1, 1], "held_out_fit_over_floor_worst": [1, 1],
                       "held_out_nominal_over_floor_median": [1, 1], "margins": s}, "cmd")
  row = next(ln for ln in md.splitlines() if ln.startswith("| J1.phase_margin_deg |"))
  assert row.endswith("| 3 of 3 | 1 (1) | 1.25 (2) |") and row.startswith("| J1.phase_margin_deg | 6 (9) ["), row
  # the gain margin's calibrated error is the smaller where both are finite: 1 dB against 0
  assert s["J1.gain_margin_db"]["calibrated_smaller"] == {"plants": 0, "of": 2}
  assert np.isclose(s["J1.delay_margin_ms"]["calibrated"]["median"], 0.0)


def test_margins_is_refused_for_the_thesis_arm_in_one_line(study, capsys):
  with pytest.raises(SystemExit):
    study.main(["--arm", "thesis", "--margins", "--out-dir", "/nonexistent/never-made"])
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and "--margins is --arm host's" in err[0], err
  assert not Path("/nonexistent/never-made").exists()
