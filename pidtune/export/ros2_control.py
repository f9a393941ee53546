"""ros2_control's `joint_trajectory_controller` (JTC) parameters file: a `gains:` map per MJCF
joint name, for the effort command interface.

The JTC's effort law per joint (ros2_controllers, control_toolbox's `Pid`), error e = q* - q:

    u = k_ff v* + k_p e + i_term + k_d (v* - v),   i_term += k_i e dt,   clamps in effort units

pidtune's (`pidtune.sim.law.pid`) is the same law: the same sign (commanded minus
measured), the derivative on the velocity error (what the JTC hands its `Pid` as `error_dot`),
the integral accumulated as the *term* (Nm) and bounded by `i_clamp`, the output clipped at the
joint's torque limit. The mapping written here:

    p, i, d            = Kp, Ki, Kd                       (Nm/rad, Nm/(rad s), Nm s/rad)
    i_clamp_max / _min = +i_clamp / -i_clamp              (Nm, bounds on the integral term)
    u_clamp_max / _min = +torque limit / -torque limit    (Nm)
    ff_velocity_scale  = the tuned k_ff (0 without the term)
    antiwindup_strategy = the tuned law's: legacy (pidtune's default, Jazzy's `Pid` exactly: integrate,
                          clamp, then the command), none, back_calculation (+ tracking_time_constant),
                          conditional_integration (each as `pidtune.sim.law.pid` computes it)

The derivative filter and the gravity feed-forward have no JTC key: the header says how the robot
gets them (`robot_side_notes`), the metadata records them, and reading the file back restores them.
Where they differ (README, "Export"): Humble's JTC (`--ros-distro humble`)
has one symmetric `i_clamp` and no output clamp (the hardware's effort limit clips instead), and
its `Pid` lets the accumulated term wind up past the clamp while it clamps only its contribution.
The gains assume pidtune's PID period (ctrl_dt): the controller_manager's update_rate must match.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import yaml

from pidtune.export.gainset import (GainFile, JointGains, drive_gains, meta_line, on_drive, on_velocity, parse_meta,
                                    summary_lines, with_law)
from pidtune.files import InputError

DISTROS = ("jazzy", "humble")
DEFAULT_CONTROLLER = "joint_trajectory_controller"
#: The command interfaces of a joint whose loop runs on its drive: hebi_hardware's
#: (HebiRobotics/hebi_hardware `src/hebi_hardware_interface.cpp` `export_command_interfaces`,
#: commit c714483: HW_IF_POSITION and HW_IF_VELOCITY per joint), and the name suffix of the JTC
#: that sends them.
DRIVE_COMMANDS = ("position", "velocity")
DRIVE_SUFFIX = "_drive"
#: The name suffix of the JTC whose PID commands velocity (`command_interfaces: [velocity]`: the JTC
#: then maps the position and velocity error to a velocity command through its PID; a drives file's
#: `[drive.velocity]`); its `u_clamp` is the velocity command's bound, in rad/s or m/s.
VELOCITY_SUFFIX = "_velocity"


def definition(distro: str) -> dict:
  """The JTC's parameter names and types for `distro` (`jtc_keys.toml`, with its sources)."""
  if distro not in DISTROS:
    raise InputError(f"--ros-distro must be one of {', '.join(DISTROS)}, got {distro!r}")
  return tomllib.loads((Path(__file__).parent / "jtc_keys.toml").read_text())[distro]


def _gains_entry(j: JointGains, distro: str) -> dict:
  if distro == "humble":
    if j.antiwindup != "legacy":
      raise InputError(f"joint {j.name}: Humble's joint_trajectory_controller has no antiwindup_strategy (its Pid "
                       f"clamps the integral's contribution only), so it cannot run {j.antiwindup}; use "
                       f"--ros-distro jazzy or tune with --antiwindup legacy")
    return {"p": j.kp, "i": j.ki, "d": j.kd, "i_clamp": j.i_clamp, "ff_velocity_scale": j.ff_velocity_scale}
  e = {"p": j.kp, "i": j.ki, "d": j.kd, "i_clamp_max": j.i_clamp, "i_clamp_min": -j.i_clamp,
       "u_clamp_max": j.torque_limit, "u_clamp_min": -j.torque_limit, "ff_velocity_scale": j.ff_velocity_scale,
       "antiwindup_strategy": j.antiwindup}
  if j.antiwindup == "back_calculation":
    e["tracking_time_constant"] = float(j.tracking_time_constant)
  return e


