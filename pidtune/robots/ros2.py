"""A ROS 2 robot as pidtune reads one: its URDF (or xacro) with the `<ros2_control>` tags, and its
controllers.yaml, to a robot directory (`robot.toml`, `drives.toml`, the MJCF, a task of joint
targets) that `pidtune tune` and the rest take (`pidtune import`).

    description   xacro expanded by the `xacro` package (`$(find PKG)` from `--package PKG=PATH`),
                  the URDF compiled by MuJoCo's URDF import (collision meshes resolved from
                  `package://` against the same paths, or dropped with a note; visual geoms are not
                  kept), one motor actuator per controlled joint (gear 1, ctrlrange the URDF's
                  `<limit effort>`), a `home` keyframe (the `<ros2_control>` state interfaces'
                  `initial_value`, else 0 inside the joint's range), a `tool` site at the last
                  link of the chain, and each URDF joint's parent and child links excluded from
                  contact (adjacent links touch by design: MoveIt's SRDF disables them so).
    controller    per `<ros2_control>` joint, the JTC's command interface (the controllers.yaml's
                  JointTrajectoryController naming the joint, else the joint's: effort before
                  velocity) gives the controller kind (`pidtune.robots.drives.structure`): effort
                  -> the host's PID on the effort interface into a stiff drive's torque lag;
                  velocity -> the host's PID on the velocity interface into the drive's velocity
                  loop (`[drive.velocity]`); position only -> held, not tunable (the drive runs a
                  loop pidtune cannot see). A joint on HEBI's hardware plugin (hebi_hardware) runs
                  its module's own cascade (`[drive.hebi]`, `pidtune.sim.hebi`): the module's type
                  from the HRDF and its gains from the gains file that the plugin's `config_pkg` /
                  `config_file` name (as hebi_hardware resolves them), the motor's constants from
                  HEBI's Gazebo plugin (`HEBI_GEAR`, `HEBI_SERIES`); the tuned gains are the module's
                  position gains (strategy 4: Nm/rad to the effort target).
    gains         the controllers.yaml's `gains` (p, i, d, i_clamp) where it has them, else a rule
                  from the link's inertia (`ASSUMED` below); its `constraints` the gate's
                  tolerances (`[[tolerance]]` in the task file).

Every number the files carry says where it came from: `imported` (the URDF, the ros2_control
tags, the controllers.yaml) or `ASSUMED` (the rule and its reasoning). No JAX here: the inputs are
checked and the files written before any simulation.
"""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from pidtune.files import InputError, write_atomic
from pidtune.robots.drives import HEBI_LOOP_DEFAULTS, HEBI_LOOPS, hebi_row

#: JointTrajectoryController's plugin name in a controller_manager's `type`
JTC_TYPE = "joint_trajectory_controller/JointTrajectoryController"
#: The command interfaces pidtune simulates a host PID on, in the order a joint's own tags are read
#: when no controllers.yaml names it (the torque interface first: pidtune's PID is a torque PID).
TUNABLE = ("effort", "velocity")
#: ASSUMED, an imported effort joint's default gains (when the controllers.yaml gives none): a
#: critically damped position loop of BASE_HZ on the link's largest inertia over home and the task's
#: reaches (the joint-space inertia's diagonal, the other joints held): Kp = I w^2, Kd = 2 I w, Ki 0; 5 Hz is well inside a 500 Hz control rate
#: and a 100 Hz torque lag. The box: 0 to BOX_X times each (Ki to Kp x 1 Hz x 2 pi x BOX_X).
BASE_HZ = 5.0
BOX_X = 10.0
#: ASSUMED, a velocity joint's drive and default PID. The drive's velocity PI: VEL_LOOP_HZ on the
#: link's smallest inertia over home and the task's reaches (kp = I_min w_v), so the loop is never
#: faster than that; on the largest it is I_min / I_max as fast (w_low), and the PI's zero sits at a
#: quarter of that (ki = kp w_low / 4), so it stays below the crossover at every pose (the
#: three-link test arm's rule, tests/robots/three_link/velocity_drives.toml, for one inertia). The
#: JTC's PID on the velocity interface ((rad/s) per rad): Kp = w_low / 4, a position loop a quarter
#: as fast as the slowest velocity loop, no I or D.
VEL_LOOP_HZ = 10.0
#: ASSUMED drive constants (no datasheet read for an imported robot; `pidtune calibrate` fits a log
#: of the real one): a 20-bit encoder (a typical absolute encoder of an industrial arm's joint),
#: one count of noise, a 50 Hz velocity estimate, a 100 Hz torque lag (a current loop), one control
#: period of sensor and of actuator delay, no payload.
ENCODER_BITS = 20
TORQUE_LAG_HZ = 100.0
VELOCITY_CUTOFF_HZ = 50.0
#: ASSUMED: the planned (slow) motion at this fraction of the URDF's velocity limit, its
#: acceleration reached in 0.5 s and its jerk in 0.1 s of that.
SLOW = 0.25
#: The controller kinds pidtune tunes: the host's PID on an interface, or a HEBI module's cascade.
TUNED_KINDS = TUNABLE + ("hebi",)
#: HEBI's ros2_control hardware plugin (HebiRobotics/hebi_hardware, hebi_hardware.xml).
HEBI_PLUGIN = "hebi_hardware/HEBIHardwareInterface"
#: HEBI's X-Series modules as HEBI's Gazebo plugin simulates them (HebiRobotics/HEBI-ROS-DEPRECATED,
#: branch develop, hebiros_gazebo_plugin/sim/joint.cpp, the thesis arm's [HEBI-SIM] source): gear
#: ratio per model (`gear_ratios`); speed constant (RPM/V) and terminal resistance (ohm) per series
#: (`Joint::generateForce`: X5 1530 / 9.99, X8 1360 / 3.19); the force law's torque constant 0.00626
#: Nm/A and efficiency 0.65. The plugin has constants for these six models only.
HEBI_GEAR = {"X5-1": 272.22, "X5-4": 762.22, "X5-9": 1742.22, "X8-3": 272.22, "X8-9": 762.22, "X8-16": 1462.222}
HEBI_SERIES = {"X5": (1530.0, 9.99), "X8": (1360.0, 3.19)}
HEBI_TORQUE_CONSTANT, HEBI_EFFICIENCY = 0.00626, 0.65
#: ASSUMED as on the thesis arm (pidtune/robots/apple_arm/drives.toml, whose sources these are):
#: 24 V (the voltage of HEBI's performance figures; the plugin's 48 V is the top supply); the cascade
#: ticks at 1 kHz (the plugin runs once per 1 ms Gazebo step; HEBI publishes no firmware rate); a
#: 14-bit output encoder; the spring 50 Nm/rad at rest and 650 at the peak torque (the middles of the
#: ranges HEBI's forum gives for post-2019 X-Series springs), its damping 5 % of critical against the
#: motor side; a rotor of 7.0e-8 kg m^2 (the thesis arm's [ARM]: HEBI publishes none), the
#: motor side's inertia rotor x gear ratio^2 (the MJCF's armature).
HEBI_VOLTAGE, HEBI_RATE = 24.0, 1000.0
HEBI_COUNTS_PER_RAD = 16384 / (2 * math.pi)
HEBI_SPRING, HEBI_SPRING_FULL, HEBI_SPRING_ZETA = 50.0, 650.0, 0.05
HEBI_ROTOR = 7.0e-8
#: The gains file's loops and the fields `pidtune.sim.hebi` computes; the rest it does not
#: simulate, and a non-neutral value of one is said in a note.
HEBI_NOT_SIMULATED = {"dead_zone": 0.0, "punch": 0.0, "target_lowpass": 1.0}


