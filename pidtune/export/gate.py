"""The safety gate every export passes: the gains re-simulated on held-out motions and perturbed
plants, against limits (`pidtune.settings.GateLimits`), beside the fallback (baseline) gains on
the very same motions, plants and noise, on one or more gate seeds (each its own perturbed plants
and noise keys; a check passes only if it passes on every seed).

Rollouts: each of the N held-out motions on the nominal plant, then P perturbed plants
(`pidtune.sim.plant.draw_plants`: masses, friction, payload, latency, a noise key each;
a calibrated drives file's intervals), plant i on motion i mod N. Figures per gain set, over all
N + P rollouts:

* crash rate, worst and median reward; the worst time after a motion's end until the goal is met;
* per tuned joint: peak |torque| (fraction of its limit), the largest fraction of a motion at the
  torque bound, overshoot, and the controller's terms (`controller_figures`): the path error, the
  error over the grasp, the goal error and velocity over the settle window; each with the
  rollout where it peaks.

The controller's terms are ros2_control's joint_trajectory_controller's own checks (its
`constraints`: read from its source, `jtc_keys.toml`), on what it sees (the encoder's reading and
the drive's velocity estimate); the tolerances are lengths at the robot's site over each joint's
lever (`tolerances`), so a 1 m and a 0.55 m link get the tolerance that keeps the gripper within
the same distance. The exported ros2 file's `constraints` block carries exactly these.

Overshoot: on every stretch where the command is at rest (v* = 0) after a move, the largest
excursion of the true joint position past the rest position in the direction of that move,
max(0, (q - q*) sign(q*_rest - q*_before)), from the true position (where the arm is).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pidtune import settings as S
from pidtune.sim.feasibility import (Tolerances, configurations, controller_figures, jax_free, levers,  # noqa: F401
                                     motion_end, overshoot, rollout_figures, settle_steps, tolerances,
                                     torque_rating)


def _figures(sim, gains, traj, joints, params, key, n_nominal: int, tol: Tolerances) -> dict:
  """The figures of one gain set `[J, 3]` over the rollouts of `traj`, one per plant of `params`
  (`[B, ...]`: the first `n_nominal` the nominal plant, then the perturbed ones), in one call."""
  arm = sim.arm
  idx = [arm.index(j) for j in joints]
  g = np.repeat(np.asarray(gains, np.float64)[None], len(traj), axis=0)
  res = sim.rollout(g, traj, joints, params=params, key=key, record=S.Record(traces=True, metrics=True))
  reward, crashed = res.reward.astype(np.float64), res.crashed
  figures, goal_reached = rollout_figures(sim, res, traj, joints, tol)
  # after a crash the state is frozen or meaningless: the crash is the figure, the others fail
  ok = ~crashed[:, None]
  figures |= {k: np.where(ok, figures[k], np.inf) for k in figures
              if k not in ("peak_torque", "saturation", "drive_saturation")}
  goal_reached = np.where(crashed, np.inf, goal_reached)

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
  iw, ig = int(np.argmin(reward)), int(np.argmax(goal_reached))
  return {"gains": {j: [float(x) for x in gg] for j, gg in zip(joints, np.asarray(gains))},
          "goal_reached": float(goal_reached[ig]), "goal_reached_at": ig,
          "nominal_goal_reached": float(np.max(goal_reached[:n_nominal])),
          "rollouts": int(len(reward)), "crash_rate": float(crashed.mean()), "crashes": int(crashed.sum()),
          "crashed_at": np.flatnonzero(crashed).tolist()[:20], "worst_reward": float(reward[iw]), "worst_at": iw,
          "median_reward": float(np.median(reward)), "nominal_median_reward": float(np.median(reward[:n_nominal])),
          "nominal": {"crash_rate": float(crashed[:n_nominal].mean()), "worst_reward": float(reward[:n_nominal].min())},
          "joints": per_joint, "rewards": reward.tolist()}


def _where(i: int, n_nominal: int) -> str:
  return f"held-out motion {i}" if i < n_nominal else f"perturbed plant {i - n_nominal} (motion {(i - n_nominal) % n_nominal})"


def _checks(t: dict, b: dict, limits: S.GateLimits, n_nominal: int, tol: Tolerances) -> list[dict]:
  """Each limit against the tuned set's figure `t` (the baseline's `b` beside it). A tolerance of
  0 is not checked (the joint_trajectory_controller's own meaning of 0)."""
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
               ratio(t["nominal"]["worst_reward"], b["nominal"]["worst_reward"])),
         check("goal met after the motion's end", "--goal-time", t["goal_reached"], tol.goal_time, "s",
               t["goal_reached_at"], b["goal_reached"], t["nominal_goal_reached"])]
  flag = lambda site: f"{site} or --joint-tolerance"
  for a, (j, f) in enumerate(t["joints"].items()):
    fb, fn = b["joints"][j], f["nominal"]
    rows = [("peak torque / limit", "peak_torque", "--max-peak-torque", limits.max_peak_torque, "x"),
            ("time at the torque bound", "saturation", "--max-saturation", limits.max_saturation, "of the motion"),
            ("overshoot", "overshoot", flag("--site-goal"), tol.goal[a], f["unit"]),
            ("path error", "path_error", flag("--site-path"), tol.path[a], f["unit"]),
            ("error over the grasp", "grasp_error", flag("--site-grasp"), tol.grasp[a], f["unit"]),
            ("goal error, settled", "held_error", flag("--site-goal"), tol.goal[a], f["unit"]),
            ("velocity, settled", "held_velocity", "--site-stopped-velocity", tol.stopped_velocity, f"{f['unit']}/s")]
    out += [check(f"{j} {name}", fl, f[key], lim, unit, f[f"{key}_at"], fb[key], fn[key])
            for name, key, fl, lim, unit in rows if lim > 0 or key in ("peak_torque", "saturation")]
  for c in out:  # a figure nobody could measure (every rollout crashed) fails
    if not np.isfinite(c["value"]):
      c["passed"] = False
  return out