def robot_side_notes(gf: GainFile, distro: str) -> list[str]:
  """How the robot gets the terms the JTC has no parameter for (the file's header says them):
  the derivative filter and the gravity feed-forward, per joint that uses them."""
  out = []
  filt = [f"{j.mjcf} {j.derivative_cutoff:g} Hz" for j in gf.joints if j.derivative_cutoff is not None]
  if filt:
    out.append("DERIVATIVE FILTER (" + ", ".join(filt) + "): the JTC has no such parameter. These gains were verified "
               "with a first-order low-pass of that cutoff on the velocity the derivative reads; apply it where the "
               "velocity state is produced (the hardware interface) or in a chained controller before the JTC, or "
               "the gains run without it (not what was verified).")
  grav = [j.mjcf for j in gf.joints if j.gravity]
  if grav:
    how = ("the Jazzy JTC adds each trajectory point's effort to the command on the effort interface: fill "
           "JointTrajectoryPoint.effort with the model's gravity torque at the point's positions (MuJoCo mj_rne at zero "
           "velocity and acceleration, or KDL's ChainIdSolver_RNE)" if distro == "jazzy" else
           "Humble's JTC ignores the trajectory's effort: a custom or chained controller must add the model's gravity "
           "torque at the commanded positions")
    out.append(f"GRAVITY FEED-FORWARD ({', '.join(grav)}): {how}; these gains were verified with it.")
  return out


_TYPES = {"double": float, "string": str, "bool": bool, "string_array": list}


def check_params(params: dict, distro: str) -> None:
  """Every key of a `ros__parameters` block that pidtune writes is one the controller declares,
  with its type and, where it has one, an allowed value. Raises InputError naming the key."""
  d = definition(distro)
  for k, v in params.get("constraints", {}).items():
    if k in d["constraints"]:
      _check_value(f"constraints.{k}", v, d["constraints"][k], None, distro)
    elif k in params.get("joints", []) and isinstance(v, dict):
      for kk, vv in v.items():
        if kk not in d["constraints_joint"]:
          raise InputError(f"constraints.{k}.{kk} is not a {distro} joint_trajectory_controller parameter")
        _check_value(f"constraints.{k}.{kk}", vv, d["constraints_joint"][kk], None, distro)
    else:
      raise InputError(f"constraints.{k} is not a {distro} joint_trajectory_controller parameter "
                       f"(nor one of its joints)")
  for k, v in params.items():
    if k in ("gains", "constraints"):
      continue
    if k not in d["top"]:
      raise InputError(f"{k!r} is not a {distro} joint_trajectory_controller parameter")
    _check_value(k, v, d["top"][k], d.get("choices", {}).get(k), distro)
  for joint, entry in params.get("gains", {}).items():
    if not isinstance(entry, dict):
      raise InputError(f"gains.{joint} must be a map of the joint's parameters (p, i, d, ...), got {entry!r}")
    for k, v in entry.items():
      if k not in d["gains"]:
        raise InputError(f"gains.{joint}.{k} is not a {distro} joint_trajectory_controller parameter "
                         f"(it declares {', '.join(d['gains'])})")
      _check_value(f"gains.{joint}.{k}", v, d["gains"][k], d.get("choices", {}).get(k), distro)


def _check_value(key, v, kind, choices, distro) -> None:
  ok = isinstance(v, _TYPES[kind]) and not (kind == "double" and isinstance(v, bool))
  if not ok:
    raise InputError(f"{key} must be a {kind} for the {distro} joint_trajectory_controller, got {v!r}")
  vals = v if isinstance(v, list) else [v]
  if choices is not None and any(x not in choices for x in vals):
    raise InputError(f"{key} = {v!r}: the {distro} joint_trajectory_controller allows {', '.join(choices)}")


