"""ROS 2 bags as logs: a rosbag2 recording (a directory with `metadata.yaml`, or its `.db3` /
`.mcap` file) read with the pure-Python `rosbags` library, no ROS install needed.

What is read, per joint of the robot (its MJCF name in the messages):
- `control_msgs/msg/JointTrajectoryControllerState` (joint_trajectory_controller's
  `~/controller_state`): `reference.positions` / `.velocities` -> reference and its velocity,
  `feedback.positions` / `.velocities` -> position and velocity (what the controller read, at the
  controller's own stamp), `output.effort` -> effort (the command sent to the drive, an effort
  interface's output).
- `sensor_msgs/msg/JointState` (`/joint_states`): position, velocity and effort where the
  controller state has none (then aligned to the reference by the header stamps).
Time is the messages' header stamp (the bag's receive time where a stamp is zero), from the
first controller state on; every field is put on the controller state's samples by linear
interpolation, and `pidtune.identify.logs.resample` then puts the log on the PID period.

A bag without its message definitions embedded (rosbag2 before Iron) is read with the Humble
typestore and control_msgs' definition of the controller state: the current one
(ros-controls/control_msgs 6.8.0, `msg/JointTrajectoryControllerState.msg`), or, where its
messages do not parse with that, Humble's (4.8.0: `desired` and `actual` besides, no
`speed_scaling_factor`); a bag that embeds its own definitions is read with those.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pidtune.files import InputError

CONTROLLER_STATE = "control_msgs/msg/JointTrajectoryControllerState"
JOINT_STATE = "sensor_msgs/msg/JointState"
_POINT = "trajectory_msgs/JointTrajectoryPoint"
_MULTI = "trajectory_msgs/MultiDOFJointTrajectoryPoint"
_HEAD = "std_msgs/Header header\nstring[] joint_names\n" + "".join(
    f"{_POINT} {f}\n" for f in ("reference", "feedback", "error", "output"))
#: control_msgs' controller state, newest first: 6.8.0 (Jazzy on), 4.8.0 (Humble).
CONTROLLER_STATE_MSGS = {
    "6.8.0": _HEAD + "string[] multi_dof_joint_names\n" + "".join(
        f"{_MULTI} multi_dof_{f}\n" for f in ("reference", "feedback", "error", "output"))
    + "float64 speed_scaling_factor\n",
    "4.8.0": _HEAD + f"{_POINT} desired\n{_POINT} actual\nstring[] multi_dof_joint_names\n" + "".join(
        f"{_MULTI} multi_dof_{f}\n" for f in ("reference", "feedback", "error", "output", "desired", "actual")),
}


def is_bag(path: Path) -> bool:
  return path.is_dir() or path.suffix in (".mcap", ".db3")


def _need_rosbags(path) -> None:
  import importlib.util

  if importlib.util.find_spec("rosbags") is None:
    raise _err(path, "is a ROS 2 bag; reading it needs the rosbags library: pip install 'pidtune[bags]'")


def typestore(version: str = "6.8.0"):
  """The Humble typestore with control_msgs' controller state (`CONTROLLER_STATE_MSGS[version]`)."""
  from rosbags.typesys import Stores, get_types_from_msg, get_typestore

  store = get_typestore(Stores.ROS2_HUMBLE)
  store.register(get_types_from_msg(CONTROLLER_STATE_MSGS[version], CONTROLLER_STATE))
  return store


def _err(path, msg) -> InputError:
  return InputError(f"log {str(path)!r}: {msg}")


def _stamp(msg, t_bag: int) -> float:
  s = msg.header.stamp
  ns = int(s.sec) * 1_000_000_000 + int(s.nanosec)
  return (ns if ns > 0 else t_bag) * 1e-9


