"""Does `pidtune calibrate` find the plant that made a log? (README, "Calibrate"): hidden plants of
the thesis arm drawn at random, each one's log of the excitation motion (J1 and J2, encoder noise,
the baseline gains) simulated and calibrated; per parameter the relative error, how often its
interval holds the truth and how often the delay is exact; the fit's wall time; on a held-out log
(the thesis motion on the same hidden plant, another noise key) the RMS error of the nominal and
the calibrated plant against the encoder's noise floor.

    python experiments/calibration_study.py                  # 20 plants (about an hour on 2 cores)
    python experiments/calibration_study.py --plants 3 --seconds 10   # a quick look
    python experiments/calibration_study.py --sysid          # and mujoco.sysid on the same logs

Hidden plants, per joint, log-uniform: Coulomb friction and viscous damping x [0.5, 2] of the
nominal (inside calibrate's x [0.25, 4] box), armature x [0.7, 1.4], spring stiffness 30 to 1000
Nm/rad and torque bandwidth 5 to 60 Hz (the issue's sensitivity ranges: the X-Series' forum range,
a decade around the assumed 30 Hz); the round-trip delay 0 to 3 periods, split as the drives file
splits it. One row per plant streams to `recovery.jsonl` in --out-dir (a killed study resumes at
the next plant); the summary is `recovery.json` and `recovery.md` there.

`--arm host` (issue 39's study over every structure; `--out-dir` default
studies/calibration/structures): the thesis arm with J1 and J2 on the host's PID
(`pidtune.robots.drives.without_modules`, where a drive's structure is open), each hidden plant's
J1 and J2 drawn **stiff or series-elastic** (even odds; a stiff drive's torque lag 5 to 60 Hz, a
spring's stiffness as above), the other parameters as above; calibrated with the structure stage
(`--structure auto`, the default), scored on the structure per joint besides; with `--tune` the
loop as a user runs it: gains tuned by `pidtune tune --unconstrained`'s search
(`pidtune.tuners.constrained.tune`, the budget `TUNE`, the margin floor kept) on the nominal, the calibrated and the true plant, each scored on the true one
over the same fresh noise keys: the regret of each against the truth's.

    python experiments/calibration_study.py --arm host --tune    # 20 plants
    python experiments/calibration_study.py --arm host --ray local   # the plants as Ray tasks, one per core

With `--ray` (`pidtune.studies.cells`) each plant's fit (and its loop) is a task; the driver
appends each row as its task finishes, so the streams' rows come in the order they finished
(the summary reads them by seed).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

RANGES = {"friction": ("x", 0.5, 2.0), "damping": ("x", 0.5, 2.0), "armature": ("x", 0.7, 1.4),
          "stiffness": ("abs", 30.0, 1000.0), "torque_bandwidth": ("abs", 5.0, 60.0)}
JOINTS = ("J1", "J2")


def hidden_plant(rng, arm, nominal, pars, drives):
  """`(PlantParams, truth {name: value}, delay)`: one random plant (module docstring)."""
  from pidtune.identify.fit import split_delay

  fr, dm, am = nominal.friction_scale.copy(), nominal.damping_scale.copy(), nominal.armature_scale.copy()
  st, bw = nominal.stiffness.copy(), nominal.torque_bandwidth.copy()
  truth = {}
  for p in pars:
    how, lo, hi = RANGES[p.kind]
    v = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    value = v * p.nominal if how == "x" else v
    i = arm.index(p.joint)
    if p.kind == "friction":
      fr[i] = value / arm.friction[i]
    elif p.kind == "damping":
      dof = int(arm.dof_adr[i])
      dm[dof] = value / arm.model.dof_damping[dof]
    elif p.kind == "armature":
      am[i] = value / arm.model.dof_armature[int(arm.dof_adr[i])]
    elif p.kind == "stiffness":
      st[i] = value
    else:
      bw[i] = value
    truth[p.name] = value
  delay = int(rng.integers(0, 4))
  sens, act = split_delay(delay, drives)
  plant = dataclasses.replace(nominal, friction_scale=fr, damping_scale=dm, armature_scale=am, stiffness=st,
                              torque_bandwidth=bw, sensor_delay=np.array(sens, np.int32),
                              actuator_delay=np.array(act, np.int32), payload=np.zeros(()))
  return plant, truth, delay


def case(seed: int, seconds: float):
  """`(arm, sim, log, gains, plant, truth, delay)`: hidden plant `seed` and its log (deterministic)."""
  from pidtune import settings as S
  from pidtune.identify import excite as X
  from pidtune.identify.fit import parameters, simulate_log
  from pidtune.robots.apple_arm import load_arm
  from pidtune.sim.rollout import Simulator

  sim = S.SimSettings(plant="realistic")
  arm = load_arm(sim_dt=sim.sim_dt)
  simulator = Simulator(sim, arm)
  pars = parameters(arm, arm.robot.load_drives(), JOINTS)
  plant, truth, delay = hidden_plant(np.random.default_rng(seed), arm, simulator.nominal_params(), pars,
                                     simulator.drives)
  traj = X.excitation(arm, JOINTS, sim.ctrl_dt)
  traj = traj.head(min(traj.q_cmd.shape[1], int(round(seconds / sim.ctrl_dt)) + 1))
  gains = arm.default_gains[[arm.index(j) for j in JOINTS]]
  log = simulate_log(arm, sim, traj, JOINTS, gains, plant, key=2 * seed + 1, source=f"hidden plant {seed}")
  return arm, sim, log, gains, plant, truth, delay


def _errors(pars, values, truth) -> list[dict]:
  return [{"name": p.name, "kind": p.kind, "truth": truth[p.name], "nominal": p.nominal, "fit": float(v),
           "rel_error": float(abs(v - truth[p.name]) / truth[p.name]),
           "nominal_rel_error": float(abs(p.nominal - truth[p.name]) / truth[p.name])} for p, v in zip(pars, values)]


def one_plant(seed: int, seconds: float, iterations: int) -> dict:
  from pidtune.identify.fit import calibrate, score, simulate_log
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.sim.trajectory import plan

  arm, sim, log, gains, plant, truth, delay = case(seed, seconds)
  fit = calibrate(arm, sim, log, gains, max_iter=iterations)
  held = simulate_log(arm, sim, plan(arm, AA.THESIS_APPLE), JOINTS, gains, plant, key=2 * seed + 2)
  rms_nom, rms_fit = score(arm, sim, held, gains, fit)
  rows = _errors(fit.pars, fit.values, truth)
  for r, lo, hi, ok in zip(rows, fit.low, fit.high, fit.excited):
    r.update(low=float(lo), high=float(hi), excited=bool(ok), covered=bool(lo <= r["truth"] <= hi))
  return {"seed": seed, "seconds": float(log.duration), "delay_true": delay, "delay_fit": fit.delay,
          "wall_s": fit.wall_s, "rollouts": fit.rollouts, "parameters": rows, "cost": fit.cost,
          "roughness": fit.roughness, "floor": fit.floor.tolist(), "rms_fit_log": fit.rms_fit.tolist(),
          "rms_nominal_log": fit.rms_nominal.tolist(), "held_out_rms_nominal": rms_nom.tolist(),
          "held_out_rms_fit": rms_fit.tolist()}


def sysid_plant(seed: int, seconds: float, iterations: int) -> dict:
  from pidtune.identify.fit import parameters
  from pidtune.identify.sysid import calibrate_sysid

  arm, sim, log, gains, plant, truth, delay = case(seed, seconds)
  r = calibrate_sysid(arm, sim, log, gains, max_iter=iterations)
  pars = parameters(arm, arm.robot.load_drives(), JOINTS)
  return {"seed": seed, "delay_true": delay, "delay_fit": r["delay"], "wall_s": r["wall_s"], "rollouts": r["rollouts"],
          "cost": r["cost"], "parameters": _errors(pars, r["values"], truth)}


def regrets(on_truth, names) -> dict:
  """`{NAME_regret, NAME_regret_ci95}` of each of `names` against the last row of `on_truth`
  `[len(names) + 1, keys]` (each choice's rewards on the true plant, paired by key, the truth's
  own choice last): `(R_truth - R) / |mean R_truth|`, its mean and 95 % half-width over the keys."""
  best, n_keys = on_truth[-1], on_truth.shape[1]
  out = {}
  for i, n in enumerate(names):
    d = (best - on_truth[i]) / abs(best.mean())
    out[f"{n}_regret"] = float(d.mean())
    out[f"{n}_regret_ci95"] = float(1.96 * d.std(ddof=1) / np.sqrt(n_keys))
  return out


def loop_plant(seed: int, seconds: float, fit_row: dict, n_gains: int, keys: int = 4, score_keys: int = 16) -> dict:
  """The loop: the best of one Sobol design of `n_gains` gain sets at the thesis apple, chosen on
  the nominal, the calibrated (`fit_row`) and the hidden true plant (each gain set's mean over
  `keys` noise keys, the same keys everywhere), each winner then scored on the true plant over
  `score_keys` fresh keys (paired); the regret of each against the winner chosen on the truth."""
  import jax

  from pidtune.identify import fit as F
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan
  from pidtune.studies.robustness import over_keys
  from pidtune.studies.sweep import sobol_design

  arm, sim, log, gains, plant, truth, delay = case(seed, seconds)
  simulator = Simulator(sim, arm)
  nom = simulator.nominal_params()
  pars = F.parameters(arm, arm.robot.load_drives(), JOINTS)
  values = np.array([next(p["fit"] for p in fit_row["parameters"] if p["name"] == q.name) for q in pars])
  rep = F.Replay(arm, sim, log, gains, pars)
  cal = jax.tree.map(lambda a: np.asarray(a)[0], rep.plants(values[None], [fit_row["delay_fit"]]))
  with_task = lambda p: dataclasses.replace(p, payload=np.asarray(nom.payload), q_noise_std=np.asarray(nom.q_noise_std))
  plants = {"nominal": nom, "calibrated": with_task(cal), "truth": with_task(plant)}
  traj = plan(arm, AA.THESIS_APPLE)
  design = sobol_design(n_gains, JOINTS, seed=0, robot=arm.robot)

  mean_reward = lambda g, p, n_keys, seed: over_keys(simulator, g, traj, JOINTS, n_keys, seed, params=p)

  winners = {n: design[int(np.argmax(mean_reward(design, p, keys, 100).mean(1)))] for n, p in plants.items()}
  W = np.stack(list(winners.values()))
  on_truth = mean_reward(W, plants["truth"], score_keys, 200)  # [3, score_keys], paired by key
  return {"seed": seed, "gains": {n: w.tolist() for n, w in winners.items()},
          "truth_reward_mean": dict(zip(winners, on_truth.mean(1).tolist())),
          **regrets(on_truth, ("nominal", "calibrated"))}


# --- --arm host: hidden plants over every structure (module docstring) ---------------------------

STIFF_ODDS = 0.5  # a hidden drive is stiff with these odds, else series-elastic
#: the loop's budget per tune (`pidtune.tuners.constrained.Search`): a tenth of `pidtune tune`'s
#: default 30 x 16 x 16, so 20 plants x 3 tunes fit in an hour on 2 cores; the same for each plant
TUNE = {"generations": 12, "popsize": 8, "plants": 4, "score_plants": 16}
SCORE_KEYS = 16  # fresh noise keys each tuned set is scored on, on the true plant (paired)


def host_arm(sim, out_dir: Path):
  """The thesis arm on the host's PID (`without_modules`: J1, J2 series-elastic into the drive's
  torque loop), its drives file written to `out_dir` (the calibrated files name it as their source)."""
  from pidtune.robots import apple_arm
  from pidtune.robots.arm import build_arm
  from pidtune.robots.drives import without_modules

  src = (Path(apple_arm.__file__).parent / "drives.toml").read_text()
  path = out_dir / "host_drives.toml"
  if not path.exists() or path.read_text() != without_modules(src):
    path.write_text(without_modules(src))
  return build_arm(dataclasses.replace(apple_arm.robot(), drives=path.resolve()), sim.sim_dt)


def host_truth(rng, arm):
  """`(truth arm, truth {name: value}, stiff {joint: bool}, delay)`: one hidden plant of `arm`
  (the host arm) as a drives file of its own: each tuned joint's structure, friction, damping,
  armature, spring or lag, and the round-trip delay (module docstring)."""
  from pidtune.identify import structure as ST
  from pidtune.identify.fit import split_delay

  drives = arm.robot.load_drives()
  stiff = {j: bool(rng.random() < STIFF_ODDS) for j in JOINTS}
  t_arm, t_dr = ST.arm_with(arm, drives, {j: None for j in JOINTS if stiff[j]})
  n = len(arm.names)
  over = {k: np.full(n, np.nan) for k in ("friction", "damping", "armature")}
  st, full, bw = (np.array(getattr(t_dr, f), float) for f in ("spring_stiffness", "spring_stiffness_full",
                                                               "torque_bandwidth"))
  draw = lambda kind: float(np.exp(rng.uniform(np.log(RANGES[kind][1]), np.log(RANGES[kind][2]))))
  truth = {}
  for j in JOINTS:
    i = arm.index(j)
    dof = int(arm.dof_adr[i])
    nominal = {"friction": float(arm.friction[i]), "damping": float(arm.model.dof_damping[dof]),
               "armature": float(arm.model.dof_armature[dof])}
    for kind, v in nominal.items():
      over[kind][i] = truth[f"{j}.{kind}"] = draw(kind) * v
    bw[i] = truth[f"{j}.torque_bandwidth"] = draw("torque_bandwidth")
    if not stiff[j]:
      ratio = full[i] / st[i]
      st[i] = truth[f"{j}.stiffness"] = draw("stiffness")
      full[i] = st[i] * ratio
  delay = int(rng.integers(0, 4))
  sens, act = split_delay(delay, drives)
  frozen = lambda a: (a.setflags(write=False), a)[1]
  t_dr = dataclasses.replace(t_dr, **{k: frozen(v) for k, v in over.items()}, spring_stiffness=frozen(st),
                             spring_stiffness_full=frozen(full), torque_bandwidth=frozen(bw),
                             sensor_delay=sens, actuator_delay=act)
  return dataclasses.replace(t_arm, robot=t_arm.robot.with_drives(t_dr)), truth, stiff, delay


def host_hidden(seed: int, out_dir: Path):
  """`(arm, truth arm, sim, truth, stiff, delay)`: hidden plant `seed` of the host arm
  (deterministic)."""
  from pidtune import settings as S

  sim = S.SimSettings(plant="realistic")
  arm = host_arm(sim, out_dir)
  t_arm, truth, stiff, delay = host_truth(np.random.default_rng(seed), arm)
  return arm, t_arm, sim, truth, stiff, delay


def host_case(seed: int, seconds: float, out_dir: Path):
  """`(arm, truth arm, sim, log, gains, truth, stiff, delay)`: hidden plant `seed` of the host arm
  and its excitation log (deterministic)."""
  from pidtune.identify import excite as X
  from pidtune.identify.fit import simulate_log

  arm, t_arm, sim, truth, stiff, delay = host_hidden(seed, out_dir)
  traj = X.excitation(arm, JOINTS, sim.ctrl_dt)
  traj = traj.head(min(traj.q_cmd.shape[1], int(round(seconds / sim.ctrl_dt)) + 1))
  gains = arm.default_gains[[arm.index(j) for j in JOINTS]]
  log = simulate_log(t_arm, sim, traj, JOINTS, gains, _unloaded(sim, t_arm), key=2 * seed + 1,
                     source=f"hidden plant {seed}")
  return arm, t_arm, sim, log, gains, truth, stiff, delay


def _unloaded(sim, arm):
  """`arm`'s nominal plant carrying nothing (the excitation and held-out logs hold no apple)."""
  from pidtune.sim.rollout import Simulator

  return dataclasses.replace(Simulator(sim, arm).nominal_params(), payload=np.zeros(()))


