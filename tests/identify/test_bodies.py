"""`calibrate` beyond the drives: the mass scale of a named body and the payload the arm carried,
each recovered from the log of a hidden plant that moved it (the other parameters at the truth,
friction fitted beside it), the calibrated drives file carrying it, and bad names refused."""

import dataclasses
import tomllib

import mujoco
import numpy as np
import pytest

from pidtune import settings as S
from pidtune.cli import main
from pidtune.identify import excite as X
from pidtune.identify.commands import calibrated_drives
from pidtune.identify.fit import Scope, calibrate, simulate_log
from pidtune.robots.apple_arm import load_arm
from pidtune.robots.drives import load_drives
from pidtune.sim.plant import PlantParams

JOINTS = ("J1", "J2")


@pytest.fixture(scope="module")
def setup():
  from pidtune.sim.rollout import Simulator

  sim = S.SimSettings(plant="realistic")
  arm = load_arm(sim_dt=sim.sim_dt)
  # 5 s of the excitation, the load carried from the first step (a log of the arm holding it)
  traj = dataclasses.replace(X.excitation(arm, JOINTS, sim.ctrl_dt).head(2500), grasp=np.zeros(1, np.int32))
  nom = Simulator(sim, arm).nominal_params()
  return sim, arm, traj, nom, arm.default_gains[[arm.index(j) for j in JOINTS]]


def _forearm(arm) -> int:
  return mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_BODY, "forearm")


def test_a_bodys_mass_scale_comes_back_and_the_drives_file_carries_it(setup, tmp_path):
  sim, arm, traj, nom, gains = setup
  ms = nom.mass_scale.copy()
  ms[_forearm(arm)] = 1.5  # hidden: the forearm 1.5x the MJCF's (an unmodelled cable and bracket)
  log = simulate_log(arm, sim, traj, JOINTS, gains, dataclasses.replace(nom, mass_scale=ms, payload=np.zeros(())), key=3)
  fit = calibrate(arm, sim, log, gains, Scope(kinds=("friction",), bodies=("forearm",)), max_iter=4)
  k = [p.name for p in fit.pars].index("forearm.mass_scale")
  # 5 %: the fit's measured error is 0.7 % (an earlier count of 3 iterations); since issue 39
  # max_iter counts every round's: 2 give 13 %, 3 6.5 %, 4 inside 5 % (measured); its 95 % interval
  # +-1.1 %; far below the nominal's 33 % error
  assert abs(fit.values[k] - 1.5) < 0.05 * 1.5
  assert fit.excited[k]
  # the source drives file with a calibrate box on J2: written back, it loads to the same box
  src = tmp_path / "source_drives.toml"
  src.write_text(open(arm.robot.drives).read().replace('name = "J2"', 'name = "J2"\ncalibrate = { damping = [0.05, 0.2] }', 1))
  text = calibrated_drives(dataclasses.replace(arm.robot, drives=src), arm, fit)
  assert "[[body]]" in text and 'name = "forearm"' in text
  # every comment of the source file is kept (tomlkit edits it in place): the numbers' sources
  comments = [ln.strip() for ln in src.read_text().splitlines() if ln.strip().startswith("#")]
  assert len(comments) > 50 and all(c in text for c in comments)
  assert text.count("# fitted: 95 %") >= 2  # the fitted numbers say so on their lines
  path = tmp_path / "drives.toml"
  path.write_text(text)
  dr = load_drives(path, arm.robot.names)
  assert dr.calibrate_bounds == {("J2", "damping"): (0.05, 0.2)}
  # the intervals perturbed plants draw from: the fit's 95 % ones (friction and the body are
  # excited and reliable kinds)
  i = {p.name: (lo, hi) for p, lo, hi in zip(fit.pars, fit.low, fit.high)}
  for name, key in (("J1.friction", ("J1", "friction")), ("forearm.mass_scale", ("forearm", "mass_scale"))):
    np.testing.assert_allclose(dr.intervals[key], i[name], rtol=1e-4)  # written to 5 digits
  assert dict(dr.body_mass_scale)["forearm"] == float(f"{fit.values[k]:.5g}")
  assert tomllib.loads(text)["body"][0]["mass_scale"] == dict(dr.body_mass_scale)["forearm"]
  p = PlantParams.nominal_realistic(arm.model, dr, arm)
  assert p.mass_scale[_forearm(arm)] == dict(dr.body_mass_scale)["forearm"]
  assert np.all(np.delete(p.mass_scale, _forearm(arm)) == 1.0)


def test_the_payload_carried_through_the_log_comes_back(setup):
  sim, arm, traj, nom, gains = setup
  assert float(nom.payload) == 0.2  # the drives file's apple: calibrate fits a factor of it
  log = simulate_log(arm, sim, traj, JOINTS, gains, dataclasses.replace(nom, payload=np.array(0.35)), key=3)
  fit = calibrate(arm, sim, log, gains, Scope(kinds=("friction",), payload=True), max_iter=3)
  k = [p.name for p in fit.pars].index("plant.payload")
  # 10 %: measured 6.9 % off (3 iterations; 5.3 % after 6); the nominal is 43 % off. It was 1.4 %
  # with the fixed 40 Hz noise high-pass replaced on 2026-12-25 by Wiener's smoother (`log_noise`),
  # under which the truth's own cost is lower (797 against 1,152; the exact noise's 211) and the
  # fit's stop is the optimiser's: it ends at cost 2,547, above the truth's (docs/plant.md, "The
  # log's noise")
  assert abs(fit.values[k] - 0.35) < 0.10 * 0.35
  text = calibrated_drives(arm.robot, arm, fit)
  assert tomllib.loads(text)["plant"]["payload"] == float(f"{fit.values[k]:.5g}")


def test_bad_bodies_are_one_line_before_any_work(tmp_path, capsys):
  log = tmp_path / "log.csv"
  log.write_text("time,J1.position,J1.reference\n" + "".join(f"{0.002 * k},0,0\n" for k in range(3000)))
  assert main(["calibrate", "--log", str(log), "--out", str(tmp_path / "o"), "--bodies", "nosuch"]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and "'nosuch' is not a body" in err[0]
  assert not (tmp_path / "o").exists()


def test_a_drives_file_scaling_an_unknown_body_is_refused(tmp_path):
  from pidtune.files import InputError
  from pidtune.problem import load_problem
  from pidtune.robots import apple_arm

  src = apple_arm.robot()
  robot_dir = tmp_path / "r"
  robot_dir.mkdir()
  (robot_dir / "drives.toml").write_text(open(src.drives).read() + '\n[[body]]\nname = "nosuch"\nmass_scale = 1.2\n')
  text = open(src.source).read()
  import re

  text = re.sub(r'(?m)^mjcf\s*=.*$', f'mjcf = "{src.mjcf}"', text, count=1)
  (robot_dir / "robot.toml").write_text(text)
  (robot_dir / "task.toml").write_text('kind = "joints"\n[[target]]\nJ1 = 0.3\n')
  with pytest.raises(InputError, match="'nosuch' is not a body of the MJCF"):
    load_problem(robot_dir / "robot.toml", task=robot_dir / "task.toml", sim=S.SimSettings(plant="realistic"))