def read_bag(path: str | Path, robot) -> dict:
  """The fields of the `pidtune.identify.logs.Log` in a ROS 2 bag (module docstring) of `robot`'s
  joints that its controller state names (`logs.read_log` makes the Log and checks it: this module
  imports no other of pidtune's identify modules); one `InputError` line for a bag that cannot be
  read or holds no usable messages."""
  path = Path(path)
  _need_rosbags(path)
  from rosbags.highlevel import AnyReader, AnyReaderError
  from rosbags.rosbag2.errors import ReaderError
  from rosbags.serde import SerdeError

  bag = path.parent if path.is_file() else path  # a .db3 / .mcap: its recording's directory
  if not (bag / "metadata.yaml").is_file():
    raise _err(path, f"is not a rosbag2 recording: no metadata.yaml in {str(bag)!r}")
  by_mjcf = {j.mjcf: j.name for j in robot.joints}
  last = list(CONTROLLER_STATE_MSGS)[-1]
  for version in CONTROLLER_STATE_MSGS:
    states, joint_states, embedded = [], [], True
    try:
      with AnyReader([bag], default_typestore=typestore(version)) as reader:
        wanted = [c for c in reader.connections if c.msgtype in (CONTROLLER_STATE, JOINT_STATE)]
        if not any(c.msgtype == CONTROLLER_STATE for c in wanted):
          topics = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections)) or "none"
          raise _err(path, f"has no {CONTROLLER_STATE} topic (joint_trajectory_controller's "
                           f"~/controller_state: the reference is read from it); its topics: {topics}")
        embedded = all(c.msgdef.data for c in wanted)
        for c, t, raw in reader.messages(connections=wanted):
          msg = reader.deserialize(raw, c.msgtype)
          (states if c.msgtype == CONTROLLER_STATE else joint_states).append((_stamp(msg, t), msg))
      break
    except InputError:
      raise
    except (ReaderError, AnyReaderError, SerdeError, OSError, ValueError, KeyError, AssertionError,
            IndexError, TypeError) as e:
      if not embedded and version != last:
        continue  # no definitions in the bag: another control_msgs version's controller state
      raise _err(path, f"cannot be read as a ROS 2 bag ({type(e).__name__}: {e})") from None
  if not states:
    raise _err(path, f"its {CONTROLLER_STATE} topic has no messages")
  states.sort(key=lambda x: x[0])
  names = list(states[0][1].joint_names)
  unknown = [n for n in names if n not in by_mjcf and n not in robot.names]
  if unknown:
    raise _err(path, f"controller state names joint(s) {', '.join(unknown)}, not of robot {robot.name!r} "
                     f"(its MJCF joints: {', '.join(by_mjcf)})")
  joints = tuple(j for j in robot.names if robot.joint(j).mjcf in names or j in names)
  cols = [names.index(robot.joint(j).mjcf if robot.joint(j).mjcf in names else j) for j in joints]
  t = np.array([s for s, _ in states])

  def field(point: str, attr: str) -> np.ndarray | None:
    rows = [np.asarray(getattr(getattr(m, point), attr), float) for _, m in states]
    if any(r.size != len(names) for r in rows):
      return None
    return np.stack(rows)[:, cols]

  position, velocity = field("feedback", "positions"), field("feedback", "velocities")
  effort = field("output", "effort")
  reference = field("reference", "positions")
  if reference is None:
    raise _err(path, f"controller state without reference positions for every joint of {', '.join(names)}")
  if joint_states and (position is None or velocity is None or effort is None):
    joint_states.sort(key=lambda x: x[0])
    tj = np.array([s for s, _ in joint_states])

    def from_js(attr):
      out = np.empty((t.size, len(joints)))
      for c, j in enumerate(joints):
        mj = robot.joint(j).mjcf
        vals = []
        for _, m in joint_states:
          n = list(m.name)
          a = np.asarray(getattr(m, attr), float)
          key = mj if mj in n else j
          if key not in n or a.size != len(n):
            return None
          vals.append(a[n.index(key)])
        out[:, c] = np.interp(t, tj, np.array(vals))
      return out

    position = position if position is not None else from_js("position")
    velocity = velocity if velocity is not None else from_js("velocity")
    effort = effort if effort is not None else from_js("effort")
  if position is None:
    raise _err(path, "has no joint positions: neither the controller state's feedback nor a "
                     f"{JOINT_STATE} topic names every joint of {', '.join(joints)}")
  return dict(time=t - t[0], joints=joints, position=position, reference=reference,
              reference_velocity=field("reference", "velocities"), velocity=velocity, effort=effort,
              source=str(path))


def write_bag(path: str | Path, log, robot, storage: str = "sqlite3") -> Path:
  """Writes `log` (a `pidtune.identify.logs.Log`) as a rosbag2 recording (`storage` "sqlite3" or "mcap") with one
  `~/controller_state` message per sample, as joint_trajectory_controller publishes it, and the
  matching `/joint_states`: the tests' fixture and a format example. Never overwrites."""
  from rosbags.rosbag2 import StoragePlugin, Writer

  path = Path(path)
  if path.exists():
    raise InputError(f"{str(path)!r} exists; pidtune never overwrites a bag")
  _need_rosbags(path)
  store = typestore()
  CS, JS = store.types[CONTROLLER_STATE], store.types[JOINT_STATE]
  Point, MDPoint = store.types["trajectory_msgs/msg/JointTrajectoryPoint"], store.types[
      "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"]
  Header, Time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
  Duration = store.types["builtin_interfaces/msg/Duration"]
  names = [robot.joint(j).mjcf for j in log.joints]
  empty = np.empty(0, float)
  zero = Duration(sec=0, nanosec=0)
  point = lambda p=empty, v=empty, e=empty: Point(positions=p, velocities=v, accelerations=empty, effort=e,
                                                  time_from_start=zero)
  md = MDPoint(transforms=[], velocities=[], accelerations=[], time_from_start=zero)
  opt = lambda a, k: empty if a is None else np.ascontiguousarray(a[k], float)  # CDR needs contiguous
  plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
  with Writer(path, version=9, storage_plugin=plugin) as w:
    cs = w.add_connection("/joint_trajectory_controller/controller_state", CONTROLLER_STATE, typestore=store)
    js = w.add_connection("/joint_states", JOINT_STATE, typestore=store)
    for k, tk in enumerate(log.time):
      ns = int(round(float(tk) * 1e9)) + 1_000_000_000  # stamps from 1 s (0 reads as "no stamp")
      hdr = Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id="")
      q, r = np.ascontiguousarray(log.position[k], float), np.ascontiguousarray(log.reference[k], float)
      msg = CS(header=hdr, joint_names=names, reference=point(r, opt(log.reference_velocity, k)),
               feedback=point(q, opt(log.velocity, k)), error=point(r - q), output=point(e=opt(log.effort, k)),
               multi_dof_joint_names=[], multi_dof_reference=md, multi_dof_feedback=md, multi_dof_error=md,
               multi_dof_output=md, speed_scaling_factor=1.0)
      w.write(cs, ns, store.serialize_cdr(msg, CONTROLLER_STATE))
      jmsg = JS(header=hdr, name=names, position=q, velocity=opt(log.velocity, k), effort=opt(log.effort, k))
      w.write(js, ns, store.serialize_cdr(jmsg, JOINT_STATE))
  return path
