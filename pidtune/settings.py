"""pidtune's settings. A robot's own numbers (joints, gain ranges, default gains, clamps, limits)
are in its description file; the thesis' task constants beside its arm
(`pidtune/robots/apple_arm/constants.py`).

Settings are frozen dataclasses: pass a modified copy (``dataclasses.replace``), never mutate.
"""

from __future__ import annotations

import dataclasses

import numpy as np


def is_int(v) -> bool:
  """An integer setting (a Python or numpy int, not a bool)."""
  return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def is_number(v) -> bool:
  """A finite real setting (a Python int or float, not a bool)."""
  return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))

GAIN_NAMES = ("Kp", "Ki", "Kd")
#: The anti-windup strategies of control_toolbox's `Pid` (`pidtune.sim.law.pid`): "legacy" the
#: clamped integral of ros_control and Jazzy's JTC default (pidtune's law before these terms);
#: the other three as Kilted / Rolling compute them.
ANTIWINDUP = ("legacy", "none", "back_calculation", "conditional_integration")
#: The controller terms beyond the PID that `SimSettings.terms` may switch on for the tuned joints:
#: the JTC's velocity feed-forward, pidtune's first-order filter on the derivative's velocity, and
#: gravity compensation at the commanded pose (`pidtune.sim.law`).
#: `velocity_loop` / `effort_loop` tune a drive's own inner loops beside its position gains (a
#: `[drive.hebi]` joint's velocity and effort PIDs; `--loops position velocity effort`): the columns
#: `LOOP_COLUMNS` names, on joints whose loop runs on their drive only.
TERMS = ("ff_velocity_scale", "derivative_cutoff", "gravity", "velocity_loop", "effort_loop")
#: A HEBI module's loops (`pidtune.robots.drives.HEBI_LOOPS`): position (the gain row's Kp, Ki, Kd),
#: and the inner ones a tuner may add, each the gains HEBI's own kit files set (hebi-python-examples
#: kits/arms/config/gains, commit 27449543: in all 21 files velocity ki, kd and effort ki are 0, so
#: they stay at the drives file's value): velocity kp; effort kp and kd.
LOOPS = ("position", "velocity", "effort")
#: Each inner-loop gain column as the `(loop, field)` of the module's gains it sets (the HEBI file's
#: section and field): the one map every layer reads.
LOOP_FIELDS = {"velocity_kp": ("velocity", "kp"), "effort_kp": ("effort", "kp"), "effort_kd": ("effort", "kd")}
LOOP_COLUMNS = {f"{lp}_loop": tuple(c for c, (loop, _) in LOOP_FIELDS.items() if loop == lp) for lp in LOOPS[1:]}
#: The gain columns after Kp, Ki, Kd, in this order, each present when its term is on (the
#: tracking time constant with `antiwindup = "back_calculation"`); gravity has no column.
TERM_COLUMNS = ("ff_velocity_scale", "tracking_time_constant", "derivative_cutoff", "velocity_kp", "effort_kp",
                "effort_kd")


def loop_terms(loops) -> tuple[str, ...]:
  """The terms of `--loops` (position is the gain row itself): ("velocity_loop", ...)."""
  bad = [lp for lp in loops if lp not in LOOPS]
  if bad:
    raise ValueError(f"--loops must name loops of {', '.join(LOOPS)}, got {', '.join(bad)}")
  return tuple(f"{lp}_loop" for lp in LOOPS[1:] if lp in loops)


def term_columns(antiwindup: str = "legacy", terms=()) -> tuple[str, ...]:
  """The extra gain columns of a controller (see `TERM_COLUMNS`)."""
  on = set(terms) | ({"tracking_time_constant"} if antiwindup == "back_calculation" else set())
  on |= {c for t in terms for c in LOOP_COLUMNS.get(t, ())}
  return tuple(c for c in TERM_COLUMNS if c in on)


def gain_names(antiwindup: str = "legacy", terms=()) -> tuple[str, ...]:
  """The columns of a tuned joint's gain row: Kp, Ki, Kd and the controller's extra terms."""
  return GAIN_NAMES + term_columns(antiwindup, terms)


