"""Logs as robots write them: the CSV reader against hand-written files, every bad log one line
before any work; the excitation motion against the robot's limits; a calibration end to end."""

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


def test_degrees_and_a_saturated_effort_are_refused(arm, tmp_path):
  log = _log(arm)
  deg = Log(time=log.time, joints=log.joints, position=np.degrees(log.position), reference=np.degrees(log.reference))
  write_log(tmp_path / "deg.csv", deg)
  with pytest.raises(InputError, match="degrees"):
    read_log(tmp_path / "deg.csv", arm, DT)
  sat = Log(time=log.time, joints=log.joints, position=log.position, reference=log.reference,
            effort=np.full_like(log.position, 16.0))
  write_log(tmp_path / "sat.csv", sat)
  with pytest.raises(InputError, match="sits at the drive's limit"):
    read_log(tmp_path / "sat.csv", arm, DT)


def test_the_excitation_stays_inside_the_limits_and_reverses(arm):
  traj = X.excitation(arm, ("J1", "J2"), DT)
  vmax, amax, _ = arm.trajectory_limits()
  for j in ("J1", "J2"):
    c = arm.index(j)
    q, v = traj.q_cmd[0, :, c], traj.v_cmd[0, :, c]
    lo, hi = arm.joint_range[c]
    assert lo < q.min() < q.max() < hi
    assert np.max(np.abs(v)) <= vmax[c] * (1 + 1e-6)
    assert np.max(np.abs(np.diff(v))) / DT <= amax[c] * 1.02  # sampled min-jerk: its peak, to 2 %
    np.testing.assert_allclose(np.diff(q), v[1:] * DT, atol=vmax[c] * DT * 0.05)  # v is q's rate
    assert np.sum(np.diff(np.sign(v[np.abs(v) > 1e-3])) != 0) >= 10  # speed reversals
  others = [c for c in range(len(arm.names)) if arm.names[c] not in ("J1", "J2")]
  np.testing.assert_array_equal(traj.q_cmd[0, :, others], np.repeat(arm.home[others][:, None], traj.q_cmd.shape[1], 1))
  assert 25 < traj.duration[0] < 45


def test_the_trajectory_yaml_is_a_follow_joint_trajectory_goal(arm):
  traj = X.excitation(arm, ("J1", "J2"), DT)
  goal = yaml.safe_load(X.trajectory_yaml(arm, ("J1", "J2"), traj))
  t = goal["trajectory"]
  assert t["joint_names"] == ["shoulder", "elbow"]
  times = [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in t["points"]]
  assert np.all(np.diff(times) > 0)
  np.testing.assert_allclose(t["points"][50]["positions"], traj.q_cmd[0, 500, [1, 2]], atol=1e-6)
