"""A prototype (not used by pidtune): a hand-unrolled kinematics for a hinge/slide tree (static body order, no level scan) against
MJX's smooth.kinematics, alone and inside mjx.step (patched at trace time). Thesis arm, B 1024.

Measured 2026-12-17 (2-core CPU, with a cold CI run beside it): the step 1.10x; body poses within
1.2e-7 of MJX's, qpos 1.5e-5 apart after 200 steps. The "alone" rows are not figures: with qpos held
constant over the loop its work can be hoisted or folded (the unrolled one "ran" 42x faster)."""
import os, sys, time
os.environ["XLA_FLAGS"] = "--xla_force_host_platform_device_count=1 --xla_cpu_use_fusion_emitters=false"
import jax, jax.numpy as jnp, numpy as np, mujoco
from mujoco import mjx
from mujoco.mjx._src import smooth, math, support
from pidtune.sim.rollout import Simulator
from pidtune import settings as S
sim = Simulator(S.SimSettings(plant="ideal"))
mm = sim.arm.stepped()
m, d0 = sim.mjx_model, sim.mjx_data0
HINGE, SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
assert set(mm.jnt_type.tolist()) <= {HINGE, SLIDE}

def chain_kinematics(m_, d):
  xpos, xquat, anchors, axes = [jnp.zeros(3)], [jnp.array([1.0, 0, 0, 0])], {}, {}
  for b in range(1, mm.nbody):
    p = mm.body_parentid[b]
    pos = xpos[p] + math.rotate(jnp.asarray(mm.body_pos[b]), xquat[p])
    quat = math.quat_mul(xquat[p], jnp.asarray(mm.body_quat[b]))
    for j in range(mm.body_jntadr[b], mm.body_jntadr[b] + mm.body_jntnum[b]):
      jp_, ja = jnp.asarray(mm.jnt_pos[j]), jnp.asarray(mm.jnt_axis[j])
      a = mm.jnt_qposadr[j]
      anchor = math.rotate(jp_, quat) + pos
      axis = math.rotate(ja, quat)
      anchors[j], axes[j] = anchor, axis
      if mm.jnt_type[j] == HINGE:
        quat = math.quat_mul(quat, math.axis_angle_to_quat(ja, d.qpos[a] - mm.qpos0[a]))
        pos = anchor - math.rotate(jp_, quat)
      else:
        pos = pos + axis * (d.qpos[a] - mm.qpos0[a])
    xpos.append(pos); xquat.append(quat)
  xpos, xquat = jnp.stack(xpos), jnp.stack(xquat)
  xmat = jax.vmap(math.quat_to_mat)(xquat)
  v = jax.vmap(support.local_to_global)
  xipos, ximat = v(xpos, xquat, jnp.asarray(mm.body_ipos), jnp.asarray(mm.body_iquat))
  d = d.replace(xanchor=jnp.stack([anchors[j] for j in range(mm.njnt)]), xaxis=jnp.stack([axes[j] for j in range(mm.njnt)]),
                xpos=xpos, xquat=xquat, xmat=xmat, xipos=xipos, ximat=ximat)
  if mm.nsite:
    sx, sm = v(xpos[mm.site_bodyid], xquat[mm.site_bodyid], jnp.asarray(mm.site_pos), jnp.asarray(mm.site_quat))
    d = d.replace(site_xpos=sx, site_xmat=sm)
  return d

B, T = 1024, 200
rng = np.random.default_rng(0)
qp = jnp.asarray(np.asarray(d0.qpos)[None] + 0.05 * rng.standard_normal((B, mm.nq)), jnp.float32)
ds = jax.vmap(lambda q: d0.replace(qpos=q, qvel=q * 0.1, ctrl=jnp.ones(mm.nu)))(qp)
orig = smooth.kinematics
def loop(f):
  return jax.jit(lambda ds: jax.lax.scan(lambda d, _: (jax.vmap(f)(d), None), ds, None, length=T)[0])
fns = {"mjx_kin": loop(lambda d: orig(m, d)), "chain_kin": loop(lambda d: chain_kinematics(m, d)),
       "mjx_step": loop(lambda d: mjx.step(m, d))}
for k in list(fns):
  jax.block_until_ready(fns[k](ds))
smooth.kinematics = chain_kinematics  # traced into the next program only
fns["chain_step"] = loop(lambda d: mjx.step(m, d))
jax.block_until_ready(fns["chain_step"](ds))
smooth.kinematics = orig
a, b = jax.vmap(lambda d: orig(m, d))(ds), jax.vmap(lambda d: chain_kinematics(m, d))(ds)
for f in ("xpos", "xquat", "xmat", "xanchor", "xaxis", "xipos", "ximat", "site_xpos"):
  print(f, float(jnp.max(jnp.abs(getattr(a, f) - getattr(b, f)))))
best = {k: 1e9 for k in fns}
for r in range(5):
  for k, f in fns.items():
    t = time.perf_counter(); jax.block_until_ready(f(ds)); best[k] = min(best[k], time.perf_counter() - t)
for k, v in best.items(): print(f"{k:10s} {v:.3f} s {B*T/v/1e3:7.1f} k/s")
print("kin chain/mjx speed", best["mjx_kin"] / best["chain_kin"], "step", best["mjx_step"] / best["chain_step"])
sa, sb = fns["mjx_step"](ds), fns["chain_step"](ds)
print("200 steps max |dq|", float(jnp.max(jnp.abs(sa.qpos - sb.qpos))))
