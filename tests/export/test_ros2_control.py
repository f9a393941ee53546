"""The ros2_control export against the joint_trajectory_controller's own parameter definition
(its key list, transcribed in pidtune/export/jtc_keys.toml with its sources), and pidtune's PID
law against the JTC's (control_toolbox's `Pid`, written out here in numpy from its source)."""

import tomllib
from pathlib import Path

import numpy as np
import pytest
import yaml

from pidtune.export import dumps, gainset, read, ros2_control
from pidtune.files import InputError
from pidtune.robots import apple_arm
from pidtune.sim import law

ROOT = Path(__file__).resolve().parents[2]
DEFINITION = tomllib.loads((ROOT / "pidtune" / "export" / "jtc_keys.toml").read_text())
#: The committed export of the thesis run (README, "Export"; docs/export/README.md says how).
THESIS_EXPORT = ROOT / "docs" / "export" / "thesis_run.ros2.yaml"
PY_TYPES = {"double": float, "string": str, "bool": bool, "string_array": list}
TUNED = {"J1": [386.910888671875, 0.5491822957992554, 52.70978927612305],
         "J2": [366.07208251953125, 0.30527380108833313, 4.857588291168213]}


@pytest.fixture(scope="module")
def arm():
  return apple_arm.robot().load()


def _gain_file(arm):
  return gainset.from_arm(arm, TUNED, {"plant": "realistic", "motion": "slow", "ctrl_dt": 0.002})


def _check_against_definition(params: dict, distro: str) -> None:
  """The test's own reading of the definition: every key declared, every value of its type."""
  d = DEFINITION[distro]
  for k, v in params.items():
    if k != "gains":
      assert k in d["top"], k
      assert isinstance(v, PY_TYPES[d["top"][k]]), (k, v)
      assert set(v) <= set(d["choices"].get(k, v)), (k, v)
  for joint, entry in params["gains"].items():
    for k, v in entry.items():
      assert k in d["gains"], f"gains.{joint}.{k} is not declared by the {distro} JTC"
      kind = d["gains"][k]
      assert isinstance(v, PY_TYPES[kind]) and not (kind == "double" and isinstance(v, bool)), (joint, k, v)
      if k in d.get("choices", {}):
        assert v in d["choices"][k], (joint, k, v)


def test_the_definition_holds_the_keys_the_issue_names():
  """The current release's per-joint keys (issue 12's list) and Humble's, as transcribed."""
  assert {"p", "i", "d", "i_clamp_max", "i_clamp_min", "u_clamp_max", "u_clamp_min", "ff_velocity_scale",
          "antiwindup_strategy"} <= set(DEFINITION["jazzy"]["gains"])
  assert {"p", "i", "d", "i_clamp", "ff_velocity_scale"} <= set(DEFINITION["humble"]["gains"])
  assert "u_clamp_max" not in DEFINITION["humble"]["gains"]


@pytest.mark.parametrize("distro", ros2_control.DISTROS)
def test_every_written_key_is_declared_by_the_controller(arm, distro):
  text = dumps(_gain_file(arm), "ros2", distro)
  doc = yaml.safe_load(text)
  params = doc["joint_trajectory_controller"]["ros__parameters"]
  _check_against_definition(params, distro)
  assert params["joints"] == arm.joint_names == list(params["gains"])
  assert params["command_interfaces"] == ["effort"]
  manager = doc["controller_manager"]["ros__parameters"]
  assert manager["update_rate"] == 500  # pidtune's 2 ms PID period
  assert manager["joint_trajectory_controller"]["type"] == DEFINITION[distro]["controller_type"]
  shoulder, elbow = params["gains"]["shoulder"], params["gains"]["elbow"]
  assert [shoulder["p"], shoulder["i"], shoulder["d"]] == TUNED["J1"]  # exact: no rounding on the way
  assert [elbow["p"], elbow["i"], elbow["d"]] == TUNED["J2"]
  a1 = arm.index("J1")
  if distro == "humble":
    assert set(shoulder) == {"p", "i", "d", "i_clamp", "ff_velocity_scale"}
    assert shoulder["i_clamp"] == arm.i_clamp[a1]
  else:
    assert (shoulder["i_clamp_max"], shoulder["i_clamp_min"]) == (arm.i_clamp[a1], -arm.i_clamp[a1])
    assert (shoulder["u_clamp_max"], shoulder["u_clamp_min"]) == (arm.torque_limit[a1], -arm.torque_limit[a1])
    assert shoulder["antiwindup_strategy"] == "legacy" and shoulder["ff_velocity_scale"] == 0.0
  rail = params["gains"]["rail"]  # an untuned joint: the robot's defaults, as simulated
  assert [rail["p"], rail["i"], rail["d"]] == list(arm.default_gains[arm.index("rail")])


def test_the_committed_thesis_run_export_passes_the_definition_and_reads_back():
  """docs/export/thesis_run.ros2.yaml, the thesis run's gains as exported: every key declared,
  read back to the gains of the run it names (the gains file's own metadata)."""
  text = THESIS_EXPORT.read_text()
  doc = yaml.safe_load(text)
  meta = gainset.parse_meta(text, THESIS_EXPORT)
  _check_against_definition(doc[meta["controller"]]["ros__parameters"], meta["ros_distro"])
  gf = read(THESIS_EXPORT)
  assert gf.tuned_names == ("J1", "J2")
  assert meta["gate"]["passed"] and not meta["forced"]
  assert set(meta["fallback"]) == {"J1", "J2"} and meta["source"]["kind"] == "run"