@dataclasses.dataclass(frozen=True)
class ImportSettings:
  """`pidtune import`'s inputs: the description (`.urdf`, `.xacro`, `.urdf.xacro`), the output
  directory (new or empty), the controllers.yaml, xacro's arguments (`k:=v`) and the package
  paths (`NAME=PATH`) `$(find NAME)` and `package://NAME/` resolve against."""

  description: str
  out: str
  controllers: str | None = None
  xacro_args: tuple = ()
  packages: tuple = ()
  name: str | None = None  # the robot's name (default: the URDF's)
  #: a MoveIt SRDF (or its xacro, expanded with the same arguments and packages): each of its
  #: `<disable_collisions>` pairs excluded from contact in the MJCF, beside the adjacent links
  srdf: str | None = None


@dataclasses.dataclass(frozen=True)
class UrdfJoint:
  name: str
  type: str  # revolute, continuous, prismatic (the others are not controlled)
  lower: float
  upper: float
  effort: float
  velocity: float
  child: str
  command: tuple = ()  # the <ros2_control> command interfaces, in the tags' order
  initial: float | None = None  # the position state interface's initial_value
  plugin: str = ""  # the hardware plugin of its <ros2_control> block
  hardware: tuple = ()  # that block's hardware <param>s, (name, value) pairs


def pairs(items, sep: str, flag: str) -> dict:
  """`{k: v}` of `k<sep>v` strings; one line naming `flag` for a malformed one."""
  out = {}
  for it in items:
    k, s, v = str(it).partition(sep)
    if not s or not k or not v:
      raise InputError(f"{flag} takes NAME{sep}VALUE, got {it!r}")
    out[k] = v
  return out


def expand(path: Path, args: dict, packages: dict) -> str:
  """The URDF text of `path`: read as it is (`.urdf`) or expanded by xacro (`$(find PKG)` from
  `packages`); one line for a missing package or a broken xacro."""
  if not path.name.endswith(".xacro"):
    return path.read_text()
  try:
    import xacro
    from xacro import substitution_args
  except ImportError as e:  # a core dependency; said plainly if it was removed
    raise InputError(f"{path.name} is a xacro file and the xacro package is missing: pip install xacro") from e

  def find(pkg):
    if pkg not in packages:
      raise InputError(f"{path.name} needs the package {pkg!r}: give --package {pkg}=PATH (its share directory)")
    return str(Path(packages[pkg]).resolve())

  original = substitution_args._eval_find
  substitution_args._eval_find = find  # xacro's own hook for $(find); ament's index is not here
  try:
    doc = xacro.process_file(str(path), mappings=dict(args))
  except InputError:
    raise
  except Exception as e:  # xacro raises its own XacroException and plain errors alike
    msg = " ".join(str(e).split()) or type(e).__name__
    arg = re.search(r"Undefined substitution argument (\S+)", msg)
    if arg:
      raise InputError(f"{path.name} needs the xacro argument {arg.group(1)!r}: give --xacro-arg "
                       f"{arg.group(1)}:=VALUE") from e
    raise InputError(f"xacro could not expand {str(path)!r}: {msg}") from e
  finally:
    substitution_args._eval_find = original
  return doc.toxml()


def parse(text: str, where: str) -> tuple[ET.Element, dict[str, UrdfJoint]]:
  """`(root, {name: UrdfJoint})` of a URDF's controlled joints (revolute, continuous, prismatic),
  each with its `<ros2_control>` interfaces; one line for a joint without limits."""
  try:
    root = ET.fromstring(text)
  except ET.ParseError as e:
    raise InputError(f"{where} is not valid XML: {e}") from e
  if root.tag != "robot":
    raise InputError(f"{where} is not a URDF (its root element is <{root.tag}>, not <robot>)")
  tags = {}
  for rc in root.iter("ros2_control"):
    hw = rc.find("hardware")
    plugin = (hw.findtext("plugin") or "").strip() if hw is not None else ""
    params = tuple((q.get("name"), (q.text or "").strip()) for q in hw.findall("param")) if hw is not None else ()
    for j in rc.findall("joint"):
      cmd = tuple(c.get("name") for c in j.findall("command_interface"))
      init = None
      for s in j.findall("state_interface"):
        p = s.find("param[@name='initial_value']")
        if s.get("name") == "position" and p is not None and (p.text or "").strip():
          init = float(p.text)
      tags[j.get("name")] = (cmd, init, plugin, params)
  joints = {}
  for j in root.findall("joint"):
    kind, name = j.get("type"), j.get("name")
    if kind not in ("revolute", "continuous", "prismatic"):
      continue
    lim = j.find("limit")
    if lim is None or lim.get("effort") is None or lim.get("velocity") is None:
      raise InputError(f"{where}: joint {name!r} has no <limit effort velocity>; pidtune needs its torque and speed limits")
    lo, hi = (-math.pi, math.pi) if kind == "continuous" else (float(lim.get("lower", 0)), float(lim.get("upper", 0)))
    if kind != "continuous" and not hi > lo:
      raise InputError(f"{where}: joint {name!r} has no range (lower {lo:g}, upper {hi:g})")
    cmd, init, plugin, params = tags.get(name, ((), None, "", ()))
    joints[name] = UrdfJoint(name, kind, lo, hi, float(lim.get("effort")), float(lim.get("velocity")),
                             j.find("child").get("link"), cmd, init, plugin, params)
  unknown = sorted(set(tags) - set(joints))
  if unknown:
    raise InputError(f"{where}: <ros2_control> names joint(s) {', '.join(unknown)}, which the URDF has not as a "
                     f"revolute, continuous or prismatic joint")
  if not any(j.command for j in joints.values()):
    raise InputError(f"{where} has no <ros2_control> joint: pidtune imports the joints a ros2_control hardware drives")
  return root, joints


def read_controllers(path: Path, joints: dict) -> dict:
  """`{controller: {"joints", "command_interfaces", "gains", "constraints"}}` of the
  JointTrajectoryControllers in a controllers.yaml (the controller_manager's `type` entries, each
  controller's `ros__parameters`); one line for a joint the URDF lacks."""
  import yaml

  class Merging(yaml.SafeLoader):
    """A repeated key's mappings merged, as ROS 2's parameter files are read (franka_ros2 writes
    `/**:` twice); PyYAML alone keeps the last."""

  def merged(a, b):
    if not (isinstance(a, dict) and isinstance(b, dict)):
      return b
    return {**a, **{k: merged(a[k], v) if k in a else v for k, v in b.items()}}

  def mapping(loader, node, deep=False):
    out = {}
    for k, v in node.value:
      key, val = loader.construct_object(k, deep=True), loader.construct_object(v, deep=True)
      out[key] = merged(out[key], val) if key in out else val
    return out

  Merging.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, mapping)
  try:
    doc = yaml.load(path.read_text(), Loader=Merging)
  except yaml.YAMLError as e:
    raise InputError(f"{str(path)!r} is not valid YAML: {' '.join(str(e).split())}") from e
  if not isinstance(doc, dict):
    raise InputError(f"{str(path)!r} is not a controllers.yaml (no mapping at its top)")
  strip = lambda k: str(k).strip("/").split("/")[-1]  # "/**/name" and "name" alike
  nodes = {}  # node name -> its ros__parameters, also under a namespace key ("/**:", as franka_ros2 writes)
  for k, v in doc.items():
    if isinstance(v, dict) and "ros__parameters" in v:
      nodes[strip(k)] = v["ros__parameters"] or {}
    elif isinstance(v, dict):
      nodes.update({strip(k2): v2["ros__parameters"] or {} for k2, v2 in v.items()
                    if isinstance(v2, dict) and "ros__parameters" in v2})
  manager = nodes.get("controller_manager", {})
  names = [k for k, v in manager.items() if isinstance(v, dict) and v.get("type") == JTC_TYPE]
  out = {}
  rate = manager.get("update_rate")
  for k, p in nodes.items():
    if k in names:
      js = list(p.get("joints") or [])
      bad = [j for j in js if j not in joints]
      if bad:
        raise InputError(f"{str(path)!r}: controller {k!r} names joint(s) {', '.join(bad)}, which the URDF does "
                         f"not have (its joints: {', '.join(joints)}); is it the controllers.yaml of another robot?")
      out[k] = {"joints": js, "command_interfaces": list(p.get("command_interfaces") or []),
                "gains": dict(p.get("gains") or {}), "constraints": dict(p.get("constraints") or {}),
                "update_rate": rate}
  if not out:
    raise InputError(f"{str(path)!r} has no {JTC_TYPE} (controller_manager's type entries)")
  return out


