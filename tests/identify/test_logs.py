"""Logs as robots write them: the CSV reader against hand-written files, every bad log one line
before any work; the excitation motion against the robot's limits; a calibration end to end."""

import dataclasses

import numpy as np
import pytest
import yaml

from pidtune.files import InputError
from pidtune.identify import excite as X
from pidtune.identify.logs import Log, read_log, resample, write_log
from pidtune.robots.apple_arm import load_arm

DT = 0.002


@pytest.fixture(scope="module")
def arm():
  return load_arm(sim_dt=DT)


def _log(arm, T=1500, **over):
  t = DT * np.arange(T)
  q = np.stack([arm.home[1] + 0.1 * np.sin(t), arm.home[2] + 0.1 * np.sin(t)], 1)
  kw = dict(time=t, joints=("J1", "J2"), position=q, reference=q + 1e-3, effort=np.zeros_like(q))
  kw.update(over)
  return Log(**kw)


def test_a_written_log_reads_back_and_mjcf_names_are_accepted(arm, tmp_path):
  log = _log(arm)
  p = write_log(tmp_path / "a.csv", log)
  back = read_log(p, arm, DT)
  assert back.joints == ("J1", "J2")
  np.testing.assert_array_equal(back.position, log.position)
  np.testing.assert_array_equal(back.effort, log.effort)
  text = p.read_text().replace("J1.", "shoulder.").replace("J2.", "elbow.")
  (tmp_path / "m.csv").write_text(text)
  assert read_log(tmp_path / "m.csv", arm, DT).joints == ("J1", "J2")


def test_resampling_puts_an_uneven_log_on_the_pid_period(arm):
  log = _log(arm)
  t = log.time + np.r_[0.0, np.random.default_rng(0).uniform(-4e-4, 4e-4, log.time.size - 2), 0.0]
  r = resample(Log(time=t, joints=log.joints, position=log.position, reference=log.reference), DT)
  np.testing.assert_allclose(np.diff(r.time), DT)
  np.testing.assert_allclose(r.time[[0, -1]], t[[0, -1]], atol=DT)


def _bad(arm, tmp_path, text):
  p = tmp_path / "bad.csv"
  p.write_text(text)
  with pytest.raises(InputError) as e:
    read_log(p, arm, DT)
  assert "\n" not in str(e.value)
  return str(e.value)


def _csv(arm, **over):
  import io

  log = _log(arm, **over)
  out = io.StringIO()
  out.write("time," + ",".join(f"{j}.{f}" for j in log.joints for f in ("position", "reference", "effort")) + "\n")
  for k in range(log.time.size):
    out.write(",".join([repr(float(log.time[k]))] + [repr(float(getattr(log, f)[k, c])) for c in range(2)
                                               for f in ("position", "reference", "effort")]) + "\n")
  return out.getvalue()


@pytest.mark.parametrize("edit, needle", [
    (lambda s: s.replace("0.004,", "0.001,", 1), "time does not increase"),
    (lambda s: "\n".join(l for i, l in enumerate(s.splitlines()) if not 100 <= i < 110) + "\n", "a gap of"),
    (lambda s: s.replace(s.splitlines()[5].split(",")[1], "nan", 1), "NaN"),
    (lambda s: s.replace("J2.reference", "J2.velocity"), "J2 has no J2.reference"),
    (lambda s: s.replace("J1.position", "J9.position"), "'J9' is not a joint"),
    (lambda s: "\n".join(s.splitlines()[:400]) + "\n", "at least 2 s"),
    (lambda s: "", "is empty"),
])
def test_a_bad_log_is_one_line(arm, tmp_path, edit, needle):
  assert needle in _bad(arm, tmp_path, edit(_csv(arm)))


