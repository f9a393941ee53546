"""`fit.log_noise`, the encoder noise calibrate replays into the logged joints, against Wiener's
own limit: on a reading made of a slow motion, a fast motion of known spectrum and white noise,
the estimate's error is within 10 % of the least mean-square error any linear estimator can reach
(Wiener 1949: per frequency S_s S_n / (S_s + S_n), from the spectra the test drew from). The
oracle is the theory, computed from the filter that made the fast motion, not from the estimate.

Measured (2026-12-25): 1.6 / 4.8 / 4.2 % above the limit on the three cases below; the fixed
40 Hz high-pass it replaced, 2.03 / 1.36 / 1.45x the limit (fails each): twice it where the
motion reaches 100 Hz (a fast drive's loop; the UR5e's drives file says 100 Hz)."""

import numpy as np
import pytest
from scipy.signal import butter, freqz, lfilter

from pidtune.identify.fit import log_noise
from pidtune.identify.logs import Log

DT, T, SIGMA = 0.002, 15001, 6e-6  # a 30 s log at 500 Hz, the UR5e's encoder noise (rad)
#: the bound over Wiener's limit: Welch's spectrum from ~28 segments scatters by ~1/sqrt(28) per
#: bin, so the plug-in gain is a few percent off the ideal one (measured at most 4.8 %, above)
OVER = 1.10


def _log(y):
  return Log(time=DT * np.arange(T), joints=("a", "b"), position=y, reference=y, reference_velocity=None,
             velocity=None, effort=None, source="test")


@pytest.mark.parametrize("cutoff, amp", [(100.0, 3.0), (30.0, 3.0), (150.0, 1.0)])
def test_the_noise_estimate_is_within_ten_percent_of_wieners_limit(cutoff, amp):
  """The fast motion: white noise of `amp` x SIGMA through a second-order low-pass at `cutoff` Hz;
  the slow motion a 0.5 rad sine at 0.3 Hz on a ramp (the log does not start or end at rest)."""
  rng = np.random.default_rng(0)
  b, a = butter(2, cutoff * 2 * DT)
  fast = lfilter(b, a, rng.standard_normal((T, 2)) * amp * SIGMA, axis=0)
  t = DT * np.arange(T)
  slow = (0.5 * np.sin(2 * np.pi * 0.3 * t) + 0.1 * t)[:, None]
  noise = rng.standard_normal((T, 2)) * SIGMA
  est = log_noise(_log(slow + fast + noise), DT, np.full(2, SIGMA))
  err = np.sqrt(((est - noise) ** 2).mean(0))
  f, H = freqz(b, a, worN=8192, fs=1 / DT)  # one-sided densities: white noise's is 2 sigma^2 dt
  S_s, S_n = 2 * DT * (amp * SIGMA) ** 2 * np.abs(H) ** 2, 2 * DT * SIGMA**2
  limit = np.sqrt(np.trapezoid(S_s * S_n / (S_s + S_n), f))
  assert np.all(err <= OVER * limit), (err / limit, err / SIGMA)
  assert np.all(err >= 0.95 * limit)  # nothing beats the limit: the oracle is the right one


def test_a_motionless_reading_is_all_noise():
  """No motion: every frequency is the noise's, the estimate is the reading less its mean (the
  low-pass keeps the mean), up to the log's two ends."""
  noise = np.random.default_rng(1).standard_normal((T, 2)) * SIGMA
  est = log_noise(_log(0.3 + noise), DT, np.full(2, SIGMA))
  inner = slice(500, -500)
  assert np.sqrt(((est - noise)[inner] ** 2).mean()) < 0.25 * SIGMA  # measured 0.17: the 5 Hz low-pass's band
