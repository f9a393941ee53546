"""The first figures a user opens, as a new user found them wanting (issue 12): the learning
curve on a log scale of the error, the gain panels in 2-D with colour limits a few outliers do
not stretch, and the sweep heat map's default pair the one that explains the reward."""

import numpy as np

from pidtune.run import plots


def _samples(rng, n=600):
  gains = np.stack([rng.uniform(0, 1000, n), rng.uniform(0, 1, n), rng.uniform(0, 100, n)], axis=1)
  # the error depends on Kp and Kd only (as on the thesis arm, where Ki's range does little)
  err = 1e-3 + 1e-5 * np.abs(gains[:, 0] - 600) + 1e-4 * np.abs(gains[:, 2] - 30)
  return gains, -err


def test_reward_over_steps_shows_the_error_on_a_log_scale(tmp_path):
  rng = np.random.default_rng(0)
  step = np.repeat(np.arange(50), 8)
  reward = -np.exp(-step / 10) * 0.01 - 0.005 + 1e-4 * rng.random(step.size)
  crashed = np.zeros(step.size, bool)
  fig = plots.reward_over_steps(tmp_path / "r.png", step, reward, crashed, -0.25, "t")
  ax = fig.axes[0]
  assert ax.get_yscale() == "log"
  lo, hi = ax.get_ylim()
  # the learning spans 0.005..0.015, the baseline 0.25: on a log axis it fills most of the decades
  assert np.log10(0.015 / 0.005) / np.log10(hi / lo) > 0.2
  assert (tmp_path / "r.png").stat().st_size > 0


def test_gains_vs_reward_is_three_2d_panels_with_robust_colours(tmp_path):
  rng = np.random.default_rng(1)
  gains, reward = _samples(rng)
  reward[:3] = -50.0  # three outliers (near-crashes)
  fig = plots.gains_vs_reward(tmp_path / "g.png", gains, reward, np.zeros(len(reward), bool), "J1")
  panels = [a for a in fig.axes if a.get_label() != "<colorbar>"]
  assert len(panels) == 3 and all(a.name == "rectilinear" for a in panels)
  assert {(a.get_xlabel(), a.get_ylabel()) for a in panels} == {("Kp", "Kd"), ("Kp", "Ki"), ("Kd", "Ki")}
  norm = panels[0].collections[0].norm
  assert norm.vmax < 1.0  # the outliers' error of 50 does not set the top of the colour scale
  np.testing.assert_allclose(np.log10([norm.vmin, norm.vmax]), np.percentile(np.log10(-reward), [5, 95]))


def test_robust_limits_are_the_5th_and_95th_percentiles():
  v = np.concatenate([np.linspace(0, 1, 101), [1e6, np.nan]])
  lo, hi = plots.robust_limits(v)
  assert (lo, hi) == (np.percentile(v[:-1], 5), np.percentile(v[:-1], 95))


def test_the_heat_maps_default_pair_is_the_informative_one():
  rng = np.random.default_rng(2)
  gains, reward = _samples(rng)
  pair = plots.informative_pair(gains[:, None, :], reward, np.zeros(len(reward), bool), [0, 1, 2])
  assert pair == (0, 2)  # Kp x Kd, not the first two columns Kp x Ki
