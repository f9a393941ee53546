"""The safety gate every export passes: the gains re-simulated on held-out motions and perturbed
plants, against limits (`pidtune.settings.GateLimits`), beside the fallback (baseline) gains on
the very same motions, plants and noise, on one or more gate seeds (each its own perturbed plants
and noise keys; a check passes only if it passes on every seed).

Rollouts: each of the N held-out motions on the nominal plant, then P perturbed plants
(`pidtune.studies.robustness.draw_plants`: masses, friction, payload, latency, a noise key each;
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
from pidtune.sim.feasibility import motion_end


def jax_free(tree):
  """A result's arrays as numpy (the figures index them on the host)."""
  import jax

  return jax.tree.map(np.asarray, tree)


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


@dataclasses.dataclass(frozen=True)
class Tolerances:
  """The controller's constraints for the tuned `joints` (rad or m, per joint): `path` (the
  joint_trajectory_controller's `trajectory`), `goal`, pidtune's `grasp`; its one
  `stopped_velocity` (rad/s or m/s) and `goal_time` (s); `lever` (m per joint unit: 1 for a
  slide) and `how` (per joint: "site" or "given") say where each came from."""

  joints: tuple
  path: np.ndarray
  goal: np.ndarray
  grasp: np.ndarray
  stopped_velocity: float
  goal_time: float
  lever: np.ndarray
  how: tuple

  def record(self) -> dict:
    return {"goal_time": self.goal_time, "stopped_velocity_tolerance": self.stopped_velocity,
            "joints": {j: {"trajectory": float(p), "goal": float(g), "grasp": float(r), "lever_m": float(lv), "from": h}
                       for j, p, g, r, lv, h in zip(self.joints, self.path, self.goal, self.grasp, self.lever, self.how)}}


def torque_rating(sim, joints) -> np.ndarray:
  """`[J]` the torque the peak-torque figure is a fraction of: the joint's torque limit (what
  the PID's output is clipped to), or on the realistic plant a series-elastic drive's peak torque
  (its link feels the spring, which the command does not clip: HebiRobotics/hebi_description's
  effort limits, `drives.toml`)."""
  full = sim.full_arm
  cols = [full.index(j) for j in joints]
  limit = np.asarray(full.torque_limit, float)[cols]
  if sim.drives is not None and sim.drives.series_elastic is not None:
    sea = np.asarray(sim.drives.series_elastic)[cols]
    limit = np.where(sea, np.asarray(sim.drives.peak_torque, float)[cols], limit)
  return limit


def levers(arm, joints, qs) -> np.ndarray:
  """`[J]` each joint's lever to the robot's site (m per rad; 1 for a slide): the largest distance
  of the site from the joint's axis over the configurations `qs` `[N, J_all]` (every joint's
  position in the arm's order), so a joint's tolerance in rad keeps the site within the length at
  its farthest reach."""
  import mujoco

  m = arm.model
  d = mujoco.MjData(m)
  if arm.robot.site is None:
    raise ValueError(f"robot {arm.robot.name!r} has no site: give joint tolerances (JOINT=PATH,GOAL,GRASP)")
  site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, arm.robot.site)
  out = np.zeros(len(joints))
  for q in np.atleast_2d(qs):
    d.qpos[:] = arm.home_qpos
    d.qpos[arm.qpos_adr] = q
    mujoco.mj_kinematics(m, d)
    p = d.site_xpos[site]
    for a, j in enumerate(joints):
      jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, arm.joint_names[arm.index(j)])
      if m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE:
        out[a] = 1.0
        continue
      n, r = d.xaxis[jid], p - d.xanchor[jid]
      out[a] = max(out[a], float(np.linalg.norm(r - (r @ n) * n)))
  return out


def settle_steps(traj) -> np.ndarray:
  """`[N]` control steps each motion rests at its end (from its last moving step to its mask's end)."""
  return traj.mask.sum(axis=1).astype(int) - motion_end(traj.v_cmd, traj.mask)


