"""HEBI X-Series gains XML (`<group_gains>`), as HEBI's APIs and Scope load it: one value per
module, space-separated, in module order; the position controller's section only.

The format as found in public sources (HEBI's example gains files; README, "Export"): a root
`group_gains` with `control_strategy` and sections `position`, `velocity`, `effort`, each with
`kp`, `ki`, `kd`, `feed_forward`, `dead_zone`, `i_clamp`, `punch`, `min_target`, `max_target`,
`target_lowpass`, `min_output`, `max_output`, `output_lowpass`, `d_on_error`. The thesis drove
its two HEBI joints (J1 an X8-16, J2 an X8-9) through the position controller alone, so pidtune
writes `control_strategy` 3 (position PID -> effort target, HEBI's core concepts), the position
gains, `i_clamp`, `min/max_output` = -+ the torque limit, `d_on_error` 1, and no velocity or
effort section (the module keeps its own). Not checked on a module: HEBI documents its gains'
units per controller, and whether its `ki` is per second (pidtune's) or per control tick must be
confirmed on the module before these gains are used (see the README).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from pidtune.export.gainset import GainFile, JointGains, meta_line, parse_meta, refuse_terms, summary_lines
from pidtune.files import InputError

CONTROL_STRATEGY = 3


def _row(values) -> str:
  return " ".join(repr(float(v)) for v in values)


def dump(gf: GainFile) -> str:
  """The XML text of the tuned joints (the HEBI modules), in the file's joint order."""
  mods = [j for j in gf.joints if j.tuned]
  # HEBI's position `feed_forward` scales the target, not its velocity, and its integral, filters
  # and effort path are its own: only the legacy PID maps onto this section
  refuse_terms(gf, "HEBI gains XML")
  if not mods:
    raise InputError("a HEBI gains file needs at least one tuned joint (the HEBI modules)")
  meta = {**gf.meta, "format": "hebi", "modules": [j.mjcf for j in mods]}
  root = ET.Element("group_gains")
  ET.SubElement(root, "control_strategy").text = " ".join(str(CONTROL_STRATEGY) for _ in mods)
  pos = ET.SubElement(root, "position")
  for tag, vals in (("kp", [j.kp for j in mods]), ("ki", [j.ki for j in mods]), ("kd", [j.kd for j in mods]),
                    ("feed_forward", [0.0] * len(mods)), ("dead_zone", [0.0] * len(mods)),
                    ("i_clamp", [j.i_clamp for j in mods]), ("punch", [0.0] * len(mods)),
                    ("min_output", [-j.torque_limit for j in mods]), ("max_output", [j.torque_limit for j in mods])):
    ET.SubElement(pos, tag).text = _row(vals)
  ET.SubElement(pos, "d_on_error").text = " ".join("1" for _ in mods)  # a flag: the derivative of the error
  ET.indent(root)
  head = "\n".join(f"<!-- {s.replace('--', '- -')} -->" for s in summary_lines(GainFile(gf.robot, gf.joints, meta)))
  return ('<?xml version="1.0" encoding="UTF-8"?>\n' + head + f"\n<!-- modules, in order: {' '.join(meta['modules'])} -->"
          + f"\n<!-- {meta_line(meta)} -->\n" + ET.tostring(root, encoding="unicode") + "\n")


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
    try:
      return [float(x) for x in el.text.split()]
    except ValueError:
      raise InputError(f"gain file {str(path)!r}: position/{tag} holds a non-number ({el.text.strip()!r})") from None

  kp, ki, kd = row("kp"), row("ki"), row("kd")
  n = len(kp)
  mods = meta.get("modules") or [f"module{i}" for i in range(n)]
  clamp, hi = row("i_clamp", [0.0] * n), row("max_output", [float("inf")] * n)
  if not all(len(r) == n for r in (ki, kd, clamp, hi)) or len(mods) != n:
    raise InputError(f"gain file {str(path)!r}: the position rows list different numbers of modules")
  names = {m: k for k, m in meta.get("joint_names", {}).items()}
  joints = tuple(JointGains(name=names.get(m, m), mjcf=m, tuned=True, kp=kp[i], ki=ki[i], kd=kd[i],
                            i_clamp=clamp[i], torque_limit=hi[i]) for i, m in enumerate(mods))
  return GainFile(robot=meta.get("robot", "?"), joints=joints, meta=meta)