@dataclasses.dataclass(frozen=True)
class PIDDefaults:
  """Overrides of the robot description's default gains and integral clamps, by joint name:
  `gains=(("wrist", (30.0, 0.5, 0.2)),)`. Empty: the description's own (for the thesis arm,
  `pidtune/robots/apple_arm/robot.toml`). Units as in `pidtune.sim.law`."""

  gains: tuple[tuple[str, tuple[float, float, float]], ...] = ()
  #: |Ki * integral| <= clamp (anti-windup, ros_control's i_clamp), per joint in N or Nm.
  i_clamp: tuple[tuple[str, float], ...] = ()

  def gain_array(self, arm) -> np.ndarray:
    """`[J_all, 3]` in the robot's joint order."""
    return self._overridden(arm, arm.default_gains, self.gains)

  def clamp_array(self, arm) -> np.ndarray:
    """`[J_all]` in the robot's joint order."""
    return self._overridden(arm, arm.i_clamp, self.i_clamp)

  def _overridden(self, arm, base: np.ndarray, overrides) -> np.ndarray:
    for n, _ in (*self.gains, *self.i_clamp):
      if n not in arm.names:
        raise ValueError(f"PID default for unknown joint {n!r}; known joints: {', '.join(arm.names)}")
    out = base.copy()
    for n, v in overrides:
      out[arm.index(n)] = v
    return out


@dataclasses.dataclass(frozen=True)
class TrajectorySettings:
  """The motion's timing, and Ruckig limits per controlled joint (the robot's joint order) that
  override the robot description's (None: the description's; for the thesis arm see
  `pidtune/robots/apple_arm/robot.toml`)."""

  max_velocity: tuple[float, ...] | None = None  # m/s or rad/s
  max_acceleration: tuple[float, ...] | None = None  # m/s^2 or rad/s^2
  max_jerk: tuple[float, ...] | None = None  # m/s^3 or rad/s^3
  grasp_time: float = 0.5  # s, hold at the apple
  settle_time: float = 0.0  # s, extra hold at home after the return (part of the reward window)
  #: "slow": the robot description's limits (the thesis' "heavier limits"); "fast": its drives
  #: file's `fast_*` limits, near the actuators' datasheet speeds. Explicit limits above win.
  motion: str = "slow"


PLANTS = ("ideal", "realistic")
ENGINES = ("auto", "mjx")
MOTIONS = ("slow", "fast")


@dataclasses.dataclass(frozen=True)
class Perturbations:
  """How far perturbed plants stray from the nominal one (domain randomisation in training and
  sweeps, and the robustness report): each body's mass and inertia x U[1 - mass, 1 + mass],
  each joint's Coulomb friction x log-uniform over `friction`, the payload U[`payload`] kg (None:
  the drives file's range), the sensor delay + an integer in [-latency, latency] control periods
  (realistic plant), and a fresh noise key per rollout."""

  mass: float = 0.2
  friction: tuple[float, float] = (0.5, 2.0)
  payload: tuple[float, float] | None = None
  latency: int = 1

  def validate(self) -> None:
    if not (isinstance(self.mass, (int, float)) and 0 <= self.mass < 1):
      raise ValueError(f"perturbed mass must be a fraction in [0, 1), got {self.mass!r}")
    lo, hi = self.friction
    if not (0 < lo <= hi and np.isfinite(hi)):
      raise ValueError(f"perturbed friction must be 0 < low <= high, got {self.friction!r}")
    if self.payload is not None and not (0 <= self.payload[0] <= self.payload[1] and np.isfinite(self.payload[1])):
      raise ValueError(f"perturbed payload must be 0 <= low <= high kg, got {self.payload!r}")
    if not isinstance(self.latency, int) or isinstance(self.latency, bool) or self.latency < 0:
      raise ValueError(f"perturbed latency must be an integer >= 0 (control periods), got {self.latency!r}")


