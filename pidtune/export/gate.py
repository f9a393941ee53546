"""The safety gate every export passes: the gains re-simulated on held-out motions and perturbed
plants, against limits (`pidtune.settings.GateLimits`), beside the fallback (baseline) gains on
the very same motions, plants and noise.

Rollouts: each of the N held-out motions on the nominal plant, then P perturbed plants
(`pidtune.studies.robustness.draw_plants`: masses, friction, payload, latency, a noise key each),
plant i on motion i mod N. Figures per gain set, over all N + P rollouts:

* crash rate, worst and median reward;
* per tuned joint: peak |torque| (fraction of its limit), the largest fraction of a motion at the
  torque bound, overshoot and final error (below), each with the rollout where it peaks.

Overshoot: on every stretch where the command is at rest (v* = 0) after a move, the largest
excursion of the true joint position past the rest position in the direction of that move,
max(0, (q - q*) sign(q*_rest - q*_before)). Final error: |q* - q| at the motion's last step
(the end of the hold at home that `pidtune export` adds, `--gate-settle`).
Both from the true position (the encoder's reading is what the PID sees, not where the arm is).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pidtune import settings as S


def overshoot(q, q_cmd, v_cmd, mask) -> np.ndarray:
  """`[B, J]` the overshoot of each rollout's joints (see the module docstring); `q`, `q_cmd`,
  `v_cmd` `[B, T, J]`, `mask` `[B, T]`."""
  B, T, J = q.shape
  out = np.zeros((B, J))
  for b in range(B):
    n = int(mask[b].sum())
    for a in range(J):
      rest = v_cmd[b, :n, a] == 0
      edges = np.flatnonzero(np.diff(np.concatenate([[0], rest.astype(np.int8), [0]])))
      starts, ends = edges[::2], edges[1::2]  # rest stretches [s, e)
      prev_end = 0
      for s, e in zip(starts, ends):
        if s > 0:
          d = q_cmd[b, s, a] - q_cmd[b, prev_end, a]
          if d != 0:
            out[b, a] = max(out[b, a], float(np.max((q[b, s:e, a] - q_cmd[b, s:e, a]) * np.sign(d))))
        prev_end = e - 1
  return out


def final_error(q, q_cmd, mask) -> np.ndarray:
  """`[B, J]` |q* - q| at each rollout's last step of the motion."""
  last = mask.sum(axis=1).astype(int) - 1
  rows = np.arange(q.shape[0])
  return np.abs(q_cmd[rows, last] - q[rows, last])


def _figures(sim, gains, traj, joints, params, key, n_nominal: int) -> dict:
  """The figures of one gain set `[J, 3]` over the rollouts of `traj`, one per plant of `params`
  (`[B, ...]`: the first `n_nominal` the nominal plant, then the perturbed ones), in one call."""
  arm = sim.arm
  idx = [arm.index(j) for j in joints]
  g = np.repeat(np.asarray(gains, np.float64)[None], len(traj), axis=0)
  res = sim.rollout(g, traj, joints, traces=True, metrics=True, params=params, key=key)
  reward, crashed = res.reward.astype(np.float64), res.crashed
  q = res.traces.qpos[..., arm.qpos_adr[idx]]
  q_cmd, v_cmd = res.traces.q_cmd[..., idx], res.traces.v_cmd[..., idx]
  ok = ~crashed[:, None]  # after a crash the state is frozen or meaningless: no overshoot or final error
  figures = {"peak_torque": res.peak_torque / arm.torque_limit[idx], "saturation": res.saturation,
             "overshoot": np.where(ok, overshoot(q, q_cmd, v_cmd, traj.mask), -np.inf),
             "final_error": np.where(ok, final_error(q, q_cmd, traj.mask), -np.inf)}

  import mujoco

  per_joint = {}
  for a, j in enumerate(joints):
    jid = mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_JOINT, arm.joint_names[idx[a]])
    f = {"unit": "m" if arm.model.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE else "rad"}
    for name, x in figures.items():  # the largest, the rollout it is in, and over the nominal plant alone
      i = int(np.argmax(x[:, a]))
      f[name], f[f"{name}_at"] = float(x[i, a]), i
    f["peak_torque_nm"] = float(res.peak_torque[f["peak_torque_at"], a])
    f["nominal"] = {name: float(np.max(x[:n_nominal, a])) for name, x in figures.items()}
    per_joint[j] = f
  iw = int(np.argmin(reward))
  return {"gains": {j: [float(x) for x in gg] for j, gg in zip(joints, np.asarray(gains))},
          "rollouts": int(len(reward)), "crash_rate": float(crashed.mean()), "crashes": int(crashed.sum()),
          "crashed_at": np.flatnonzero(crashed).tolist()[:20], "worst_reward": float(reward[iw]), "worst_at": iw,
          "median_reward": float(np.median(reward)), "nominal_median_reward": float(np.median(reward[:n_nominal])),
          "nominal": {"crash_rate": float(crashed[:n_nominal].mean()), "worst_reward": float(reward[:n_nominal].min())},
          "joints": per_joint, "rewards": reward.tolist()}


