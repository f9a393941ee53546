"""The same identification with MuJoCo's own toolbox, `mujoco.sysid` (the mujoco package's `sysid`
extra), for the recovery study's side-by-side (`experiments/calibration_study.py --sysid`).

`mujoco.sysid` replays a log's *controls* open loop through an MJCF model; pidtune's plant (the PID
in the loop, the delayed and quantised encoder, the series-elastic drives' law) is not an MJCF,
so the comparison hands `mujoco.sysid.optimize` (its default backend: `mujoco.minimize`'s
box-bounded Levenberg-Marquardt, forward differences evaluated as one vectorised residual call) the
very residual pidtune fits: `Replay`'s closed-loop readings against the log, scaled by the
encoder's floor, the parameters in log space inside calibrate's box. The round-trip delay is an
integer of control periods, which a gradient method cannot move: it is fixed at calibrate's own
scan on the nominal plant. What differs is the optimiser alone.
"""

from __future__ import annotations

import time

import numpy as np

from pidtune import settings as S
from pidtune.identify import fit as F
from pidtune.identify.logs import Log


def calibrate_sysid(arm, sim: S.SimSettings, log: Log, gains, max_iter: int = 12, eps: float = F.FD_STEP) -> dict:
  """`{values, delay, wall_s, rollouts, cost}` of `mujoco.sysid.optimize` on `log` (module
  docstring). `eps`: its finite-difference step in log-parameter space (calibrate's, by default:
  the cost is rough below a percent, `fit.NUDGE`)."""
  from mujoco import sysid

  t0 = time.perf_counter()
  rep = F.Replay(arm, sim, log, gains, F.parameters(arm, arm.robot.load_drives(), log.joints))
  pars, dr = rep.pars, rep.drives
  scan = np.arange(max(F.MAX_DELAY, int(dr.sensor_delay + dr.actuator_delay)) + 1)
  R, _ = rep.residuals(np.repeat(np.log([p.nominal for p in pars])[None], scan.size, 0), scan)
  delay = int(scan[np.argmin((R**2).sum(1))])

  params = sysid.ParameterDict()
  for p in pars:
    params.add(sysid.Parameter(p.name, np.log(p.nominal), np.log(p.low), np.log(p.high)))

  def residual_fn(x, _params):
    """`mujoco.minimize` calls with one point `[P]` or a batch of columns `[P, m]`."""
    X = np.asarray(x, float)
    X = X[None] if X.ndim == 1 else X.T
    r, _ = rep.residuals(X, np.full(X.shape[0], delay))
    return [r[0] if np.ndim(x) == 1 else r.T], None, None

  opt, res = sysid.optimize(params, residual_fn, optimizer="mujoco", verbose=False, max_iters=max_iter, eps=eps)
  x = np.asarray(res.x, float).reshape(-1)
  r = residual_fn(x, opt)[0][0]
  return {"values": np.exp(x), "delay": delay, "wall_s": time.perf_counter() - t0, "rollouts": rep.rollouts,
          "cost": float(r @ r)}