OBJECTIVES = ("mean", "p5", "constrained")
#: The constrained objective's plants per candidate, at least (common random numbers; issue 21).
MIN_CONSTRAINED_SAMPLES = 4
#: s the gated (and the constrained objective's) motions hold at home after the return: the
#: settle window the goal must be held over, from `GateLimits.goal_time` on (`pidtune export
#: --gate-settle`'s default; `pidtune tune`'s hold).
GATE_SETTLE = 0.5
#: s, the gate's goal time where neither `--goal-time` nor the robot file gives one (`GateLimits`)
GOAL_TIME = 0.25


def check_scoring(randomize: bool, plant_samples, objective: str) -> None:
  """How a gain set is scored on perturbed plants (training, sweeps): ValueError naming the bad
  setting. `plant_samples` > 1 scores each gain set on that many plants, so it needs them; the
  constrained objective (the gate's figures as constraints) needs at least
  `MIN_CONSTRAINED_SAMPLES` of them."""
  if not isinstance(plant_samples, (int, np.integer)) or isinstance(plant_samples, bool) or plant_samples < 1:
    raise ValueError(f"plant_samples must be an integer >= 1, got {plant_samples!r}")
  if plant_samples > 1 and not randomize:
    raise ValueError("plant_samples > 1 scores each gain set on several perturbed plants: it needs randomize")
  if objective not in OBJECTIVES:
    raise ValueError(f"objective must be {' or '.join(OBJECTIVES)}, got {objective!r}")
  if objective == "constrained" and (not randomize or plant_samples < MIN_CONSTRAINED_SAMPLES):
    raise ValueError(f"the constrained objective scores every candidate on the same perturbed plants: it needs "
                     f"randomize and plant_samples >= {MIN_CONSTRAINED_SAMPLES}, got "
                     f"{'randomize' if randomize else 'no randomize'} and {plant_samples}")


@dataclasses.dataclass(frozen=True)
class Record:
  """What `Simulator.rollout` returns beyond the reward: the per-step `traces` (memory grows as
  B * T), each tuned joint's peak torque and time at the torque bound (`metrics`), and, with
  `gate` the goal time (s) of the gate's settle window, the gate's figures
  (`RolloutResult.figures`, `pidtune.sim.feasibility`)."""

  traces: bool = False
  metrics: bool = False
  gate: float | None = None