def host_plant(seed: int, seconds: float, iterations: int, out_dir: Path) -> dict:
  """One hidden plant of the host arm calibrated with the structure stage; the calibrated drives
  file written to `out_dir/plant-<seed>/drives.toml` (the loop tunes on it)."""
  from pidtune.identify import commands as C
  from pidtune.identify.fit import Scope, calibrate, score, simulate_log
  from pidtune.robots import drives as D
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.sim.trajectory import plan

  arm, t_arm, sim, log, gains, truth, stiff, delay = host_case(seed, seconds, out_dir)
  fit = calibrate(arm, sim, log, gains, Scope(), max_iter=iterations)
  chosen = D.with_structure(arm.robot.load_drives(), {arm.index(j): s for j, s in fit.structure.items()})
  fit_stiff = {j: D.structure(chosen, arm.index(j)) == "stiff" for j in JOINTS}
  held = simulate_log(t_arm, sim, plan(arm, AA.THESIS_APPLE), JOINTS, gains, _unloaded(sim, t_arm), key=2 * seed + 2)
  rms_nom, rms_fit = score(arm, sim, held, gains, fit)
  rows = []  # a parameter the truth and the chosen structure share (a spring's where both have one)
  for p, v, lo, hi, ok in zip(fit.pars, fit.values, fit.low, fit.high, fit.excited):
    if p.name in truth and (p.kind not in ("stiffness", "torque_bandwidth") or fit_stiff[p.joint] == stiff[p.joint]):
      t = truth[p.name]
      rows.append({"name": p.name, "kind": p.kind, "truth": t, "nominal": p.nominal, "fit": float(v),
                   "rel_error": float(abs(v - t) / t), "nominal_rel_error": float(abs(p.nominal - t) / t),
                   "low": float(lo), "high": float(hi), "excited": bool(ok), "covered": bool(lo <= t <= hi)})
  d = out_dir / f"plant-{seed}"
  d.mkdir(exist_ok=True)
  from pidtune.files import write_atomic

  write_atomic(d / "drives.toml", C.calibrated_drives(arm.robot, arm, fit))
  chosen_row = next((r for r in fit.structures if r["chosen"]), None)
  runner = sorted((r for r in fit.structures if not r["chosen"]), key=lambda r: r["criterion"])
  return {"seed": seed, "seconds": float(log.duration), "delay_true": delay, "delay_fit": fit.delay,
          "stiff_true": stiff, "stiff_fit": fit_stiff, "structure_right": fit_stiff == stiff,
          "criterion_gap": (runner[0]["criterion"] - chosen_row["criterion"]) if chosen_row and runner else None,
          "wall_s": fit.wall_s, "rollouts": fit.rollouts, "parameters": rows, "cost": fit.cost,
          "roughness": fit.roughness, "floor": fit.floor.tolist(), "rms_fit_log": fit.rms_fit.tolist(),
          "rms_nominal_log": fit.rms_nominal.tolist(), "held_out_rms_nominal": rms_nom.tolist(),
          "held_out_rms_fit": rms_fit.tolist()}