def configurations(traj, every: int = 25) -> np.ndarray:
  """`[N, J_all]` the commanded configurations of `traj`'s motions, every `every`-th step (50 ms
  at the 2 ms period) and each target: where `levers` looks for a joint's farthest reach."""
  rows = [traj.q_cmd[b, :int(traj.mask[b].sum()):every] for b in range(len(traj))]
  return np.concatenate(rows + [traj.targets])


def tolerances(arm, joints, limits: S.GateLimits, qs) -> Tolerances:
  """The gate's tolerances for `joints`: `limits`' site lengths over each joint's lever (`levers`
  over the configurations `qs`), or a joint's own (`limits.joint_tolerances`)."""
  given = {t[0]: t[1:] for t in limits.joint_tolerances}
  unknown = set(given) - set(joints)
  if unknown:
    raise ValueError(f"joint tolerance for {', '.join(sorted(unknown))}, which the gate does not tune "
                     f"(tuned: {', '.join(joints)})")
  lv = levers(arm, joints, qs) if len(given) < len(joints) or limits.site_stopped_velocity else np.ones(len(joints))
  if np.any(lv <= 0):
    j = joints[int(np.argmin(lv))]
    raise ValueError(f"joint {j} does not move the site: give its tolerance (JOINT=PATH,GOAL,GRASP)")
  site = np.array([limits.site_path, limits.site_goal, limits.site_grasp])
  rows = np.array([given[j] if j in given else site / lv[a] for a, j in enumerate(joints)], float)
  return Tolerances(joints=tuple(joints), path=rows[:, 0], goal=rows[:, 1], grasp=rows[:, 2],
                    stopped_velocity=float(limits.site_stopped_velocity / lv.max()), goal_time=float(limits.goal_time),
                    lever=lv, how=tuple("given" if j in given else "site" for j in joints))


def controller_figures(q, v, q_cmd, v_cmd, mask, grasp, dt: float, tol: Tolerances) -> dict:
  """The joint_trajectory_controller's checks on each rollout, from the state it sees (`q`, `v`
  `[B, T, J]`: the reading and the velocity estimate), the command `q_cmd`, `v_cmd` and `mask`
  `[B, T]`, `grasp` `[B]` (the first step at the target) and the control period `dt`:

  * `path_error` `[B, J]`: max |q* - q| while before the last point (every step before the
    motion's end: the last step whose commanded velocity is nonzero, plus one);
  * `grasp_error` `[B, J]`: max |q* - q| over the hold at the target (from the grasp, while the
    command rests there);
  * `goal_reached` `[B]`: s after the end until every joint is within its goal tolerance and
    `stopped_velocity` at once (the controller's success), inf if never;
  * `held_error`, `held_velocity` `[B, J]`: max |q* - q| and max |v| from `goal_time` after the
    end to the motion's last step (the settle window: the goal held, not met once)."""
  B, T, J = q.shape
  e = np.abs(q_cmd - q)
  n = mask.sum(axis=1).astype(int)
  end = motion_end(v_cmd, mask)
  k = np.arange(T)[None]
  before = (k < end[:, None])[..., None]
  path = np.max(np.where(before, e, 0.0), axis=1)
  grasp_error = np.zeros((B, J))
  for b in range(B):
    g = int(grasp[b])
    if g < n[b]:
      rest = np.all(v_cmd[b, g:n[b]] == 0, axis=1) & np.all(q_cmd[b, g:n[b]] == q_cmd[b, g], axis=1)
      stop = g + (int(np.argmin(rest)) if not rest.all() else rest.size)
      grasp_error[b] = e[b, g:max(stop, g + 1)].max(axis=0)
  # a tolerance of 0 is not checked (the controller's `tol > 0 && |err| > tol`)
  stopped = (np.abs(v) <= tol.stopped_velocity) | (tol.stopped_velocity <= 0)
  inside = np.all(((e <= tol.goal) | (tol.goal <= 0)) & stopped, axis=2)
  after = (k >= end[:, None]) & (k < n[:, None])
  hit = inside & after
  goal_reached = np.where(hit.any(1), (np.argmax(hit, axis=1) - end) * dt, np.inf)
  window = ((k >= end[:, None] + int(round(tol.goal_time / dt))) & (k < n[:, None]))[..., None]
  held_error = np.max(np.where(window, e, 0.0), axis=1)
  held_velocity = np.max(np.where(window, np.abs(v), 0.0), axis=1)
  no_window = ~window[..., 0].any(1)
  held_error[no_window], held_velocity[no_window] = np.inf, np.inf  # a motion too short to settle fails
  return {"path_error": path, "grasp_error": grasp_error, "goal_reached": goal_reached,
          "held_error": held_error, "held_velocity": held_velocity}


