"""Flags shared by the `pidtune` commands (robot, task, apple, gains, plant, perturbations) and the
`Problem` they name. No JAX here: every command checks its flags and builds its Problem's host
side (the robot file, the MJCF, the task, the drives file) before `start_jax`."""

from __future__ import annotations

import argparse

from pidtune import settings as S
from pidtune.files import InputError


def apple(text: str):
  parts = text.split(",")
  try:
    xyz = [float(p) for p in parts]
  except ValueError:
    xyz = []
  if len(xyz) != 3:
    raise argparse.ArgumentTypeError(f"apple {text!r} must read X,Y,Z in metres, e.g. 0,0.625,0.5 "
                                     f"or -0.3,0.6,0.5")
  return xyz


def problem_flags(p, apples: str = "one") -> None:
  """`--robot`, `--task` and (`apples` "one" or "many": one --apple or repeatable) `--apple`."""
  p.add_argument("--robot", metavar="ROBOT.toml", default=None,
                 help="a robot description (docs/robots.md); default: the thesis arm")
  p.add_argument("--task", metavar="TASK.toml", default=None,
                 help="a task file (targets by joint name or site points); needed with --robot")
  if apples == "one":
    p.add_argument("--apple", type=apple, default=None,
                   help="X,Y,Z of the apple in metres (thesis arm; default the thesis apple 0,0.625,0.5)")
  elif apples == "many":
    p.add_argument("--apple", type=apple, action="append", default=None,
                   help="X,Y,Z of an apple (thesis arm; repeat for several; default the thesis apple)")


def plant_flags(p) -> None:
  p.add_argument("--plant", choices=list(S.PLANTS), default=None,
                 help="realistic (default; ideal for a robot without a drives file): the drives' encoder, "
                      "latency, torque lag, speed-torque line and payload; ideal: the thesis' perfect sensor "
                      "and torque source")
  p.add_argument("--motion", choices=list(S.MOTIONS), default="slow",
                 help="slow (default): the robot file's limits; fast: near the datasheet speeds")


def controller_flags(p) -> None:
  """`--antiwindup` / `--terms`: the controller `--gains` are for (each term column one more number
  after Kd, in `pidtune.settings.gain_names` order)."""
  p.add_argument("--antiwindup", choices=list(S.ANTIWINDUP), default=None,
                 help="the tuned joints' anti-windup strategy (default legacy; a gain file's or run's own)")
  p.add_argument("--terms", nargs="+", choices=[t for t in S.TERMS if t not in S.LOOP_COLUMNS], default=None,
                 help="controller terms the --gains carry after Kd, in the order ff_velocity_scale, "
                      "tracking_time_constant (back_calculation), derivative_cutoff; gravity takes no number")
  p.add_argument("--loops", nargs="+", choices=list(S.LOOPS), default=None,
                 help="the loops of a [drive.hebi] module to tune (default position: the gain row's Kp, Ki, Kd); "
                      "velocity adds the module's velocity kp, effort its effort kp and kd (columns after the "
                      "terms', in that order; the others stay at the drives file's values)")


def law_of(args, source_law=None) -> tuple[str, tuple[str, ...]]:
  """`(antiwindup, terms)` of the controller flags, or a source's own (a gain file's, a run's) when
  they are not given; ValueError when both are given and differ."""
  terms = getattr(args, "terms", None)
  loops = getattr(args, "loops", None)
  if loops is not None:
    terms = tuple(terms or ()) + S.loop_terms(loops)
  given = (getattr(args, "antiwindup", None), terms)
  flags = (given[0] or "legacy", tuple(given[1] or ()))
  if source_law is None:
    return flags
  if given != (None, None) and flags != tuple(source_law):
    raise ValueError(f"--antiwindup / --terms ({flags[0]}; {', '.join(flags[1]) or 'none'}) differ from the controller "
                     f"the gains were verified with ({source_law[0]}; {', '.join(source_law[1]) or 'none'})")
  return tuple(source_law)


def perturb_flags(p) -> None:
  d = S.Perturbations()
  p.add_argument("--mass", type=float, default=d.mass, help=f"link masses x U[1-m, 1+m] (default {d.mass})")
  p.add_argument("--friction", type=float, nargs=2, default=list(d.friction), metavar=("LO", "HI"),
                 help=f"friction x log-uniform [LO, HI] (default {d.friction[0]} {d.friction[1]})")
  p.add_argument("--payload", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                 help="payload kg, uniform (default: the drives file's range, 0.1 0.3)")
  p.add_argument("--latency", type=int, default=d.latency,
                 help=f"sensor delay +- this many control periods (default {d.latency})")


def perturb(args) -> S.Perturbations:
  p = S.Perturbations(mass=args.mass, friction=tuple(args.friction),
                      payload=None if args.payload is None else tuple(args.payload), latency=args.latency)
  p.validate()
  return p