def kinds(joints: dict, controllers: dict) -> dict[str, tuple[str, str, str | None]]:
  """`{joint: (kind, why, controller)}`: "effort", "velocity" or "position" (held) per
  `<ros2_control>` joint (module docstring)."""
  by_joint = {j: (n, c) for n, c in controllers.items() for j in c["joints"]}
  out = {}
  for j in joints.values():
    if not j.command:
      continue
    if j.plugin == HEBI_PLUGIN:  # the module's cascade takes the position (and velocity) set-points
      if "position" not in j.command:
        raise InputError(f"joint {j.name!r} runs on {HEBI_PLUGIN} without a position command interface; "
                         f"pidtune simulates a HEBI module's position cascade")
      name, c = by_joint.get(j.name, (None, None))
      if c is not None and not set(c["command_interfaces"]) <= {"position", "velocity"}:
        raise InputError(f"controller {name!r} commands {c['command_interfaces']} of joint {j.name!r}, which "
                         f"{HEBI_PLUGIN} takes as position and velocity set-points only")
      out[j.name] = ("hebi", f"the hardware plugin {HEBI_PLUGIN}: the module's own cascade", name)
      continue
    if "hebi" in j.plugin.lower():
      raise InputError(f"joint {j.name!r} runs on {j.plugin}, not HEBI's ros2_control plugin {HEBI_PLUGIN}: "
                       f"describe it by hand (docs/robots.md, [drive.hebi])")
    if j.name in by_joint:
      name, c = by_joint[j.name]
      ci = c["command_interfaces"]
      if len(ci) != 1 or ci[0] not in j.command:
        raise InputError(f"controller {name!r} commands {ci} of joint {j.name!r}, whose <ros2_control> tags offer "
                         f"{list(j.command)}; one command interface the hardware has is what pidtune simulates")
      kind, why = ci[0], f"controller {name!r}'s command_interfaces"
    else:
      kind = next((k for k in TUNABLE if k in j.command), "position")
      name, why = None, f"the <ros2_control> tags ({', '.join(j.command)})"
    out[j.name] = ("position" if kind not in TUNABLE else kind, why, name)
  return out


def _hebi_rows(root: ET.Element, where: str, n: int) -> dict:
  """`{loop: {field: [n floats]}, "control_strategy": [n]}` of a HEBI gains file (`<group_gains>`)."""
  row = lambda el, tag: hebi_row(el, tag, where, n)
  if root.tag != "group_gains":
    raise InputError(f"{where} is not a HEBI gains file (its root element is <{root.tag}>, not <group_gains>)")
  cs = root.find("control_strategy")
  if cs is None:
    raise InputError(f"{where} has no <control_strategy>")
  out = {"control_strategy": row(cs, "control_strategy")}
  for loop in HEBI_LOOPS:
    el = root.find(loop)
    out[loop] = {} if el is None else {f.tag: row(f, f"{loop}/{f.tag}") for f in el}
  return out


def hebi_modules(joints: dict, kind: dict, packages: dict) -> tuple[dict, list[str]]:
  """`({joint: module}, notes)` of the joints on HEBI's plugin: as hebi_hardware reads its arm, the
  robot config `<share of config_pkg>/<config_file>` (its `names`, `hrdf`, `gains: default`), each
  module's type the HRDF's `<actuator type>` in order, its loops the gains file's columns. A module
  is `{"model", "strategy", "loops": {loop: {field: value}}, "i_clamp", "gear", "speed_constant",
  "resistance"}`. One line for a missing package, file, module name or a model HEBI's plugin has no
  constants for."""
  import yaml

  hebi = [n for n, (k, _, _) in kind.items() if k == "hebi"]
  if not hebi:
    return {}, []
  by_config = {}
  for n in hebi:
    hw = dict(joints[n].hardware)
    pkg, file = hw.get("config_pkg", ""), hw.get("config_file", "")
    if not pkg or not file:
      raise InputError(f"joint {n!r} runs on {HEBI_PLUGIN}, whose config_pkg / config_file are empty: give "
                       f"--xacro-arg config_pkg:=PKG --xacro-arg config_file:=FILE (hebi_hardware reads the arm's "
                       f"robot config at <share of PKG>/FILE)")
    if pkg not in packages:
      raise InputError(f"joint {n!r}'s robot config is in the package {pkg!r}: give --package {pkg}=PATH")
    by_config.setdefault(Path(packages[pkg]) / file, []).append(n)
  out, notes = {}, []
  for cfg_path, names in by_config.items():
    if not cfg_path.is_file():
      raise InputError(f"no such HEBI robot config: {str(cfg_path)!r} (config_pkg / config_file)")
    try:
      cfg = yaml.safe_load(cfg_path.read_text())
    except yaml.YAMLError as e:
      raise InputError(f"{str(cfg_path)!r} is not valid YAML: {' '.join(str(e).split())}") from None
    if not (isinstance(cfg, dict) and isinstance(cfg.get("names"), list) and isinstance(cfg.get("hrdf"), str)
            and isinstance(cfg.get("gains"), dict) and isinstance(cfg["gains"].get("default"), str)):
      raise InputError(f"{str(cfg_path)!r} is not a HEBI robot config (it needs names, hrdf and gains: default)")
    modules = [str(m) for m in cfg["names"]]
    hrdf, gains = (cfg_path.parent / cfg["hrdf"], cfg_path.parent / cfg["gains"]["default"])
    for f in (hrdf, gains):
      if not f.is_file():
        raise InputError(f"{str(cfg_path)!r} names {str(f)!r}, which does not exist")
    try:
      types = [a.get("type", "") for a in ET.parse(hrdf).getroot().iter("actuator")]
      groot = ET.parse(gains).getroot()
    except ET.ParseError as e:
      raise InputError(f"{str(hrdf)!r} or {str(gains)!r} is not valid XML: {e}") from None
    if len(types) != len(modules):
      raise InputError(f"{str(hrdf)!r} has {len(types)} actuator(s) for the config's {len(modules)} names")
    rows = _hebi_rows(groot, str(gains), len(modules))
    plugins = cfg.get("plugins") if isinstance(cfg.get("plugins"), list) else []
    gravity = any(isinstance(pl, dict) and pl.get("type") == "GravityCompensationEffort" and pl.get("enabled", True)
                  for pl in plugins)  # HEBI's Arm API sends the gravity torque as the effort command
    for n in names:
      m = next((i for i, mod in enumerate(modules) if n == mod or n.endswith(mod)), None)  # a prefix added
      if m is None:
        raise InputError(f"joint {n!r} is none of the modules {str(cfg_path)!r} names ({', '.join(modules)})")
      model = types[m]
      if model not in HEBI_GEAR:
        raise InputError(f"joint {n!r} is a HEBI {model}; HEBI's simulation (hebiros_gazebo_plugin) gives motor "
                         f"constants for {', '.join(HEBI_GEAR)} only")
      strategy = int(rows["control_strategy"][m])
      if strategy not in (1, 2, 3, 4):
        raise InputError(f"{str(gains)!r}: module {modules[m]!r} runs control strategy {strategy}; pidtune "
                         f"simulates strategies 1-4")
      loops = {lp: {f: rows[lp][f][m] for f in HEBI_LOOP_DEFAULTS if f in rows[lp]} for lp in HEBI_LOOPS}
      for lp in HEBI_LOOPS:
        odd = {f: rows[lp][f][m] for f, neutral in HEBI_NOT_SIMULATED.items() if f in rows[lp] and rows[lp][f][m] != neutral}
        if odd:
          notes.append(f"{n}: the gains file's {lp} " + ", ".join(f"{f} {v:g}" for f, v in odd.items())
                       + " not simulated (pidtune.sim.hebi)")
      k_s, r = HEBI_SERIES[model[:2]]
      out[n] = {"gravity": gravity, "model": model, "strategy": strategy, "loops": loops, "module": modules[m],
                "i_clamp": rows["position"].get("i_clamp", [None] * len(modules))[m],
                "gear": HEBI_GEAR[model], "speed_constant": k_s, "resistance": r,
                "files": (cfg_path, hrdf, gains)}
  return out, notes


