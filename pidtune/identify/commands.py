"""`pidtune excite` and `pidtune calibrate`: every input checked (one line, exit 2) and every output
path checked before any work; outputs written atomically."""

from __future__ import annotations

import dataclasses
import datetime
import json
from pathlib import Path

import numpy as np

from pidtune import settings as S
from pidtune.files import InputError, write_atomic, write_json


def add_parsers(sub) -> None:
  x = sub.add_parser("excite", help="an excitation motion for calibrate: CSV + FollowJointTrajectory YAML, "
                                    "and the log the robot's nominal plant would give")
  x.add_argument("--robot", metavar="ROBOT.toml", default=None, help="a robot description (default: the thesis arm)")
  x.add_argument("--joints", nargs="+", default=None,
                 help="joints to excite (default: J1 J2 on the thesis arm, every tunable joint of a --robot)")
  x.add_argument("--out", required=True, metavar="DIR", help="a new or empty directory")
  c = sub.add_parser("calibrate", help="identify the realistic plant from a log of the robot; write a "
                                       "calibrated drives file, a robot file naming it, and a report")
  c.add_argument("--robot", metavar="ROBOT.toml", default=None, help="a robot description (default: the thesis arm)")
  c.add_argument("--log", required=True, help="the log: CSV, or a ROS 2 bag (a rosbag2 directory, .db3 or .mcap; README, 'Calibrate')")
  c.add_argument("--held-out", metavar="LOG", help="a second log, not fitted, to check the calibrated plant on")
  c.add_argument("--gains", action="append", default=[], metavar="JOINT=KP,KI,KD",
                 help="the gains that ran on the robot while it logged (a joint per flag; the others the "
                      "robot file's defaults)")
  c.add_argument("--gains-file", metavar="FILE", help="the gains that ran, as a file pidtune export wrote")
  c.add_argument("--out", required=True, metavar="DIR", help="a new or empty directory")
  c.add_argument("--iterations", type=int, default=12,
                 help="Levenberg-Marquardt iterations in all, over every round (default 12); a killed calibrate "
                      "run again with the same flags goes on from its journal in --out")
  c.add_argument("--joints", nargs="+", default=None, metavar="JOINT",
                 help="the joints to fit (default: every logged joint the robot file tunes whose effort is not at "
                      "its limit for most of the log; the others are replayed on their logged references)")
  c.add_argument("--bodies", nargs="+", default=[], metavar="BODY",
                 help="MJCF bodies whose mass scale to fit too (mass and rotational inertia x [0.5, 2] of the "
                      "MJCF's; written as [[body]] tables)")
  c.add_argument("--structure", choices=("auto", "file"), default="auto",
                 help="auto (default): choose each host-loop drive's structure, stiff or series-elastic, first "
                      "(the candidates ranked on held-out blocks of the log; the table in the report); file: keep "
                      "the drives file's")
  c.add_argument("--payload", action="store_true",
                 help="fit the load the arm carried through the log at its site, x [0.25, 4] of the drives "
                      "file's payload (written as the calibrated file's payload)")


#: The file a running calibrate keeps its state in (inside --out; `fit.calibrate(journal=...)`).
JOURNAL = "calibrate.journal.json"


def _out_dir(path, journal: bool = False) -> Path:
  """`path` checked to be a new or empty directory (or, with `journal`, one holding only a killed
  calibrate's journal, which the run then finishes)."""
  p = Path(path)
  if p.exists() and (not p.is_dir() or any(f.name != JOURNAL or not journal for f in p.iterdir())):
    raise InputError(f"--out {str(p)!r} exists and is not an empty directory; pidtune does not overwrite it")
  return p


def _tag(st, robot, gains, joints) -> dict:
  """What a calibrate's residuals depend on beyond its flags' iterations: the logs' and the robot's
  files (their SHA-256), the gains, the fitted scope; a journal of another tag is not resumed."""
  import hashlib

  sha = lambda f: hashlib.sha256(Path(f).read_bytes()).hexdigest() if f and Path(f).is_file() else str(f)
  return {"log": sha(st.log), "robot": sha(robot.source), "drives": sha(robot.drives),
          "gains": np.asarray(gains, float).round(12).tolist(), "joints": list(joints),
          "bodies": list(st.bodies), "payload": bool(st.payload), "structure": st.structure}