def host_loop(seed: int, out_dir: Path) -> dict:
  """The loop on hidden plant `seed`: `pidtune tune --unconstrained`'s search (budget `TUNE`, the
  same seed and perturbations for each; the mean reward over a generation's perturbed plants, the
  phase-margin floor kept: a small budget rarely finds a set the gate's figures allow, and the least
  violating one's reward says nothing of the plant) on the nominal host arm, on the calibrated one (`plant-<seed>/drives.toml`,
  as calibrate wrote it) and on the truth, each recommendation then scored on the true plant (with
  the drives file's payload) over SCORE_KEYS fresh noise keys, paired: each one's regret against
  the truth's recommendation, `(R_truth - R) / |R_truth|`, its mean and 95 % interval over the keys.
  Not yet counted: whether a recommendation keeps its phase margin on the truth (a set tuned on a
  wrong plant may be unstable in the small on the true one and still score well there, held by
  the friction); run on one short plant only so far (session 17's note)."""
  from pidtune import settings as S
  from pidtune.problem import on_simulator
  from pidtune.robots.drives import load_drives
  from pidtune.sim.rollout import Simulator
  from pidtune.studies.robustness import over_keys
  from pidtune.tuners import constrained

  arm, t_arm, sim, truth, stiff, delay = host_hidden(seed, out_dir)  # the log is calibrate's, not needed here
  cal = load_drives(out_dir / f"plant-{seed}" / "drives.toml", arm.robot.names)
  arms = {"nominal": arm, "calibrated": dataclasses.replace(arm, robot=arm.robot.with_drives(cal)), "truth": t_arm}
  search = constrained.Search(**TUNE, seed=seed, constrained=False)
  out = {"seed": seed, "tune": TUNE, "gains": {}, "feasible": {}, "tune_wall_s": {}}
  for name, a in arms.items():
    t0 = time.perf_counter()
    r = constrained.tune(on_simulator(Simulator(sim, a), joints=JOINTS), S.GateLimits(), S.Perturbations(), search)
    out["gains"][name], out["feasible"][name] = np.asarray(r["gains"], float).tolist(), bool(r["feasible"])
    out["tune_wall_s"][name] = time.perf_counter() - t0
  truth_sim = Simulator(sim, t_arm)
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.sim.trajectory import plan

  W = np.stack([np.asarray(out["gains"][n])[:, :3] for n in arms])
  R = over_keys(truth_sim, W, plan(arm, AA.THESIS_APPLE), JOINTS, SCORE_KEYS, 300 + seed)  # [3, keys]
  out["truth_reward_mean"] = dict(zip(arms, R.mean(1).tolist()))
  return out | regrets(R, ("nominal", "calibrated"))