#: The explicit coupling of a series-elastic drive and its link (`pidtune.sim.law`: the link gets the
#: spring's mean torque, held over the control period h) is stable for h w < 2, w = sqrt(k / I_link)
#: the link-side spring mode. A HEBI module is simulated on its cascade where h w <= SPRING_STEP_AT_REST
#: with the spring at rest (half that limit: the thesis arm's J2 at 0.04) and <= 2 at its full-load
#: stiffness; a stiffer mode (a light gripper on an X5-1: ~560 Hz) is beyond the realistic plant.
SPRING_STEP_AT_REST = 1.0


def _tuning_controller(kind: dict) -> str | None:
  """The controllers.yaml's JTC the robot file names (`ros2_controller`): the first of the host-tuned
  joints' controllers, or None."""
  return next((c for k, _, c in kind.values() if k in TUNABLE and c), None)


def _control_rate(controllers: dict, kind: dict) -> float | None:
  """The robot file's `control_rate` (Hz): the controller_manager's update_rate of that JTC, where it
  is a positive number, else None (pidtune's default period)."""
  c = _tuning_controller(kind)
  rate = controllers[c].get("update_rate") if c else None
  return rate if isinstance(rate, (int, float)) and not isinstance(rate, bool) and rate > 0 else None


#: ros2_controllers' joint_trajectory_controller_parameters.yaml (94e74de35): `constraints.goal_time`
#: defaults to 0 ("the controller will wait a potentially infinite amount of time"),
#: `constraints.stopped_velocity_tolerance` to 0.01
JTC_STOPPED_VELOCITY = 0.01


def _constraint_lines(controllers: dict, kind: dict) -> list[str]:
  """The robot file's `goal_time` and `stopped_velocity_tolerance` (the gate's, where no flag
  gives one): the `constraints` of the JTC that commands the tuned joints. Its goal_time where it
  is above 0 (the JTC's 0 waits without limit: the gate keeps pidtune's, said so); its
  stopped_velocity_tolerance where the file sets it (left out, the JTC checks its default 0.01,
  which the gate leaves unchecked by default: said so)."""
  from pidtune.settings import GOAL_TIME, is_number

  name = next((c for k, _, c in kind.values() if k in TUNED_KINDS and c), None)
  if name is None:
    return []
  c = controllers[name].get("constraints") or {}
  L = []
  goal = c.get("goal_time")
  if is_number(goal) and goal > 0:
    L.append(f"goal_time = {_exact(goal)}  # imported: {name}'s constraints.goal_time (s; the gate's goal time)")
  else:
    L.append(f"# goal_time: {name}'s constraints.goal_time is {'0' if goal is not None else 'unset (0)'}: the JTC "
             f"waits for the goal without limit; the gate reads it {GOAL_TIME:g} s after the motion's end "
             f"(ASSUMED: pidtune.settings.GateLimits)")
  stopped = c.get("stopped_velocity_tolerance")
  if is_number(stopped) and stopped >= 0:
    L.append(f"stopped_velocity_tolerance = {_exact(stopped)}  # imported: {name}'s "
             f"constraints.stopped_velocity_tolerance (every joint; 0: not checked)")
  else:
    L.append(f"# stopped_velocity_tolerance: unset in {name}'s constraints, so the JTC checks its default "
             f"{JTC_STOPPED_VELOCITY:g} at the goal; the gate does not by default (a velocity estimate's noise at "
             f"rest can exceed it: pidtune.settings.GateLimits): set it here to check it")
  return L


def _control_dt(controllers: dict, kind: dict) -> float:
  """The control period the imported robot runs at (s): its `control_rate`, else pidtune's default."""
  from pidtune.settings import SimSettings

  rate = _control_rate(controllers, kind)
  return 1.0 / rate if rate else SimSettings().ctrl_dt


def _unresolved_springs(I: dict, armature: dict, modules: dict, dt: float) -> dict[str, str]:
  """`{joint: why}` of the HEBI modules whose link-side spring mode the realistic plant cannot
  integrate at the control period `dt` (`SPRING_STEP_AT_REST`); `I[n][0]` the smallest joint-space
  inertia over the motions (the armature included, which the series-elastic drive moves off the link)."""
  out = {}
  for n in modules:
    link = max(I[n][0] - armature[n], 1e-12)
    w0, wf = math.sqrt(HEBI_SPRING / link), math.sqrt(HEBI_SPRING_FULL / link)
    if dt * w0 > SPRING_STEP_AT_REST or dt * wf > 2:
      out[n] = (f"its spring's mode on the link's {link:.3g} kg m^2 is {w0 / (2 * math.pi):.0f} Hz at rest "
                f"({wf / (2 * math.pi):.0f} at full load), beyond the realistic plant's {1e3 * dt:g} ms step "
                f"(h w {dt * w0:.2f}, at most {SPRING_STEP_AT_REST:g}): held by a stiff stand-in")
  return out


def _mesh_path(filename: str, base: Path, packages: dict) -> Path | None:
  if filename.startswith("package://"):
    pkg, _, rel = filename[len("package://"):].partition("/")
    return Path(packages[pkg]) / rel if pkg in packages else None
  if filename.startswith("file://"):
    return Path(filename[len("file://"):])
  return base / filename


