"""The closed loop's frequency response read off a log: from each joint's logged reference to its
logged reading (what the controller saw), by Welch's averaged cross- and auto-spectra (scipy.signal:
`csd`, `welch`, `coherence`), the H1 estimate H = P_ry / P_rr with its coherence.

`pidtune excite` ends each joint's excitation on a swept sine (0.3 to 20 Hz) for it; `pidtune
calibrate` estimates the log's response, and the same estimate of the nominal and the calibrated
plant's replays of the same reference, so the three compare on one footing (the same windows, the
same encoder, the same delay), and reports how far each model's magnitude lies from the log's
where the log's coherence says the estimate holds (`COHERENT`). An estimate of a linear loop: it is
checked against pidtune's own linearisation of the loop (`pidtune.sim.margins`, its reference
input) on a frictionless joint (tests/identify/test_frf.py).
"""

from __future__ import annotations

import numpy as np

#: Welch's segment (s): 4 s resolves 0.25 Hz, the sweep's 0.3 Hz start; half-overlapping Hann windows.
SEGMENT_S = 4.0
#: The coherence above which an estimate counts (its random error about 1 dB and 5 deg at the
#: averages a 50 s log gives: Bendat & Piersol's |H| error 1 / sqrt(2 n_d) sqrt(1 - g^2) / g).
COHERENT = 0.9
#: The band a comparison is taken over (Hz): the sweep's.
BAND = (0.3, 20.0)


def estimate(reference: np.ndarray, reading: np.ndarray, dt: float, segment_s: float = SEGMENT_S):
  """`(f [F] Hz, H [F, J], coherence [F, J])`: each column's response from `reference [T, J]` to
  `reading [T, J]` (a log's, or a replay's), both sampled at `dt`, linear trends removed."""
  from scipy.signal import coherence, csd, welch

  n = min(int(round(segment_s / dt)), reference.shape[0])
  kw = dict(fs=1.0 / dt, nperseg=n, detrend="linear", axis=0)
  f, p_rr = welch(reference, **kw)
  _, p_ry = csd(reference, reading, **kw)
  _, coh = coherence(reference, reading, **kw)
  with np.errstate(divide="ignore", invalid="ignore"):
    H = p_ry / p_rr
  return f, H, coh


def compare(log, q_models: dict, dt: float) -> dict:
  """The log's response and each model's (`q_models`: `{label: readings [T, J]}` replayed on the
  log's reference), per joint: the frequencies, magnitudes (dB), phases (deg) and the log's
  coherence, and each model's mean |dB| distance from the log over the band where the log's
  coherence is at least `COHERENT` (None where no frequency is: a log without a sweep, or one
  whose joint barely moved). JSON-ready."""
  f, H, coh = estimate(log.reference, log.position, dt)
  band = (f >= BAND[0]) & (f <= BAND[1])
  out = {"f_hz": f[band].tolist(), "coherent": COHERENT, "joints": {}}
  models = {k: estimate(log.reference, q, dt)[1] for k, q in q_models.items()}
  db = lambda h: 20 * np.log10(np.maximum(np.abs(h), 1e-300))
  for c, j in enumerate(log.joints):
    ok = band & (coh[:, c] >= COHERENT)
    row = {"log_db": db(H[band, c]).tolist(), "log_deg": np.degrees(np.angle(H[band, c])).tolist(),
           "coherence": coh[band, c].tolist(), "coherent_points": int(ok.sum())}
    for k, Hm in models.items():
      row[f"{k}_db"] = db(Hm[band, c]).tolist()
      row[f"{k}_deg"] = np.degrees(np.angle(Hm[band, c])).tolist()
      row[f"{k}_error_db"] = float(np.mean(np.abs(db(Hm[ok, c]) - db(H[ok, c])))) if ok.any() else None
    out["joints"][j] = row
  return out
