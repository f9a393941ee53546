"""The classical route (`--tuner relay`): a relay-feedback experiment per joint, then a tuning rule.

Astrom and Hagglund (1984; "PID Controllers: Theory, Design, and Tuning", 2nd ed., 1995, sec.
2.7 and 6.2): with the joint's PID replaced by a relay of amplitude d and hysteresis eps, a loop
with enough phase lag settles into a limit cycle of period P_u and amplitude a; the describing
function of the relay gives the ultimate gain

    K_u = 4 d / (pi sqrt(a^2 - eps^2)),

and a rule maps (K_u, P_u) to gains with Ki = Kp / Ti, Kd = Kp Td (pidtune's parallel form):

    rule                      Kp / K_u    Ti / P_u    Td / P_u
    zn (Ziegler-Nichols 1942)   0.6         0.5        0.125
    tl (Tyreus-Luyben 1992)     1/2.2       2.2        1/6.3
    zn-no-overshoot             0.2         0.5        1/3

In simulation, per tuned joint: the arm moves to the task's first target under the baseline
gains, holds there for `HOLD_S`, and during the hold that joint alone runs the relay (the others
keep their baseline PID). The oscillation is read from the *measured* position the PID would see
(the realistic plant's encoder, with its delay), as on a real drive; its last half is analysed.
Numbers: d is `AMPLITUDE` of the joint's torque limit (a test should stay small: a few mrad of
motion); eps is `HYSTERESIS_COUNTS` encoder counts on the realistic plant (its noise is one
count, so the relay does not switch on noise), 1e-5 rad on the ideal plant (no noise).

A loop with little phase lag (the ideal plant: a torque source on an inertia, no delay) cycles at
a few control periods with a tiny amplitude, so K_u and the rules' gains are huge: they are
clipped to the gain box and the clipping is reported. The cost: one rollout per joint.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
from flax import struct

from pidtune import gains as G, settings as S
from pidtune.sim import law
from pidtune.tuners.base import AskTell, BestSoFar


@struct.dataclass
class RelayTest:
  """A relay-feedback experiment (Astrom-Hagglund) inside a rollout, per joint `[J_all]` of the
  simulator's arm: where `mask`, from the motion's grasp step (the arrival at the target) to step
  `stop`, the joint's PID is replaced by the relay u = +-amplitude on the sign of the measured
  error, switching only past +-hysteresis (rad or m). Run as the rollout's `Hook` (`relay_law`)."""

  mask: jnp.ndarray  # [J] bool
  amplitude: jnp.ndarray  # [J] Nm or N
  hysteresis: jnp.ndarray  # [J]
  stop: jnp.ndarray  # () step


def relay_law(test: RelayTest, grasp, k, e, u, r_prev):
  """The relay in place of the PID where the test is on (`Hook.fn`): `(u, relay output)`."""
  on = test.mask & (k >= grasp) & (k < test.stop)
  r = law.relay(jnp, e, test.hysteresis, r_prev)
  return jnp.where(on, test.amplitude * r, u), jnp.where(on, r, r_prev)


#: Kp / K_u, Ti / P_u, Td / P_u of each rule (see the module docstring).
RULES = {"zn": (0.6, 0.5, 0.125), "tl": (1 / 2.2, 2.2, 1 / 6.3), "zn-no-overshoot": (0.2, 0.5, 1 / 3)}
#: The relay's amplitude, as a fraction of the joint's torque limit.
AMPLITUDE = 0.1
#: The hysteresis in encoder counts (realistic plant).
HYSTERESIS_COUNTS = 3
#: The hysteresis without an encoder (ideal plant), rad or m.
HYSTERESIS_IDEAL = 1e-5
#: How long each joint runs the relay at the target (s).
HOLD_S = 3.0


def ultimate(y: np.ndarray, dt: float, amplitude: float, hysteresis: float) -> tuple[float, float, float]:
  """`(K_u, P_u, a)` from a sustained relay oscillation `y [T]` (the measured output, sampled
  every dt): the period from the mean interval between upward crossings of its mean, the
  amplitude as half its peak-to-peak. Raises ValueError if it does not oscillate."""
  y = np.asarray(y, np.float64)
  c = y - y.mean()
  up = np.flatnonzero((c[:-1] < 0) & (c[1:] >= 0))
  if len(up) < 3:
    raise ValueError(f"no sustained oscillation: {len(up)} upward crossings in {len(y) * dt:.2f} s")
  t = (up + c[up] / (c[up] - c[up + 1])) * dt  # interpolated crossing times
  period = float(np.mean(np.diff(t)))
  a = float((y.max() - y.min()) / 2)
  ku = 4 * amplitude / (np.pi * np.sqrt(a * a - hysteresis * hysteresis)) if a > hysteresis else 4 * amplitude / (np.pi * a)
  return float(ku), period, a


def rule_gains(ku: float, pu: float, rule: str) -> np.ndarray:
  """`[Kp, Ki, Kd]` of a rule (`RULES`) in pidtune's parallel form."""
  if rule not in RULES:
    raise ValueError(f"unknown relay rule {rule!r}; rules: {', '.join(RULES)}")
  kp_r, ti_r, td_r = RULES[rule]
  kp = kp_r * ku
  return np.array([kp, kp / (ti_r * pu), kp * td_r * pu])