def disabled_pairs(text: str, where: str, links: set) -> list[tuple[str, str]]:
  """The `<disable_collisions link1 link2>` pairs of an SRDF (MoveIt's: links never or always in
  contact, adjacent ones); one line for a pair naming a link the URDF lacks."""
  try:
    root = ET.fromstring(text)
  except ET.ParseError as e:
    raise InputError(f"{where} is not valid XML: {e}") from e
  pairs_ = [(d.get("link1"), d.get("link2")) for d in root.iter("disable_collisions")]
  bad = sorted({x for p in pairs_ for x in p if x not in links})
  if bad:
    raise InputError(f"{where} disables collisions of link(s) {', '.join(bad[:3])}, which the URDF does not have; "
                     f"is it the SRDF of another robot or of other xacro arguments?")
  return pairs_


def mjcf(root: ET.Element, joints: dict, controlled: list, home: dict, base: Path,
         packages: dict, excluded=(), armature=None) -> tuple[str, list[str], dict]:
  """`(MJCF text, notes, {mesh source: its name under meshes/})`: the URDF compiled by MuJoCo with
  the controlled joints' motors, the `home` keyframe and the `tool` site (module docstring); the
  text names each kept mesh as `meshes/NAME` (the caller copies them there). `armature`: `{joint:
  kg m^2}` set on those joints (a HEBI module's motor side; a URDF has no armature)."""
  import mujoco

  root = ET.fromstring(ET.tostring(root))  # a copy: the caller's tree stays the URDF
  for rc in list(root.iter("ros2_control")):
    root.remove(rc)
  notes, dropped, copies = [], {}, {}
  for link in root.findall("link"):
    for tag in ("visual", "collision"):
      for el in list(link.findall(tag)):
        m = el.find("geometry/mesh")
        if m is None:
          continue
        src = _mesh_path(m.get("filename", ""), base, packages)
        if tag == "visual" or src is None or not src.is_file() or src.suffix.lower() not in (".stl", ".obj"):
          if tag == "collision":
            dropped[m.get("filename")] = "no such file" if src is not None and not src.is_file() else (
                "not a mesh MuJoCo reads (STL, OBJ)" if src is not None and src.is_file() else "its package not given")
          link.remove(el)
          continue
        src = src.resolve()
        copies[src] = f"{link.get('name')}_{src.name}"
        m.set("filename", str(src))
  if dropped:
    notes.append(f"{len(dropped)} collision mesh(es) dropped (the contact probe cannot see them): "
                 + "; ".join(f"{k} ({v})" for k, v in list(dropped.items())[:3]) + (" ..." if len(dropped) > 3 else ""))
  ext = ET.SubElement(root, "mujoco")
  ET.SubElement(ext, "compiler", discardvisual="true", fusestatic="false", balanceinertia="true")
  try:
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
  except Exception as e:
    raise InputError(f"MuJoCo cannot compile the URDF: {' '.join(str(e).split())}") from e
  for n, arm in (armature or {}).items():
    spec.joint(n).armature = arm
  for n in controlled:  # a continuous joint: unlimited in the physics, half a turn each way for pidtune
    if joints[n].type == "continuous":  # (its targets' range; a state beyond it counts as a crash)
      jt = spec.joint(n)
      jt.range, jt.limited = [joints[n].lower, joints[n].upper], mujoco.mjtLimited.mjLIMITED_FALSE
  for n in controlled:
    a = spec.add_actuator()
    a.name, a.target, a.trntype = f"{n}_motor", n, mujoco.mjtTrn.mjTRN_JOINT
    a.ctrlrange = [-joints[n].effort, joints[n].effort]
    a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
  # adjacent links touch by design (MoveIt's SRDF disables their collisions as "Adjacent");
  # MuJoCo filters a parent and its child, but not a child of a body welded to the world (the base)
  adjacent = [(j.find("parent").get("link"), j.find("child").get("link")) for j in root.findall("joint")]
  rigid = {}  # each link's group of links joined to it by fixed joints (one rigid body in the URDF)
  for j in root.findall("joint"):
    if j.get("type") == "fixed":
      a, b = j.find("parent").get("link"), j.find("child").get("link")
      group = rigid.get(a, {a}) | rigid.get(b, {b})
      for x in group:
        rigid[x] = group
  seen = set()
  for a0, b0 in adjacent + list(excluded):  # and the SRDF's pairs (`disabled_pairs`), over their rigid groups
    for a in rigid.get(a0, {a0}):
      for b in rigid.get(b0, {b0}):
        if a != b and frozenset((a, b)) not in seen and spec.body(a) is not None and spec.body(b) is not None:
          seen.add(frozenset((a, b)))
          e = spec.add_exclude()
          e.bodyname1, e.bodyname2 = a, b
  leaf = _leaf(root)
  body = spec.body(leaf)
  if body is None:  # a fused or renamed link: the last body of the compiled tree
    body = spec.bodies[-1]
  body.add_site(name="tool")
  try:
    model = spec.compile()
  except Exception as e:
    raise InputError(f"MuJoCo cannot compile the URDF: {' '.join(str(e).split())}") from e
  qpos = model.qpos0.copy()
  for n, q in home.items():
    qpos[model.jnt_qposadr[model.joint(n).id]] = q
  spec.add_key(name="home", qpos=qpos)
  spec.compile()
  text = spec.to_xml()
  for src, name in copies.items():
    text = text.replace(f'"{src}"', f'"meshes/{name}"')
  return text, notes, copies


def _leaf(root: ET.Element) -> str:
  """The child link of the URDF's longest chain (the tool end)."""
  children = {}
  for j in root.findall("joint"):
    children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
  depth = lambda l: 1 + max((depth(c) for c in children.get(l, [])), default=0)
  parents = {c for cs in children.values() for c in cs}
  link = next(l.get("name") for l in root.findall("link") if l.get("name") not in parents)
  while children.get(link):
    link = max(children[link], key=depth)
  return link


def home_of(joints: dict, controlled: list) -> tuple[dict, dict]:
  """`({joint: q}, {joint: source})`: the `initial_value` where the tags give one (imported), else 0
  or the range's nearest end to 0 (assumed)."""
  q, src = {}, {}
  for n in controlled:
    j = joints[n]
    if j.initial is not None:
      q[n], src[n] = float(np.clip(j.initial, j.lower, j.upper)), "imported: its position state interface's initial_value"
    else:
      q[n], src[n] = float(np.clip(0.0, j.lower, j.upper)), "ASSUMED: 0 inside its range (no initial_value)"
  return q, src


def probe(text: str, out: Path, controlled: list, targets: list[dict]) -> tuple[dict, dict]:
  """`({joint: (I_min, I_max)}, {joint: lever})`: the smallest and largest diagonal of the
  joint-space inertia (kg m^2 or kg) and the tool site's largest distance from each hinge's axis over home and the `targets`
  (m; 1 for a slide), as the gate's tolerances take it (`pidtune.sim.feasibility.levers`)."""
  import mujoco

  from pidtune.robots.arm import inertia_diagonal, site_levers

  path = out / ".probe.xml"
  path.write_text(text)
  try:
    m = mujoco.MjModel.from_xml_path(str(path))
  finally:
    path.unlink()
  d = mujoco.MjData(m)
  jids = [m.joint(n).id for n in controlled]
  qposes = np.repeat(m.key("home").qpos[None], len(targets) + 1, 0)
  for row, t in zip(qposes[1:], targets):
    for n, q in t.items():
      row[m.jnt_qposadr[m.joint(n).id]] = q
  diag = []
  for q in qposes:
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    diag.append(inertia_diagonal(m, d, m.jnt_dofadr[jids]))
  diag = np.array(diag)
  levers = site_levers(m, m.site("tool").id, jids, qposes)
  return ({n: (float(lo), float(hi)) for n, lo, hi in zip(controlled, diag.min(0), diag.max(0))},
          dict(zip(controlled, levers.tolist())))


