"""The gate's figures as constraints of a tuning objective, inside the jitted rollout.

`pidtune.export.gate` judges a gain set on per-step traces, on the host. A tuner needs the same
figures on every candidate of every update, under jit, without keeping traces (B x T x J per
field): `windows` turns each motion's commands into per-step masks once, on the host (they depend
only on the motion, not on the rollout), and the rollout keeps running maxima of the masked
errors in its scan carry (`Simulator.rollout(gate=...)`, `pidtune.problem.reward_fn(objective="constrained")`).

The masks, in the gate's terms (`gate.controller_figures`, `gate.overshoot`; tested against them):

* `path` `[N, T]`: before the motion's last point (steps before `motion_end`);
* `grasp` `[N, T]`: the hold at the target, from the grasp while the command rests there (at
  least the grasp step);
* `held` `[N, T]`: the settle window, from `goal_time` after the end to the motion's last step;
  `no_window` `[N]`: a motion too short to settle (its held figures are inf: it fails);
* `sign` `[N, T, J]`: +-1 where joint j rests after a move in that direction (the overshoot is the
  largest `(q - q_cmd) * sign` there, at least 0), 0 elsewhere.

And the rule that turns figures into one number a tuner maximises (`score`), shared with
`pidtune tune` (`pidtune.tuners.constrained`): each figure as a fraction of its limit, worst over a
candidate's plants; the violation is the sum of max(0, ratio - 1) (a ratio counts at most 1e6,
a non-finite one 1e6), plus `CRASH_VIOLATION` for a crash; a feasible candidate (violation 0) scores
its mean reward, an infeasible one `-(INFEASIBLE + violation)`. `INFEASIBLE` (10) exceeds any
feasible |reward| (a non-crashed motion's error integral is bounded by the crash error times the
motion's length, under 3 on the thesis arm), so every feasible candidate ranks before every
infeasible one, and among infeasible ones the smaller violation ranks first (Deb's rule in one
number). The tiers are strict: a non-crashed candidate's violation is at most `len(NAMES)` x 1e6,
under `CRASH_VIOLATION`, so every crashed candidate ranks after every one that did not crash (with
a crash worth 100, as before issue 40's HEBI arm, five joints each 20-46x over a tolerance summed
past it, and a search that crashed every candidate ranked them beside the baseline).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pidtune import settings as S

INFEASIBLE = 10.0
#: A non-finite figure's ratio (a motion too short to settle; NaN after a blow-up), and the most a
#: finite one counts.
NONFINITE = 1e6
#: Above any non-crashed violation (`len(NAMES)` ratios of at most NONFINITE, and the phase margin's)
CRASH_VIOLATION = 1e7
#: The constraints, in the order `ratios` returns them.
NAMES = ("saturation", "peak_torque", "overshoot", "path_error", "grasp_error", "held_error", "held_velocity")


def motion_end(v_cmd, mask) -> np.ndarray:
  """`[B]` the first step of each motion's final rest (its last step with a nonzero commanded
  velocity, plus one; 0 if it never moves): the controller's "last point" of the trajectory;
  `v_cmd` `[B, T, J]`, `mask` `[B, T]`."""
  moving = np.any(v_cmd != 0, axis=2) & mask
  return np.where(moving.any(1), mask.shape[1] - np.argmax(moving[:, ::-1], axis=1), 0)


def windows(q_cmd, v_cmd, mask, grasp, goal_time: float, dt: float) -> dict:
  """The per-step masks of the module docstring for motions `q_cmd`, `v_cmd` `[N, T, J]` (the
  tuned joints' columns), `mask` `[N, T]`, `grasp` `[N]`."""
  q_cmd, v_cmd, mask = np.asarray(q_cmd), np.asarray(v_cmd), np.asarray(mask, bool)
  N, T, J = q_cmd.shape
  n = mask.sum(axis=1).astype(int)
  end = motion_end(v_cmd, mask)
  k = np.arange(T)[None]
  grasp_w = np.zeros((N, T), bool)
  sign = np.zeros((N, T, J), np.float32)
  for b in range(N):
    g = int(grasp[b])
    if g < n[b]:
      rest = np.all(v_cmd[b, g:n[b]] == 0, axis=1) & np.all(q_cmd[b, g:n[b]] == q_cmd[b, g], axis=1)
      stop = g + (int(np.argmin(rest)) if not rest.all() else rest.size)
      grasp_w[b, g:max(stop, g + 1)] = True
    for a in range(J):
      still = v_cmd[b, :n[b], a] == 0
      edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(np.int8), [0]])))
      prev_end = 0
      for s, e in zip(edges[::2], edges[1::2]):  # rest stretches [s, e)
        if s > 0:
          d = q_cmd[b, s, a] - q_cmd[b, prev_end, a]
          if d != 0:
            sign[b, s:e, a] = np.sign(d)
        prev_end = e - 1
  held = (k >= end[:, None] + int(round(goal_time / dt))) & (k < n[:, None])
  return {"path": k < end[:, None], "grasp": grasp_w, "held": held, "no_window": ~held.any(1), "sign": sign}


