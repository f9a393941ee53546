"""The robustness report: gain sets evaluated over the same N perturbed plants.

Every gain set meets the same plants (drawn once from one seed: link masses, friction, payload,
latency, noise keys; `pidtune.sim.plant.sample`), plant i on motion i mod M of the given motions,
so the comparison is paired. Per gain set: the nominal plant's reward, reward percentiles
(5 / 50 / 95) with a crash counted at the crash reward, the crash rate, the worst case, and per
tuned joint the peak |torque| and the fraction of the motion at the torque bound (median and
worst over the plants).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from pidtune import gains as G, settings as S
from pidtune.run.config import RUN_GAINS, gains_from_run  # noqa: F401  (the run's gains: pidtune.run)

def over_keys(sim, gains, traj, joints, n_keys: int, seed: int, params=None) -> np.ndarray:
  """`[n, n_keys]` the rewards of gain sets `gains` `[n, J, 3]` on `traj`, each over the same
  `n_keys` noise keys (split from `seed`): paired across gain sets, plants and calls."""
  import jax

  k = np.asarray(jax.random.key_data(jax.random.split(jax.random.key(seed), n_keys)))
  keys = jax.random.wrap_key_data(np.tile(k, (gains.shape[0], 1)))
  r = sim.rollout(np.repeat(gains, n_keys, 0), traj, joints=joints, params=params, key=keys).reward
  return r.reshape(gains.shape[0], n_keys)


def report(sim, gain_sets: dict[str, np.ndarray], traj, joints, n: int = 256,
           perturb: S.Perturbations = S.Perturbations(), seed: int = 0) -> dict:
  """The report (a JSON-ready dict) of `gain_sets` `{label: [J, 3]}` over n plants."""
  joints = G.check_joints(joints, sim.arm)
  from pidtune.sim.plant import draw_plants  # JAX: imported where the work starts

  params, key = draw_plants(sim, n, perturb, seed)
  motion = traj.take(np.arange(n) % len(traj))
  out = {"plant": sim.sim.plant, "plants": n, "seed": seed, "perturbations": dataclasses.asdict(perturb),
         "payload_range": list(sim.payload_range(perturb)), "motions": len(traj),
         "apples": np.asarray(traj.apples).tolist(), "joints": list(joints), "crash_reward": sim.sim.crash_reward,
         "gain_sets": {}}
  for label, g in gain_sets.items():
    g = G.check_gains(np.asarray(g, np.float64)[None], joints, sim.arm.robot, sim.sim.term_columns)[0]
    nominal = sim.rollout(np.repeat(g[None], len(traj), axis=0), traj, joints, record=S.Record(metrics=True))
    res = sim.rollout(np.repeat(g[None], n, axis=0), motion, joints, params=params, key=key,
                      record=S.Record(metrics=True))
    r = res.reward.astype(np.float64)
    out["gain_sets"][label] = {
        "gains": G.as_dict(g, joints),
        "nominal_reward": float(nominal.reward.mean()),
        "reward_p5": float(np.percentile(r, 5)), "reward_p50": float(np.percentile(r, 50)),
        "reward_p95": float(np.percentile(r, 95)), "reward_mean": float(r.mean()),
        "worst_reward": float(r.min()), "crash_rate": float(res.crashed.mean()),
        "peak_torque": {j: {"median": float(np.median(res.peak_torque[:, a])), "max": float(res.peak_torque[:, a].max()),
                            "limit": float(sim.arm.torque_limit[sim.arm.index(j)])}
                        for a, j in enumerate(joints)},
        "time_at_saturation": {j: {"median": float(np.median(res.saturation[:, a])),
                                   "max": float(res.saturation[:, a].max())} for a, j in enumerate(joints)},
        "rewards": r.tolist(),
    }
  return out


def figure(path: Path, rep: dict) -> Path:
  """Reward over the plants per gain set (box 5-95 %, median; log of the error), and the time at
  the torque bound per joint."""
  from matplotlib.figure import Figure  # the object API: no pyplot, no backend switch

  labels = list(rep["gain_sets"])
  sets = [rep["gain_sets"][k] for k in labels]
  fig = Figure(figsize=(11, 4.2))
  a, b = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
  err = [np.maximum(-np.asarray(s["rewards"]), 1e-9) for s in sets]
  a.boxplot(err, whis=(5, 95), showfliers=True, flierprops={"markersize": 2})
  a.set_xticks(range(1, len(labels) + 1), [f"{k}\ncrash {s['crash_rate']:.0%}" for k, s in zip(labels, sets)],
               fontsize=8)
  a.set_yscale("log")
  a.set_ylabel("-reward (integral |e| dt, rad s; crash = 3)")
  a.set_title(f"{rep['plants']} perturbed plants ({rep['plant']}), box 25-75 %, whiskers 5-95 %", fontsize=9)
  joints = rep["joints"]
  x = np.arange(len(joints))
  w = 0.8 / max(len(sets), 1)
  for i, (k, s) in enumerate(zip(labels, sets)):
    b.bar(x + i * w, [100 * s["time_at_saturation"][j]["median"] for j in joints], w, label=k)
  b.set_xticks(x + w * (len(sets) - 1) / 2, joints)
  b.set_ylabel("time at the torque bound, % (median)")
  b.legend(fontsize=7)
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  return path