def gains_by_joint(specs, robot=None) -> dict:
  """`{joint: (Kp, Ki, Kd)}` of `--gains JOINT=KP,KI,KD` flags, by the robot's joint names."""
  from pidtune import gains as G

  given = {}
  for spec in specs:
    j, g = G.parse_gain_spec(spec, robot)
    if j in given:
      raise ValueError(f"--gains names {j} twice ({j}={','.join(map(repr, given[j]))} and {spec!r}); "
                       f"give each joint once")
    given[j] = g
  return given


def robot_of(args):
  """The `Robot` the flags name (`--robot`, default the thesis arm); one line if it is bad. No
  `--plant` given: `args.plant` becomes realistic, or ideal (with a note) for a robot without a
  drives file, as `pidtune train` chooses."""
  from pidtune.problem import _robot

  robot = _robot(getattr(args, "robot", None))
  if hasattr(args, "plant") and args.plant is None:
    args.plant = "realistic" if robot.drives is not None else "ideal"
    if robot.drives is None:
      from pidtune.cliargs import note

      note(f"robot {robot.name!r} has no drives file: the ideal plant (perfect sensor, torque source); "
           f"add one for the realistic plant (docs/plant.md)")
  return robot


def announce(problem):
  """`problem`, its notes printed (`pidtune: note: ...`: how its model is simulated)."""
  from pidtune.cliargs import note

  for line in problem.notes:
    note(line)
  return problem


def problem(args, joints=None, apples=None, sim: S.SimSettings | None = None,
            traj: S.TrajectorySettings | None = None):
  """The `Problem` of a command's flags (`--robot`, `--task`, `--apple`, `--plant`, `--motion`),
  its notes printed. `joints` None: `--joints` if the command has it, else the robot's default."""
  from pidtune.problem import load_problem

  if apples is None:
    a = getattr(args, "apple", None)
    apples = None if a is None else (a if isinstance(a[0], list) else [a])
  robot_of(args)  # resolves --plant
  sim = sim if sim is not None else S.SimSettings(plant=args.plant)
  traj = traj if traj is not None else S.TrajectorySettings(motion=args.motion)
  joints = joints if joints is not None else getattr(args, "joints", None)
  return announce(load_problem(robot=getattr(args, "robot", None), task=getattr(args, "task", None),
                               apples=apples, joints=joints, sim=sim, traj=traj))


def gains_from_file(gf, path, problem) -> dict:
  """The tuned joints' gains of an exported file, checked against the problem's robot: the joints
  it holds at their defaults, the clamps and torque limits must be the robot's, as the simulation
  uses those."""
  import numpy as np

  robot, arm = problem.robot, problem.arm
  if gf.robot not in (robot.name, "?"):
    raise InputError(f"gain file {str(path)!r} is for robot {gf.robot!r}, not {robot.name!r}; give its "
                     f"robot with --robot")
  limits = dict(zip(arm.names, arm.torque_limit))
  for j in gf.joints:
    if j.name not in robot.names:
      raise InputError(f"gain file {str(path)!r}: joint {j.name!r} is not a joint of {robot.name} "
                       f"({', '.join(robot.names)})")
    spec = robot.joint(j.name)
    if j.i_clamp != spec.i_clamp:
      raise InputError(f"gain file {str(path)!r}: {j.name} i_clamp {j.i_clamp:g} differs from the robot's "
                       f"{spec.i_clamp:g}")
    if np.isfinite(j.torque_limit) and j.torque_limit != limits[j.name]:  # Humble's files state none
      raise InputError(f"gain file {str(path)!r}: {j.name} torque limit {j.torque_limit:g} differs from the "
                       f"robot's {limits[j.name]:g}")
    if not j.tuned and (j.kp, j.ki, j.kd) != tuple(spec.gains):
      raise InputError(f"gain file {str(path)!r}: {j.name} is not marked tuned but its gains "
                       f"{j.kp:g}/{j.ki:g}/{j.kd:g} differ from the robot's defaults "
                       f"{'/'.join(f'{x:g}' for x in spec.gains)}")
  law = (problem.sim.antiwindup, tuple(problem.sim.terms))
  if gf.law != law:
    raise InputError(f"gain file {str(path)!r} was verified with anti-windup {gf.law[0]} and terms "
                     f"{', '.join(gf.law[1]) or 'none'}; this problem simulates {law[0]} and "
                     f"{', '.join(law[1]) or 'none'}")
  return {j.name: tuple(j.row(problem.columns)) for j in gf.joints if j.tuned}


def start_jax() -> None:
  """After validation: JAX's persistent compilation cache (this imports JAX)."""
  from pidtune.cache import enable_compilation_cache

  enable_compilation_cache()