@dataclasses.dataclass(frozen=True)
class SimSettings:
  """Physics, control and crash settings of a rollout. `plant`: "realistic" (the robot's drives:
  encoder, latency, torque lag, speed-torque line, payload; `pidtune.sim.law`) or "ideal" (a
  perfect sensor and a torque source, as the thesis' Gazebo plant; the thesis reproduction)."""

  sim_dt: float = 0.002  # s, physics step (written into the model's opt.timestep)
  ctrl_dt: float = 0.002  # s, PID period; a multiple of sim_dt
  friction_velocity: float = 0.01  # rad/s or m/s, v_s of the smooth Coulomb law tanh(v / v_s)
  crash_error: float = 0.5  # rad or m; |q_cmd - q| above this on any controlled joint is a crash
  crash_reward: float = -3.0  # thesis 5.2.1
  chunk_size: int = 1024  # rollouts per jitted call; bounds memory for any batch
  unroll: int = 1  # lax.scan unroll of the control loop
  #: what steps the physics: "mjx" `mjx.step` (the default); "auto" pidtune's own step for a
  #: contact-free tree of hinges and slides (`pidtune.sim.chain`, the same equations as MuJoCo's
  #: Euler step) where the model is one, else `mjx.step`. Decided by measurement (docs/benchmark.md,
  #: "The engine"): on the main job, three whole-process runs each in alternation, the chain step
  #: bought 1.08x (median; the rule: MJX unless it buys >= 1.3x), so it is opt-in.
  engine: str = "mjx"
  pid: PIDDefaults = PIDDefaults()
  plant: str = "realistic"
  #: kg at the grasp site from the grasp on, the nominal plant's apple; None: the drives file's
  #: (0.2 kg for the thesis arm) on the realistic plant, none on the ideal one.
  payload: float | None = None
  #: The tuned joints' controller beyond Kp, Ki, Kd (`pidtune.sim.law.pid`): the integral's
  #: anti-windup strategy (`ANTIWINDUP`) and the extra terms switched on (`TERMS`); each tuned
  #: term is one more gain column (`gain_names`). The joints held by their defaults keep "legacy".
  antiwindup: str = "legacy"
  terms: tuple[str, ...] = ()

  @property
  def gain_names(self) -> tuple[str, ...]:
    return gain_names(self.antiwindup, self.terms)

  @property
  def term_columns(self) -> tuple[str, ...]:
    """The gain columns after Kd (`term_columns`)."""
    return term_columns(self.antiwindup, self.terms)

  def validate(self) -> None:
    """Raises ValueError naming the first bad setting (before any model is built)."""
    if self.antiwindup not in ANTIWINDUP:
      raise ValueError(f"antiwindup must be one of {', '.join(ANTIWINDUP)}, got {self.antiwindup!r}")
    bad = [t for t in self.terms if t not in TERMS]
    if bad or len(set(self.terms)) != len(self.terms):
      raise ValueError(f"controller terms must be distinct names of {', '.join(TERMS)}, got {', '.join(self.terms)}")
    for name in ("sim_dt", "ctrl_dt", "friction_velocity", "crash_error"):
      v = getattr(self, name)
      if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a finite number > 0 (seconds, or rad / m), got {v!r}")
    if not np.isfinite(self.crash_reward):
      raise ValueError(f"crash_reward must be finite, got {self.crash_reward!r}")
    for name in ("chunk_size", "unroll"):
      v = getattr(self, name)
      if not isinstance(v, int) or isinstance(v, bool) or v < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    if self.payload is not None and not (isinstance(self.payload, (int, float)) and np.isfinite(self.payload)
                                         and self.payload >= 0):
      raise ValueError(f"payload must be a mass >= 0 in kg, got {self.payload!r}")
    if self.plant not in PLANTS:
      raise ValueError(f"plant must be one of {', '.join(PLANTS)}, got {self.plant!r}")
    if self.engine not in ENGINES:
      raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {self.engine!r}")
    self._substeps()  # the ctrl_dt / sim_dt pair

  @property
  def substeps(self) -> int:
    """Physics steps per control step (`ctrl_dt / sim_dt`, checked)."""
    return self._substeps()

  def _substeps(self) -> int:
    if not (self.sim_dt > 0 and self.ctrl_dt > 0):
      raise ValueError(f"sim_dt={self.sim_dt} and ctrl_dt={self.ctrl_dt} must be > 0")
    n = round(self.ctrl_dt / self.sim_dt)
    if n < 1 or abs(n * self.sim_dt - self.ctrl_dt) > 1e-9:
      raise ValueError(
          f"ctrl_dt={self.ctrl_dt} must be a positive multiple of sim_dt={self.sim_dt}"
      )
    return n


