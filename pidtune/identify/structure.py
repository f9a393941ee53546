"""Which structure each host-loop drive has, and the delay, before the continuous parameters
(`pidtune calibrate --structure auto`, the default; issue 39): a log of a stiff drive behind a long
delay was fitted as a soft spring with no delay when the drives file said "series-elastic", and
the model family had no way to say "stiff".

The candidates: the drives file's own structure and each host-loop hinge drive (`pidtune.robots.
drives.structure`: "stiff" or "series-elastic"; a drive's own cascade and a velocity loop keep
theirs) flipped to the other, every combination (single flips only past MAX_FLEXIBLE drives). A
drive the file calls stiff gets a hypothesised spring (`hypothesised_spring`); one it calls
series-elastic loses its spring (its torque loop's bandwidth becomes the stiff drive's lag).

First a common stage: COMMON_ITERATIONS of Levenberg-Marquardt (the delay free) on the drives
file's own structure, whose friction, damping and armature (SHARED) every candidate then starts
from. Each candidate, on one compiled replay (`pidtune.identify.fit.Replay`; the stage is
`pidtune.identify.fit.select_structure`, this module its pieces): the delay scanned over
its integers at that start, a coarse grid at the best delay (each spring's stiffness over
SPRING_GRID and each torque bandwidth x BANDWIDTH_GRID, one at a time), then LOCAL_ITERATIONS of
Levenberg-Marquardt from the grid's best at each delay in turn (the delay held), the best delay
kept, all on the log's *fitting* blocks only: the log is cut into
BLOCK_S blocks, the even ones fit, the odd ones held out (a time split would hold out whole
joints: `pidtune excite` moves one joint at a time). The candidates are ranked by an information
criterion on the held-out blocks (`criterion`): the held-out cost's log-likelihood with the
residuals' lag-1 autocorrelation counted (one for all candidates, the median of theirs),
penalised by the parameters' count (BIC's ln n per parameter, with the noise known: the
encoder's floor), so a spring that fits no better than a stiff drive loses by its penalty. The winner
is the full fit's start (`pidtune.identify.fit.calibrate`); the table of every candidate (its
fitting and held-out cost, delay, criterion) is in the report.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from pidtune.robots.drives import SPRING_FIELDS, structure, with_structure

#: A hypothesised spring's stiffness at rest (Nm/rad): the coarse grid, by half-decades from the
#: softest series-elastic class (the X-Series' 30 Nm/rad at rest, [HEBI-K] in the thesis arm's
#: drives.toml) to 3000, where a 0.15 kg m^2 motor side's mode (23 Hz) nears a stiff drive's
#: tens-of-Hz torque lag and the two structures stop being told apart by a position log.
SPRING_GRID = (30.0, 100.0, 300.0, 1000.0, 3000.0)
#: The hypothesised spring's nominal (the grid's geometric middle) and its damping ratio against
#: the motor side (5 % of critical: the thesis arm's drives.toml assumes the same, no source
#: gives one); it is linear (nothing says it hardens) and its loop critically damped (as drives.toml).
SPRING_NOMINAL = 300.0
SPRING_ZETA = 0.05
#: The torque bandwidth's coarse grid, factors of the drives file's (a decade around it).
BANDWIDTH_GRID = (1 / 3, 3.0)
LOCAL_ITERATIONS = 1
#: The common stage before the candidates: Levenberg-Marquardt iterations (the delay free) on the
#: drives file's own structure from the nominal, whose values of the SHARED kinds every candidate
#: starts from. Without it each candidate was compared where its friction, damping and armature were
#: still the nominal's: on the recovery study's host plant 0 every candidate's cost was 140-600x the
#: truth's, and 2-5 % apart between delays 0-2, so neither the structure nor the delay was decided
#: by the log (measured, 2026-12-25).
COMMON_ITERATIONS = 3
SHARED = ("friction", "damping", "armature", "mass_scale", "payload")
#: The blocks the log is cut into (s): even ones fit, odd ones held out. Longer than the loop's
#: settling under a thesis arm's gains (~0.3 s, docs/margins.md), so a block's error is mostly its
#: own; short against one joint's excitation segment (several seconds), so both halves see each.
BLOCK_S = 0.5
#: More host-loop drives than this: single flips only (2^n candidates, each a compile, otherwise).
MAX_FLEXIBLE = 3


def hypothesised_spring(arm, drives, i: int) -> dict:
  """The SPRING_FIELDS of a spring on joint `i`'s drive, which the drives file calls stiff."""
  dof = int(arm.dof_adr[i])
  J_m = float(drives.armature[i]) if drives.armature is not None and np.isfinite(drives.armature[i]) \
      else float(arm.model.dof_armature[dof])
  k = SPRING_NOMINAL
  return {"spring_stiffness": k, "spring_stiffness_full": k, "spring_damping": 2 * SPRING_ZETA * np.sqrt(k * J_m),
          "peak_torque": float(arm.torque_limit[i]), "torque_loop_damping": 1.0}