def excite(args) -> int:
  from pidtune import flags as F
  from pidtune.robots.arm import build_arm

  robot = F.robot_of(args)
  out = _out_dir(args.out)
  sim = S.SimSettings(plant="realistic" if robot.drives is not None else "ideal")
  arm = build_arm(robot, sim.sim_dt)
  from pidtune.problem import THESIS_JOINTS

  joints = tuple(args.joints or (THESIS_JOINTS if args.robot is None else robot.tuned))
  for j in joints:
    arm.index(j)
  from pidtune.identify.excite import excitation, trajectory_yaml
  from pidtune.identify.logs import Log, write_log

  traj = excitation(arm, joints, sim.ctrl_dt)
  cols = [arm.index(j) for j in joints]
  gains = arm.default_gains[cols]
  F.start_jax()
  from pidtune.identify.fit import simulate_log

  log = simulate_log(arm, sim, traj, joints, gains, source=f"pidtune excite, {sim.plant} plant of {robot.name}")
  out.mkdir(parents=True, exist_ok=True)
  write_log(out / "excitation.csv", Log(time=traj.t, joints=joints, position=traj.q_cmd[0][:, cols],
                                        reference=traj.q_cmd[0][:, cols], reference_velocity=traj.v_cmd[0][:, cols]))
  write_atomic(out / "excitation.yaml", trajectory_yaml(arm, joints, traj))
  write_log(out / "simulated_log.csv", log)
  write_json(out / "excitation.json", {"robot": robot.name, "joints": list(joints), "duration_s": float(traj.duration[0]),
                                       "ctrl_dt": sim.ctrl_dt,
                                       "gains": {j: [float(x) for x in g] for j, g in zip(joints, gains)},
                                       "note": "run excitation.yaml under these gains (the robot file's defaults), "
                                               "log it, then: pidtune calibrate --log LOG --out DIR"})
  print(f"excitation of {', '.join(joints)}: {traj.duration[0]:.1f} s -> {out}/excitation.csv, excitation.yaml; "
        f"the {sim.plant} plant's log of it: {out}/simulated_log.csv")
  print("gains to run it under: " + "  ".join(f"{j}={','.join(f'{x:g}' for x in g)}" for j, g in zip(joints, gains)))
  return 0


@dataclasses.dataclass(frozen=True)
class CalibrateSettings:
  """What `calibrate` fits: the `robot` (a robot TOML with a drives file; None the thesis arm) from
  `log` (CSV or a ROS 2 bag) logged under `gains` ({joint: (Kp, Ki, Kd)}; the others, and those of
  `gains_file`, an exported file, at the robot's defaults), checked on `held_out` (a second log, not
  fitted); `iterations` Levenberg-Marquardt iterations at most; `bodies` MJCF bodies whose mass
  scale is fitted too; `payload` the carried load fitted too; the files written into `out` (a new or
  empty directory)."""

  log: str
  out: str
  robot: str | None = None
  held_out: str | None = None
  gains: dict = dataclasses.field(default_factory=dict)
  gains_file: str | None = None
  iterations: int = 12
  bodies: tuple = ()
  payload: bool = False
  structure: str = "auto"  # "auto" (choose each host-loop drive's) or "file" (`fit.Scope.structure`)
  #: the joints to fit (default: every logged joint the robot file tunes whose effort is not at its
  #: limit for most of the log; the log's other joints are replayed on their logged references)
  joints: tuple = ()


@dataclasses.dataclass(frozen=True)
class CalibrationResult:
  """What `calibrate` wrote into `out`: `drives` (the calibrated drives file), `robot` (a robot file
  naming it: `--robot` of the next command), `report` (calibration.json's content), `fit` the
  identification (`pidtune.identify.fit`'s result: parameters, RMS, intervals, warnings)."""

  out: Path
  drives: Path
  robot: Path
  report: dict
  fit: object


