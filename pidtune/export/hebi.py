"""HEBI X-Series gains XML (`<group_gains>`), as HEBI's APIs (hebi-py's
`GroupCommand.read_gains`) and hebi_hardware (`<config_pkg>/config/gains/<robot>_gains.xml`) load
it: one value per module, space-separated, in module order.

The gains pidtune writes here are the gains it simulated the module with (`pidtune.sim.hebi`, the
drives file's `[drive.hebi]` table): the control strategy, the position loop with the tuned kp, ki,
kd (Nm/rad, Nm/rad per tick, Nm s/rad under strategy 4: its position PID outputs the effort target;
PWM units under strategy 3), and the velocity and effort loops as the drives file gives them
(HEBI's own defaults for the thesis arm). Each loop's section holds the fields the simulation
computes: kp, ki, kd, feed_forward, min_output, max_output, output_lowpass, d_on_error. Gains tuned
on the host's PID (the ideal plant, or a joint without a `[drive.hebi]`) are refused: they are
Nm/rad of a different loop, and the module would run them as its own.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from pidtune.export.gainset import (GainFile, JointGains, drive_gains, meta_line, on_drive, parse_meta, refuse_terms,
                                    summary_lines, with_law)
from pidtune.files import InputError
from pidtune.robots.drives import HEBI_LOOP_DEFAULTS, HEBI_LOOPS as SECTIONS, hebi_row
from pidtune.settings import LOOP_COLUMNS, LOOP_FIELDS

FIELDS = tuple(HEBI_LOOP_DEFAULTS)  # each section's fields, as the simulation computes them


def _num(v) -> str:
  v = float(v)
  return "inf" if v == float("inf") else "-inf" if v == -float("inf") else repr(v)


def dump(gf: GainFile) -> str:
  """The XML text of the tuned joints that run on a HEBI module (the metadata's `on_drive`)."""
  drives = on_drive(gf)
  # the gravity term on a module is no gain of its: the host sends it as the module's effort command
  # (HEBI's Arm API, the GravityCompensationEffort plugin of the arm's robot config), so the file
  # says it was verified with it and the metadata's law block keeps it for the read-back
  refuse_terms(gf, "HEBI gains XML", allow=("gravity",) if all(j.name in drives for j in gf.joints if j.gravity) else ())
  tuned = [j for j in gf.joints if j.tuned]
  host = [j.name for j in tuned if j.name not in drives]
  if host:
    plant = gf.meta.get("plant", "?")
    raise InputError(f"a HEBI gains file sets the modules' own loops, but {', '.join(host)} "
                     f"{'was' if len(host) == 1 else 'were'} tuned on the host's PID ({plant} plant): export "
                     f"--format ros2, or tune on the realistic plant of a robot whose drives file gives those "
                     f"joints a [drive.hebi] table")
  mods = [j for j in tuned if j.name in drives]
  if not mods:
    raise InputError("a HEBI gains file needs at least one tuned joint on a HEBI module")
  meta = {**gf.meta, "format": "hebi", "modules": [j.mjcf for j in mods],
          "drive_gains": drive_gains(mods)}
  root = ET.Element("group_gains")
  ET.SubElement(root, "control_strategy").text = " ".join(str(int(drives[j.name]["strategy"])) for j in mods)
  for sec in SECTIONS:
    el = ET.SubElement(root, sec)
    for f in FIELDS:
      vals = [_value(j, drives, sec, f) for j in mods]
      if f == "d_on_error":
        ET.SubElement(el, f).text = " ".join(str(int(bool(v))) for v in vals)
      else:
        ET.SubElement(el, f).text = " ".join(_num(v) for v in vals)
  ET.indent(root)
  head = "\n".join(f"<!-- {s.replace('--', '- -')} -->" for s in summary_lines(GainFile(gf.robot, gf.joints, meta)))
  head += ("\n<!-- strategy 4: position kp Nm/rad, ki Nm/rad per control tick, kd Nm s/rad; velocity and effort "
           "loops output PWM. Simulated as HEBI's plugin computes the cascade (pidtune.sim.hebi). -->")
  grav = [j.mjcf for j in mods if j.gravity]
  if grav:
    head += (f"\n<!-- verified with gravity compensation on {' '.join(grav)}: the host sends the arm model's gravity "
             f"torque at the commanded pose as each module's effort command (HEBI's Arm API, the "
             f"GravityCompensationEffort plugin of the robot config): run the arm with it enabled. -->")
  return ('<?xml version="1.0" encoding="UTF-8"?>\n' + head + f"\n<!-- modules, in order: {' '.join(meta['modules'])} -->"
          + f"\n<!-- {meta_line(meta)} -->\n" + ET.tostring(root, encoding="unicode") + "\n")


def _value(j: JointGains, drives: dict, sec: str, f: str) -> float:
  """What the module runs for `sec`/`f`: the tuned position gains, a tuned inner loop's gain
  (`--loops`), else the drives file's value."""
  if sec == "position" and f in ("kp", "ki", "kd"):
    return getattr(j, f)
  for col, (loop, field) in LOOP_FIELDS.items():
    if (loop, field) == (sec, f) and getattr(j, col) is not None:
      return getattr(j, col)
  return drives[j.name]["loops"][sec][f]


def load(text: str, path) -> GainFile:
  try:
    root = ET.fromstring(text)
  except ET.ParseError as err:
    raise InputError(f"gain file {str(path)!r} is not valid XML ({err})") from None
  if root.tag != "group_gains" or root.find("position") is None:
    raise InputError(f"gain file {str(path)!r}: not a HEBI gains file (no group_gains/position)")
  meta = parse_meta(text, path)
  pos = root.find("position")

  def row(tag, default=None):
    el = pos.find(tag)
    if el is None or not (el.text or "").split():
      if default is None:
        raise InputError(f"gain file {str(path)!r}: position/{tag} is missing")
      return default
    return hebi_row(el, f"position/{tag}", f"gain file {str(path)!r}")

  kp, ki, kd = row("kp"), row("ki"), row("kd")
  n = len(kp)
  mods = meta.get("modules") or [f"module{i}" for i in range(n)]
  clamp, hi = row("i_clamp", [0.0] * n), row("max_output", [float("inf")] * n)
  if not all(len(r) == n for r in (ki, kd, clamp, hi)) or len(mods) != n:
    raise InputError(f"gain file {str(path)!r}: the position rows list different numbers of modules")
  names = {m: k for k, m in meta.get("joint_names", {}).items()}
  limits, rec = meta.get("torque_limits", {}), meta.get("drive_gains") or {}
  clamps = [float(rec[names.get(m, m)][3]) if names.get(m, m) in rec else clamp[i] for i, m in enumerate(mods)]
  tuned_loops = [c for t in ((meta.get("law") or {}).get("terms") or ()) for c in LOOP_COLUMNS.get(t, ())]
  loops = {c: _section_row(root, *LOOP_FIELDS[c], n, path) for c in tuned_loops}
  joints = tuple(with_law(JointGains(name=names.get(m, m), mjcf=m, tuned=True, kp=kp[i], ki=ki[i], kd=kd[i],
                                     i_clamp=clamps[i], torque_limit=float(limits.get(names.get(m, m), hi[i])),
                                     **{c: loops[c][i] for c in tuned_loops}), meta, ("gravity",))
                 for i, m in enumerate(mods))
  _check_verified(root, meta, [names.get(m, m) for m in mods], path, tuned_loops)
  return GainFile(robot=meta.get("robot", "?"), joints=joints, meta=meta)


def _section_row(root, sec: str, f: str, n: int, path) -> list[float]:
  """The `n` values of `sec`/`f` (a tuned inner loop's gains)."""
  return hebi_row(root.find(f"{sec}/{f}"), f"{sec}/{f}", f"gain file {str(path)!r}", n)


def _check_verified(root, meta: dict, names, path, tuned_loops=()) -> None:
  """The strategy and the untuned loops in the file are those pidtune simulated (the metadata's
  `on_drive`): a file edited after export no longer carries what was verified. Files without
  that metadata (older pidtune, or HEBI's own) are read as they are."""
  drives = meta.get("on_drive") or {}
  if not drives or not all(n in drives for n in names):
    return
  strat = (root.findtext("control_strategy") or "").split()
  if [int(float(x)) for x in strat] != [int(drives[n]["strategy"]) for n in names]:
    raise InputError(f"gain file {str(path)!r}: control_strategy {' '.join(strat)} is not the strategy the gains "
                     f"were verified with ({' '.join(str(drives[n]['strategy']) for n in names)})")
  for sec in SECTIONS:
    for f in FIELDS:
      if (sec == "position" and f in ("kp", "ki", "kd")) or any(LOOP_FIELDS[c] == (sec, f) for c in tuned_loops):
        continue
      el = root.find(f"{sec}/{f}")
      got = hebi_row(el, f"{sec}/{f}", f"gain file {str(path)!r}") if el is not None else None
      want = [float(drives[n]["loops"][sec][f]) for n in names]
      if got != want:
        raise InputError(f"gain file {str(path)!r}: {sec}/{f} {got} differs from what the gains were verified "
                         f"with ({want})")