#: The margins' figures `--margins` compares (`pidtune.sim.margins.Margins.row`'s keys).
MARGIN_FIGURES = ("phase_margin_deg", "gain_margin_db", "delay_margin_ms", "crossover_hz")


def host_margins(seed: int, out_dir: Path) -> dict:
  """What decides the gate on hidden plant `seed`: the baseline gains' margins (`pidtune.sim.margins`,
  the gate's analysis: each tuned joint's loop broken where the gate breaks it, worst over the thesis
  motion's poses) on the nominal host arm, on the calibrated one (`plant-<seed>/drives.toml`, as
  calibrate wrote it) and on the truth; each figure's error against the truth's."""
  from pidtune.robots.apple_arm import constants as AA
  from pidtune.robots.drives import load_drives
  from pidtune.sim import margins as MG
  from pidtune.sim.rollout import Simulator
  from pidtune.sim.trajectory import plan

  arm, t_arm, sim, truth, stiff, delay = host_hidden(seed, out_dir)
  cal = load_drives(out_dir / f"plant-{seed}" / "drives.toml", arm.robot.names)
  arms = {"nominal": arm, "calibrated": dataclasses.replace(arm, robot=arm.robot.with_drives(cal)), "truth": t_arm}
  poses = MG.sample_poses(plan(arm, AA.THESIS_APPLE))
  cols = [arm.index(j) for j in JOINTS]
  out = {"seed": seed, "delay_true": delay}
  for name, a in arms.items():
    simulator = Simulator(sim, a)
    full = MG.full_gains(simulator.default_gains, cols, np.asarray(a.default_gains, float)[cols][None])
    out[name] = MG.margins(a, sim, full, JOINTS, poses).row(0)
  return out | margin_errors(out)