def _fitted(st, robot, arm, logs) -> tuple[list, list[str]]:
  """`(joints, notes)`: the joints to fit (`st.joints`, or every logged joint the robot file tunes
  whose effort is not at its limit for most of the log; the log's others are replayed on their
  logged references) and one note per joint left out. InputError for a --joints joint the log
  lacks, not tunable, or saturated."""
  from pidtune.identify.logs import saturated, saturated_error

  log = logs[0]
  sat = saturated(log, arm)
  notes = []
  if st.joints:
    for j in st.joints:
      if j not in log.joints:
        raise InputError(f"--joints {j}: the log {st.log!r} does not log it (it logs {', '.join(log.joints)})")
      if j not in robot.tuned:
        raise InputError(f"--joints {j}: not tunable (tuned = false in {robot.name}'s robot file); tunable: "
                         f"{', '.join(robot.tuned)}")
      if j in sat:
        raise saturated_error(log, arm, j, sat[j])
    fit = list(dict.fromkeys(st.joints))
  else:
    fit = [j for j in log.joints if j in robot.tuned and j not in sat]
    for j in log.joints:
      if j not in robot.tuned:
        notes.append(f"{j} is logged but not tunable (tuned = false): left out of the fit, its logged reference "
                     f"drives its replay")
      elif j in sat:
        notes.append(f"{j}'s effort sits at the drive's limit for {100 * sat[j]:.0f} % of the log: left out of the "
                     f"fit (its plant cannot be seen through a saturated loop), its logged reference drives its "
                     f"replay")
  if not fit:
    raise InputError(f"the log {st.log!r} leaves no joint to fit ({'; '.join(notes)})")
  return fit, notes


def calibrate_plant(st: CalibrateSettings, log=None) -> CalibrationResult:
  """Identify the realistic plant of `st.robot` from `st.log` (`pidtune calibrate`); every input
  checked (`InputError`) before any simulation. `log(line)`: progress lines (default silent)."""
  from pidtune.robots import apple_arm
  from pidtune.robots.arm import build_arm
  from pidtune.robots.robot import load_robot

  say = log or (lambda line: None)
  robot = apple_arm.robot() if st.robot is None else load_robot(st.robot)
  if robot.drives is None:
    raise InputError(f"robot {robot.name!r} has no drives file: calibrate identifies the realistic plant, which "
                     f"a drives file describes (docs/robots.md)")
  out = _out_dir(st.out, journal=True)
  sim = S.SimSettings(plant="realistic")
  arm = build_arm(robot, sim.sim_dt)
  from pidtune.identify.logs import read_log, resample

  logs = [resample(read_log(p, arm, sim.ctrl_dt), sim.ctrl_dt) for p in [st.log] + ([st.held_out] if st.held_out else [])]
  if len(logs) > 1 and logs[1].joints != logs[0].joints:
    raise InputError(f"--held-out {st.held_out!r} logs {', '.join(logs[1].joints)}, --log {st.log!r} "
                     f"{', '.join(logs[0].joints)}: give logs of the same joints")
  fitted, notes = _fitted(st, robot, arm, logs)
  for n in notes:
    say(f"pidtune: note: {n}")
  given = dict(st.gains)
  if st.gains_file:
    from pidtune.export import read

    for j, g in read(st.gains_file).gains.items():
      given.setdefault(j, g)
  gains = np.array([given.get(j, arm.default_gains[arm.index(j)]) for j in fitted], float)
  if not S.is_int(st.iterations) or st.iterations < 1:
    raise InputError(f"--iterations must be >= 1, got {st.iterations}")
  if st.structure not in ("auto", "file"):
    raise InputError(f"--structure must be auto or file, got {st.structure!r}")
  if len(set(st.bodies)) < len(st.bodies):
    raise InputError(f"--bodies names a body twice: {' '.join(st.bodies)}")
  from pidtune.identify.fit import Journal, Scope, _resume, calibrate as fit_plant, parameters, score, split

  from pidtune.robots.drives import body_ids

  drives = robot.load_drives()
  try:
    body_ids(drives, arm.model)
  except ValueError as err:
    raise InputError(str(err)) from None
  pars = parameters(arm, drives, fitted, st.bodies, st.payload)  # its one-line errors, before JAX
  from pidtune import flags as F

  journal = Journal(out / JOURNAL, _tag(st, robot, gains, fitted))
  _resume(journal.path, journal.tag, pars)  # a garbled or foreign journal: one line, before JAX
  out.mkdir(parents=True, exist_ok=True)  # the journal's folder, from the first iteration on
  F.start_jax()
  fit = fit_plant(arm, sim, logs[0], gains, Scope(bodies=tuple(st.bodies), payload=st.payload, joints=tuple(fitted),
                                                  structure=st.structure),
                  max_iter=st.iterations, progress=lambda t: say(f"calibrate: {t}"), journal=journal)
  held = None
  if st.held_out:
    rms_nominal, rms_fit = score(arm, sim, logs[1], gains, fit)
    held = {"log": str(st.held_out), "rms_nominal": rms_nominal.tolist(), "rms_calibrated": rms_fit.tolist()}
  write_atomic(out / "drives.toml", calibrated_drives(robot, arm, fit))
  write_atomic(out / "robot.toml", _robot_file(robot, out))
  from pidtune.identify import frf

  shown = split(logs[0], fitted)[0]  # the fitted joints' columns of the log
  report = _report(robot, fit, shown, held)
  report["frf"] = frf.compare(shown, {"nominal": fit.q_nominal, "calibrated": fit.q_fit}, sim.ctrl_dt)
  write_json(out / "calibration.json", report)
  write_atomic(out / "calibration.md", _markdown(report))
  _figure(out / "calibration.png", shown, fit, report["frf"])
  journal.path.unlink(missing_ok=True)  # the report holds the fit's record now
  return CalibrationResult(out=out, drives=out / "drives.toml", robot=out / "robot.toml", report=report, fit=fit)