def experiment(sim, traj_settings, target_traj_fn, joints, rule: str = "tl") -> dict:
  """Runs the relay experiment for every tuned joint on `sim`'s nominal plant and returns
  `{"gains": [J, 3] clipped to the box, "raw": [J, 3], "clipped": [[bool] * 3] * J, "ku", "pu",
  "amplitude", "rollouts"}`. `target_traj_fn(traj_settings)` plans the motion to the target with
  those timing settings (the hold is set here)."""
  from pidtune.sim.rollout import Hook

  joints = G.check_joints(joints, sim.arm)
  on = [j for j in joints if sim.realistic and sim.drives.on_drive[sim.full_arm.index(j)]]
  if on:
    raise ValueError(f"the relay experiment switches the host's command, but the loop of {', '.join(on)} "
                     f"runs on the drive (the drives file's [drive.hebi]): "
                     f"run it on the ideal plant, or on joints the host's PID drives")
  traj = target_traj_fn(dataclasses.replace(traj_settings, grasp_time=HOLD_S)).take([0])
  dt = sim.sim.ctrl_dt
  base = G.baseline(joints, sim.sim.pid, sim.arm, sim.sim.term_columns)
  J_all, n = len(sim.arm.names), len(joints)
  cols = [sim.arm.index(j) for j in joints]
  lsb = sim.drives.lsb()[sim.cols] if sim.realistic else None
  grasp, hold = int(traj.grasp[0]), int(round(HOLD_S / dt))
  mask = np.zeros((n, J_all), bool)
  amp, eps = np.zeros((n, J_all)), np.zeros((n, J_all))
  for i, c in enumerate(cols):
    mask[i, c] = True
    amp[i, c] = AMPLITUDE * sim.arm.torque_limit[c]
    eps[i, c] = HYSTERESIS_COUNTS * lsb[c] if lsb is not None else HYSTERESIS_IDEAL
  test = RelayTest(mask=mask, amplitude=amp, hysteresis=eps, stop=np.full(n, grasp + hold))
  res = sim.rollout(np.repeat(base[None], n, axis=0), traj, joints, hook=Hook(test, relay_law),
                    record=S.Record(traces=True))
  out = {"rule": rule, "ku": [], "pu": [], "amplitude": [], "raw": [], "rollouts": n, "relay_s": HOLD_S}
  for i, c in enumerate(cols):
    y = res.traces.q[i, grasp + hold // 2: grasp + hold, c]
    ku, pu, a = ultimate(y, dt, amp[i, c], eps[i, c])
    out["ku"].append(ku)
    out["pu"].append(pu)
    out["amplitude"].append(a)
    out["raw"].append(rule_gains(ku, pu, rule).tolist())
  low, high = G.bounds(joints, sim.arm)
  raw = np.array(out["raw"])
  out["gains"] = np.clip(raw, low, high).tolist()
  out["clipped"] = ((raw < low) | (raw > high)).tolist()
  return out


@struct.dataclass
class RelayState:
  best: BestSoFar
  key: object
  step: jnp.ndarray
  plant_key: object = None  # set by AskTell.init


class RelayTuner(AskTell):
  """The relay experiment's gain set behind the tuner interface: it is fixed before the first
  update (`experiment`), and every update scores it on the batch's motions (so a run directory
  records its reward; one update is all it needs)."""

  name = "relay"

  @classmethod
  def create(cls, setup):
    """Runs the experiment at the problem's first motion (holding `grasp_time` there), on the
    problem's full model, with the run's rule; then the tuner that scores its gains."""
    import dataclasses

    from pidtune.sim.trajectory import plan_task

    problem, cfg = setup.problem, setup.cfg
    first = dataclasses.replace(problem.task.take([0]), holds=None)
    report = experiment(problem.simulator, cfg.traj, lambda ts: plan_task(problem.arm, first, ts, cfg.sim.ctrl_dt),
                        problem.joints, cfg.relay_rule)
    return cls(*setup.box_args(), report=report, terms=problem.baseline()[:, 3:])

  def __init__(self, joints, batch: int, reward_fn, low, high, seed: int = 0, report: dict | None = None,
               terms=None):
    """`terms` `[J, G - 3]`: the controller terms' columns beside the rule's Kp, Ki, Kd (the
    robot's baselines: a relay rule gives no feed-forward or filter)."""
    super().__init__(joints, batch, reward_fn, low, high, seed)
    self.report = report
    g = np.asarray(report["gains"], np.float64)
    self.gains = jnp.asarray(g if terms is None else np.concatenate([g, terms], axis=1), jnp.float32)

  def init_tuner(self, key) -> RelayState:
    return RelayState(best=BestSoFar(gains=self.gains, reward=jnp.array(-jnp.inf, jnp.float32)),
                      key=key, step=jnp.array(0))

  def ask(self, state):
    return jnp.broadcast_to(self.gains, (self.batch,) + self.gains.shape), state

  def tell(self, state, gains, reward, crashed):
    return state

  def summary(self, state) -> dict:
    return {**super().summary(state), "relay": self.report}