@dataclasses.dataclass(frozen=True)
class GateLimits:
  """The safety gate's limits (`pidtune export`; `pidtune.export.gate`): a gain set is written
  only if, over every held-out motion on the nominal plant and every perturbed plant, it stays
  within all of them. The defaults, each with its reason (thesis arm: 1.0 m stretched):

  * `max_crash_rate` 0: a crash is a joint out of its range or an error above `crash_error`; on
    the robot that is a collision or a fault stop, so none is allowed.
  * `worst_error_ratio` 1: the set's worst reward (integral |e| dt, any motion, any plant) may be
    at most this times the fallback's (the baseline gains', same motions and plants): a set that
    fails worse than the gains one would revert to is no improvement to hand over.
  * `max_peak_torque` 1: peak |torque| as a fraction of the joint's torque limit (a series-elastic
    drive on the realistic plant: of its peak torque, since the link feels the spring, which the
    command's clip does not bound). The PID's output is clipped at the limit, so on a stiff drive
    the default only reports; set e.g. 0.8 to keep a torque reserve.
  * `max_saturation` 0.10: fraction of a motion a tuned joint spends at its torque bound. At the
    bound the loop is open (the gains no longer shape the response); beyond a tenth of the motion
    the tracking figures describe the drive's limit rather than the gains.
  * overshoot: how far a tuned joint passes a commanded rest position in the direction it came
    from, against the joint's goal tolerance (below): more would push the apple or the branch.

  The rest are the controller's own terms, below."""

  max_crash_rate: float = 0.0
  worst_error_ratio: float = 1.0
  max_peak_torque: float = 1.0
  max_saturation: float = 0.10
  #: The controller's own terms (ros2_control's joint_trajectory_controller `constraints`, read
  #: from its source: `trajectory` a path tolerance while before the last point, `goal` a
  #: tolerance after it, met with |velocity| <= `stopped_velocity_tolerance` within `goal_time`),
  #: as lengths and a speed at the robot's site, mapped to each tuned joint by its lever
  #: (`pidtune.export.gate.tolerances`); `JOINT=PATH,GOAL,GRASP` overrides in joint units:
  #:
  #: * `site_goal` 0.01 m: at the goal the gripper within 10 mm of where the motion ends, a
  #:   seventh of an apple's ~70 mm diameter (the gate's rad limits before, 0.01 rad on a 1 m arm).
  #: * `site_grasp` 0.01 m: over the hold at the target (the grasp) the same 10 mm, so the fingers
  #:   close around the apple rather than on its side.
  #: * `site_path` 0.05 m: while moving, 5x the goal's, the ratio of the joint_trajectory_
  #:   controller documentation's example (trajectory 0.05, goal 0.01 rad); ASSUMED: no source
  #:   gives an orchard's clearance.
  #: * `site_stopped_velocity` (None: the robot file's `stopped_velocity_tolerance`, its
  #:   controller's, in joint units, else) 0 m/s, not checked (the controller's meaning of 0): the velocity the
  #:   controller sees is the drive's estimate, whose noise at rest on the thesis arm's realistic
  #:   plant reaches 0.29 rad/s (J1, median over 32 held-out rollouts of the largest |v| in the
  #:   settle window, baseline gains; the true velocity's 0.015) - above any speed a drift argument
  #:   gives (5 mm per 0.1 s at the site: 0.06 rad/s on J1), so a stopped check would fail on the
  #:   sensor, not the gains. The settled goal error bounds the drift instead. Set > 0 (m/s at the
  #:   site; the controller's one `stopped_velocity_tolerance` is it over the tuned joints' longest
  #:   lever) for a drive with a cleaner estimate.
  #: * `goal_time` (None: the robot file's, its controller's `constraints.goal_time`, else)
  #:   `GOAL_TIME` 0.25 s: the goal met at most this after the motion's end (the controller's
  #:   `goal_time`, whose 0 would wait forever); ASSUMED, half of the gate's 0.5 s hold at home, whose
  #:   rest (the settle window) must hold the goal tolerance too.
  #:
  #: A flag beats the robot file, which beats pidtune's default (`goal_time_of`, `feasibility.tolerances`).
  site_path: float = 0.05
  site_goal: float = 0.01
  site_grasp: float = 0.01
  site_stopped_velocity: float | None = None
  goal_time: float | None = None
  joint_tolerances: tuple = ()  # ((joint, path, goal, grasp), ...) in rad or m, in place of the site's
  #: deg, each tuned joint's worst phase margin at the held-out motions' poses on the nominal plant
  #: (`pidtune margins`), its closed loop stable: 30 deg is the common floor of a loop accepted
  #: for hardware (the search's own floor, `pidtune tune --min-phase-margin`, is 45, so its
  #: recommendation has room); under it a step rings for cycles and a few ms more delay than
  #: modelled destabilises. 0: not checked.
  gate_phase_margin: float = 30.0

  def validate(self) -> None:
    for f in dataclasses.fields(self):
      if f.name == "joint_tolerances":
        for t in self.joint_tolerances:
          if len(t) != 4 or not all(isinstance(x, (int, float)) and np.isfinite(x) and x > 0 for x in t[1:]):
            raise ValueError(f"a joint tolerance is JOINT=PATH,GOAL,GRASP, each > 0, got {t!r}")
        continue
      v = getattr(self, f.name)
      if v is None and f.name in ("site_stopped_velocity", "goal_time"):  # the robot file's, else the default
        continue
      if not (is_number(v) and v >= 0):
        raise ValueError(f"gate limit {f.name} must be a finite number >= 0, got {v!r}")
    if self.goal_time is not None and not self.goal_time > 0:
      raise ValueError("gate limit goal_time must be > 0 s (the controller's 0 would wait forever)")
    if self.max_crash_rate > 1 or self.max_saturation > 1:
      raise ValueError("gate limits max_crash_rate and max_saturation are fractions in [0, 1]")
    if self.gate_phase_margin >= 90:
      raise ValueError(f"gate limit gate_phase_margin must be under 90 deg, got {self.gate_phase_margin:g}")