def test_degrees_are_refused_and_a_saturated_joint_is_left_out_unless_asked(arm, tmp_path):
  """Degrees: refused. A joint whose effort sits at its limit (J1 at its 16 Nm, a gripper holding
  its grip) is read, left out of the fit with one note and replayed on its logged reference; named
  in --joints it is refused in one line; a log that leaves nothing to fit is refused."""
  from types import SimpleNamespace

  from pidtune.identify.commands import _fitted
  from pidtune.identify.fit import split

  log = _log(arm)
  deg = Log(time=log.time, joints=log.joints, position=np.degrees(log.position), reference=np.degrees(log.reference))
  write_log(tmp_path / "deg.csv", deg)
  with pytest.raises(InputError, match="degrees"):
    read_log(tmp_path / "deg.csv", arm, DT)
  effort = np.zeros_like(log.position)
  effort[:, log.column("J1")] = 16.0
  sat = Log(time=log.time, joints=log.joints, position=log.position, reference=log.reference, effort=effort)
  write_log(tmp_path / "sat.csv", sat)
  read = read_log(tmp_path / "sat.csv", arm, DT)
  st = SimpleNamespace(joints=(), log=str(tmp_path / "sat.csv"))
  fit, notes = _fitted(st, arm.robot, arm, [read])
  assert fit == ["J2"] and len(notes) == 1
  assert "J1's effort sits at the drive's limit for 100 % of the log: left out of the fit" in notes[0]
  with pytest.raises(InputError, match="J1.effort sits at the drive's limit"):
    _fitted(SimpleNamespace(joints=("J1",), log=st.log), arm.robot, arm, [read])
  with pytest.raises(InputError, match="leaves no joint to fit"):
    _fitted(st, arm.robot, arm, [dataclasses.replace(read, effort=np.full_like(effort, 16.0))])
  # a whole-arm log: the rail (tuned = false) is read, left out of the fit with a note, replayed
  rail = np.full((log.time.size, 1), arm.home[arm.index("rail")])
  whole = Log(time=log.time, joints=("rail",) + log.joints, position=np.hstack([rail, log.position]),
              reference=np.hstack([rail, log.reference]))
  write_log(tmp_path / "whole.csv", whole)
  whole = read_log(tmp_path / "whole.csv", arm, DT)
  fit, notes = _fitted(st, arm.robot, arm, [whole])
  assert fit == list(log.joints) and "rail is logged but not tunable" in notes[0]
  mine, held = split(whole, fit)  # what calibrate's replay gets: the fitted joints, the rest driven
  assert mine.joints == log.joints and held.joints == ("rail",)


def test_the_excitation_stays_inside_the_limits_and_reverses(arm):
  """The moves and each joint's swept sine inside the robot file's velocity and acceleration (the
  sweep's jerk inside the drives file's fast one, the moves' inside the robot file's), at home at
  the start and the end; the sweeps one joint at a time."""
  traj = X.excitation(arm, ("J1", "J2"), DT)
  moves = X.excitation(arm, ("J1", "J2"), DT, chirps=False).q_cmd.shape[1]
  vmax, amax, jmax = arm.trajectory_limits()
  fast_jerk = arm.robot.load_drives().fast_max_jerk
  moving = []
  for j in ("J1", "J2"):
    c = arm.index(j)
    q, v = traj.q_cmd[0, :, c], traj.v_cmd[0, :, c]
    lo, hi = arm.joint_range[c]
    assert lo < q.min() < q.max() < hi and q[0] == q[-1] == arm.home[c]
    assert np.max(np.abs(v)) <= vmax[c] * (1 + 1e-6)
    assert np.max(np.abs(np.diff(v))) / DT <= amax[c] * 1.02  # sampled min-jerk: its peak, to 2 %
    np.testing.assert_allclose(np.diff(q), v[1:] * DT, atol=vmax[c] * DT * 0.05)  # v is q's rate
    assert np.sum(np.diff(np.sign(v[np.abs(v) > 1e-3])) != 0) >= 10  # speed reversals
    jerk = np.abs(np.diff(v, 2)) / DT**2
    assert jerk[:moves - 3].max() <= jmax[c] * 1.05 and jerk[moves:].max() <= fast_jerk[c] * 1.05
    moving.append(np.abs(q[moves:] - arm.home[c]) > 1e-9)
  assert not np.any(moving[0] & moving[1]) and moving[0].any() and moving[1].any()  # one sweep at a time
  others = [c for c in range(len(arm.names)) if arm.names[c] not in ("J1", "J2")]
  np.testing.assert_array_equal(traj.q_cmd[0, :, others], np.repeat(arm.home[others][:, None], traj.q_cmd.shape[1], 1))
  assert 40 < traj.duration[0] < 60


def test_the_trajectory_yaml_is_a_follow_joint_trajectory_goal(arm):
  traj = X.excitation(arm, ("J1", "J2"), DT)
  goal = yaml.safe_load(X.trajectory_yaml(arm, ("J1", "J2"), traj))
  t = goal["trajectory"]
  assert t["joint_names"] == ["shoulder", "elbow"]
  times = [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in t["points"]]
  assert np.all(np.diff(times) > 0)
  np.testing.assert_allclose(t["points"][50]["positions"], traj.q_cmd[0, 500, [1, 2]], atol=1e-6)


# --- ROS 2 bags ------------------------------------------------------------------------------