def _where(i: int, n_nominal: int) -> str:
  return f"held-out motion {i}" if i < n_nominal else f"perturbed plant {i - n_nominal} (motion {(i - n_nominal) % n_nominal})"


def _checks(t: dict, b: dict, limits: S.GateLimits, n_nominal: int) -> list[dict]:
  """Each limit against the tuned set's figure `t` (the baseline's `b` beside it)."""
  def check(name, flag, value, limit, unit, at, base, nominal):
    return {"figure": name, "flag": flag, "value": value, "limit": limit, "unit": unit,
            "passed": bool(value <= limit), "where": None if at is None or value <= 0 else _where(at, n_nominal),
            "baseline": base, "nominal": nominal}

  def ratio(worst, base):
    return (-worst) / max(-base, 1e-12)

  out = [check("crash rate", "--max-crash-rate", t["crash_rate"], limits.max_crash_rate, "",
               t["crashed_at"][0] if t["crashed_at"] else None, b["crash_rate"], t["nominal"]["crash_rate"]),
         check("worst error / baseline's worst", "--worst-error-ratio", ratio(t["worst_reward"], b["worst_reward"]),
               limits.worst_error_ratio, "x", t["worst_at"], 1.0,
               ratio(t["nominal"]["worst_reward"], b["nominal"]["worst_reward"]))]
  for j, f in t["joints"].items():
    fb, fn = b["joints"][j], f["nominal"]
    out += [check(f"{j} peak torque / limit", "--max-peak-torque", f["peak_torque"], limits.max_peak_torque, "x",
                  f["peak_torque_at"], fb["peak_torque"], fn["peak_torque"]),
            check(f"{j} time at the torque bound", "--max-saturation", f["saturation"], limits.max_saturation,
                  "of the motion", f["saturation_at"], fb["saturation"], fn["saturation"]),
            check(f"{j} overshoot", "--max-overshoot", f["overshoot"], limits.max_overshoot, f["unit"],
                  f["overshoot_at"], fb["overshoot"], fn["overshoot"]),
            check(f"{j} final error", "--max-final-error", f["final_error"], limits.max_final_error, f["unit"],
                  f["final_error_at"], fb["final_error"], fn["final_error"])]
  for c in out:  # a figure nobody could measure (every rollout crashed) fails
    if not np.isfinite(c["value"]):
      c["passed"] = False
  return out


def describe(c: dict) -> str:
  """One line of a failed check: the figure, where, the limit and its flag, the baseline's."""
  pct = c["unit"] in ("", "of the motion")
  fmt = (lambda v: f"{100 * v:.1f} %") if pct else (lambda v: f"{v:.4g}{'' if c['unit'] == 'x' else ' ' + c['unit']}")
  return (f"{c['figure']} {fmt(c['value'])}" + (f" at {c['where']}" if c["where"] else "")
          + f" > limit {fmt(c['limit'])} ({c['flag']}); baseline {fmt(c['baseline'])}")


def run(sim, gains, baseline, joints, traj, limits: S.GateLimits = S.GateLimits(), plants: int = 64,
        perturb: S.Perturbations = S.Perturbations(), seed: int = 0) -> dict:
  """The gate's report (JSON-ready) for `gains` `[J, 3]` against `baseline` `[J, 3]` on the
  held-out motions `traj` and `plants` perturbed plants."""
  import jax

  from pidtune.studies.robustness import draw_plants

  limits.validate()
  n = len(traj)
  nominal = jax.tree.map(lambda a: np.broadcast_to(np.asarray(a), (n,) + np.shape(a)), sim.nominal_params())
  params, motions = nominal, traj
  if plants:
    drawn, _ = draw_plants(sim, plants, perturb, seed)
    params = jax.tree.map(lambda a, b: np.concatenate([a.astype(b.dtype), b]), nominal, drawn)
    motions = traj.take(np.concatenate([np.arange(n), np.arange(plants) % n]))
  key = jax.random.key(seed)
  t = _figures(sim, gains, motions, joints, params, key, n)
  b = _figures(sim, baseline, motions, joints, params, key, n)
  checks = _checks(t, b, limits, n)
  failed = [describe(c) for c in checks if not c["passed"]]
  return {"passed": not failed, "failed": failed, "limits": dataclasses.asdict(limits), "targets": n,
          "plants": plants, "perturbations": dataclasses.asdict(perturb) if plants else None, "seed": seed,
          "plant": sim.sim.plant, "apples": np.asarray(traj.apples).tolist(), "checks": checks,
          "tuned": t, "baseline": b}


def summary(rep: dict) -> dict:
  """The gate's figures for an exported file's metadata (no per-rollout lists)."""
  t = rep["tuned"]
  return {"passed": rep["passed"], "failed": rep["failed"], "targets": rep["targets"], "plants": rep["plants"],
          "seed": rep["seed"], "limits": rep["limits"],
          "figures": {k: t[k] for k in ("crash_rate", "worst_reward", "median_reward", "nominal_median_reward")}
          | {"joints": {j: {k: v for k, v in f.items() if not k.endswith("_at") and k != "nominal"}
                        for j, f in t["joints"].items()}},
          "baseline_worst_reward": rep["baseline"]["worst_reward"]}