def rollout_figures(sim, res, traj, joints, tol: Tolerances) -> tuple[dict, np.ndarray]:
  """`({figure: [B, J]}, goal_reached [B])` of a traced rollout with metrics (`res`) of `traj`:
  the peak torque as a fraction of `torque_rating`, the time at the torque bound, the overshoot
  (true position) and the controller's figures (`controller_figures`, on the reading), every
  rollout as it ran (a crashed one's too: the caller decides what a crash means)."""
  arm = sim.arm
  idx = [arm.index(j) for j in joints]
  tr = jax_free(res.traces)
  q = tr.qpos[..., arm.qpos_adr[idx]]
  q_cmd, v_cmd = tr.q_cmd[..., idx], tr.v_cmd[..., idx]
  ctl = controller_figures(tr.q_read[..., idx], tr.v_read[..., idx], q_cmd, v_cmd, traj.mask, traj.grasp,
                           sim.sim.ctrl_dt, tol)
  figures = {"peak_torque": np.asarray(res.peak_torque) / torque_rating(sim, joints),
             "saturation": np.asarray(res.saturation), "overshoot": overshoot(q, q_cmd, v_cmd, traj.mask),
             "drive_saturation": (np.zeros_like(np.asarray(res.saturation)) if res.drive_saturation is None
                                  else np.asarray(res.drive_saturation))}
  figures |= {k: ctl[k] for k in ("path_error", "grasp_error", "held_error", "held_velocity")}
  return figures, ctl["goal_reached"]


def _figures(sim, gains, traj, joints, params, key, n_nominal: int, tol: Tolerances) -> dict:
  """The figures of one gain set `[J, 3]` over the rollouts of `traj`, one per plant of `params`
  (`[B, ...]`: the first `n_nominal` the nominal plant, then the perturbed ones), in one call."""
  arm = sim.arm
  idx = [arm.index(j) for j in joints]
  g = np.repeat(np.asarray(gains, np.float64)[None], len(traj), axis=0)
  res = sim.rollout(g, traj, joints, traces=True, metrics=True, params=params, key=key)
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
          + f" > limit {fmt(c['limit'])} ({c['flag']}); baseline {fmt(c['baseline'])}")


def run(sim, gains, baseline, joints, traj, limits: S.GateLimits = S.GateLimits(), plants: int = 64,
        perturb: S.Perturbations = S.Perturbations(), seed: int = 0, seeds: int = 1) -> dict:
  """The gate's report (JSON-ready) for `gains` `[J, 3]` against `baseline` `[J, 3]` on the
  held-out motions `traj` and `plants` perturbed plants, on `seeds` gate seeds (`seed`,
  `seed + 1`, ...: each its own perturbed plants and noise keys): a check passes only if it
  passes on every seed; its value is the worst seed's, with every seed's value and the margin."""
  import jax

  from pidtune.studies.robustness import draw_plants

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
  per_seed = []
  for s in range(seed, seed + seeds):
    params, motions = nominal, traj
    if plants:
      drawn, _ = draw_plants(sim, plants, perturb, s)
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