def margin_errors(row: dict) -> dict:
  """`{nominal_error, calibrated_error}`: per joint and MARGIN_FIGURES the figure less the truth's
  (None where either is: an infinite gain margin) of a `host_margins` row's three plants."""
  return {f"{name}_error": {j: {f: (None if row[name][j][f] is None or row["truth"][j][f] is None
                                    else row[name][j][f] - row["truth"][j][f]) for f in MARGIN_FIGURES}
                            for j in JOINTS} for name in ("nominal", "calibrated")}


#: Resamples of the bootstrap interval of a median error (`summarise_margins`; a fixed seed, so a
#: summary is the same from the same rows).
BOOTSTRAP = 2000


def median_ci(a: np.ndarray) -> list | None:
  """The 95 % percentile-bootstrap interval of `a`'s median (BOOTSTRAP resamples), None under 3 values."""
  if a.size < 3:
    return None
  m = np.median(np.random.default_rng(0).choice(a, (BOOTSTRAP, a.size)), axis=1)
  return [float(np.percentile(m, 2.5)), float(np.percentile(m, 97.5))]


def summarise_margins(rows: list[dict], fits: list[dict]) -> dict:
  """Per joint and figure the median (worst) absolute error of the nominal and the calibrated
  plant's margin against the truth's over `rows`, each median's 95 % bootstrap interval, and on
  how many plants the calibrated error is the smaller (paired, the plants where both have the
  figure); the calibrated one's median also split by whether the fit's delay (`fits`, the same
  seeds) is the truth's."""
  out = {}
  right = {f["seed"]: f["delay_fit"] == f["delay_true"] for f in fits}
  for j in JOINTS:
    for f in MARGIN_FIGURES:
      e = lambda n, rs: np.array([abs(r[f"{n}_error"][j][f]) for r in rs if r[f"{n}_error"][j][f] is not None])
      fig = {}
      for n in ("nominal", "calibrated"):
        a = e(n, rows)
        fig[n] = {"median": float(np.median(a)) if a.size else None, "worst": float(a.max()) if a.size else None,
                  "plants": int(a.size), "ci95": median_ci(a)}
      both = [r for r in rows if all(r[f"{n}_error"][j][f] is not None for n in ("nominal", "calibrated"))]
      fig["calibrated_smaller"] = {"plants": sum(abs(r["calibrated_error"][j][f]) < abs(r["nominal_error"][j][f])
                                                 for r in both), "of": len(both)}
      for k, want in (("calibrated_delay_right", True), ("calibrated_delay_wrong", False)):
        a = e("calibrated", [r for r in rows if right[r["seed"]] == want])
        fig[k] = {"median": float(np.median(a)) if a.size else None, "plants": int(a.size)}
      out[f"{j}.{f}"] = fig
  return out


def summarise(rows: list[dict]) -> dict:
  kinds = sorted({p["name"] for r in rows for p in r["parameters"]}, key=lambda n: (n.split(".")[1], n))
  per = {}
  for n in kinds:
    ps = [p for r in rows for p in r["parameters"] if p["name"] == n]
    e = np.array([p["rel_error"] for p in ps])
    per[n] = {"median_rel_error": float(np.median(e)), "worst_rel_error": float(e.max()),
              "nominal_median_rel_error": float(np.median([p["nominal_rel_error"] for p in ps])),
              "covered": float(np.mean([p["covered"] for p in ps])),
              "flagged_not_excited": float(np.mean([not p["excited"] for p in ps]))}
  floor = np.array([r["floor"] for r in rows])
  held_fit, held_nom = np.array([r["held_out_rms_fit"] for r in rows]), np.array([r["held_out_rms_nominal"] for r in rows])
  return {"plants": len(rows), "parameters": per,
          "delay_exact": float(np.mean([r["delay_true"] == r["delay_fit"] for r in rows])),
          "wall_s_median": float(np.median([r["wall_s"] for r in rows])),
          "wall_s_worst": float(np.max([r["wall_s"] for r in rows])),
          "held_out_fit_over_floor_median": np.median(held_fit / floor, 0).tolist(),
          "held_out_fit_over_floor_worst": np.max(held_fit / floor, 0).tolist(),
          "held_out_nominal_over_floor_median": np.median(held_nom / floor, 0).tolist()}


