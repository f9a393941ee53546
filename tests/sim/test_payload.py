"""The payload carried without a body of its own (`plant.composite_fields`): the site's body with
the apple folded in is the same rigid body as today's extra payload body, checked in C MuJoCo
(float64) on the quantities the dynamics use: the joint-space mass matrix and the bias forces
(gravity, Coriolis) at random states, and each subtree's mass and centre of mass. The MJX rollout
with it against the C reference with the body: tests/sim/test_plant.py (perturbed plants)."""

import mujoco
import numpy as np
import pytest

from pidtune.sim import plant
from pidtune.sim.plant import PlantParams, apply_mujoco, composite_fields, perturbed_model

FIELDS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_subtreemass")


@pytest.mark.parametrize("payload", [0.3, 1e-3])
def test_composite_site_body_is_the_payload_body(arm, payload):
  with_body, lay_b = perturbed_model(arm, True)
  nominal, lay_c = perturbed_model(arm, True, composite=True)
  assert nominal.nbody == arm.model.nbody and lay_c.carrier is not None
  rng = np.random.default_rng(0)
  params = PlantParams.nominal(arm.model, len(arm.names)).replace(
      payload=np.array(payload), mass_scale=rng.uniform(0.8, 1.3, arm.model.nbody))
  mb = apply_mujoco(with_body, params, lay_b)
  mc = apply_mujoco(nominal, params, lay_c)  # the payload is not in a model without its body ...
  for k, v in composite_fields(np, {k: getattr(mc, k).copy() for k in FIELDS}, payload, lay_c).items():
    getattr(mc, k)[:] = v  # ... until it is folded in
  # C skips a body's inertial frame where the MJCF made it the body's (its `body_sameframe`; the
  # gripper's is "same rotation"); MJX always composes it, so only this C copy needs the flag off
  mc.body_sameframe[lay_c.carrier[0]] = 0
  db, dc = mujoco.MjData(mb), mujoco.MjData(mc)
  names = [mc.body(i).name for i in range(mc.nbody)]
  ids_b = [mb.body(n).id for n in names]
  for _ in range(5):
    q = rng.uniform(mc.jnt_range[:, 0], mc.jnt_range[:, 1]) if mc.njnt else np.zeros(0)
    for d in (db, dc):
      d.qpos[:] = np.where(mc.jnt_limited, q, 0.3)
      d.qvel[:] = rng.normal(0, 1, mc.nv) if d is db else db.qvel
      mujoco.mj_forward(mb if d is db else mc, d)
    Mb, Mc = np.zeros((mb.nv, mb.nv)), np.zeros((mc.nv, mc.nv))
    mujoco.mj_fullM(mb, db, Mb)
    mujoco.mj_fullM(mc, dc, Mc)
    # float64 sums of the same terms in another order: 1e-12 of the matrix's scale
    np.testing.assert_allclose(Mc, Mb, rtol=0, atol=1e-12 * np.abs(Mb).max())
    np.testing.assert_allclose(dc.qfrc_bias, db.qfrc_bias, rtol=0, atol=1e-12 * np.abs(db.qfrc_bias).max())
    np.testing.assert_allclose(dc.subtree_com, db.subtree_com[ids_b], rtol=0, atol=1e-12)
  np.testing.assert_allclose(mc.body_subtreemass, mb.body_subtreemass[ids_b], rtol=1e-12)


def test_quaternion_round_trip():
  """`_mat_to_quat` inverts `_quat_to_mat` on random rotations, every pivot branch among them."""
  rng = np.random.default_rng(1)
  for q in list(rng.normal(size=(50, 4))) + [np.array([0.0, 1, 0, 0]), np.array([0.0, 0, 1, 0]), np.array([0.0, 0, 0, 1])]:
    q = q / np.linalg.norm(q) * (1 if q[0] >= 0 else -1)
    back = plant._mat_to_quat(np, plant._quat_to_mat(np, q))
    np.testing.assert_allclose(back if back @ q > 0 else -back, q, atol=1e-12)
