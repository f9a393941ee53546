"""The plain gain file, JSON or YAML, for anything that is not ros2_control or HEBI:

    {"format": "pidtune-gains", "robot": ..., "pidtune": {metadata},
     "joints": {"J1": {"mjcf": "shoulder", "tuned": true, "kp": .., "ki": .., "kd": ..,
                       "i_clamp": .., "torque_limit": .., "ff_velocity_scale": 0.0,
                       "antiwindup": "legacy", "tracking_time_constant": null,
                       "derivative_cutoff": null, "gravity": false}, ...}}

in pidtune's law and units (`pidtune.sim.law`): every controller term pidtune tunes, as it
simulated it (a file without the term fields reads as the legacy PID alone)."""

from __future__ import annotations

import json

import yaml

from pidtune import settings as S
from pidtune.export.gainset import GainFile, JointGains, meta_line, parse_meta, summary_lines
from pidtune.files import InputError

_FIELDS = ("mjcf", "tuned", "kp", "ki", "kd", "i_clamp", "torque_limit")
_TERMS = {"ff_velocity_scale": float, "antiwindup": str, "tracking_time_constant": float,
          "derivative_cutoff": float, "gravity": bool, "velocity_kp": float, "effort_kp": float, "effort_kd": float}


def _doc(gf: GainFile, fmt: str) -> dict:
  return {"format": "pidtune-gains", "robot": gf.robot, "pidtune": {**gf.meta, "format": fmt},
          "joints": {j.name: {f: getattr(j, f) for f in _FIELDS + tuple(_TERMS)} for j in gf.joints}}


def dump_json(gf: GainFile) -> str:
  """JSON has no comments: the summary lines go in as `summary`, before the gains."""
  doc = _doc(gf, "json")
  doc = {"format": doc["format"], "summary": summary_lines(GainFile(gf.robot, gf.joints, doc["pidtune"])), **doc}
  return json.dumps(doc, indent=2) + "\n"


def dump_yaml(gf: GainFile) -> str:
  doc = _doc(gf, "yaml")
  head = "\n".join(f"# {s}" for s in summary_lines(GainFile(gf.robot, gf.joints, doc["pidtune"])))
  return head + f"\n# {meta_line(doc['pidtune'])}\n" + yaml.safe_dump(doc, sort_keys=False, width=120)


def load(text: str, path, fmt: str) -> GainFile:
  try:
    doc = json.loads(text) if fmt == "json" else yaml.safe_load(text)
  except (json.JSONDecodeError, yaml.YAMLError) as err:
    raise InputError(f"gain file {str(path)!r} is not valid {fmt.upper()} ({str(err).splitlines()[0]})") from None
  if not isinstance(doc, dict) or doc.get("format") != "pidtune-gains" or not isinstance(doc.get("joints"), dict):
    raise InputError(f"gain file {str(path)!r}: not a pidtune gain file (no format: pidtune-gains / joints)")
  meta = doc.get("pidtune") or parse_meta(text, path)
  joints = []
  for name, e in doc["joints"].items():
    try:
      terms = {f: (None if e[f] is None else kind(e[f])) for f, kind in _TERMS.items() if f in e}
      joints.append(JointGains(name=name, mjcf=str(e["mjcf"]), tuned=bool(e["tuned"]),
                               **{f: float(e[f]) for f in _FIELDS[2:]}, **terms))
    except (KeyError, TypeError, ValueError):
      raise InputError(f"gain file {str(path)!r}: joint {name!r} needs {', '.join(_FIELDS)}") from None
    if joints[-1].antiwindup not in S.ANTIWINDUP:
      raise InputError(f"gain file {str(path)!r}: joint {name!r} antiwindup {joints[-1].antiwindup!r} is not one of "
                       f"{', '.join(S.ANTIWINDUP)}")
  return GainFile(robot=str(doc.get("robot", "?")), joints=tuple(joints), meta=meta)
