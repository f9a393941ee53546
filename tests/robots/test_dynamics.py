"""The model MJX steps while contacts are off (`Arm.stepped`): the arm's model without its geoms,
lights and cameras. Oracle: C MuJoCo's own step and mass matrix on the full model, which must be
reproduced bit for bit (the copy holds the same compiled numbers, so no tolerance is needed)."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from pidtune.robots import apple_arm
from pidtune.robots.arm import _without_visuals, build_arm
from pidtune.robots.robot import load_robot

THREE_LINK = Path(__file__).resolve().parent / "three_link" / "three_link.toml"


def _arms():
  thesis = apple_arm.robot()
  return {"thesis": lambda: build_arm(thesis, 0.002),
          "thesis welded": lambda: build_arm(thesis, 0.002, weld=(("rail", 0.5), ("gripper_roll", 0.0))),
          "thesis payload": lambda: build_arm(thesis, 0.002, payload=True),
          # inertia from its geoms' density, position and velocity actuators converted to motors
          "three_link": lambda: build_arm(load_robot(THREE_LINK), 0.002)}


@pytest.mark.parametrize("name", list(_arms()))
def test_the_copy_steps_as_the_full_model(name):
  arm = _arms()[name]()
  full, dyn = arm.model, arm.dynamics
  assert dyn is not None and full.ngeom > 0
  assert (dyn.ngeom, dyn.nlight, dyn.ncam) == (0, 0, 0)
  assert arm.stepped().ngeom == 0  # contacts are off in both MJCFs
  rng = np.random.default_rng(0)
  d, e = mujoco.MjData(full), mujoco.MjData(dyn)
  for m, x in ((full, d), (dyn, e)):
    mujoco.mj_resetDataKeyframe(m, x, 0)
  for _ in range(1000):
    u = rng.uniform(-0.3, 0.3, full.nu) * np.maximum(np.abs(full.actuator_ctrlrange[:, 1]), 1.0)
    d.ctrl[:] = e.ctrl[:] = u
    mujoco.mj_step(full, d)
    mujoco.mj_step(dyn, e)
  np.testing.assert_array_equal(e.qpos, d.qpos)
  np.testing.assert_array_equal(e.qvel, d.qvel)
  np.testing.assert_array_equal(e.site_xpos, d.site_xpos)
  for _ in range(3):  # the mass matrix and bias forces at random poses and velocities
    d.qpos[:] = e.qpos[:] = full.qpos0 + rng.uniform(-0.5, 0.5, full.nq)
    d.qvel[:] = e.qvel[:] = rng.uniform(-1, 1, full.nv)
    mujoco.mj_forward(full, d)
    mujoco.mj_forward(dyn, e)
    Md, Me = np.zeros((full.nv, full.nv)), np.zeros((full.nv, full.nv))
    mujoco.mj_fullM(full, d, Md)
    mujoco.mj_fullM(dyn, e, Me)
    np.testing.assert_array_equal(Me, Md)
    np.testing.assert_array_equal(e.qfrc_bias, d.qfrc_bias)


def test_contacts_on_steps_the_full_model():
  arm = build_arm(apple_arm.robot(), 0.002)
  off = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
  arm.model.opt.disableflags &= ~off  # as a robot file's contacts = true leaves an MJCF with contacts
  assert arm.stepped() is arm.model
  arm.model.opt.disableflags |= off  # what the contact probe does after the arm is built
  arm.model.opt.timestep = 0.001
  dyn = arm.stepped()
  assert dyn.ngeom == 0 and dyn.opt.disableflags == arm.model.opt.disableflags and dyn.opt.timestep == 0.001
  assert arm.dynamics.opt.timestep == 0.002  # the arm's own copy unchanged


def test_the_payload_models_options_are_the_arms():
  """The C reference's model with the payload body is compiled again from the MJCF; the options
  pidtune changed in the arm's model since (the contact probe's) carry over."""
  from pidtune.sim.plant import perturbed_model

  arm = build_arm(apple_arm.robot(), 0.002)
  arm.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EQUALITY)
  pm, _ = perturbed_model(arm, payload=True)
  assert pm.nbody == arm.model.nbody + 1 and pm.opt.disableflags == arm.model.opt.disableflags


XML = """<mujoco>
  <option {option}><flag contact="disable"/></option>
  <worldbody>
    <light pos="0 0 2"/>
    <body name="link">
      <joint name="j" axis="0 1 0"/>
      <geom name="g" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
      {body}
    </body>
  </worldbody>
  <actuator><motor joint="j" ctrlrange="-1 1"/></actuator>
  {sensor}
</mujoco>"""


@pytest.mark.parametrize("body, sensor, option, kept", [
    ("", "", "", True),
    ("", '<sensor><framepos objtype="geom" objname="g"/></sensor>', "", False),  # a sensor reads a geom
    ('<body pos="0.3 0 0"><joint axis="0 1 0"/><geom size="0.02"/></body>', "", "", False),  # an unnamed body
    ("", "", 'density="1.2"', False),  # a fluid: its forces may come from the geoms' shapes
])
def test_a_model_that_needs_its_geoms_keeps_them(tmp_path, body, sensor, option, kept):
  path = tmp_path / "m.xml"
  path.write_text(XML.format(body=body, sensor=sensor, option=option))
  model = mujoco.MjModel.from_xml_path(str(path))
  dyn = _without_visuals(path, lambda spec: None, model)
  assert (dyn is not None) == kept
  if kept:
    assert dyn.ngeom == 0 and dyn.nlight == 0
    np.testing.assert_array_equal(dyn.body_inertia, model.body_inertia)