def summarise_sysid(rows: list[dict], ours: list[dict]) -> dict:
  names = [p["name"] for p in rows[0]["parameters"]]
  med = lambda rs, n: float(np.median([p["rel_error"] for r in rs for p in r["parameters"] if p["name"] == n]))
  return {"plants": len(rows), "delay_exact": float(np.mean([r["delay_true"] == r["delay_fit"] for r in rows])),
          "wall_s_median": float(np.median([r["wall_s"] for r in rows])),
          "median_rel_error": {n: med(rows, n) for n in names},
          "pidtune_median_rel_error_same_plants": {n: med(ours, n) for n in names},
          "cost_ratio_sysid_over_pidtune_median": float(np.median([a["cost"] / b["cost"] for a, b in zip(rows, ours)]))}


def markdown(s: dict, cmd: str) -> str:
  lines = [f"Recovery over {s['plants']} hidden plants (`{cmd}`): delay exact in {100 * s['delay_exact']:.0f} %, "
           f"fit wall median {s['wall_s_median']:.0f} s (worst {s['wall_s_worst']:.0f} s) on this machine.", "",
           "| parameter | median rel. error (nominal's) | worst | interval holds truth | flagged not excited |",
           "|---|---|---|---|---|"]
  for n, p in s["parameters"].items():
    lines.append(f"| {n} | {100 * p['median_rel_error']:.1f} % ({100 * p['nominal_median_rel_error']:.0f} %) | "
                 f"{100 * p['worst_rel_error']:.0f} % | {100 * p['covered']:.0f} % | {100 * p['flagged_not_excited']:.0f} % |")
  f, w, nm = s["held_out_fit_over_floor_median"], s["held_out_fit_over_floor_worst"], s["held_out_nominal_over_floor_median"]
  lines += ["", f"Held-out log (thesis motion), RMS / encoder floor, median (worst): calibrated J1 {f[0]:.2f} "
            f"({w[0]:.2f}), J2 {f[1]:.2f} ({w[1]:.2f}); nominal J1 {nm[0]:.2f}, J2 {nm[1]:.2f}."]
  if "structure_right" in s:
    lines += ["", f"Structure (stiff or series-elastic per joint) right on {100 * s['structure_right']:.0f} % of the plants "
              f"({100 * s['structure_right_per_joint']:.0f} % of the joints); a spring's stiffness and the torque "
              f"bandwidth are scored where the chosen structure is the truth's."]
  if "margins" in s:
    lines += ["", "What decides the gate (`--margins`): the baseline gains' margins on the nominal and the calibrated "
              "plant against the truth's (the gate's analysis, worst over the thesis motion's poses), absolute error, "
              "median (worst) and the median's 95 % bootstrap interval; on how many plants the calibrated error is the "
              "smaller; the calibrated one's median also where the fit's delay is right / wrong (plants):", "",
              "| figure | nominal | calibrated | calibrated smaller | calibrated, delay right | delay wrong |",
              "|---|---|---|---|---|---|"]
    fmt = lambda v: "-" if v is None else f"{v:.3g}"
    ci = lambda c: "" if c is None else f" [{fmt(c[0])}, {fmt(c[1])}]"
    for n, m in s["margins"].items():
      lines.append(f"| {n} | {fmt(m['nominal']['median'])} ({fmt(m['nominal']['worst'])}){ci(m['nominal']['ci95'])} | "
                   f"{fmt(m['calibrated']['median'])} ({fmt(m['calibrated']['worst'])}){ci(m['calibrated']['ci95'])} | "
                   f"{m['calibrated_smaller']['plants']} of {m['calibrated_smaller']['of']} | "
                   f"{fmt(m['calibrated_delay_right']['median'])} ({m['calibrated_delay_right']['plants']}) | "
                   f"{fmt(m['calibrated_delay_wrong']['median'])} ({m['calibrated_delay_wrong']['plants']}) |")
  if "tune_loop" in s:
    o = s["tune_loop"]
    b = o["budget"]
    lines += ["", f"The loop ({o['plants']} plants; `pidtune tune --unconstrained`'s search, {b['generations']} x {b['popsize']} x "
              f"{b['plants']} plants, on the nominal, the calibrated and the true plant; each recommendation scored on "
              f"the truth over {o['score_keys']} shared noise keys): regret against the truth's recommendation, median "
              f"(worst): nominal {100 * o['nominal_regret_median']:.1f} % ({100 * o['nominal_regret_worst']:.1f} %), "
              f"calibrated {100 * o['calibrated_regret_median']:.1f} % ({100 * o['calibrated_regret_worst']:.1f} %)."]
  if "loop" in s:
    o = s["loop"]
    lines += ["", f"The loop ({o['plants']} plants, {o['n_gains']} Sobol gain sets at the thesis apple, chosen on each plant over 4 shared "
              f"noise keys, scored on the true plant over 16): regret against choosing on the truth, median (worst): "
              f"nominal {100 * o['nominal_regret_median']:.1f} % ({100 * o['nominal_regret_worst']:.1f} %), "
              f"calibrated {100 * o['calibrated_regret_median']:.1f} % ({100 * o['calibrated_regret_worst']:.1f} %)."]
  if "sysid" in s:
    y = s["sysid"]
    lines += ["", f"`mujoco.sysid.optimize` (backend `mujoco`) on the same residual, {y['plants']} plants: wall median "
              f"{y['wall_s_median']:.0f} s, delay exact {100 * y['delay_exact']:.0f} % (fixed at the nominal scan), "
              f"final cost / pidtune's median {y['cost_ratio_sysid_over_pidtune_median']:.2f}.", "",
              "| parameter | mujoco.sysid median rel. error | pidtune's |", "|---|---|---|"]
    for n, e in y["median_rel_error"].items():
      lines.append(f"| {n} | {100 * e:.1f} % | {100 * y['pidtune_median_rel_error_same_plants'][n]:.1f} % |")
  return "\n".join(lines) + "\n"