def flexible(arm, drives, joints) -> list[str]:
  """The joints of `joints` whose structure calibrate may choose: host-loop hinge drives."""
  import mujoco

  hinge = lambda j: arm.model.jnt_type[arm.model.dof_jntid[int(arm.dof_adr[arm.index(j)])]] == mujoco.mjtJoint.mjJNT_HINGE
  return [j for j in joints if structure(drives, arm.index(j)) in ("stiff", "series-elastic") and hinge(j)]


def candidates(arm, drives, joints) -> list[dict]:
  """`[{joint: spring fields, or None for stiff}]`: the structures to compare, the drives file's own
  first (`{}`), then each combination of flips of the `flexible` joints."""
  flex = flexible(arm, drives, joints)
  if len(flex) > MAX_FLEXIBLE:
    combos = [(j,) for j in flex]
  else:
    combos = [c for n in range(1, len(flex) + 1) for c in itertools.combinations(flex, n)]
  flip = lambda j: None if drives.series_elastic[arm.index(j)] else hypothesised_spring(arm, drives, arm.index(j))
  return [{}] + [{j: flip(j) for j in c} for c in combos]


def label(drives, arm, joints, changes: dict) -> str:
  """`"J1 stiff, J2 series-elastic"`: each of `joints`' structure under `changes`."""
  kind = lambda j: (("stiff" if changes[j] is None else "series-elastic") if j in changes
                    else structure(drives, arm.index(j)))
  return ", ".join(f"{j} {kind(j)}" for j in joints)


def arm_with(arm, drives, changes: dict):
  """`(arm, drives)` of the candidate `changes` (`{joint: spring fields or None}`)."""
  if not changes:
    return arm, drives
  d = with_structure(drives, {arm.index(j): s for j, s in changes.items()})
  return dataclasses.replace(arm, robot=arm.robot.with_drives(d)), d


def blocks(T: int, dt: float, J: int) -> np.ndarray:
  """`[T * J]` bool: the flattened residual's columns in the fitting blocks (even BLOCK_S ones)."""
  k = np.arange(T) * dt // BLOCK_S
  return np.repeat(k % 2 == 0, J)


def criterion(cost_held: float, rho: float, k: int, n_fit: int) -> float:
  """An information criterion on the held-out blocks, BIC's with the noise known: the residuals are
  scaled by the encoder's floor (`Replay.scale`), so -2 ln L is their sum of squares, counted as
  (1 - rho) / (1 + rho) of it for their lag-1 autocorrelation rho (so many independent residuals
  carry the information), plus ln n per parameter (n: the fitting blocks' effective count). A
  spring must lower the held-out cost by more than ln n floors^2 to be chosen. Lower is better."""
  f = (1 - rho) / (1 + rho)
  return cost_held * f + k * float(np.log(max(n_fit * f, 2.0)))


def lag1(R: np.ndarray, J: int) -> float:
  """The residuals' mean lag-1 autocorrelation over the joints, in [0, 0.999] (0 where one is
  constant: a replay that matches the log to the count)."""
  rr = R.reshape(-1, J)
  with np.errstate(invalid="ignore", divide="ignore"):
    r = [np.corrcoef(rr[:-1, c], rr[1:, c])[0, 1] for c in range(J)]
  return float(np.clip(np.nan_to_num(np.mean(r)), 0.0, 0.999))


def to_json(changes: dict) -> dict:
  """`{joint: {"structure": ..., "spring": {...}}}` of a candidate's changes (the journal's)."""
  return {j: ({"structure": "stiff"} if s is None else {"structure": "series-elastic", "spring": dict(s)})
          for j, s in changes.items()}


def from_json(d: dict) -> dict:
  return {j: (None if v["structure"] == "stiff" else {f: float(v["spring"][f]) for f in SPRING_FIELDS})
          for j, v in d.items()}
