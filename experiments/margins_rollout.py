"""The thesis arm's margins (pidtune.sim.margins) beside the nonlinear C rollout (reference.closed_loop):
a 0.02 rad step on J1 and J2 held for 4 s at home on the realistic plant, with its Coulomb
friction and without it (as the margins model the loop); the oscillation's peak-to-peak over the
last 0.6 s as a share of the step. docs/margins.md holds its output.

    python experiments/margins_rollout.py
"""
import numpy as np, mujoco, time
from pidtune import settings as S
from pidtune.robots.apple_arm import load_arm
from pidtune.sim import margins as MG
from pidtune.sim.reference import closed_loop
sim = S.SimSettings(plant="realistic")
arm = load_arm(sim_dt=sim.sim_dt)
d = mujoco.MjData(arm.model); mujoco.mj_resetDataKeyframe(arm.model, d, arm.model.key(arm.robot.home).id)
pose = d.qpos[arm.qpos_adr].copy()
J1, J2 = arm.index("J1"), arm.index("J2")
sets = [((15,0,1),(30,0,1)), ((60,0.5,5),(60,0.5,3)), ((676,0.32,47.6),(676,0.32,47.6)), ((200,0,20),(200,0,10)), ((100,0,2),(100,0,1))]
G = np.repeat(sim.pid.gain_array(arm)[None], len(sets), 0)
for b,(a,c) in enumerate(sets): G[b,J1], G[b,J2] = a, c
t=time.time(); m = MG.margins(arm, sim, G, ("J1","J2"), pose[None]); print(f"margins {time.time()-t:.1f}s")
import dataclasses
from pidtune.sim.plant import PlantParams
nominal = PlantParams.nominal_realistic(arm.model, arm.robot.load_drives(), arm)
frictionless = dataclasses.replace(nominal, friction_scale=np.zeros_like(np.asarray(nominal.friction_scale, float)))
T = 2000
qc = np.repeat(pose[None], T, 0); qc[:, [J1, J2]] += 0.02
for b in range(len(sets)):
  p2p = {}
  for name, params in (("friction", nominal), ("frictionless", frictionless)):
    out = closed_loop(arm, sim, G[b], qc, np.zeros_like(qc), params=params)
    p2p[name] = [round(float(np.ptp(qc[-300:, k] - out["q"][-300:, k]) / 0.02), 4) for k in (J1, J2)]
  print(sets[b], "phase margin", [round(float(m.phase[b, i]), 1) for i in range(2)],
        "stable", [bool(m.stable[b, i]) for i in range(2)], "oscillation / step", p2p)