def main(argv=None) -> int:
  from pidtune import cliargs, xla

  p = cliargs.Parser(prog="calibration_study.py", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--plants", type=int, default=20)
  p.add_argument("--seconds", type=float, default=30.0, help="of the excitation motion per log (default 30)")
  p.add_argument("--iterations", type=int, default=12, help="calibrate's Levenberg-Marquardt iterations per round")
  p.add_argument("--arm", choices=("thesis", "host"), default="thesis",
                 help="thesis: the thesis arm's drives file, its structure given; host: J1, J2 on the host's PID, "
                      "each hidden drive stiff or series-elastic, calibrated with the structure stage (module docstring)")
  p.add_argument("--tune", action="store_true",
                 help="--arm host: also the loop, gains tuned by pidtune tune's search on the nominal, calibrated "
                      "and true plants, scored on the truth (the regret)")
  p.add_argument("--margins", action="store_true",
                 help="--arm host: also the baseline gains' margins on the nominal, calibrated and true plants "
                      "(what decides the gate), each figure's error against the truth's")
  p.add_argument("--out-dir", type=Path, default=None,
                 help="default studies/calibration (--arm thesis) or studies/calibration/structures (--arm host)")
  p.add_argument("--loop", type=int, default=0, metavar="N",
                 help="also the loop: N Sobol gain sets chosen on the nominal, calibrated and true plants, scored on the truth")
  p.add_argument("--loop-plants", type=int, default=None, metavar="M", help="the loop on the first M plants only")
  p.add_argument("--sysid", action="store_true", help="also fit each log with mujoco.sysid (pip install 'pidtune[sysid]')")
  p.add_argument("--sysid-plants", type=int, default=None, metavar="N", help="mujoco.sysid on the first N plants only")
  cliargs.add_ray(p)
  args = p.parse_args(argv)
  cliargs.check_ray(args)
  if args.out_dir is None:
    args.out_dir = Path("studies/calibration") / ("structures" if args.arm == "host" else "")
  if args.arm == "host" and (args.loop or args.sysid):
    cliargs.fail("--arm host takes --tune for the loop (not --loop or --sysid)")
  if args.tune and args.arm != "host":
    cliargs.fail("--tune is --arm host's loop; the thesis arm's is --loop N")
  if args.margins and args.arm != "host":
    cliargs.fail("--margins is --arm host's (the thesis arm's drives run HEBI's cascade, their margins are the module's)")
  if args.plants < 1 or args.iterations < 1:
    cliargs.fail("--plants and --iterations must be >= 1")
  if not 2.0 <= args.seconds:
    cliargs.fail(f"--seconds must be at least 2 (calibrate's shortest log), got {args.seconds:g}")
  args.out_dir.mkdir(parents=True, exist_ok=True)
  xla.configure()
  from pidtune.cache import enable_compilation_cache
  from pidtune.files import resume_jsonl

  enable_compilation_cache()
  if args.sysid:
    import importlib.util

    if importlib.util.find_spec("colorama") is None or importlib.util.find_spec("absl") is None:
      cliargs.fail("--sysid needs mujoco's sysid extra: pip install 'pidtune[sysid]'")

  tag = {"seconds_asked": args.seconds, "iterations": args.iterations}
  resume = lambda stream: resume_jsonl(stream, tag, "seed")
  from pidtune.studies.cells import Pool

  with Pool(args.ray, args.workers, say=lambda s: print(s, flush=True)) as pool:
    if args.arm == "host":
      return host_main(args, argv, tag, resume, pool)
    return thesis_main(args, argv, tag, resume, pool)


def thesis_main(args, argv, tag, resume, pool) -> int:
  from pidtune.files import append_jsonl, write_atomic

  streams = {"pidtune": args.out_dir / "recovery.jsonl", "sysid": args.out_dir / "sysid.jsonl"}
  done = {k: resume(p) for k, p in streams.items() if k == "pidtune" or args.sysid}
  n_sysid = args.plants if args.sysid_plants is None else min(args.sysid_plants, args.plants)
  cells = [(k, seed, args.seconds, args.iterations) for seed in range(args.plants) for k in ("pidtune", "sysid")
           if k in done and seed not in done[k] and not (k == "sysid" and seed >= n_sysid)]
  for (k, seed, *_), r in pool.run(_fit_cell, cells):
    r = r | tag
    append_jsonl(streams[k], r)
    done[k][seed] = r
    print(f"plant {seed} ({k}): delay {r['delay_true']} -> {r['delay_fit']}, wall {r['wall_s']:.0f} s", flush=True)
  rows = [done["pidtune"][s] for s in range(args.plants)]
  if args.loop:
    stream = args.out_dir / "loop.jsonl"
    loops = resume(stream)
    n_loop = args.plants if args.loop_plants is None else min(args.loop_plants, args.plants)
    cells = [(seed, args.seconds, rows[seed], args.loop) for seed in range(n_loop)
             if seed not in loops or loops[seed].get("n_gains") != args.loop]
    for (seed, *_), r in pool.run(loop_plant, cells):
      r = r | tag | {"n_gains": args.loop}
      append_jsonl(stream, r)
      loops[seed] = r
      print(f"plant {seed} (loop): regret nominal {r['nominal_regret']:.3f}, calibrated {r['calibrated_regret']:.3f}",
            flush=True)
  s = summarise(rows)
  if args.loop:
    L = [loops[i] for i in range(n_loop)]
    s["loop"] = {"n_gains": args.loop, "plants": n_loop, **{f"{n}_regret_median": float(np.median([r[f"{n}_regret"] for r in L]))
                                          for n in ("nominal", "calibrated")},
                 **{f"{n}_regret_worst": float(np.max([r[f"{n}_regret"] for r in L])) for n in ("nominal", "calibrated")}}
  if args.sysid:
    s["sysid"] = summarise_sysid([done["sysid"][i] for i in range(n_sysid)], rows[:n_sysid])
  cmd = "python experiments/calibration_study.py" + "".join(f" {a}" for a in (argv if argv is not None else sys.argv[1:]))
  write_atomic(args.out_dir / "recovery.json", json.dumps({"summary": s, "plants": rows, "command": cmd}, indent=2))
  md = markdown(s, cmd)
  write_atomic(args.out_dir / "recovery.md", md)
  print(md)
  return 0


def _fit_cell(kind: str, seed: int, seconds: float, iterations: int) -> dict:
  """One hidden plant's fit: pidtune's (`one_plant`) or mujoco.sysid's (`sysid_plant`)."""
  return (one_plant if kind == "pidtune" else sysid_plant)(seed, seconds, iterations)


def host_main(args, argv, tag, resume, pool) -> int:
  """--arm host: the structure study (and with --tune its loop), resumable per plant."""
  from pidtune.files import append_jsonl, write_atomic

  out = args.out_dir
  stream, loop_stream = out / "recovery.jsonl", out / "loop.jsonl"
  margin_stream = out / "margins.jsonl"
  done, loops = resume(stream), (resume(loop_stream) if args.tune else {})
  margins = resume(margin_stream) if args.margins else {}
  # a plant's calibrated drives file (not committed) is rewritten only where the loop or the
  # margins read it
  reads = lambda seed: (args.tune and seed not in loops) or (args.margins and seed not in margins)
  cells = [(seed, args.seconds, args.iterations, out) for seed in range(args.plants)
           if seed not in done or (reads(seed) and not (out / f"plant-{seed}" / "drives.toml").exists())]
  for (seed, *_), r in pool.run(host_plant, cells):
    r = r | tag
    append_jsonl(stream, r)
    done[seed] = r
    print(f"plant {seed}: stiff {r['stiff_true']} -> {r['stiff_fit']}, delay {r['delay_true']} -> {r['delay_fit']}, "
          f"wall {r['wall_s']:.0f} s", flush=True)
  if args.tune:  # each plant's loop reads the drives file its fit wrote
    for (seed, _), r in pool.run(host_loop, [(seed, out) for seed in range(args.plants) if seed not in loops]):
      r = r | tag
      append_jsonl(loop_stream, r)
      loops[seed] = r
      print(f"plant {seed} (loop): regret nominal {r['nominal_regret']:+.3f}, calibrated {r['calibrated_regret']:+.3f}",
            flush=True)
  if args.margins:
    for (seed, _), r in pool.run(host_margins, [(seed, out) for seed in range(args.plants) if seed not in margins]):
      r = r | tag
      append_jsonl(margin_stream, r)
      margins[seed] = r
      e = r["calibrated_error"]
      print(f"plant {seed} (margins): phase margin error calibrated "
            + ", ".join(f"{j} {e[j]['phase_margin_deg']:+.2f} deg" if e[j]["phase_margin_deg"] is not None
                        else f"{j} -" for j in JOINTS), flush=True)
  rows = [done[s] for s in range(args.plants)]
  s = summarise(rows)
  if args.margins:
    s["margins"] = summarise_margins([margins[i] for i in range(args.plants)], rows)
  s["structure_right"] = float(np.mean([r["structure_right"] for r in rows]))
  s["structure_right_per_joint"] = float(np.mean([r["stiff_fit"][j] == r["stiff_true"][j] for r in rows for j in JOINTS]))
  if args.tune:
    L = [loops[i] for i in range(args.plants)]
    s["tune_loop"] = {"plants": len(L), "budget": TUNE, "score_keys": SCORE_KEYS,
                      **{f"{n}_regret_median": float(np.median([r[f"{n}_regret"] for r in L])) for n in ("nominal", "calibrated")},
                      **{f"{n}_regret_worst": float(np.max([r[f"{n}_regret"] for r in L])) for n in ("nominal", "calibrated")}}
  cmd = "python experiments/calibration_study.py" + "".join(f" {a}" for a in (argv if argv is not None else sys.argv[1:]))
  write_atomic(out / "recovery.json", json.dumps({"summary": s, "plants": rows, "command": cmd,
                                                  **({"loop": L} if args.tune else {})}, indent=2))
  md = markdown(s, cmd)
  write_atomic(out / "recovery.md", md)
  print(md)
  return 0


if __name__ == "__main__":
  sys.exit(main())