def describe(c: dict) -> str:
  """One line of a failed check: the figure, where, the limit and its flag, the baseline's."""
  pct = c["unit"] in ("", "of the motion")
  fmt = (lambda v: f"{100 * v:.1f} %") if pct else (lambda v: f"{v:.4g}{'' if c['unit'] == 'x' else ' ' + c['unit']}")
  return (f"{c['figure']} {fmt(c['value'])}" + (f" at {c['where']}" if c["where"] else "")
          + (f" (gate seed {c['seed']})" if "seed" in c else "")
          + (f" < limit {fmt(c['limit'])}" if c.get("higher") else f" > limit {fmt(c['limit'])}")
          + ("" if c.get("stable", True) else ", the closed loop UNSTABLE")
          + f" ({c['flag']}); baseline {fmt(c['baseline'])}")


#: The perturbed plants of each gate seed (its first ones) the margins are also taken on, beside the
#: nominal: the margins of one plant cost about one compile per delay structure (the perturbed
#: latency's 3) and ~0.1 s each, where the gate's rollouts on all of its plants take minutes.
GATE_MARGIN_PLANTS = 8


def margin_checks(sim, gains, baseline, joints, traj, limits: S.GateLimits, plants=((None,),)) -> list[dict]:
  """Each tuned joint's worst phase margin (`pidtune.sim.margins`) of `gains` and `baseline`
  `[J, G]` at up to 20 poses of the held-out motions `traj`, worst over each gate seed's plants
  `plants` (per seed a list of `PlantParams`, None the nominal), against `limits.gate_phase_margin`
  (a figure that must be at least its limit, `higher`; an unstable closed loop, on any plant,
  fails whatever its margin reads): the value the worst seed's, `values` each seed's, `nominal`
  the nominal plant's. The simulator keeps the compiled linearisations."""
  from pidtune.sim import margins as MG

  if limits.gate_phase_margin <= 0:
    return []
  cols = [sim.arm.index(j) for j in joints]
  full = MG.full_gains(sim.default_gains, cols, np.stack([gains, baseline]))
  loops = MG.loops_for(sim, sim.arm, sim.sim, cols)
  poses = MG.sample_poses(traj)
  nominal = MG.margins(sim.arm, sim.sim, full, joints, poses, loops=loops)
  per = []  # each seed's worst: its perturbed plants' beside the nominal's, taken once
  for ps in plants:
    drawn = [p for p in ps if p is not None]
    m = nominal if not drawn else MG.margins(sim.arm, sim.sim, full, joints, poses, params=drawn, loops=loops)
    per.append((np.minimum(m.phase, nominal.phase), m.stable & nominal.stable))
  out = []
  for a, j in enumerate(joints):
    vals = [float(phase[0, a]) for phase, _ in per]
    w = int(np.argmin(vals))
    stable = all(bool(st[0, a]) for _, st in per)
    out.append({"figure": f"{j} phase margin", "flag": "--gate-phase-margin", "value": vals[w], "values": vals,
                "limit": limits.gate_phase_margin, "unit": "deg", "higher": True, "stable": stable,
                "passed": bool(stable and min(vals) >= limits.gate_phase_margin), "where": None,
                "baseline": float(min(phase[1, a] for phase, _ in per)), "nominal": float(nominal.phase[0, a]),
                "plants": len(plants[0])})
  return out


