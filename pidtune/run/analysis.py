"""Table 6.1: linear regression of the reward on the sampled gains, crashes included and excluded."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def regression(gains: np.ndarray, reward: np.ndarray, crashed: np.ndarray, joints,
               gain_names=("Kp", "Ki", "Kd")) -> list[dict]:
  """Ordinary least squares `reward ~ 1 + gains` over all samples `[N, J, G]` (columns `gain_names`).

  Returns one row per gain: `{"gain": "J1 Kp", "excluded": coef, "included": coef}` (the
  coefficient with crashes excluded and included; positive = higher reward = less error).
  """
  X = gains.reshape(len(gains), -1)
  names = [f"{j} {k}" for j in joints for k in gain_names]
  out = {n: {"gain": n} for n in names}
  for label, keep in (("excluded", ~crashed), ("included", np.ones_like(crashed))):
    if keep.sum() <= X.shape[1] + 1:
      coef = np.full(X.shape[1], np.nan)
    else:
      A = np.column_stack([np.ones(keep.sum()), X[keep]])
      coef = np.linalg.lstsq(A, reward[keep], rcond=None)[0][1:]
    for n, c in zip(names, coef):
      out[n][label] = float(c)
  return list(out.values())


def write_tables(rows: list[dict], directory: Path) -> None:
  with open(directory / "coefficients.csv", "w") as f:
    f.write("gain,crashes_excluded,crashes_included\n")
    for r in rows:
      f.write(f"{r['gain']},{r['excluded']:.6g},{r['included']:.6g}\n")
  md = "| gain | crashes excluded | crashes included |\n|---|---|---|\n"
  md += "".join(f"| {r['gain']} | {r['excluded']:.6g} | {r['included']:.6g} |\n" for r in rows)
  (directory / "coefficients.md").write_text(md)