def calibrate(args) -> int:
  """`pidtune calibrate`'s flags to `calibrate_plant`; the ending lines."""
  from pidtune import flags as F

  robot = F.robot_of(args)
  st = CalibrateSettings(log=args.log, out=args.out, robot=args.robot, held_out=args.held_out,
                         gains=F.gains_by_joint(args.gains, robot), gains_file=args.gains_file,
                         iterations=args.iterations, bodies=tuple(args.bodies), payload=args.payload,
                         joints=tuple(args.joints or ()), structure=args.structure)
  res = calibrate_plant(st, log=print)
  fit = res.fit
  for w in fit.warnings():
    print(f"pidtune: warning: {w}")
  joints = list(res.report["rms_nominal"])
  print(f"calibrated in {fit.wall_s:.1f} s ({fit.rollouts} rollouts): RMS "
        + ", ".join(f"{j} {a:.3g} -> {b:.3g} (floor {c:.3g})" for j, a, b, c in
                    zip(joints, fit.rms_nominal, fit.rms_fit, fit.floor)))
  if fit.structures:
    rank = sorted(fit.structures, key=lambda c: c["criterion"])
    print(f"structure {rank[0]['label']} (held-out criterion {rank[0]['criterion']:.1f}, delay {rank[0]['delay']}); "
          f"runner-up {rank[1]['label']} ({rank[1]['criterion']:.1f}, delay {rank[1]['delay']})")
  print("response " + "; ".join(f"{j} nominal {_db(v['nominal_error_db'])} -> calibrated "
                                f"{_db(v['calibrated_error_db'])} off the log's ({v['coherent_points']} coherent points)"
                                for j, v in res.report["frf"]["joints"].items()))
  print(f"report   {res.out}/calibration.md\nwritten  {res.drives}, {res.robot}")
  from pidtune.problem import THESIS_NAME

  task = "" if robot.name == THESIS_NAME else " --task TASK.toml"  # a copy of the thesis arm keeps its apple
  print(f"next     pidtune tune --robot {res.robot}{task} --out gains.yaml  (or evaluate / export --gains "
        f"with --robot {res.robot})")
  return 0


