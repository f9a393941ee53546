"""What an exported file holds: every PID-controlled joint's gains, clamps and torque limit, and
the metadata that says where they come from (robot, plant, task, run, the safety gate's figures,
the fallback gains). Each format (`ros2_control`, `hebi`, `plain`) writes and reads this one
object. No JAX here."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from pidtune.files import InputError

#: The comment line that carries the metadata as one JSON object, in every format.
META_TAG = "pidtune-meta:"
#: The metadata's own version (a reader refuses a newer one).
META_VERSION = 1


@dataclasses.dataclass(frozen=True)
class JointGains:
  """One joint: pidtune's name, the MJCF name (what a controller calls it), whether it was tuned
  (else the robot's default gains), Kp, Ki, Kd (SI: Nm/rad, Nm/(rad s), Nm s/rad for hinges), the
  bound on the integral term (Nm) and the torque limit (Nm) pidtune's PID clips its output to."""

  name: str
  mjcf: str
  tuned: bool
  kp: float
  ki: float
  kd: float
  i_clamp: float
  torque_limit: float
  # The controller's terms beyond Kp, Ki, Kd (`pidtune.sim.law.pid`; off: the legacy PID alone):
  ff_velocity_scale: float = 0.0  # the JTC's velocity feed-forward (Nm s/rad on the effort interface)
  antiwindup: str = "legacy"  # control_toolbox's antiwindup_strategy
  tracking_time_constant: float | None = None  # s, back_calculation's (None: not used)
  derivative_cutoff: float | None = None  # Hz, pidtune's derivative filter (None: none)
  gravity: bool = False  # the model's gravity torque at the commanded pose fed forward
  # A HEBI module's inner loops, where tuned (`--loops`; None: the drives file's values run)
  velocity_kp: float | None = None  # PWM per rad/s
  effort_kp: float | None = None  # PWM per Nm
  effort_kd: float | None = None  # PWM per Nm per tick

  def terms_on(self) -> list[str]:
    """The terms this joint uses beyond the legacy PID, by name (what a format must hold)."""
    on = []
    if self.ff_velocity_scale != 0.0:
      on.append("ff_velocity_scale")
    if self.antiwindup != "legacy":
      on.append(f"antiwindup_strategy {self.antiwindup}")
    if self.derivative_cutoff is not None:
      on.append("derivative_cutoff")
    if self.gravity:
      on.append("gravity")
    return on

  def row(self, columns=()) -> list[float]:
    """Kp, Ki, Kd and the term `columns` (`pidtune.settings.term_columns`): the gain row."""
    return [self.kp, self.ki, self.kd] + [float(getattr(self, c)) for c in columns]


#: The fields of a `JointGains` beyond the legacy PID (the metadata's `law` block records them per joint)
TERM_FIELDS = ("ff_velocity_scale", "antiwindup", "tracking_time_constant", "derivative_cutoff", "gravity",
               "velocity_kp", "effort_kp", "effort_kd")



@dataclasses.dataclass(frozen=True)
class GainFile:
  robot: str
  joints: tuple[JointGains, ...]
  meta: dict = dataclasses.field(default_factory=dict, compare=False)

  @property
  def tuned_names(self) -> tuple[str, ...]:
    return tuple(j.name for j in self.joints if j.tuned)

  @property
  def law(self) -> tuple[str, tuple[str, ...]]:
    """`(antiwindup, terms)`: the controller the tuned joints were verified with (the
    metadata's `law`; `SimSettings.antiwindup` / `.terms`), ("legacy", ()) when it has none."""
    law = self.meta.get("law") or {}
    return str(law.get("antiwindup", "legacy")), tuple(law.get("terms", ()))

  def gains(self, names=None, columns=None) -> np.ndarray:
    """`[J, G]` (Kp, Ki, Kd and the term `columns`; default the file's own law's) of `names`
    (default: the tuned joints), in that order."""
    from pidtune import settings as S

    by = {j.name: j for j in self.joints}
    names = self.tuned_names if names is None else names
    missing = [n for n in names if n not in by]
    if missing:
      raise InputError(f"the gain file has no joint {missing[0]!r} (it has {', '.join(by)})")
    columns = S.term_columns(*self.law) if columns is None else columns
    return np.array([by[n].row(columns) for n in names], dtype=np.float64).reshape(len(names), 3 + len(columns))


def from_arm(arm, gains: dict, meta: dict, pid=None, antiwindup: str = "legacy", terms=()) -> GainFile:
  """A `GainFile` of all `arm`'s controlled joints: the joints in `gains` (`{name: [Kp, Ki, Kd,
  term columns...]}`, the columns of `pidtune.settings.term_columns(antiwindup, terms)`) marked
  tuned with that controller, the others at the default gains the simulation used (the robot's,
  with `pid`'s overrides, a `PIDDefaults`; the legacy PID and the velocity feed-forward its
  controller runs, `JointSpec.ff_velocity_scale`); the integral clamps likewise."""
  from pidtune import settings as S

  pid = S.PIDDefaults() if pid is None else pid
  defaults, clamps = pid.gain_array(arm), pid.clamp_array(arm)
  cols = S.term_columns(antiwindup, terms)
  joints = []
  for a, n in enumerate(arm.names):
    g = gains.get(n, defaults[a])
    own_ff = arm.robot.joint(n).ff_velocity_scale  # a held joint keeps its controller's
    extra = {"ff_velocity_scale": float(own_ff)} if own_ff else {}
    if n in gains:
      if len(g) != 3 + len(cols):
        raise ValueError(f"joint {n}: {len(g)} gains for the columns Kp, Ki, Kd{''.join(', ' + c for c in cols)}")
      extra = {c: float(v) for c, v in zip(cols, g[3:])}
      extra.update(antiwindup=antiwindup, gravity="gravity" in terms and arm.robot.joint(n).gravity)
    joints.append(JointGains(name=n, mjcf=arm.joint_names[a], tuned=n in gains, kp=float(g[0]),
                             ki=float(g[1]), kd=float(g[2]), i_clamp=float(clamps[a]),
                             torque_limit=float(arm.torque_limit[a]), **extra))
  meta = {"version": META_VERSION, **meta, "robot": arm.robot.name,
          "joint_names": {j.name: j.mjcf for j in joints}, "tuned": [j.name for j in joints if j.tuned],
          "torque_limits": {j.name: j.torque_limit for j in joints}}
  if getattr(arm.robot, "ros2_controller", None):  # its controllers.yaml's JTC (`pidtune import`)
    meta["ros2_controller"] = arm.robot.ros2_controller
  if antiwindup != "legacy" or terms:
    meta["law"] = {"antiwindup": antiwindup, "terms": list(terms),
                   "joints": {j.name: {f: getattr(j, f) for f in TERM_FIELDS} for j in joints if j.tuned}}
  return GainFile(robot=arm.robot.name, joints=tuple(joints), meta=meta)


def drive_meta(robot) -> dict:
  """`{"on_drive": {joint: its [drive.hebi] table}, "on_velocity": {joint: its [drive.velocity]
  table}}` for the robot's joints whose loop runs on their drive, or whose host PID commands a
  velocity, on the realistic plant (`pidtune.robots.drives`; each key only where some joint has it):
  the metadata that says which loop the gains were simulated as, and what the HEBI file writes for
  the other loops."""
  drives = robot.load_drives()
  on = {n: h for n, h in zip(robot.names, drives.hebi) if h is not None} if drives.hebi else {}
  vel = {n: t for n, t in zip(robot.names, drives.velocity) if t is not None} if drives.velocity else {}
  return ({"on_drive": on} if on else {}) | ({"on_velocity": vel} if vel else {})


def on_velocity(gf: "GainFile") -> dict:
  """`{joint name: [drive.velocity] table}` of the file's joints whose host PID commands velocity."""
  return dict(gf.meta.get("on_velocity") or {})


def on_drive(gf: "GainFile") -> dict:
  """`{joint name: [drive.hebi] table}` of the file's joints simulated on their drive's own loop."""
  return dict(gf.meta.get("on_drive") or {})


def drive_gains(joints) -> dict:
  """`{joint name: [Kp, Ki, Kd, i_clamp, torque_limit]}`: the metadata's record of module joints'
  gains (the formats read them back from it: the ros2 file holds none, the HEBI file no clamp)."""
  return {j.name: [j.kp, j.ki, j.kd, j.i_clamp, j.torque_limit] for j in joints}


def with_law(j: JointGains, meta: dict, fields=TERM_FIELDS) -> JointGains:
  """A joint read back from a format that cannot hold every term, its `fields` (those the format
  has no key for) completed from the metadata's `law` block (what it verified)."""
  rec = (meta.get("law") or {}).get("joints", {}).get(j.name)
  if not rec:
    return j
  return dataclasses.replace(j, **{f: rec[f] for f in fields if f in rec})


def refuse_terms(gf: GainFile, fmt: str, allow=()) -> None:
  """InputError naming the first joint's term beyond the legacy PID, which the format `fmt` cannot
  hold (`allow`: the terms it carries another way)."""
  for j in gf.joints:
    bad = [t for t in j.terms_on() if t not in allow]
    if bad:
      raise InputError(f"the {fmt} format cannot hold {bad[0]} (joint {j.name}); export these gains as "
                       f"--format ros2, json or yaml, or tune without that term")


def meta_line(meta: dict) -> str:
  """The metadata as one comment-safe line (no `--`, which an XML comment may not hold)."""
  return f"{META_TAG} " + json.dumps(meta, separators=(",", ":")).replace("--", "-\\u002d")


def parse_meta(text: str, path) -> dict:
  """The metadata of a file's `pidtune-meta:` comment line; {} when it has none."""
  for line in text.splitlines():
    s = line.strip().lstrip("#").strip()
    if s.startswith("<!--"):
      s = s[4:].strip()
    if s.startswith(META_TAG):
      body = s[len(META_TAG):].strip()
      if body.endswith("-->"):
        body = body[:-3].strip()
      try:
        meta = json.loads(body)
      except json.JSONDecodeError as err:
        raise InputError(f"gain file {str(path)!r}: its {META_TAG} line is not valid JSON ({err})") from None
      if not isinstance(meta, dict):
        raise InputError(f"gain file {str(path)!r}: its {META_TAG} line is not a JSON object")
      if meta.get("version", 0) > META_VERSION:
        raise InputError(f"gain file {str(path)!r} was written by a newer pidtune (metadata version "
                         f"{meta['version']}; this one reads {META_VERSION})")
      return meta
  return {}


def summary_lines(gf: GainFile) -> list[str]:
  """Human-readable header lines (without comment markers) every format starts with."""
  m = gf.meta
  gate = m.get("gate", {})
  src = m.get("source", {})
  lines = [f"pidtune export of PID gains: robot {gf.robot}, plant {m.get('plant')}, motion {m.get('motion')}, "
           f"task {m.get('task', {}).get('name', '?')}",
           (f"from {m['origin']}" if m.get("origin") else
            "from the gains given on the command line (--gains)" if src.get("kind") == "gains" else
            f"from {src.get('kind', '?')} {src.get('path', '')} {src.get('which', '')}".rstrip()),
           f"written {m.get('written', '?')} by pidtune {m.get('pidtune', '?')}"]
  if gate:
    verdict = "PASSED" if gate.get("passed") else "FAILED"
    lines.append(f"safety gate: {verdict} on {gate.get('targets')} held-out motions and "
                 f"{gate.get('plants')} perturbed plants" + (" -- WRITTEN ANYWAY (--force)" if m.get("forced") else ""))
    lines += [f"  {c}" for c in gate.get("failed", [])]
  fb = m.get("fallback", {})
  law = m.get("law")
  if fb:  # with the term columns the gate's baseline ran with (the controller's own, at their baselines)
    from pidtune import settings as S

    cols = S.term_columns(law.get("antiwindup", "legacy"), law.get("terms") or ()) if law else ()
    lines.append("fallback (revert to these, the robot's baseline gains): "
                 + "; ".join(f"{gf.meta['joint_names'].get(n, n)} Kp={g[0]:g} Ki={g[1]:g} Kd={g[2]:g}"
                             + "".join(f" {c}={x:g}" for c, x in zip(cols, g[3:])) for n, g in fb.items()))
  if law:
    lines.append(f"controller: anti-windup {law.get('antiwindup')}; terms {', '.join(law.get('terms') or ['none'])} "
                 f"(per joint: the pidtune-meta line's law)")
  dt = m.get("ctrl_dt")
  if dt:
    lines.append(f"pidtune simulated a {1 / dt:g} Hz PID loop (ctrl_dt {dt:g} s): run the controller at that rate")
  lines.append("all metadata, machine-readable: the pidtune-meta line")
  return lines