@pytest.mark.parametrize("bad, match", [
    ({"gains": {"shoulder": {"kp": 1.0}}}, "gains.shoulder.kp is not"),
    ({"gains": {"shoulder": {"p": "15"}}}, "must be a double"),
    ({"gains": {"shoulder": {"antiwindup_strategy": "clamp"}}}, "allows"),
    ({"command_interfaces": ["torque"], "gains": {}}, "allows"),
    ({"update_rate": 500, "gains": {}}, "is not a jazzy"),
])
def test_a_key_the_controller_does_not_declare_is_refused(bad, match):
  with pytest.raises(InputError, match=match):
    ros2_control.check_params(bad, "jazzy")


def _jtc_newest(kp, ki, kd, i_min, i_max, u_min, u_max, e, de, dt):
  """control_toolbox's Pid::compute_command with antiwindup_strategy none (rolling/kilted source):
  the command from the previous period's integral term, then the term integrates and is clamped."""
  i_term, out = 0.0, []
  for ek, dek in zip(e, de):
    out.append(min(max(kp * ek + i_term + kd * dek, u_min), u_max))
    i_term = min(max(i_term + ki * ek * dt, i_min), i_max)
  return np.array(out)


def _jtc_humble(kp, ki, kd, i_clamp, e, de, dt):
  """Humble's control_toolbox Pid (antiwindup false, as its JTC builds it): the term accumulates
  unclamped, only its contribution to the command is clamped; no output clamp."""
  i_term, out = 0.0, []
  for ek, dek in zip(e, de):
    i_term += ki * dt * ek
    out.append(kp * ek + min(max(i_term, -i_clamp), i_clamp) + kd * dek)
  return np.array(out)


def _pidtune(kp, ki, kd, i_clamp, u_max, e, de, dt):
  i, out = 0.0, []
  for ek, dek in zip(e, de):
    u, i = law.pid(np, np.array([kp, ki, kd]), law.Bounds(i_clamp, u_max), i, law.Track(0.0, 0.0, ek, dek), dt)
    out.append(float(u))
  return np.array(out)


def test_pidtune_law_is_the_jtc_law_but_one_period_of_the_integral():
  """README, "Export": with the mapping written (i_clamp_max/min = +-i_clamp, u_clamp = +-limit,
  ff 0, none), the newest JTC's command differs from pidtune's only by this period's integral
  increment Ki e dt (it integrates after computing the command), where neither saturates."""
  rng = np.random.default_rng(0)
  dt, kp, ki, kd, clamp, umax = 0.002, 386.9, 0.55, 52.7, 2.0, 16.0
  e, de = 1e-3 * rng.standard_normal(2000), 1e-2 * rng.standard_normal(2000)
  ours = _pidtune(kp, ki, kd, clamp, umax, e, de, dt)
  jtc = _jtc_newest(kp, ki, kd, -clamp, clamp, -umax, umax, e, de, dt)
  np.testing.assert_allclose(ours - jtc, ki * e * dt, rtol=0, atol=1e-12)
  assert np.abs(ours - jtc).max() < 1e-5  # Nm: the README's bound for these gains


def test_humble_winds_up_past_the_clamp_where_pidtune_does_not():
  """README, "Export": after the integral has saturated, Humble's term stays at its clamp until
  the accumulated error unwinds; pidtune's leaves it at the first error of the other sign."""
  dt, ki, clamp = 0.002, 1.0, 0.01
  e = np.concatenate([np.full(500, 0.05), np.full(20, -0.05)])  # 1 s pushing up, then back
  zero = np.zeros_like(e)
  ours = _pidtune(0.0, ki, 0.0, clamp, 1e9, e, zero, dt)
  humble = _jtc_humble(0.0, ki, 0.0, clamp, e, zero, dt)
  np.testing.assert_allclose(ours[:500], humble[:500], atol=1e-15)  # the same until the clamp matters
  assert ours[-1] < clamp and humble[-1] == clamp


@pytest.mark.parametrize("distro", ros2_control.DISTROS)
def test_the_constraints_block_is_checked_against_the_definition(distro):
  """The block the gate's tolerances become (`constraints`) passes the check; a key the controller
  does not declare, or a joint the file does not control, is refused naming it."""
  tol = {"goal_time": 0.25, "stopped_velocity_tolerance": 0.0,
         "joints": {"J1": {"trajectory": 0.06, "goal": 0.012, "grasp": 0.012}}}
  block = ros2_control.constraints(tol, {"J1": "shoulder"})
  assert block == {"stopped_velocity_tolerance": 0.0, "goal_time": 0.25, "shoulder": {"trajectory": 0.06, "goal": 0.012}}
  params = {"joints": ["shoulder"], "gains": {}, "constraints": block}
  ros2_control.check_params(params, distro)
  with pytest.raises(InputError, match="constraints.shoulder.grasp"):
    ros2_control.check_params(params | {"constraints": block | {"shoulder": {"grasp": 0.01}}}, distro)
  with pytest.raises(InputError, match="constraints.elbow"):
    ros2_control.check_params(params | {"constraints": block | {"elbow": {"goal": 0.01}}}, distro)