def dump(gf: GainFile, distro: str = "jazzy", controller: str = DEFAULT_CONTROLLER) -> str:
  """The parameters file's text: a comment header (summary and the metadata line), the
  controller_manager's block (update_rate: pidtune's PID rate; the controller's type), then
  `controller: ros__parameters: {joints, command_interfaces, state_interfaces, gains}`."""
  import dataclasses

  if controller == DEFAULT_CONTROLLER and gf.meta.get("ros2_controller"):  # the robot's own controller's name
    controller = gf.meta["ros2_controller"]
  drives, vel = on_drive(gf), on_velocity(gf)
  blocks = {}
  for suffix, interface, group in (
      ("", "effort", [j for j in gf.joints if j.name not in drives and j.name not in vel]),
      (VELOCITY_SUFFIX, "velocity",
       [dataclasses.replace(j, torque_limit=float(vel[j.name]["limit"])) for j in gf.joints if j.name in vel])):
    if not group:
      continue
    params = {"joints": [j.mjcf for j in group], "command_interfaces": [interface],
              "state_interfaces": ["position", "velocity"],
              "gains": {j.mjcf: _gains_entry(j, distro) for j in group}}
    if gf.meta.get("constraints"):
      params["constraints"] = constraints(gf.meta["constraints"], {j.name: j.mjcf for j in group}, strict=False)
    check_params(params, distro)
    blocks[f"{controller}{suffix}"] = params
  on = [j for j in gf.joints if j.name in drives]
  grav = [j.name for j in on if j.gravity]
  if grav:  # simulated as the module's effort command (HEBI's Arm API sends its gravity compensation so)
    raise InputError(f"joint {grav[0]} runs its loop on its HEBI module, whose ros2_control interface (hebi_hardware) "
                     f"takes position and velocity commands only: the gravity feed-forward these gains were verified "
                     f"with cannot reach it; export --format json or yaml (HEBI's Arm API sends gravity compensation as "
                     f"the effort command), or tune without gravity")
  if on:  # their loop runs on the module (hebi_hardware: position and velocity commands; no JTC gains)
    dparams = {"joints": [j.mjcf for j in on], "command_interfaces": list(DRIVE_COMMANDS),
               "state_interfaces": ["position", "velocity"]}
    if gf.meta.get("constraints"):
      dparams["constraints"] = constraints(gf.meta["constraints"], {j.name: j.mjcf for j in on}, strict=False)
    check_params(dparams, distro)
    blocks[f"{controller}{DRIVE_SUFFIX}"] = dparams
  meta = {**gf.meta, "format": "ros2_control", "ros_distro": distro, "controller": controller}
  if on:  # the module's gains live in the HEBI file; the metadata keeps them, so the file reads back whole
    meta["drive_gains"] = drive_gains(on)
  head = [f"# {s}" for s in summary_lines(GainFile(gf.robot, gf.joints, meta))]
  head.insert(1, f"# joint_trajectory_controller parameters, ROS 2 {distro} keys ("
                 + ", ".join(f"{p['command_interfaces'][0]} interface" for n, p in blocks.items() if "gains" in p) + ")")
  if vel:
    head.insert(2, f"# {', '.join(j.mjcf for j in gf.joints if j.name in vel)}: controller {controller}{VELOCITY_SUFFIX}'s "
                   f"PID commands velocity (rad/s per rad); u_clamp is the velocity command's bound; the drive's own "
                   f"velocity loop (simulated as the drives file's [drive.velocity]) turns it into torque")
  head[2:2] = [f"# {n}" for n in robot_side_notes(gf, distro)]
  if on:
    head.insert(2, f"# {', '.join(j.mjcf for j in on)}: the module runs the loop (HEBI gains file, pidtune export "
                   f"--format hebi); controller {controller}{DRIVE_SUFFIX} sends it position and velocity set-points "
                   f"(hebi_hardware's command interfaces) and has no gains")
  manager = {"update_rate": int(round(1 / gf.meta["ctrl_dt"])) if gf.meta.get("ctrl_dt") else 500}
  manager.update({name: {"type": definition(distro)["controller_type"]} for name in blocks})
  body = yaml.safe_dump({"controller_manager": {"ros__parameters": manager},
                         **{name: {"ros__parameters": p} for name, p in blocks.items()}},
                        sort_keys=False, default_flow_style=False, width=120)
  return "\n".join(head + [f"# {meta_line(meta)}"]) + "\n" + body


def constraints(tol: dict, mjcf: dict, strict: bool = True) -> dict:
  """The controller's `constraints` block from the gate's tolerances (`gate.Tolerances.record`):
  exactly the goal time, stopped-velocity tolerance and per-joint path (`trajectory`) and goal
  tolerances the gains passed (the grasp tolerance has no key: the controller cannot hold it)."""
  out = {"stopped_velocity_tolerance": float(tol["stopped_velocity_tolerance"]), "goal_time": float(tol["goal_time"])}
  for j, t in tol["joints"].items():
    if j in mjcf or strict:
      out[mjcf[j]] = {"trajectory": float(t["trajectory"]), "goal": float(t["goal"])}
  return out