def calibrated_drives(robot, arm, fit) -> str:
  """The robot's drives file with the fitted numbers in place, each with its interval and the log:
  the source file edited with tomlkit, so every comment of it (the numbers' sources) is kept, and
  each fitted number says so on its line."""
  import tomlkit

  from pidtune.identify.fit import UNRELIABLE

  src = Path(robot.drives)
  doc = tomlkit.parse(src.read_text())
  fitted = {(p.joint, p.kind): (v, lo, hi, ok) for p, v, lo, hi, ok in
            zip(fit.pars, fit.values, fit.low, fit.high, fit.excited)}
  intervals = _intervals(fit)
  r5 = lambda v: float(f"{v:.5g}")
  said = lambda lo, hi, ok: f"fitted: 95 % [{lo:.5g}, {hi:.5g}]" + ("" if ok else " NOT EXCITED by the log")

  def put(table, key, value, note=None):
    """`table[key] = value`, with `note` as the line's comment (the source's own comment replaced)."""
    item = tomlkit.item(value)
    if note:
      item.comment(note)
    table[key] = item

  plant = doc["plant"]
  note = f"fitted round trip {fit.delay} periods (nominal {fit.nominal_delay}), split as the source splits it"
  put(plant, "sensor_delay", fit.sensor_delay, note)
  put(plant, "actuator_delay", fit.actuator_delay, note)
  if ("plant", "payload") in fitted:
    fv, lo, hi, ok = fitted[("plant", "payload")]
    put(plant, "payload", r5(fv), said(lo, hi, ok) + f" (kg carried through the log; source {plant['payload']})")
  from pidtune.robots.drives import SPRING_FIELDS

  for d in doc["drive"]:
    name = d["name"]
    if name in fit.structure:  # calibrate chose another structure than the file's (`fit.structure`)
      spring, chose = fit.structure[name], next(r for r in fit.structures if r["chosen"])
      why = (f"calibrate chose {chose['label']} (held-out criterion {chose['criterion']:.1f}; the candidates in "
             f"calibration.md)")
      for f in SPRING_FIELDS:
        if spring is None:
          d.pop(f, None)
        else:
          put(d, f, r5(spring[f]), "hypothesised (pidtune.identify.structure)")
      what = "stiff: the file's spring removed" if spring is None else "series-elastic: a spring the file did not have"
      d.add(tomlkit.comment(f"{what}: {why}"))
    stiff_ratio = d.get("spring_stiffness_full", 0) / d["spring_stiffness"] if "spring_stiffness" in d else None
    for f in list(d.keys()):
      kind = {"spring_stiffness": "stiffness"}.get(f, f)
      if (name, kind) in fitted:
        fv, lo, hi, ok = fitted[(name, kind)]
        put(d, f, r5(fv), said(lo, hi, ok) + (" (not identified reliably yet: docs/plant.md)" if kind in UNRELIABLE else ""))
      elif f == "spring_stiffness_full" and (name, "stiffness") in fitted:
        put(d, f, r5(fitted[(name, "stiffness")][0] * stiff_ratio), "scaled with the fitted spring_stiffness")
      elif f == "noise_counts" and name in fit.joints:
        i = fit.joints.index(name)
        put(d, f, float(f"{fit.noise_std[i] * d['counts_per_unit']:.4g}"), "read off the log (second differences)")
    for kind in ("friction", "damping", "armature"):
      if (name, kind) in fitted and kind not in d:
        fv, lo, hi, ok = fitted[(name, kind)]
        put(d, kind, r5(fv), said(lo, hi, ok) + f" ({UNIT[kind]}, in place of the MJCF's)")
    known = {k: [r5(lo), r5(hi)] for (j, k), (lo, hi) in intervals.items() if j == name}
    if known:
      merged = {**{k: list(v) for k, v in d.get("interval", {}).items()}, **known}
      table = tomlkit.inline_table()
      table.update(merged)
      put(d, "interval", table, "what the log pins down (perturbed plants draw each log-uniform over it)")
  bodies = doc.get("body")
  for b in dict.fromkeys(p.joint for p in fit.pars if p.kind == "mass_scale"):
    fv, lo, hi, ok = fitted[(b, "mass_scale")]
    lo, hi = intervals[(b, "mass_scale")]
    if bodies is None:
      bodies = doc["body"] = tomlkit.aot()
    row = next((x for x in bodies if x["name"] == b), None)
    if row is None:
      row = tomlkit.table()
      row["name"] = b
      bodies.append(row)
    put(row, "mass_scale", r5(fv), said(lo, hi, ok) + " (mass and rotational inertia x the MJCF's)")
    row["interval"] = [r5(lo), r5(hi)]
  head = (f"# Calibrated by pidtune calibrate on {datetime.date.today().isoformat()} from the log {fit.source!r};\n"
          f"# the source drives file was {str(src)!r}, kept here with every comment. A fitted number\n"
          f"# carries its 95 % interval (Gauss-Newton, residuals' autocorrelation counted, widened to the values\n"
          f"# a slice over the box cannot tell from the fit) on its line; one the log did not excite says so.\n\n")
  return head + tomlkit.dumps(doc)