def _fmt(x: float) -> str:
  return f"{float(f'{x:.4g}'):g}" if abs(x) < 1e16 else f"{x:.4g}"


def _velocity_loop(I: tuple) -> tuple[float, float, float]:
  """`(kp, ki, w_low)` of a velocity joint's drive PI on its inertia range `I` (`VEL_LOOP_HZ`)."""
  w = 2 * math.pi * VEL_LOOP_HZ
  kp, w_low = I[0] * w, w * I[0] / I[1]
  return kp, kp * w_low / 4, w_low


def _critically_damped(I: float) -> list[float]:
  """`[Kp, Ki, Kd]` of a critically damped position loop of `BASE_HZ` on inertia `I`: I w^2, 0, 2 I w."""
  w = 2 * math.pi * BASE_HZ
  return [I * w * w, 0.0, 2 * I * w]


def _gains(kind: str, j: UrdfJoint, I: tuple, given: dict | None) -> dict:
  """One joint's default `gains`, box `top`, `clamp` (i_clamp) and each one's source line (`rule`,
  `box`, `clamp_note`: "" where imported with the gains) (`BASE_HZ`, `VEL_LOOP_HZ`)."""
  if kind == "hebi":  # the module's position PID (strategy 4: Nm/rad to the effort target; ki per tick)
    I = I[1]
    rule = _critically_damped(I)
    pos = given["loops"]["position"]
    g = [float(pos.get(k, 0.0)) for k in ("kp", "ki", "kd")]
    kp = max(g[0], rule[0])
    top = [BOX_X * kp, max(BOX_X * g[1], BOX_X * kp * 2 * math.pi / HEBI_RATE), BOX_X * max(g[2], rule[2])]
    return {"gains": g, "top": top, "clamp": float(given["i_clamp"] if given["i_clamp"] is not None else 1.0),
            "rule": f"imported: the module's gains file (position kp, ki, kd), {given['files'][2].name}",
            "box": (f"ASSUMED: {BOX_X:g}x the larger of the imported and a critically damped {BASE_HZ:g} Hz loop on the "
                    f"link's largest {I:.4g} kg m^2 (Ki per {1e3 / HEBI_RATE:g} ms tick: Kp x 2 pi x {BOX_X:g} /s)"),
            "clamp_note": "imported: the gains file's position i_clamp" if given["i_clamp"] is not None
            else "ASSUMED: 1 (the gains file has no position i_clamp)"}
  if kind in ("effort", "position"):  # a held joint: the host's torque PID stands in for the drive's loop
    I = I[1]
    base = _critically_damped(I)
    top = [BOX_X * base[0], BOX_X * base[0] * 2 * math.pi, BOX_X * base[2]]
    clamp = 0.2 * j.effort
    rule = f"ASSUMED: a critically damped {BASE_HZ:g} Hz loop on the link's largest {I:.4g} kg m^2 (home, the task's reaches)"
    box = f"ASSUMED: {BOX_X:g}x the default gains (Ki: Kp x 2 pi x {BOX_X:g} /s)"
  else:
    w = _velocity_loop(I)[2] / 4
    base = [w, 0.0, 0.0]
    top = [BOX_X * w, BOX_X * w * w, 1.0]
    clamp = 0.2 * j.velocity
    rule = f"ASSUMED: a {w / (2 * math.pi):.3g} Hz position loop, a quarter of the drive's slowest velocity loop"
    box = f"ASSUMED: Kp to {BOX_X:g}x, Ki to {BOX_X:g} Kp^2, Kd to 1"
  out = {"gains": base, "top": top, "clamp": clamp, "rule": rule, "box": box,
         "clamp_note": "ASSUMED: 20 % of the joint's limit"}
  if given:
    g = [float(given.get(k, 0.0)) for k in ("p", "i", "d")]
    own_clamp = "i_clamp" in given or "i_clamp_max" in given
    out.update(gains=g, top=[max(t, BOX_X * x) for t, x in zip(top, g)],
               clamp=float(given.get("i_clamp", given.get("i_clamp_max", clamp))),
               rule="imported: the controllers.yaml's gains (p, i, d)" + (", i_clamp" if own_clamp else ""),
               box=box + " or 10x the imported", clamp_note="" if own_clamp else out["clamp_note"],
               # the JTC's velocity feed-forward k_ff (ros2_controllers' parameter file: gains.<joint>.
               # ff_velocity_scale, default 0): the baseline of the ff_velocity_scale term
               ff=float(given.get("ff_velocity_scale", 0.0)))
  return out


def write(st: ImportSettings, log=None) -> dict:
  """Reads, checks and writes the robot directory `st.out` (module docstring); returns what it wrote:
  `{"robot", "drives", "task", "mjcf", "joints": {name: kind}, "notes"}`. Everything is checked
  before the directory is made."""
  log = log or (lambda line: None)
  src = Path(st.description)
  if not src.is_file():
    raise InputError(f"no such description: {str(src)!r}")
  if not re.search(r"\.(urdf|xacro)$", src.name):
    raise InputError(f"{str(src)!r} is not a .urdf or .xacro file")
  out = Path(st.out)
  if out.exists() and (not out.is_dir() or any(out.iterdir())):
    raise InputError(f"--out {str(out)!r} exists and is not an empty directory; pidtune does not overwrite it")
  packages = pairs(st.packages, "=", "--package")
  for k, v in packages.items():
    if not Path(v).is_dir():
      raise InputError(f"--package {k}={v}: no such directory")
  args = pairs(st.xacro_args, ":=", "--xacro-arg")
  text = expand(src, args, packages)
  root, joints = parse(text, str(src))
  controllers = {}
  if st.controllers:
    cp = Path(st.controllers)
    if not cp.is_file():
      raise InputError(f"no such controllers file: {str(cp)!r}")
    controllers = read_controllers(cp, joints)
  excluded = []
  if st.srdf:
    sp = Path(st.srdf)
    if not sp.is_file():
      raise InputError(f"no such SRDF: {str(sp)!r}")
    excluded = disabled_pairs(expand(sp, args, packages), str(sp),
                              {l.get("name") for l in root.findall("link")})
  kind = kinds(joints, controllers)
  controlled = list(kind)
  modules, module_notes = hebi_modules(joints, kind, packages)
  home, home_src = home_of(joints, controlled)
  armature = {n: HEBI_ROTOR * m["gear"] ** 2 for n, m in modules.items()}
  model_text, notes, copies = mjcf(root, joints, controlled, home, src.parent, packages, excluded, armature)
  notes += module_notes
  if st.srdf:
    notes.append(f"{len(excluded)} link pair(s) excluded from contact as the SRDF disables them")
  name = st.name or re.sub(r"[^A-Za-z0-9_]+", "_", root.get("name") or src.name.split(".")[0])
  out.mkdir(parents=True, exist_ok=True)  # every input checked and compiled: now the files
  if copies:
    (out / "meshes").mkdir(exist_ok=True)
    for a, b in copies.items():
      shutil.copyfile(a, out / "meshes" / b)
  targets = _targets(joints, kind, home)
  I, lever = probe(model_text, out, controlled, targets)
  held = _unresolved_springs(I, armature, modules, _control_dt(controllers, kind))
  if held:  # those modules held by a stiff stand-in (the link's armature kept), the reaches made again
    for n, why in held.items():
      kind[n] = ("position", why, None)
      modules.pop(n)
      notes.append(f"{n}: held, not tuned: {why}")
    targets = _targets(joints, kind, home)
    I, lever = probe(model_text, out, controlled, targets)
  by_joint = {j: (n, c) for n, c in controllers.items() for j in c["joints"]}
  gains = {}
  for n in controlled:
    c = by_joint.get(n, (None, {}))[1]
    gains[n] = _gains(kind[n][0], joints[n], I[n], modules[n] if n in modules else (c.get("gains") or {}).get(n))
  files = {"mjcf": out / f"{name}.xml", "robot": out / "robot.toml", "drives": out / "drives.toml",
           "task": out / "task.toml"}
  write_atomic(files["mjcf"], model_text)
  per_joint = {n: {"gains": gains[n], "home": home_src[n], "lever": lever[n]} for n in controlled}
  write_atomic(files["robot"], _robot_toml(name, src, files, joints, kind, per_joint, controllers))
  write_atomic(files["drives"], _drives_toml(src, joints, kind, I, modules, armature))
  write_atomic(files["task"], _task_toml(targets))
  for line in notes:
    log(f"import: {line}")
  return {**{k: str(v) for k, v in files.items()}, "joints": {n: k for n, (k, _, _) in kind.items()}, "notes": notes,
          "hebi_gravity": any(m["gravity"] for m in modules.values())}