def run(sim, gains, baseline, joints, traj, gate_settings: S.GateSettings = S.GateSettings(seeds=1)) -> dict:
  """The gate's report (JSON-ready) for `gains` `[J, 3]` against `baseline` `[J, 3]` on the
  held-out motions `traj` (their targets and hold are the caller's: `gate_settings.targets` and
  `.settle` are not read here) and `gate_settings.plants` perturbed plants (`.perturb`'s ranges),
  on `.seeds` gate seeds (`.seed`, `.seed + 1`, ...: each its own perturbed plants and noise
  keys), against `.limits`: a check passes only if it passes on every seed; its value is the worst
  seed's, with every seed's value and the margin."""
  import jax

  from pidtune.sim.plant import draw_plants, unstack

  gs = gate_settings
  limits, plants, perturb, seed, seeds = gs.limits, gs.plants, gs.perturb, gs.seed, gs.seeds
  limits.validate()
  if not (isinstance(seeds, int) and seeds >= 1):
    raise ValueError(f"gate seeds must be an integer >= 1, got {seeds!r}")
  n = len(traj)
  tol = tolerances(sim.arm, joints, limits, configurations(traj))
  rest = settle_steps(traj)
  if rest.min() * sim.sim.ctrl_dt <= tol.goal_time:
    raise ValueError(f"the gate's motions rest {rest.min() * sim.sim.ctrl_dt:g} s at their end, not more than the "
                     f"goal time {tol.goal_time:g} s: nothing is left to read the settled goal on "
                     f"(--gate-settle must exceed --goal-time)")
  nominal = jax.tree.map(lambda a: np.broadcast_to(np.asarray(a), (n,) + np.shape(a)), sim.nominal_params())
  per_seed, margin_plants = [], []
  for s in range(seed, seed + seeds):
    params, motions = nominal, traj
    margin_plants.append([None])
    if plants:
      drawn, _ = draw_plants(sim, plants, perturb, s)
      margin_plants[-1] += unstack(drawn, min(plants, GATE_MARGIN_PLANTS))
      params = jax.tree.map(lambda a, b: np.concatenate([a.astype(b.dtype), b]), nominal, drawn)
      motions = traj.take(np.concatenate([np.arange(n), np.arange(plants) % n]))
    key = jax.random.key(s)
    t = _figures(sim, gains, motions, joints, params, key, n, tol)
    b = _figures(sim, baseline, motions, joints, params, key, n, tol)
    per_seed.append((t, b, _checks(t, b, limits, n, tol)))
  checks = []
  for rows in zip(*(c for _, _, c in per_seed)):
    worst = max(range(seeds), key=lambda i: rows[i]["value"] if np.isfinite(rows[i]["value"]) else np.inf)
    c = dict(rows[worst])
    c.update(passed=all(r["passed"] for r in rows), seed=seed + worst, values=[r["value"] for r in rows],
             margin=float(c["limit"] - c["value"]), baseline=float(max(r["baseline"] for r in rows)))
    checks.append(c)
  for c in margin_checks(sim, gains, baseline, joints, traj, limits, margin_plants):
    c.update(seed=seed + int(np.argmin(c["values"])), margin=float(c["value"] - c["limit"]))
    checks.append(c)
  failed = [describe(c) for c in checks if not c["passed"]]
  # the drive's own output at its limit (its motor's line): beside the tuned loop's, not gated
  reported = [{"figure": f"{j} drive at its motor's line", "unit": "of the motion",
               "value": max(t["joints"][j]["drive_saturation"] for t, _, _ in per_seed),
               "nominal": max(t["joints"][j]["nominal"]["drive_saturation"] for t, _, _ in per_seed),
               "baseline": max(b["joints"][j]["drive_saturation"] for _, b, _ in per_seed)}
              for j in joints] if sim.sim.plant == "realistic" else []
  t, b, _ = per_seed[0]
  return {"passed": not failed, "failed": failed, "limits": dataclasses.asdict(limits), "targets": n,
          "plants": plants, "perturbations": dataclasses.asdict(perturb) if plants else None, "seed": seed,
          "seeds": list(range(seed, seed + seeds)), "tolerances": tol.record(),
          "plant": sim.sim.plant, "checks": checks, "reported": reported,
          **({"apples": np.asarray(traj.apples).tolist()} if np.all(np.isfinite(traj.apples)) else {}),
          "tuned": t, "baseline": b}


def summary(rep: dict) -> dict:
  """The gate's figures for an exported file's metadata (no per-rollout lists)."""
  t = rep["tuned"]
  return {"passed": rep["passed"], "failed": rep["failed"], "targets": rep["targets"], "plants": rep["plants"],
          "seed": rep["seed"], "seeds": rep["seeds"], "limits": rep["limits"], "tolerances": rep["tolerances"],
          "margins": {c["figure"]: c["margin"] for c in rep["checks"]},
          "figures": {k: t[k] for k in ("crash_rate", "worst_reward", "median_reward", "nominal_median_reward")}
          | {"joints": {j: {k: v for k, v in f.items() if not k.endswith("_at") and k != "nominal"}
                        for j, f in t["joints"].items()}},
          "baseline_worst_reward": rep["baseline"]["worst_reward"]}