def _intervals(fit) -> dict:
  """`{(joint or body, kind): (low, high)}` what a perturbed plant draws from: the fit's 95 %
  interval where the log excites the parameter and calibrate identifies its kind reliably, else
  its whole box (the log cannot tell those values apart). The payload is not among them (the
  drives file's payload_range is the task's)."""
  from pidtune.identify.fit import UNRELIABLE

  return {(p.joint, p.kind): ((lo, hi) if ok and p.kind not in UNRELIABLE else (p.low, p.high))
          for p, lo, hi, ok in zip(fit.pars, fit.low, fit.high, fit.excited) if p.kind != "payload"}


UNIT = {"friction": "Nm or N", "damping": "Nm s/rad or N s/m", "armature": "kg m^2 or kg"}


def _robot_file(robot, out: Path) -> str:
  """A copy of the robot file naming the calibrated drives file (its MJCF by absolute path)."""
  src = Path(robot.source)
  text = src.read_text()
  import re

  text = re.sub(r'(?m)^mjcf\s*=.*$', f"mjcf = {json.dumps(str(Path(robot.mjcf).resolve()))}", text, count=1)
  text = re.sub(r'(?m)^drives\s*=.*$', 'drives = "drives.toml"   # calibrated by pidtune calibrate', text, count=1)
  return f"# {src.name} with the calibrated drives file (pidtune calibrate -> {out}).\n" + text


def _report(robot, fit, log, held) -> dict:
  from pidtune.identify.fit import UNITS

  return {"robot": robot.name, "log": fit.source, "samples": int(log.time.size), "wall_s": fit.wall_s,
          "rollouts": fit.rollouts,
          "parameters": [{"name": p.name, "unit": UNITS[p.kind],
                          "nominal": p.nominal, "value": float(v), "low": float(lo), "high": float(hi),
                          "bounds": [p.low, p.high], "excited": bool(ok)}
                         for p, v, lo, hi, ok in zip(fit.pars, fit.values, fit.low, fit.high, fit.excited)],
          "delay": {"round_trip": fit.delay, "sensor": fit.sensor_delay, "actuator": fit.actuator_delay,
                    "nominal": fit.nominal_delay},
          "noise_std": dict(zip(log.joints, fit.noise_std.tolist())),
          "rms_nominal": dict(zip(log.joints, fit.rms_nominal.tolist())),
          "rms_calibrated": dict(zip(log.joints, fit.rms_fit.tolist())),
          "floor": dict(zip(log.joints, fit.floor.tolist())),
          "cost": fit.cost, "cost_roughness": fit.roughness,
          "held_out": held, "warnings": fit.warnings(), "history": fit.history,
          "structures": fit.structures}


def _figure(path: Path, log, fit, response: dict | None = None) -> None:
  """Per joint: the logged reading against the replay on the nominal and the calibrated plant,
  the residuals of both, with the encoder's floor, and (`response`: `frf.compare`'s) the loop's
  frequency response from reference to reading, the log's beside the two replays', where the log's
  coherence holds solid and dotted where it does not."""
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  J = len(log.joints)
  rows = 3 if response else 2
  fig, ax = plt.subplots(rows, J, figsize=(6 * J, 3 * rows), squeeze=False)
  for c, j in enumerate(log.joints):
    ax[1, c].sharex(ax[0, c])
    ax[0, c].plot(log.time, log.position[:, c], "k", lw=1, label="log")
    ax[0, c].plot(log.time, fit.q_nominal[:, c], lw=0.8, label="nominal plant")
    ax[0, c].plot(log.time, fit.q_fit[:, c], lw=0.8, label="calibrated plant")
    ax[0, c].set_title(f"{j}: reading (rad or m)")
    ax[1, c].plot(log.time, fit.q_nominal[:, c] - log.position[:, c], lw=0.6,
                  label=f"nominal, RMS {fit.rms_nominal[c]:.2e}")
    ax[1, c].plot(log.time, fit.q_fit[:, c] - log.position[:, c], lw=0.6,
                  label=f"calibrated, RMS {fit.rms_fit[c]:.2e}")
    for s in (-1, 1):
      ax[1, c].axhline(s * fit.floor[c], color="k", ls=":", lw=0.8)
    ax[1, c].set_title(f"{j}: replay - log (dotted: the encoder's floor)")
    ax[1, c].set_xlabel("time (s)")
    ax[0, c].legend(fontsize=8)
    ax[1, c].legend(fontsize=8)
    if response:
      r, f = response["joints"][j], np.asarray(response["f_hz"])
      ok = np.asarray(r["coherence"]) >= response["coherent"]
      a = ax[2, c]
      for key, label, style in (("log", "log", "k"), ("nominal", "nominal plant", "C0"),
                                ("calibrated", "calibrated plant", "C1")):
        y = np.asarray(r[f"{key}_db"])
        err = "" if key == "log" or r.get(f"{key}_error_db") is None else f", {r[f'{key}_error_db']:.2f} dB off"
        a.semilogx(f, np.where(ok, y, np.nan), style, lw=1, label=label + err)
        a.semilogx(f, np.where(ok, np.nan, y), style, lw=0.5, ls=":")
      a.set_title(f"{j}: reference -> reading (dotted: coherence < {response['coherent']:g})")
      a.set_xlabel("frequency (Hz)")
      a.set_ylabel("|H| (dB)")
      a.legend(fontsize=8)
  fig.tight_layout()
  from pidtune.files import atomic_paths

  with atomic_paths(path) as (tmp,):
    fig.savefig(tmp, format="png", dpi=90)
  plt.close(fig)