#: control_msgs' own definitions of the controller state, as in ros-controls/control_msgs
#: (msg/JointTrajectoryControllerState.msg, comments dropped): 4.8.0 (Humble) and 6.8.0.
HUMBLE_STATE = """std_msgs/Header header
string[] joint_names
trajectory_msgs/JointTrajectoryPoint reference
trajectory_msgs/JointTrajectoryPoint feedback
trajectory_msgs/JointTrajectoryPoint error
trajectory_msgs/JointTrajectoryPoint output
trajectory_msgs/JointTrajectoryPoint desired
trajectory_msgs/JointTrajectoryPoint actual
string[] multi_dof_joint_names
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_reference
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_feedback
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_error
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_output
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_desired
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_actual
"""


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_bag_reads_back_as_its_log(arm, tmp_path, storage):
  from pidtune.identify.bags import write_bag

  log = _log(arm, velocity=np.zeros((1500, 2)) + 0.5)
  bag = write_bag(tmp_path / "bag", log, arm.robot, storage)
  back = read_log(bag, arm, DT)
  assert back.joints == ("J1", "J2")
  np.testing.assert_allclose(back.time, log.time, atol=1e-9)  # nanosecond stamps
  for f in ("position", "reference", "velocity", "effort"):
    np.testing.assert_array_equal(getattr(back, f), getattr(log, f), err_msg=f)
  assert back.reference_velocity is None  # the log had none: empty arrays in the messages
  with pytest.raises(InputError, match="never overwrites"):
    write_bag(tmp_path / "bag", log, arm.robot, storage)


def test_a_humble_bag_without_definitions_is_read_with_humbles_message(arm, tmp_path):
  """A bag as Humble's rosbag2 writes it (no message definitions stored), its controller state in
  control_msgs 4.8.0's layout, written here with rosbags alone."""
  import sqlite3

  from rosbags.rosbag2 import Writer
  from rosbags.typesys import Stores, get_types_from_msg, get_typestore

  store = get_typestore(Stores.ROS2_HUMBLE)
  name = "control_msgs/msg/JointTrajectoryControllerState"
  store.register(get_types_from_msg(HUMBLE_STATE, name))
  T = store.types
  t0 = T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)
  pt = lambda p=(): T["trajectory_msgs/msg/JointTrajectoryPoint"](
      positions=np.asarray(p, float), velocities=np.empty(0), accelerations=np.empty(0), effort=np.empty(0),
      time_from_start=t0)
  md = T["trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"](transforms=[], velocities=[], accelerations=[],
                                                             time_from_start=t0)
  log = _log(arm)
  path = tmp_path / "humble"
  with Writer(path, version=8) as w:
    c = w.add_connection("/jtc/controller_state", name, typestore=store)
    for k in range(log.time.size):
      ns = 5_000_000_000 + 2_000_000 * k
      hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                     frame_id="")
      msg = T[name](header=hdr, joint_names=["shoulder", "elbow"], reference=pt(log.reference[k]),
                    feedback=pt(log.position[k]), error=pt(), output=pt(), desired=pt(log.reference[k]),
                    actual=pt(log.position[k]), multi_dof_joint_names=[], multi_dof_reference=md,
                    multi_dof_feedback=md, multi_dof_error=md, multi_dof_output=md, multi_dof_desired=md,
                    multi_dof_actual=md)
      w.write(c, ns, store.serialize_cdr(msg, name))
  db = next(path.glob("*.db3"))
  with sqlite3.connect(db) as con:
    con.execute("DELETE FROM message_definitions")  # as Humble's bags: no definitions stored
  back = read_log(path, arm, DT)
  np.testing.assert_array_equal(back.position, log.position)
  np.testing.assert_array_equal(back.reference, log.reference)
  assert back.effort is None
  back = read_log(db, arm, DT)  # the .db3 itself names its recording
  np.testing.assert_array_equal(back.position, log.position)


def test_a_bad_bag_is_one_line(arm, tmp_path):
  from rosbags.rosbag2 import Writer
  from rosbags.typesys import Stores, get_typestore

  from pidtune.identify.bags import write_bag

  store = get_typestore(Stores.ROS2_HUMBLE)
  with Writer(tmp_path / "js", version=9) as w:  # joint states only: no reference
    c = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
    w.write(c, 1, store.serialize_cdr(store.types["sensor_msgs/msg/JointState"](
        header=store.types["std_msgs/msg/Header"](stamp=store.types["builtin_interfaces/msg/Time"](sec=1, nanosec=0),
                                                  frame_id=""), name=["shoulder"], position=np.zeros(1),
        velocity=np.zeros(1), effort=np.zeros(1)), "sensor_msgs/msg/JointState"))
  garbled = write_bag(tmp_path / "g", _log(arm), arm.robot, "sqlite3")
  db = next(garbled.glob("*.db3"))
  db.write_bytes(db.read_bytes()[:3000])  # truncated
  (tmp_path / "empty").mkdir()
  for path, needle in ((tmp_path / "js", "has no control_msgs/msg/JointTrajectoryControllerState topic"),
                       (garbled, "cannot be read as a ROS 2 bag"), (tmp_path / "empty", "no metadata.yaml")):
    with pytest.raises(InputError) as e:
      read_log(path, arm, DT)
    assert needle in str(e.value) and "\n" not in str(e.value), str(e.value)