#: ASSUMED, the tolerances (rad) of a joint that does not move the tool site (its lever 0: a
#: wrist's last joint turning the flange about itself) where the controller gives none: the
#: trajectory and goal tolerances of ros2_controllers' JTC documentation's example
#: (`pidtune.settings.GateLimits`' reasoning for the site's 5 cm / 1 cm)
NO_LEVER_TOLERANCE = (0.05, 0.01)


def _tolerance(c: dict, n: str, lever: float) -> tuple[list | None, str]:
  """`(tolerance or None, its comment)` of joint `n` from its controller's `constraints`: the
  trajectory (path) and goal tolerances where both are set (the JTC's 0 means not checked); a joint
  with no lever to the site gets NO_LEVER_TOLERANCE instead of the site's."""
  t = (c.get("constraints") or {}).get(n) or {}
  path, goal = float(t.get("trajectory", 0) or 0), float(t.get("goal", 0) or 0)
  if path > 0 and goal > 0:
    return [path, goal], "imported: the controller's constraints (trajectory, goal)"
  if lever < 1e-6:
    return list(NO_LEVER_TOLERANCE), ("ASSUMED: the JTC documentation's example (it does not move the tool site, "
                                      "so the site's tolerances say nothing of it)")
  return None, ("the controller's constraints leave its trajectory or goal tolerance 0 (not checked): the gate "
                "derives both from the site's") if c else "no controllers.yaml: the gate derives its tolerances from the site's"


def _robot_toml(name, src, files, joints, kind, per_joint, controllers) -> str:
  """robot.toml's text; `per_joint[n]`: `gains` (`_gains`'), `home` (its source), `lever` (m)."""
  L = [f"# Imported by pidtune import from {src.name} (the URDF's <ros2_control> joints). Each number says where",
       "# it came from: imported (the URDF, its ros2_control tags, the controllers.yaml) or ASSUMED (the rule",
       "# in pidtune/robots/ros2.py). Gains of a velocity-interface joint are in (rad/s) per rad (the JTC's PID",
       "# output is the velocity command); of an effort joint in Nm per rad.",
       f'name = "{name}"', f'mjcf = "{files["mjcf"].name}"', 'home = "home"', 'site = "tool"',
       f'drives = "{files["drives"].name}"']
  if any(k == "hebi" for k, _, _ in kind.values()):
    L.insert(4, "# A HEBI module's joint: its gains are the module's position PID (the gains file's kp, ki, kd; Ki per tick),")
    L.insert(5, "# which `pidtune export --format hebi` writes back into that file's form.")
  tuned_by = _tuning_controller(kind)
  if tuned_by:  # the ros2 export names its controller so (one per command interface: suffixed)
    L.append(f'ros2_controller = "{tuned_by}"  # imported: the controllers.yaml\'s JointTrajectoryController')
    rate = _control_rate(controllers, kind)
    if rate:
      L.append(f"control_rate = {_fmt(rate)}  # imported: the controller_manager's update_rate (Hz; pidtune's "
               f"control and physics period)")
  L += _constraint_lines(controllers, kind)
  L.append("")
  for n, (k, why, cname) in kind.items():
    j = joints[n]
    G = per_joint[n]["gains"]
    tuned = k in TUNED_KINDS
    v = SLOW * j.velocity
    what = ("the module's own position cascade" if k == "hebi" else "the host PID on the " + k + " interface"
            if tuned else "position only: held, not tunable")
    L += ["[[joint]]", f'mjcf = "{n}"',
          f"# controller: {what} ({why})",
          f"tuned = {'true' if tuned else 'false'}",
          f"gains = [{', '.join(_fmt(x) for x in G['gains'])}]  # {G['rule']}",
          "gain_low = [0.0, 0.0, 0.0]",
          f"gain_high = [{', '.join(_fmt(x) for x in G['top'])}]  # {G['box']}",
          f"i_clamp = {_fmt(G['clamp'])}" + (f"  # {G['clamp_note']}" if G["clamp_note"] else ""),
          f"torque_limit = {_fmt(j.effort)}  # imported: the URDF's <limit effort>",
          f"max_velocity = {_fmt(v)}  # ASSUMED: {SLOW:g} x the URDF's <limit velocity> {_fmt(j.velocity)}",
          f"max_acceleration = {_fmt(v / 0.5)}  # ASSUMED: reached in 0.5 s",
          f"max_jerk = {_fmt(v / 0.5 / 0.1)}  # ASSUMED: the acceleration reached in 0.1 s",
          f"# home: {per_joint[n]['home']}"]
    if tuned:
      tol, note = _tolerance(controllers.get(cname, {}), n, per_joint[n]["lever"])
      L.append(f"tolerance = [{', '.join(_fmt(x) for x in tol)}]  # {note}" if tol else f"# tolerance: {note}")
    ff = G.get("ff", 0.0)
    if ff:
      L.append(f"ff_velocity_scale = {_exact(ff)}  # imported: the controllers.yaml's gains.{n}.ff_velocity_scale "
               f"(the JTC's velocity feed-forward; simulated with --terms ff_velocity_scale)")
      if ff > G["top"][2]:  # its term's range (default [0, Kd's top]) must hold it
        L += ["[joint.terms]", f"ff_velocity_scale = [0.0, {_exact(ff)}]  # the imported feed-forward is its top"]
    L.append("")
  return "\n".join(L)


