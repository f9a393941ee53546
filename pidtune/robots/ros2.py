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
                  loop pidtune cannot see). A hardware plugin of HEBI's (hebi_hardware) runs the
                  module's cascade, which this importer does not write yet: refused in one line.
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
    for j in rc.findall("joint"):
      cmd = tuple(c.get("name") for c in j.findall("command_interface"))
      init = None
      for s in j.findall("state_interface"):
        p = s.find("param[@name='initial_value']")
        if s.get("name") == "position" and p is not None and (p.text or "").strip():
          init = float(p.text)
      tags[j.get("name")] = (cmd, init, plugin)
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
    cmd, init, plugin = tags.get(name, ((), None, ""))
    joints[name] = UrdfJoint(name, kind, lo, hi, float(lim.get("effort")), float(lim.get("velocity")),
                             j.find("child").get("link"), cmd, init, plugin)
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
    if "hebi" in j.plugin.lower():
      raise InputError(f"joint {j.name!r} runs on {j.plugin} (a HEBI module's own cascade): pidtune import does not "
                       f"write HEBI drives yet; describe it by hand (docs/robots.md, [drive.hebi])")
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
         packages: dict, excluded=()) -> tuple[str, list[str], dict]:
  """`(MJCF text, notes, {mesh source: its name under meshes/})`: the URDF compiled by MuJoCo with
  the controlled joints' motors, the `home` keyframe and the `tool` site (module docstring); the
  text names each kept mesh as `meshes/NAME` (the caller copies them there)."""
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


def _gains(kind: str, j: UrdfJoint, I: tuple, given: dict | None) -> dict:
  """One joint's default `gains`, box `top`, `clamp` (i_clamp) and each one's source line (`rule`,
  `box`, `clamp_note`: "" where imported with the gains) (`BASE_HZ`, `VEL_LOOP_HZ`)."""
  if kind == "effort":
    I = I[1]
    w = 2 * math.pi * BASE_HZ
    base = [I * w * w, 0.0, 2 * I * w]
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
               box=box + " or 10x the imported", clamp_note="" if own_clamp else out["clamp_note"])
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
  home, home_src = home_of(joints, controlled)
  model_text, notes, copies = mjcf(root, joints, controlled, home, src.parent, packages, excluded)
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
  by_joint = {j: (n, c) for n, c in controllers.items() for j in c["joints"]}
  gains = {}
  for n in controlled:
    c = by_joint.get(n, (None, {}))[1]
    gains[n] = _gains(kind[n][0], joints[n], I[n], (c.get("gains") or {}).get(n))
  files = {"mjcf": out / f"{name}.xml", "robot": out / "robot.toml", "drives": out / "drives.toml",
           "task": out / "task.toml"}
  write_atomic(files["mjcf"], model_text)
  per_joint = {n: {"gains": gains[n], "home": home_src[n], "lever": lever[n]} for n in controlled}
  write_atomic(files["robot"], _robot_toml(name, src, files, joints, kind, per_joint, controllers))
  write_atomic(files["drives"], _drives_toml(src, joints, kind, I))
  write_atomic(files["task"], _task_toml(targets))
  for line in notes:
    log(f"import: {line}")
  return {**{k: str(v) for k, v in files.items()}, "joints": {n: k for n, (k, _, _) in kind.items()}, "notes": notes}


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
  tuned_by = [c for n, (k, _, c) in kind.items() if k in TUNABLE and c]
  if tuned_by:  # the ros2 export names its controller so (one per command interface: suffixed)
    L.append(f'ros2_controller = "{tuned_by[0]}"  # imported: the controllers.yaml\'s JointTrajectoryController')
    rate = controllers[tuned_by[0]].get("update_rate")
    if isinstance(rate, (int, float)) and not isinstance(rate, bool) and rate > 0:
      L.append(f"control_rate = {_fmt(rate)}  # imported: the controller_manager's update_rate (Hz; pidtune's "
               f"control and physics period)")
  L.append("")
  for n, (k, why, cname) in kind.items():
    j = joints[n]
    G = per_joint[n]["gains"]
    tuned = k in TUNABLE
    v = SLOW * j.velocity
    L += ["[[joint]]", f'mjcf = "{n}"',
          f"# controller: {'the host PID on the ' + k + ' interface' if tuned else 'position only: held, not tunable'} ({why})",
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
    L.append("")
  return "\n".join(L)


def _drives_toml(src, joints, kind, I) -> str:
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
  tuned = [n for n, (k, _, _) in kind.items() if k in TUNABLE]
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
