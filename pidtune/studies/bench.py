"""Benchmark stages: batched MJX closed loop against C MuJoCo on the same model and horizon.

Every figure is measured in the run that prints it; ratios are formed within one run.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from pidtune import gains as G
from pidtune import settings as S, xla
from pidtune.robots.apple_arm import constants as AA
from pidtune.problem import reward_fn as objective_of
from pidtune.sim.reference import closed_loop, rollout_closed_loop
from pidtune.sim.rollout import Simulator
from pidtune.sim.trajectory import Trajectories, plan


def peak_rss_mb() -> float:
  """This process's peak resident memory so far (VmHWM; ru_maxrss would carry the parent's
  high-water mark into a child across exec)."""
  try:
    with open("/proc/self/status") as f:
      for line in f:
        if line.startswith("VmHWM:"):
          return int(line.split()[1]) / 1024
  except OSError:
    pass
  return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


#: A benchmark stage is timed over repeated calls until it has run at least this long (s): a ratio
#: of timer-sized walls is not a figure (issue 23: the quick mode's ratios from 5-50 ms walls
#: contradicted the full run's).
MIN_STAGE_S = 0.5


def _round(fn, min_s: float) -> tuple[float, int]:
  n, t0 = 0, time.perf_counter()
  while True:
    fn()
    n += 1
    wall = time.perf_counter() - t0
    if wall >= min_s:
      return wall / n, n


def time_for(fn, min_s: float = MIN_STAGE_S) -> tuple[float, int]:
  """`(seconds per call, calls)`: `fn` after one warm-up call, repeated until `min_s` have passed."""
  fn()
  return _round(fn, min_s)


def time_call(fn, repeats: int = 1) -> float:
  """Seconds per call of `fn` after one warm-up call: the best of `repeats` rounds, each of
  repeated calls lasting at least `MIN_STAGE_S`, so every stage, quick or full, runs long enough."""
  fn()
  return min(_round(fn, MIN_STAGE_S)[0] for _ in range(repeats))


def in_alternation(calls: dict, repeats: int) -> dict:
  """`{name: (seconds per call, calls)}`: each of `calls` (warm: their first call made) timed once
  a round for at least `MIN_STAGE_S`, best of `repeats` rounds, so a load that comes and goes
  falls on every stage alike."""
  best = {k: (np.inf, 0) for k in calls}
  for _ in range(repeats):
    for k, fn in calls.items():
      best[k] = min(best[k], _round(fn, MIN_STAGE_S), key=lambda t: t[0])
  return best


def mjx_closed_loop(sim: Simulator, traj: Trajectories, batches, repeats: int = 1) -> list[dict]:
  """The MJX rollout at each total batch B (one jitted call each: `chunk_size` is raised to B)."""
  rows = []
  T = traj.q_cmd.shape[1]
  for B in batches:
    one = Simulator(dataclasses.replace(sim.sim, chunk_size=max(B, sim.sim.chunk_size)), arm=sim.full_arm,
                    weld=sim.weld)
    g = np.repeat(G.baseline()[None], B, axis=0)
    wall = time_call(lambda: one.rollout(g, traj), repeats)
    steps = B * T * sim.substeps
    rows.append({"B": B, "devices": len(sim.devices), "per_device": B // len(sim.devices),
                 "calls": -(-B // one.chunk_size), "wall_s": wall,
                 "env_steps_per_s": steps / wall, "rollouts_per_s": B / wall, "peak_rss_mb": peak_rss_mb(),
                 "welded": [n for n, _ in sim.weld], "engine": "chain" if sim.physics.chain is not None else "mjx",
                 "xla": xla.record()})
  return rows


def robot_rollouts(problem, batches, contacts_on: bool | None = None) -> list[dict]:
  """MJX throughput of a user's `Problem` (its robot, task and plant) at each batch B, the
  robot's default gains on its first motion: env-steps/s, each stage timed >= `MIN_STAGE_S`.
  `contacts_on`: with True / False, the same on a copy of the model with contacts (and the
  constraint solver) on / off, to measure what they cost."""
  import mujoco

  arm = problem.arm
  if contacts_on is not None:
    m = arm.model.__copy__()
    bits = mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    m.opt.disableflags = (m.opt.disableflags & ~bits) if contacts_on else (m.opt.disableflags | bits)
    arm = dataclasses.replace(arm, model=m)
  traj = problem.traj.take([0])
  T = int(traj.mask[0].sum())
  traj = traj.head(T)
  rows = []
  for B in batches:
    sim = Simulator(dataclasses.replace(problem.sim, chunk_size=max(B, problem.sim.chunk_size)), arm=arm)
    g = np.repeat(problem.baseline()[None], B, axis=0)
    wall, calls = time_for(lambda: sim.rollout(g, traj, problem.joints))
    steps = B * T * sim.substeps
    rows.append({"B": B, "devices": len(sim.devices), "wall_s": wall, "timed_calls": calls,
                 "env_steps_per_s": steps / wall, "rollouts_per_s": B / wall,
                 "contacts": None if contacts_on is None else contacts_on})
  return rows


def freeze_error(sim: Simulator, n_apples: int = 100) -> dict:
  """Reward of the welded training model (`Simulator(weld=...)`) against the full model, relative,
  at the thesis apple and at `n_apples` workspace apples (the multi-apple draw; 0: the thesis
  apple only), for the baseline and three gain sets across the box (one rollout batch each)."""
  from pidtune.run.presets import sample_apples

  gains = np.array([G.baseline(), [[800.0, 0.5, 5.0], [800.0, 0.2, 5.0]], [[300.0, 1.0, 20.0], [100.0, 0.0, 2.0]],
                    [[1000.0, 1.0, 100.0], [1000.0, 1.0, 45.0]]])
  out = {"gains": gains.tolist()}
  sets = [("thesis_apple", np.array([AA.THESIS_APPLE]))]
  if n_apples:
    sets.append((f"{n_apples}_workspace_apples", sample_apples(n_apples, 0)))
  for name, apples in sets:
    traj = plan(sim.arm, apples)
    weld = traj.constant_joints(sim.arm, ("J1", "J2"))
    frozen = Simulator(sim.sim, arm=sim.arm, weld=weld)
    n = len(apples)
    g = np.repeat(gains, n, axis=0)
    t = traj.take(np.tile(np.arange(n), len(gains)))
    full_r, frz_r = sim.rollout(g, t).reward, frozen.rollout(g, t).reward
    rel = np.abs(frz_r - full_r) / np.abs(full_r)
    out[name] = {"welded": [w for w, _ in weld], "median": float(np.median(rel)), "max": float(rel.max()),
                 "max_per_gain_set": rel.reshape(len(gains), n).max(1).tolist()}
  return out


def mjx_plant_params(sim: Simulator, traj: Trajectories, B: int, repeats: int = 3,
                     stages: tuple[str, ...] | None = None) -> dict:
  """Today's rollout (nominal model folded in as a constant) against the same rollout with
  `PlantParams` as vmapped arguments: nominal values (the same physics), a 0.2 kg payload (the
  model with the payload body), 1e-4 encoder noise, and the realistic plant (its drives' sensing,
  latency, lag, speed-torque line, 0.2 kg payload: `SimSettings(plant="realistic")`, nominal),
  and the payload as an extra body (`payload_body`: the model before the composite); timed in
  alternation, best of `repeats` rounds of at least `MIN_STAGE_S` each. `stages`: those names
  only (None: every one)."""
  import dataclasses

  from pidtune.sim.plant import PlantParams

  g = np.repeat(G.baseline()[None], B, axis=0)
  # the payload picked up a quarter into the horizon (a short horizon ends before the motion's own
  # grasp), so the payload stages carry it for most of the rollout
  traj = dataclasses.replace(traj, grasp=np.minimum(traj.grasp, traj.q_cmd.shape[1] // 4).astype(np.int32))
  params = PlantParams.nominal(sim.arm.model, len(sim.default_gains))
  payload = dataclasses.replace(params, payload=np.array(0.2))
  noise = dataclasses.replace(params, q_noise_std=np.full(len(sim.default_gains), 1e-4))
  calls = {"constant": lambda: sim.rollout(g, traj), "params": lambda: sim.rollout(g, traj, params=params),
           "payload": lambda: sim.rollout(g, traj, params=payload),
           "noise": lambda: sim.rollout(g, traj, params=noise)}
  real = Simulator(dataclasses.replace(sim.sim, plant="realistic"), arm=sim.full_arm)
  calls["realistic"] = lambda: real.rollout(g, traj)
  body = Simulator(sim.sim, arm=sim.full_arm)  # the payload as an extra body, as before the composite
  body.composite_payload = False
  calls["payload_body"] = lambda: body.rollout(g, traj, params=payload)
  calls = {k: fn for k, fn in calls.items() if stages is None or k in stages}
  for fn in calls.values():
    fn()  # compile
  best = {k: w for k, (w, _) in in_alternation(calls, repeats).items()}
  steps = B * traj.q_cmd.shape[1] * sim.substeps
  return {k: {"B": B, "devices": len(sim.devices), "wall_s": w, "env_steps_per_s": steps / w,
              "peak_rss_mb": peak_rss_mb()} for k, w in best.items()}


def step_levers(traj: Trajectories, B: int, repeats: int = 3) -> dict:
  """Issue 23's levers on the step, side by side at one batch B (one jitted call: `chunk_size`
  B, except the chunk stage), the baseline gains, timed in alternation (best of `repeats`
  rounds of at least `MIN_STAGE_S`): the ideal nominal model; the realistic plant as it runs; the
  realistic plant with the control loop's `lax.scan` unrolled 2x and 4x; in chunks of B / 2; and
  without its series-elastic drives (the drives' first-order lag at the same bandwidth, the
  armature back on the link: the spring joints' cost)."""
  import dataclasses

  g = np.repeat(G.baseline()[None], B, axis=0)
  traj = dataclasses.replace(traj, grasp=np.minimum(traj.grasp, traj.q_cmd.shape[1] // 4).astype(np.int32))
  base = S.SimSettings(chunk_size=B)
  sims = {"ideal": Simulator(dataclasses.replace(base, plant="ideal")),
          "realistic": Simulator(base),
          "realistic_unroll2": Simulator(dataclasses.replace(base, unroll=2)),
          "realistic_unroll4": Simulator(dataclasses.replace(base, unroll=4)),
          "realistic_chunk_half": Simulator(dataclasses.replace(base, chunk_size=max(1, B // 2)))}
  lag = Simulator(base)
  lag.drives = dataclasses.replace(lag.drives, series_elastic=np.zeros_like(lag.drives.series_elastic), hebi=())
  lag.behind_spring = None
  sims["realistic_no_spring"] = lag
  calls = {k: (lambda sim=sim: sim.rollout(g, traj)) for k, sim in sims.items()}
  rewards = {k: np.asarray(fn().reward) for k, fn in calls.items()}  # compile; the rewards as a check
  best = {k: w for k, (w, _) in in_alternation(calls, repeats).items()}
  steps = B * traj.q_cmd.shape[1]
  rows = {k: {"B": B, "devices": len(sims[k].devices), "wall_s": w, "env_steps_per_s": steps / w,
              "max_reward_change": float(np.max(np.abs(rewards[k] - rewards["realistic"]) / np.abs(rewards["realistic"])))
              if k.startswith("realistic") else None} for k, w in best.items()}
  r = lambda a, b: rows[a]["env_steps_per_s"] / rows[b]["env_steps_per_s"]
  ratios = {"realistic_vs_ideal": r("realistic", "ideal"), "unroll2_vs_1": r("realistic_unroll2", "realistic"),
            "unroll4_vs_1": r("realistic_unroll4", "realistic"), "chunk_half_vs_whole": r("realistic_chunk_half", "realistic"),
            "no_spring_vs_spring": r("realistic_no_spring", "realistic")}
  return {"stages": rows, "ratios": ratios, "steps": int(traj.q_cmd.shape[1]), "peak_rss_mb": peak_rss_mb()}


def tile_sizes(steps: int, B: int, tiles=(16, 32, 64, 128, 256, 1024), repeats: int = 3) -> dict:
  """The chain step's rollout of B rollouts in one call (`chunk_size` B) in tiles of each size of
  `tiles` per device (`pidtune.sim.device.TILE`, set while each simulator traces), against
  `mjx.step`'s untiled, in alternation: best of `repeats` rounds of at least `MIN_STAGE_S`; the
  ideal plant, the thesis apple's first `steps` control steps, the baseline gains."""
  from pidtune.sim import device as R

  traj = plan(thesis_simulator().arm, AA.THESIS_APPLE).head(steps)
  g = np.repeat(G.baseline()[None], B, axis=0)
  calls, kept = {}, R.TILE
  try:
    for t in tiles:
      R.TILE = t  # read when the rollout is traced: on this simulator's first call, below
      sim = Simulator(S.SimSettings(plant="ideal", chunk_size=B))
      sim.rollout(g, traj)
      calls[f"tile_{t}"] = lambda sim=sim: sim.rollout(g, traj)
  finally:
    R.TILE = kept
  mjx = Simulator(S.SimSettings(plant="ideal", chunk_size=B, engine="mjx"))
  calls["mjx"] = lambda: mjx.rollout(g, traj)
  calls["mjx"]()
  env_steps = B * steps
  rows = {k: {"B": B, "devices": len(mjx.devices), "wall_s": w, "calls": n, "env_steps_per_s": env_steps / w}
          for k, (w, n) in in_alternation(calls, repeats).items()}
  return {"stages": rows, "vs_mjx": {k: r["env_steps_per_s"] / rows["mjx"]["env_steps_per_s"] for k, r in rows.items()},
          "steps": steps, "xla": xla.record()}


def engines(steps: int, B: int, repeats: int = 3, full: bool = True) -> dict:
  """MJX against C MuJoCo in one process, in alternation (run it with every core as a device and
  pidtune's tuned flags: `in_subprocess`): each engine's stage once a round, best of `repeats`
  rounds of at least `MIN_STAGE_S`, so a load that comes and goes, or a machine that runs slower
  late in the run, falls on every stage alike. The ratios MJX vs C are formed from these rows only
  (the per-batch MJX rows of the report run in their own processes, at other times than the C
  stages: a drift between them would enter their quotient). At batch B, the thesis apple's first
  `steps` control steps, the baseline gains: MJX on the full model, every constant joint welded,
  the welds a run chooses, and the realistic plant (payload from a quarter in); `mujoco.rollout`
  open loop of the ideal closed loop's controls (the C ceiling), the C closed loops (one
  `Rollout` call per control step; `mujoco.batch`), the realistic plant's C closed loop and its
  model's open-loop ceiling, each on every core; the same models on pidtune's chain step (full,
  every constant joint welded, realistic). `full` False (the quick mode): without the two stages
  only the full run's figures need (MJX on the welds a run chooses, the chain step welded)."""
  from pidtune.sim.reference import batch_closed_loop, plant_setup

  n_cpu = os.cpu_count() or 1
  chunk = max(B, S.SimSettings().chunk_size)  # one jitted call per rollout batch
  sims = {k: thesis_simulator(m, chunk, engine) for k, m, engine in (
      ("mjx", "full", "mjx"), ("mjx_frozen", "all", "mjx"), ("mjx_auto_welds", "run", "mjx"),
      ("mjx_realistic", "realistic", "mjx"), ("chain", "full", "auto"), ("chain_frozen", "all", "auto"),
      ("chain_realistic", "realistic", "auto")) if full or k not in ("mjx_auto_welds", "chain_frozen")}
  assert all(s.physics.chain is not None for k, s in sims.items() if k.startswith("chain"))
  sim, real = sims["mjx"], sims["mjx_realistic"]
  traj = plan(sim.arm, AA.THESIS_APPLE).head(steps)
  traj_real = dataclasses.replace(traj, grasp=np.minimum(traj.grasp, steps // 4).astype(np.int32))
  g = np.repeat(G.baseline()[None], B, axis=0)
  calls = {k: (lambda s=s, t=(traj_real if k.endswith("realistic") else traj): s.rollout(g, t)) for k, s in sims.items()}
  controls, state = open_loop_controls(sim, traj)
  calls["mujoco_rollout"] = _open_loop(sim.arm.stepped(), controls, state, B, n_cpu)
  calls["mujoco_rollout_realistic"] = _open_loop(plant_setup(real.arm, real.sim)[0], controls, state, B, n_cpu)
  gains_all = np.repeat(sim.default_gains[None], B, axis=0)
  gains_all[:, [sim.arm.index("J1"), sim.arm.index("J2")]] = G.baseline()
  q_cmd, v_cmd = np.repeat(traj.q_cmd[:1], B, axis=0), np.repeat(traj.v_cmd[:1], B, axis=0)
  calls["c_closed_loop"] = lambda: rollout_closed_loop(sim.arm, sim.sim, gains_all, q_cmd, v_cmd, nthread=n_cpu)
  calls["mujoco_batch"] = lambda: batch_closed_loop(sim.arm, sim.sim, gains_all, q_cmd, v_cmd, nthread=n_cpu)
  calls["c_closed_loop_realistic"] = lambda: rollout_closed_loop(real.arm, real.sim, gains_all, q_cmd, v_cmd,
                                                                 nthread=n_cpu, grasp=steps // 4)
  for fn in calls.values():
    fn()  # compile (MJX), warm the pools (C)
  env_steps = B * steps * sim.substeps
  rows = {k: {"B": B, "devices": len(sims["mjx"].devices) if k in sims else None,
              "threads": None if k in sims else n_cpu, "wall_s": w, "calls": n,
              "env_steps_per_s": env_steps / w, "welded": [j for j, _ in sims[k].weld] if k in sims else []}
          for k, (w, n) in in_alternation(calls, repeats).items()}
  r = lambda a, b: rows[a]["env_steps_per_s"] / rows[b]["env_steps_per_s"] if a in rows else None
  c_best = max(("c_closed_loop", "mujoco_batch"), key=lambda k: rows[k]["env_steps_per_s"])
  ratios = {"mjx_vs_mujoco_rollout": r("mjx", "mujoco_rollout"),
            "mjx_frozen_vs_mujoco_rollout": r("mjx_frozen", "mujoco_rollout"),
            "mjx_auto_welds_vs_mujoco_rollout": r("mjx_auto_welds", "mujoco_rollout"),
            "mjx_vs_c_closed_loop": r("mjx", c_best), "mjx_frozen_vs_c_closed_loop": r("mjx_frozen", c_best),
            "rollout_closed_loop_vs_mujoco_batch": r("c_closed_loop", "mujoco_batch"),
            "realistic_mjx_vs_mujoco_rollout": r("mjx_realistic", "mujoco_rollout_realistic"),
            "realistic_mjx_vs_c_closed_loop": r("mjx_realistic", "c_closed_loop_realistic"),
            "realistic_vs_ideal": r("mjx_realistic", "mjx"),
            # pidtune's chain step (`pidtune.sim.chain`), the rollout's engine on this arm since 2026-12-18
            "chain_vs_mjx": r("chain", "mjx"), "chain_realistic_vs_mjx_realistic": r("chain_realistic", "mjx_realistic"),
            "chain_vs_mujoco_rollout": r("chain", "mujoco_rollout"), "chain_vs_c_closed_loop": r("chain", c_best),
            "chain_frozen_vs_c_closed_loop": r("chain_frozen", c_best),
            "realistic_chain_vs_mujoco_rollout": r("chain_realistic", "mujoco_rollout_realistic"),
            "realistic_chain_vs_c_closed_loop": r("chain_realistic", "c_closed_loop_realistic"),
            "realistic_vs_ideal_chain": r("chain_realistic", "chain")}
  ratios = {k: v for k, v in ratios.items() if v is not None}  # of the stages run
  return {"stages": rows, "ratios": ratios, "steps": steps, "repeats": repeats, "peak_rss_mb": peak_rss_mb(),
          "xla": xla.record()}


def _open_loop(m, controls, state, nbatch: int, threads: int):
  """A call of `mujoco.rollout` of `controls` on `m` for `nbatch` copies on `threads` threads."""
  datas = [mujoco.MjData(m) for _ in range(threads)]
  spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED
  init = np.tile(state, (nbatch, 1))
  ctrl = np.broadcast_to(controls, (nbatch,) + controls.shape)
  return lambda: mj_rollout.rollout(m, datas, init, ctrl, control_spec=spec)


def open_loop_controls(sim: Simulator, traj: Trajectories):
  """ctrl and qfrc_applied `[T, nu + nv]` of the baseline closed loop, and the initial state."""
  res = sim.rollout(G.baseline(), traj, record=S.Record(traces=True))
  controls = np.concatenate([res.traces.ctrl[0], res.traces.qfrc_applied[0]], axis=-1)
  controls = np.repeat(controls, sim.substeps, axis=0).astype(np.float64)
  m = sim.arm.stepped()
  d = mujoco.MjData(m)
  d.qpos[:], d.qvel[:] = sim.qpos0, sim.qvel0
  spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
  state = np.empty(mujoco.mj_stateSize(m, spec))
  mujoco.mj_getState(m, d, state, spec)
  return controls, state


def python_loop(sim: Simulator, traj: Trajectories) -> dict:
  gains_all = sim.default_gains.copy()
  gains_all[[sim.arm.index("J1"), sim.arm.index("J2")]] = G.baseline()
  wall, calls = _round(lambda: closed_loop(sim.arm, sim.sim, gains_all, traj.q_cmd[0], traj.v_cmd[0]), MIN_STAGE_S)
  return {"B": 1, "wall_s": wall, "calls": calls, "env_steps_per_s": traj.q_cmd.shape[1] * sim.substeps / wall,
          "peak_rss_mb": peak_rss_mb()}


def thesis_simulator(model: str = "full", chunk_size: int | None = None, engine: str = "auto") -> Simulator:
  """The simulator of the thesis apple's motion: the `full` model, `all` (every joint the motion
  never moves welded), or `run` (the welds a training run chooses, `pidtune.sim.freeze`);
  `chunk_size`: rollouts per jitted call (default `SimSettings`'); `engine`: `SimSettings.engine`
  ("auto": pidtune's chain step on this arm; "mjx": `mjx.step`)."""
  kw = {"engine": engine, **({} if chunk_size is None else {"chunk_size": chunk_size})}
  if model == "realistic":  # the realistic plant, nominal (its drives, springs, payload from the grasp on)
    return Simulator(S.SimSettings(plant="realistic", **kw))
  sim = Simulator(S.SimSettings(plant="ideal", **kw))
  if model == "full":
    return sim
  traj = plan(sim.arm, AA.THESIS_APPLE)
  if model == "all":
    weld = traj.constant_joints(sim.arm, ("J1", "J2"))
  else:
    from pidtune.sim.freeze import choose_welds

    weld = choose_welds(sim.arm, sim.sim, traj, ("J1", "J2"))[0]
  return Simulator(sim.sim, arm=sim.arm, weld=weld)


def _trainer(sim: Simulator, batch: int):
  from pidtune.tuners.a2c.train import AgentSettings, Trainer

  traj = plan(sim.full_arm, AA.THESIS_APPLE)
  trainer = Trainer(AgentSettings(batch=batch), objective_of(sim, ("J1", "J2")), np.array([AA.THESIS_APPLE]))
  return trainer, sim.traj_data(traj)


def training_rate(batch: int, updates: int, frozen: bool = False) -> dict:
  """Actor-critic updates/s at the thesis apple (whole motion), `updates` per jitted block;
  `frozen`: on the training model with the welds `single_apple.py` chooses by default."""
  from pidtune.tuners.a2c.train import schedule

  sim = thesis_simulator("run" if frozen else "full")
  trainer, data = _trainer(sim, batch)
  state = trainer.init()
  idx = schedule(1, batch, 0, updates, 0)
  wall = time_call(lambda: jax.block_until_ready(trainer.run(state, data, idx)[1].reward_mean))  # the first compiles
  return {"B": batch, "devices": len(sim.devices), "updates": updates, "wall_s": wall,
          "updates_per_s": updates / wall, "rollouts_per_s": updates * batch / wall,
          "peak_rss_mb": peak_rss_mb(), "welded": [n for n, _ in sim.weld], "xla": xla.record()}


def compile_probe(what: str, steps: int, batch: int) -> dict:
  """In this process: the first call (trace + compile or cache load + one run) of the rollout or
  of one training update."""
  sim = Simulator(S.SimSettings(plant="ideal"))
  t0 = time.perf_counter()
  if what == "rollout":
    traj = plan(sim.arm, AA.THESIS_APPLE).head(steps)
    sim.rollout(np.repeat(G.baseline()[None], batch, 0), traj)
  else:
    from pidtune.tuners.a2c.train import schedule

    trainer, data = _trainer(sim, batch)
    t0 = time.perf_counter()
    _, m = trainer.run(trainer.init(), data, schedule(1, batch, 0, 1, 0))
    jax.block_until_ready(m.reward_mean)
  return {"first_call_s": time.perf_counter() - t0, "peak_rss_mb": peak_rss_mb()}


def compile_times(steps: int, batch: int, train_batch: int, train: bool = True) -> dict:
  """Cold (empty persistent cache) and warm (same cache, new process) first-call times of the
  rollout and (`train`) of one training update."""
  out = {}
  with tempfile.TemporaryDirectory() as cache:
    env = dict(os.environ, PIDTUNE_JAX_CACHE=cache, XLA_FLAGS=xla.flags_for("", None))
    for what, b in (("rollout", batch), ("train_update", train_batch))[:2 if train else 1]:
      for kind in ("cold", "warm"):
        cmd = [sys.executable, "-m", "pidtune.studies.bench", "compile", what, str(steps), str(b)]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        total = time.perf_counter() - t0
        probe = json.loads(p.stdout.strip().splitlines()[-1])
        out[f"{what} {kind}"] = {**probe, "process_s": total, "B": b}
  return out


def script_times(quick: bool) -> dict:
  """Wall time of the experiment scripts on their default settings (`--updates 2` with `quick`),
  before (XLA's default flags, the full model: `PIDTUNE_XLA_DEFAULTS=1 ... --full-model`) and
  after (pidtune's defaults), each once in a new process with the user's compilation cache as it
  is (compiling is seconds of a minutes-long run); and the cold start of single_apple.py (an
  empty cache) to its first logged update."""
  root = Path(__file__).resolve().parents[2] / "experiments"
  if not (root / "single_apple.py").is_file():
    return {"note": f"no experiments/ beside the package ({root}); run from a source checkout"}
  out = {}
  extra = ["--updates", "2", "--log-every", "1"] if quick else []
  base = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}  # each script sets its own
  with tempfile.TemporaryDirectory() as tmp:
    for script in ("single_apple", "multi_apple"):
      for when, env_add, flags in (("before", {"PIDTUNE_XLA_DEFAULTS": "1"}, ["--full-model"]), ("after", {}, [])):
        env = base | env_add
        # the ideal plant: the speed change of issue 9 (the thesis reproduction's plant)
        cmd = [sys.executable, str(root / f"{script}.py"), "--no-progress", "--plant", "ideal", *extra, *flags]
        run_dir = Path(tmp) / f"{script}-{when}"
        t0 = time.perf_counter()
        subprocess.run(cmd + ["--run-dir", str(run_dir)], env=env, capture_output=True, check=True)
        total = time.perf_counter() - t0
        res = json.loads((run_dir / "result.json").read_text())
        out[f"{script} {when}"] = {"process_s": total, "train_s": res["wall_s"], "updates": res["updates"],
                                   "updates_per_s": res["updates"] / res["wall_s"], "batch": res["batch"]}
    env = base | {"PIDTUNE_JAX_CACHE": str(Path(tmp) / "cold")}
    run_dir = Path(tmp) / "cold-run"
    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, str(root / "single_apple.py"), "--no-progress", "--log-every", "1",
                          "--run-dir", str(run_dir)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    metrics = run_dir / "metrics.csv"
    while p.poll() is None and not (metrics.is_file() and len(metrics.read_bytes().splitlines()) >= 2):
      time.sleep(0.1)
    out["single_apple cold start to first update"] = {"process_s": time.perf_counter() - t0}
    p.kill()
    p.wait()
  return out


def in_subprocess(n_devices: int, *args, tuned: bool = True) -> object:
  """Runs `python -m pidtune.studies.bench ARGS` with `n_devices` XLA host devices and pidtune's
  tuned XLA flags (`tuned=False`: XLA's defaults); its last JSON line."""
  env = dict(os.environ, XLA_FLAGS=xla.flags_for("", n_devices, tuned))
  cmd = [sys.executable, "-m", "pidtune.studies.bench", *map(str, args)]
  p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
  return json.loads(p.stdout.strip().splitlines()[-1])


def environment() -> dict:
  import flax
  import mujoco.mjx

  return {
      "device": str(jax.devices()[0].device_kind), "platform": jax.default_backend(),
      "cpu_count": os.cpu_count(), "machine": platform.machine(), "python": platform.python_version(),
      "jax": jax.__version__, "mujoco": mujoco.__version__, "flax": flax.__version__,
  }


def _main(argv):
  from pidtune.cache import enable_compilation_cache

  enable_compilation_cache()
  if argv[0] == "compile":
    print(json.dumps(compile_probe(argv[1], int(argv[2]), int(argv[3]))))
  elif argv[0] == "train":
    print(json.dumps(training_rate(int(argv[1]), int(argv[2]), argv[3:] == ["1"])))
  elif argv[0] == "mjx":  # STEPS PER_DEVICE_BATCHES WELDS (0: none, 1: every constant joint, auto: a run's,
    # real: none, on the realistic plant, the payload from a quarter into the horizon as the C reference's)
    # [ENGINE]: SimSettings.engine, "auto" (pidtune's chain step on this arm) by default
    sim = thesis_simulator({"0": "full", "1": "all", "auto": "run", "real": "realistic"}[argv[3]],
                           engine=argv[4] if len(argv) > 4 else "auto")
    traj = plan(sim.full_arm, AA.THESIS_APPLE).head(int(argv[1]))
    if argv[3] == "real":
      traj = dataclasses.replace(traj, grasp=np.minimum(traj.grasp, traj.q_cmd.shape[1] // 4).astype(np.int32))
    n = len(sim.devices)
    print(json.dumps(mjx_closed_loop(sim, traj, [int(b) * n for b in argv[2].split(",")])))
  elif argv[0] == "engines":  # STEPS B REPEATS [quick]
    print(json.dumps(engines(int(argv[1]), int(argv[2]), int(argv[3]), full=argv[4:] != ["quick"])))
  elif argv[0] == "tiles":  # STEPS B: the chain step's tile sizes (run it with one device: `in_subprocess(1, ...)`)
    print(json.dumps(tile_sizes(int(argv[1]), int(argv[2]))))


if __name__ == "__main__":
  _main(sys.argv[1:])