def _hebi_drive(n: str, j: UrdfJoint, mod: dict, armature: float) -> list[str]:
  """The drives file's lines of a HEBI module's joint: a series-elastic drive and its `[drive.hebi]`."""
  cfg, hrdf, gains = (f.name for f in mod["files"])
  damping = 2 * HEBI_SPRING_ZETA * math.sqrt(HEBI_SPRING * armature)
  L = ["[[drive]]", f'name = "{n}"',
       f"# HEBI {mod['model']} (the HRDF {hrdf}; module {mod['module']!r} of {cfg}): a series-elastic module running",
       "# its own cascade. ASSUMED as on the thesis arm (HEBI_* in pidtune/robots/ros2.py): encoder, velocity",
       "# estimate, spring, voltage and tick.",
       f"counts_per_unit = {_exact(HEBI_COUNTS_PER_RAD)}  # ASSUMED: a 14-bit output encoder",
       "noise_counts = 1.0  # ASSUMED", f"velocity_cutoff = {_fmt(VELOCITY_CUTOFF_HZ)}  # ASSUMED",
       f"torque_bandwidth = {_fmt(TORQUE_LAG_HZ)}  # unused: the module's cascade drives this joint",
       f"no_load_speed = {_fmt(j.velocity)}  # imported: the URDF's <limit velocity> (HEBI's no-load speed)",
       f"fast_max_velocity = {_fmt(0.8 * j.velocity)}  # ASSUMED: 0.8 x the no-load speed (as the thesis arm)",
       f"fast_max_acceleration = {_fmt(0.8 * j.velocity / 0.25)}  # ASSUMED: reached in 0.25 s",
       f"fast_max_jerk = {_fmt(0.8 * j.velocity / 0.25 / 0.05)}  # ASSUMED: that in 0.05 s",
       f"spring_stiffness = {_fmt(HEBI_SPRING)}  # ASSUMED: HEBI's forum, X-Series springs 30-70 Nm/rad at rest",
       f"spring_stiffness_full = {_fmt(HEBI_SPRING_FULL)}  # ASSUMED: 300-1000 Nm/rad at full load",
       f"spring_damping = {_fmt(damping)}  # ASSUMED: {100 * HEBI_SPRING_ZETA:g} % of critical against the motor side "
       f"{armature:.4g} kg m^2",
       f"peak_torque = {_fmt(j.effort)}  # imported: the URDF's <limit effort> (hebi_description's peak)",
       "torque_loop_damping = 1.0  # unused: the module's cascade drives this joint", "",
       "[drive.hebi]",
       "# the module's cascade: motor constants of HEBI's Gazebo plugin (sim/joint.cpp; HEBI_GEAR, HEBI_SERIES), the",
       f"# loops imported from the gains file {gains}",
       f'model = "{mod["model"]}"', f"strategy = {mod['strategy']}  # imported: control_strategy",
       f"rate = {_fmt(HEBI_RATE)}  # ASSUMED: the plugin's 1 ms tick",
       f"gear_ratio = {_exact(mod['gear'])}", f"voltage = {_exact(HEBI_VOLTAGE)}  # ASSUMED: HEBI's performance figures' 24 V",
       f"speed_constant = {_exact(mod['speed_constant'])}", f"terminal_resistance = {_exact(mod['resistance'])}",
       f"torque_constant = {_exact(HEBI_TORQUE_CONSTANT)}", f"efficiency = {_exact(HEBI_EFFICIENCY)}"]
  for lp in HEBI_LOOPS:
    fields = {f: v for f, v in mod["loops"][lp].items() if not (lp == "position" and f in ("kp", "ki", "kd"))}
    if fields:
      L.append(f"{lp} = {{ " + ", ".join(f"{f} = {_exact(v)}" for f, v in fields.items()) + " }")
  return L + [""]


def _exact(x: float) -> str:
  """A source's number as TOML, every digit kept (`_fmt` keeps 4: a gear ratio of 1462.222 read 1462)."""
  x = float(x)
  return "inf" if x == math.inf else "-inf" if x == -math.inf else repr(x)


def _drives_toml(src, joints, kind, I, modules=None, armature=None) -> str:
  modules = modules or {}
  cpu = 2**ENCODER_BITS / (2 * math.pi)
  L = [f"# Drives of the robot imported from {src.name} by pidtune import. The URDF gives each joint's torque and",
       "# speed limits (imported); nothing in a URDF gives the encoders, delays or the drive's own loops, so",
       f"# those are ASSUMED (pidtune/robots/ros2.py): a {ENCODER_BITS}-bit encoder, one count of noise, a "
       f"{VELOCITY_CUTOFF_HZ:g} Hz velocity estimate,",
       f"# a {TORQUE_LAG_HZ:g} Hz torque lag (a current loop), one control period of sensor and of actuator delay, no payload.",
       "# `pidtune calibrate` fits them (and the structure) to a log of the real robot.", "",
       "[plant]", "sensor_delay = 1  # ASSUMED", "actuator_delay = 1  # ASSUMED", "payload = 0.0  # ASSUMED: none",
       "payload_range = [0.0, 0.0]", ""]
  for n, (k, _, _) in kind.items():
    j = joints[n]
    if n in modules:
      L += _hebi_drive(n, j, modules[n], armature[n])
      continue
    L += ["[[drive]]", f'name = "{n}"', f"counts_per_unit = {_fmt(cpu)}  # ASSUMED: {ENCODER_BITS}-bit",
          "noise_counts = 1.0  # ASSUMED", f"velocity_cutoff = {_fmt(VELOCITY_CUTOFF_HZ)}  # ASSUMED",
          f"torque_bandwidth = {_fmt(TORQUE_LAG_HZ)}  # ASSUMED: a current loop",
          f"no_load_speed = {_fmt(j.velocity)}  # imported: the URDF's <limit velocity> (the speed-torque line ends there)",
          f"fast_max_velocity = {_fmt(j.velocity)}  # imported: the URDF's <limit velocity>",
          f"fast_max_acceleration = {_fmt(j.velocity / 0.25)}  # ASSUMED: reached in 0.25 s",
          f"fast_max_jerk = {_fmt(j.velocity / 0.25 / 0.05)}  # ASSUMED: that in 0.05 s"]
    if k == "velocity":
      kp, ki, w_low = _velocity_loop(I[n])
      L += ["", "[drive.velocity]",
            f"# ASSUMED: the drive's velocity PI, {VEL_LOOP_HZ:g} Hz on the link's smallest {I[n][0]:.4g} kg m^2 (home, "
            f"the task's reaches), {w_low / (2 * math.pi):.3g} Hz on its largest {I[n][1]:.4g}, the zero a quarter of that",
            f"kp = {_fmt(kp)}", f"ki = {_fmt(ki)}",
            f"limit = {_fmt(j.velocity)}  # imported: the URDF's <limit velocity>"]
    L.append("")
  return "\n".join(L)


def _targets(joints, kind, home) -> list[dict]:
  """Three joint-space reaches of the tuned joints: each a quarter of its range (at most a turn)
  from home, alternately up and down, the third half as far, clipped 5 % inside the range."""
  tuned = [n for n, (k, _, _) in kind.items() if k in TUNED_KINDS]
  out = []
  for t, sign in enumerate((1, -1, 1)):
    row = {}
    for i, n in enumerate(tuned):
      j = joints[n]
      span = min(j.upper - j.lower, 2 * math.pi)
      s = sign * (1 if i % 2 == 0 else -1) * (1 if t < 2 else 0.5)
      row[n] = float(f"{np.clip(home[n] + s * span / 4, j.lower + 0.05 * span, j.upper - 0.05 * span):.4g}")
    out.append(row)
  return out


def _task_toml(targets) -> str:
  L = ["# Joint-space reaches of the imported robot's tuned joints (pidtune import): each joint a quarter of",
       "# its range from home, alternately up and down, the third half as far, clipped inside the range.",
       'kind = "joints"', "hold = 0.5", ""]
  for row in targets:
    L += ["[[target]]", *(f"{n} = {q:g}" for n, q in row.items()), ""]
  return "\n".join(L)