def ratios(xp, fig: dict, no_window, peak_ratio, saturation, tol, limits) -> dict:
  """`{constraint: [B]}` each rollout's worst figure over its tuned joints as a fraction of its
  limit: `fig` the running maxima `[B, J]` (`path`, `grasp`, `held`, `held_v`, `over`),
  `peak_ratio` the peak torque over its rating and `saturation` `[B, J]`, `tol` the gate's
  `Tolerances`, `limits` its `GateLimits`. `held_velocity` only where the tolerance is checked."""
  f = lambda x: np.asarray(x, float) if xp is np else xp.asarray(np.asarray(x, np.float32))
  inf = xp.where(no_window[:, None], xp.inf, 0.0)
  out = {"saturation": saturation / max(limits.max_saturation, 1e-12),
         "peak_torque": peak_ratio / max(limits.max_peak_torque, 1e-12),
         "overshoot": fig["over"] / f(tol.goal), "path_error": fig["path"] / f(tol.path),
         "grasp_error": fig["grasp"] / f(tol.grasp), "held_error": fig["held"] / f(tol.goal) + inf}
  if tol.stopped_velocity > 0:
    out["held_velocity"] = fig["held_v"] / tol.stopped_velocity + inf
  return {k: xp.max(v, axis=-1) for k, v in out.items()}


def violation(xp, worst: dict, crashed):
  """The violation of candidates whose worst ratios over their plants are `worst` (`{name: [P]}`)
  and which crashed on any of them (`[P]`): module docstring."""
  v = sum(xp.maximum(0.0, xp.minimum(xp.where(xp.isfinite(r), r, NONFINITE), NONFINITE) - 1.0) for r in worst.values())
  return xp.where(crashed, CRASH_VIOLATION + v, v)


#: A candidate under the phase-margin floor (`margin_violation`) is scored without a rollout and
#: ranks after every candidate that was rolled out, crashed ones included.
MARGIN_VIOLATION = 2 * CRASH_VIOLATION
#: The same floor's tier where the set was rolled out all the same (a search's finalists and the
#: baseline, `pidtune.tuners.constrained.margin_first(every=True)`): below a crash, above what the
#: figures of a set that ran give in practice (each excess a ratio's; a non-finite one NONFINITE),
#: so a set that crashed is never recommended over one under the floor that did not (with the
#: unrolled tier, twice a crash's, it could be)
ROLLED_MARGIN_VIOLATION = CRASH_VIOLATION / 2


def margin_violation(xp, phase, stable, floor: float, tier: float = MARGIN_VIOLATION):
  """`[P]`: 0 where every tuned joint's phase margin `phase [P, J]` (deg) is at least `floor` and
  its closed loop `stable [P, J]`; else `tier` (`MARGIN_VIOLATION`: the set is not rolled out;
  `ROLLED_MARGIN_VIOLATION`: it is) plus the deficits summed over the
  joints, each (floor - margin) / floor (a loop the eigenvalues call unstable at least 1: as bad
  as a margin of 0, whatever its margin reads). `floor` 0: always 0."""
  if floor <= 0:
    return xp.zeros(phase.shape[0])
  d = xp.maximum(0.0, (floor - xp.where(xp.isfinite(phase), phase, -180.0)) / floor)
  d = xp.where(stable, d, xp.maximum(d, 1.0))
  v = d.sum(axis=-1)
  return xp.where(v > 0, tier + v, 0.0)


def score(xp, reward, viol):
  """One number a tuner maximises: the mean `reward` where feasible, else -(INFEASIBLE + violation)."""
  return xp.where(viol <= 0, reward, -(INFEASIBLE + viol))


# ---- the gate's rule on traces: tolerances, levers, settle windows, figures ----------------------
# (`pidtune.export.gate` runs it over held-out motions and perturbed plants and writes the report)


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

  from pidtune.robots.arm import site_levers

  m = arm.model
  if arm.robot.site is None:
    raise ValueError(f"robot {arm.robot.name!r} has no site: give joint tolerances (JOINT=PATH,GOAL,GRASP)")
  site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, arm.robot.site)
  qs = np.atleast_2d(qs)
  full = np.repeat(np.asarray(arm.home_qpos, np.float64)[None], len(qs), 0)
  full[:, arm.qpos_adr] = qs
  jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, arm.joint_names[arm.index(j)]) for j in joints]
  return site_levers(m, site, jids, full)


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
  over the configurations `qs`), or a joint's own (`limits.joint_tolerances`, else the robot file's
  `tolerance`: the controller's own constraints). The goal time and the stopped velocity likewise:
  `limits`' where given (a flag; the site's speed over the longest lever), else the robot file's
  (its controller's `goal_time`, `stopped_velocity_tolerance` in joint units), else pidtune's
  (`S.GOAL_TIME`; 0, not checked)."""
  own = {j.name: j.tolerance for j in arm.robot.joints if j.tolerance is not None and j.name in joints}
  given = {**own, **{t[0]: t[1:] for t in limits.joint_tolerances}}
  unknown = set(given) - set(joints)
  if unknown:
    raise ValueError(f"joint tolerance for {', '.join(sorted(unknown))}, which the gate does not tune "
                     f"(tuned: {', '.join(joints)})")
  lv = levers(arm, joints, qs) if len(given) < len(joints) or limits.site_stopped_velocity else np.ones(len(joints))
  if limits.site_stopped_velocity is not None:
    stopped = float(limits.site_stopped_velocity / lv.max()) if limits.site_stopped_velocity else 0.0
  else:
    stopped = arm.robot.stopped_velocity or 0.0
  short = [j for a, j in enumerate(joints) if j not in given and lv[a] <= 0]
  if short:
    raise ValueError(f"joint {short[0]} does not move the site: give its tolerance (JOINT=PATH,GOAL,GRASP)")
  site = np.array([limits.site_path, limits.site_goal, limits.site_grasp])
  rows = np.array([given[j] if j in given else site / lv[a] for a, j in enumerate(joints)], float)
  return Tolerances(joints=tuple(joints), path=rows[:, 0], goal=rows[:, 1], grasp=rows[:, 2],
                    stopped_velocity=stopped, goal_time=S.goal_time_of(limits, arm.robot),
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