@dataclasses.dataclass(frozen=True)
class GateSettings:
  """How the safety gate runs (`pidtune export`, `pidtune tune`): `targets` held-out motions (a
  `task` file's, else drawn near the tuned ones), each on the nominal plant and `plants` perturbed
  plants (`perturb`'s ranges), for each of `seeds` seeds from `seed` (every check must pass on all),
  each motion holding `settle` s at home after its return; `limits` the checks' limits."""

  targets: int = 100
  plants: int = 64
  seeds: int = 2
  seed: int = 0
  settle: float = GATE_SETTLE
  task: str | None = None
  limits: GateLimits = dataclasses.field(default_factory=GateLimits)
  perturb: Perturbations = dataclasses.field(default_factory=Perturbations)

  def validate(self) -> None:
    self.limits.validate()
    self.perturb.validate()
    for n, lo in (("targets", 1), ("plants", 0), ("seeds", 1)):
      v = getattr(self, n)
      if not is_int(v):
        raise ValueError(f"--gate-{n} must be an integer, got {v!r}")
      if v < lo:
        raise ValueError(f"--gate-{n} must be >= {lo}, got {v}")
    if self.limits.goal_time is not None:  # else the robot's, checked by `on_robot`
      check_settle(self.settle, self.limits.goal_time)

  def on_robot(self, robot) -> "GateSettings":
    """These settings with `robot`'s goal time where no flag gave one (`goal_time_of`), checked
    against the hold: one line before any simulation."""
    own = self.limits.goal_time is None and getattr(robot, "goal_time", None) is not None
    s = dataclasses.replace(self, limits=dataclasses.replace(self.limits, goal_time=goal_time_of(self.limits, robot)))
    check_settle(s.settle, s.limits.goal_time, robot if own else None)
    return s


def goal_time_of(limits: GateLimits, robot) -> float:
  """s, the gate's goal time on `robot` (a `Robot`, or None): `limits.goal_time` (a flag), else the
  robot file's `goal_time` (its controller's), else `GOAL_TIME`."""
  if limits.goal_time is not None:
    return float(limits.goal_time)
  own = getattr(robot, "goal_time", None)
  return float(own) if own is not None else GOAL_TIME


def check_settle(settle: float, goal_time: float, robot=None) -> None:
  """ValueError where the gate's hold at home (`--gate-settle`) does not outlast the goal time
  (`robot`: the robot whose file gave it, named in the line)."""
  if not (np.isfinite(settle) and settle > goal_time):
    whose = f" (robot file {str(robot.source)!r}'s goal_time, its controller's)" if robot is not None else ""
    raise ValueError(f"--gate-settle must exceed --goal-time: the goal ({goal_time:g} s{whose}) is read on the "
                     f"rest of the hold, so it must be met below the gate's {settle:g} s hold at home")


@dataclasses.dataclass(frozen=True)
class ExportSettings:
  """What `pidtune export` writes: `out` in `format` (ros2: `ros_distro`'s keys, the controller
  named `controller`), the gate's report at `report` (default OUT.gate.json); `force` writes a
  refused set anyway (its header says so); `origin` names the command that chose the gains;
  `schedule` (a conditioned tuner's run) a gain table over `schedule_grid` besides."""

  format: str
  out: str
  ros_distro: str = "jazzy"
  controller: str = "joint_trajectory_controller"
  report: str | None = None
  force: bool = False
  overwrite: bool = False
  origin: str | None = None
  schedule: bool = False
  schedule_grid: str = "5,3"