def load(text: str, path) -> GainFile:
  """Reads a parameters file back (the JTC block, by its `gains:` map; joint names mapped through
  the metadata's `joint_names`)."""
  try:
    doc = yaml.safe_load(text)
  except yaml.YAMLError as err:
    raise InputError(f"gain file {str(path)!r} is not valid YAML ({str(err).splitlines()[0]})") from None
  meta = parse_meta(text, path)
  blocks = [(k, v["ros__parameters"]) for k, v in (doc or {}).items()
            if isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict)] if isinstance(doc, dict) else []
  for k, p in blocks:
    if k.endswith(DRIVE_SUFFIX) and "gains" not in p and list(p.get("command_interfaces", [])) != list(DRIVE_COMMANDS):
      raise InputError(f"gain file {str(path)!r}: controller {k} drives joints whose loop runs on the module: its "
                       f"command_interfaces must be {list(DRIVE_COMMANDS)} (hebi_hardware's), got "
                       f"{p.get('command_interfaces')!r}")
  blocks = [(k, p) for k, p in blocks if isinstance(p.get("gains"), dict)]
  vel_names = set(meta.get("on_velocity") or {})
  for k, p in blocks:  # each controller's interface is the one its joints' gains were simulated on
    named = {n for n, m in meta.get("joint_names", {}).items() if m in p.get("joints", [])}
    interface = list(p.get("command_interfaces", []))
    if named & vel_names and interface != ["velocity"]:
      raise InputError(f"gain file {str(path)!r}: controller {k} commands {', '.join(interface) or 'nothing'} for "
                       f"{', '.join(sorted(named & vel_names))}, whose gains were simulated on the velocity interface "
                       f"(rad/s per rad): a mismatch pidtune does not convert")
    if interface == ["velocity"] and meta.get("joint_names") and named - vel_names:
      raise InputError(f"gain file {str(path)!r}: controller {k} commands velocity for "
                       f"{', '.join(sorted(named - vel_names))}, whose gains were simulated on the effort interface "
                       f"(Nm per rad): a mismatch pidtune does not convert")
  n_vel = sum(list(p.get("command_interfaces", [])) == ["velocity"] for _, p in blocks)
  if not blocks or n_vel > 1 or len(blocks) - n_vel > 1:
    raise InputError(f"gain file {str(path)!r}: expected one controller with ros__parameters.gains (and at most "
                     f"one more on the velocity interface), found {len(blocks)}")
  params = {}
  for _, p in blocks:  # the joints of every controller with gains, one map
    params = {**p, **params, "joints": params.get("joints", []) + list(p.get("joints", list(p["gains"]))),
              "gains": {**params.get("gains", {}), **p["gains"]}}
  humble = set(definition("humble")["gains"])  # a file without metadata: Humble's if its keys allow
  distro = meta.get("ros_distro") or ("humble" if all(set(e) <= humble for e in params["gains"].values()
                                                      if isinstance(e, dict)) else "jazzy")
  try:
    check_params(params, distro)
  except InputError as err:
    raise InputError(f"gain file {str(path)!r}: {err}") from None
  names = {m: n for n, m in meta.get("joint_names", {}).items()}
  tuned = set(meta.get("tuned", []))
  joints = []
  drive_gains = meta.get("drive_gains") or {}
  for mjcf in list(meta.get("joint_names", {}).values()) or params.get("joints", list(params["gains"])):
    name = names.get(mjcf, mjcf)
    if name in drive_gains and mjcf not in params["gains"]:
      kp, ki, kd, clamp, limit = (float(x) for x in drive_gains[name])
      joints.append(with_law(JointGains(name=name, mjcf=mjcf, tuned=name in tuned, kp=kp, ki=ki, kd=kd,
                                        i_clamp=clamp, torque_limit=limit), meta))
      continue
    if mjcf not in params.get("joints", list(params["gains"])):
      continue
    e = params["gains"].get(mjcf)
    if e is None or not all(k in e for k in ("p", "i", "d")):
      raise InputError(f"gain file {str(path)!r}: joint {mjcf!r} has no p, i, d gains")
    name = names.get(mjcf, mjcf)
    clamp = e.get("i_clamp", e.get("i_clamp_max", 0.0))
    aw = e.get("antiwindup_strategy", "legacy")
    if aw == "none" and "law" not in meta and meta.get("format") == "ros2_control":
      aw = "legacy"  # pidtune before the controller's terms wrote `none` for its (legacy) law
    tt = e.get("tracking_time_constant") if aw == "back_calculation" else None
    j = JointGains(name=name, mjcf=mjcf, tuned=name in tuned, kp=float(e["p"]), ki=float(e["i"]),
                   kd=float(e["d"]), i_clamp=float(clamp),
                   torque_limit=float(meta.get("torque_limits", {}).get(name, float("inf")) if name in vel_names
                                      else e.get("u_clamp_max", meta.get("torque_limits", {}).get(name, float("inf")))),
                   ff_velocity_scale=float(e.get("ff_velocity_scale", 0.0)), antiwindup=aw,
                   tracking_time_constant=None if tt is None else float(tt))
    # the terms the JTC has no key for (derivative filter, gravity): from what the metadata verified
    joints.append(with_law(j, meta, ("derivative_cutoff", "gravity")))
  return GainFile(robot=meta.get("robot", "?"), joints=tuple(joints), meta=meta)