def _db(x) -> str:
  """A frequency-response error (dB) as the report and the ending print it ("-": no coherent point)."""
  return "-" if x is None else f"{x:.2f} dB"


def _markdown(r: dict) -> str:
  lines = [f"# Calibration of {r['robot']}", "", f"Log: `{r['log']}`, {r['samples']} samples; "
           f"{r['rollouts']} rollouts in {r['wall_s']:.1f} s.", "",
           "| parameter | nominal | fitted | 95 % interval | excited |", "|---|---|---|---|---|"]
  for p in r["parameters"]:
    lines.append(f"| {p['name']} ({p['unit']}) | {p['nominal']:.4g} | {p['value']:.4g} | "
                 f"{p['low']:.4g} .. {p['high']:.4g} | {'yes' if p['excited'] else '**no**'} |")
  d = r["delay"]
  lines += ["", f"Round-trip delay: {d['round_trip']} periods (nominal {d['nominal']}; sensor {d['sensor']}, "
            f"actuator {d['actuator']}: only the sum is seen from a host log).", "",
            "| joint | encoder noise | RMS nominal | RMS calibrated | floor |", "|---|---|---|---|---|"]
  for j in r["rms_nominal"]:
    lines.append(f"| {j} | {r['noise_std'][j]:.3g} | {r['rms_nominal'][j]:.3g} | {r['rms_calibrated'][j]:.3g} | "
                 f"{r['floor'][j]:.3g} |")
  lines += ["", f"Cost {r['cost']:.6g}; its roughness (spread over parameters nudged by 1e-4) "
            f"{r['cost_roughness']:.3g}: an interval holds every value whose slice cost is within "
            "twice that (or the chi-square band) of the fit's.", "", "![measured vs simulated](calibration.png)"]
  if r.get("frf"):
    lines += ["", "Frequency response from reference to reading (Welch; `pidtune.identify.frf`), the mean "
                  f"magnitude error against the log's where its coherence is at least {r['frf']['coherent']:g}:", "",
              "| joint | coherent points | nominal | calibrated |", "|---|---|---|---|"]
    for j, v in r["frf"]["joints"].items():
      lines.append(f"| {j} | {v['coherent_points']} | {_db(v['nominal_error_db'])} | {_db(v['calibrated_error_db'])} |")
  if r.get("structures"):
    lines += ["", "Structures compared (`pidtune.identify.structure`: each fitted on the log's even "
                  "0.5 s blocks, ranked by an information criterion on the odd ones; lower is better):", "",
              "| structure | parameters | delay | fitting cost | held-out cost | criterion | |",
              "|---|---|---|---|---|---|---|"]
    for c in r["structures"]:
      lines.append(f"| {c['label']} | {c['parameters']} | {c['delay']} | {c['cost_fit']:.6g} | {c['cost_held']:.6g} | "
                   f"{c['criterion']:.1f} | {'**chosen**' if c['chosen'] else ''} |")
  if r["held_out"]:
    h = r["held_out"]
    lines += ["", f"Held-out log `{h['log']}`: RMS nominal {h['rms_nominal']}, calibrated {h['rms_calibrated']}."]
  if r["warnings"]:
    lines += ["", "Warnings:"] + [f"- {w}" for w in r["warnings"]]
  return "\n".join(lines) + "\n"
