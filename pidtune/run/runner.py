"""Shared main of the experiment scripts: parse and check everything, then train and write results.

Order, so that a bad input costs nothing: parse the flags (standard library), build and validate
the run's settings, check the run directory (new: absent or empty; resumed: its settings.json and
its kind), and only then import JAX and build the simulator. Every refusal is one line
`pidtune: error: ...` with exit status 2, and nothing is created.
"""

from __future__ import annotations

import dataclasses
import json

from pidtune import cliargs, xla

#: Flags that still apply to a resumed run (everything else comes from its settings.json).
_RESUME_FLAGS = ("resume", "no_progress")


def parse(cli_cls, argv=None, description: str | None = None, prog: str | None = None):
  p = cliargs.Parser(prog=prog, description=description,
                     formatter_class=cliargs.argparse.RawDescriptionHelpFormatter)
  cliargs.add_dataclass(p, cli_cls)
  return cliargs.from_namespace(cli_cls, p.parse_args(argv))


def prepare(cli, to_config, kind: str):
  """`(RunConfig, run_dir, resume, Problem)` after every check that needs no JAX (the robot file,
  its MJCF, the task file, the drives file: `pidtune.problem.from_config`); raises ValueError /
  FileExistsError / FileNotFoundError with the one-line reason."""
  from pidtune.flags import announce
  from pidtune.problem import from_config
  from pidtune.run.config import check_new_run_dir, default_run_dir, load_settings

  if cli.resume is not None:
    given = [f.name for f in dataclasses.fields(cli) if f.name not in _RESUME_FLAGS
             and getattr(cli, f.name) != f.default]
    if given:
      flags = ", ".join("--" + g.replace("_", "-") for g in given)
      raise ValueError(f"--resume continues a run with its own settings; drop {flags}")
    cfg = load_settings(cli.resume, kind)
    return cfg, cli.resume, True, from_config(cfg)
  cfg = to_config(cli)
  cfg.validate()
  if cfg.kind != kind:  # pragma: no cover - a preset of the wrong kind is a programming error
    raise AssertionError(f"{cfg.experiment} is not a {kind} experiment")
  run_dir = check_new_run_dir(cli.run_dir or default_run_dir(cfg.experiment))
  return cfg, run_dir, False, announce(from_config(cfg))


def main(cli_cls, to_config, kind: str, argv=None, description: str | None = None,
         prog: str | None = None) -> int:
  """Runs one experiment script; returns its exit status."""
  from pidtune.files import InputError

  xla.configure()  # before JAX: one host device per core (the batch is sharded), tuned CPU flags
  cli = parse(cli_cls, argv, description, prog=prog or f"{kind}.py")
  try:
    cfg, run_dir, resume, problem = prepare(cli, to_config, kind)
  except (ValueError, FileExistsError, FileNotFoundError) as err:
    cliargs.fail(err)

  from pidtune.cache import enable_compilation_cache
  from pidtune.run.experiment import Run

  enable_compilation_cache()
  try:
    run = Run(cfg, run_dir, resume=resume, problem=problem)
  except (InputError, FileExistsError, FileNotFoundError) as err:
    cliargs.fail(err)
  print(f"run directory: {run.dir}", flush=True)
  start = int(run.state.step)
  run.train(progress=not cli.no_progress)
  # a resumed run that trained nothing more: its result.json as written, where it is whole
  result = (run.finished() if resume and int(run.state.step) == start else None) or run.finish()
  summary = {k: result[k] for k in ("baseline", "policy", "best_sample", "wall_s", "crash_rate",
                                    "skipped_updates") if k in result}
  if "test_improved" in result:
    summary["test_improved"] = f"{result['test_improved']} / {result['test_total']}"
    summary["test_beats_best_sample"] = f"{result['test_beats_best_sample']} / {result['test_total']}"
  if cli.json:
    print(json.dumps(summary, indent=2))
  else:
    print("\n".join(ending(result, run.dir, on_modules(run))))
  return 0


def on_modules(run) -> tuple[str, ...]:
  """The run's tuned joints that ran on their HEBI module's cascade (the realistic plant, a drives
  file's `[drive.hebi]`): their gains are the modules' position gains, which a HEBI gains file
  holds (a ros2 file's JTC for those joints carries none)."""
  drives = run.sim.drives  # the simulator's, loaded on the realistic plant only
  if drives is None:
    return ()
  on = dict(zip(run.sim.full_arm.names, drives.on_drive))
  return tuple(j for j in run.joints if on.get(j))


def ending(result: dict, run_dir, modules=()) -> list[str]:
  """The few lines a run ends with: the recommendation against the baseline on the training
  motions, the crash rate and wall time, where the files are, and the next command (the gate):
  `--format hebi` where the tuned joints ran on their HEBI modules (`modules`)."""
  def gains(g):
    return "; ".join(f"{j} " + ", ".join(f"{x:.4g}" for x in v) for j, v in g.items())

  out = []
  pol, base = result.get("policy"), result.get("baseline")
  if pol:
    out.append(f"result   policy {pol['reward']:.5g} ({gains(pol['gains'])})"
               + (f" against the baseline's {base['reward']:.5g}" if base else "") + " on the training motions")
  best = result.get("best_sample")
  if best:
    out.append(f"         best sample {best['reward']:.5g} ({gains(best['gains'])})")
  if "test_improved" in result:
    out.append(f"held-out the policy beats the baseline on {result['test_improved']} of {result['test_total']} test "
               f"motions, the best sample on {result['test_beats_best_sample']}")
  from pidtune.sim.margins import phase_line
  from pidtune.tuners.constrained import edge_line

  for name, rows in result.get("margins", {}).items():
    out.append(f"margins  {name.replace('_', ' ')}: {phase_line(rows)} (phase, the nominal plant; the gate needs "
               f"30 deg: pidtune margins)")
  for name, rows in result.get("edges", {}).items():
    for e in rows:
      out.append(f"edge     {name.replace('_', ' ')}: {edge_line(e)}")
  if "crash_rate" in result:
    out.append(f"run      {100 * result['crash_rate']:.2f} % of training rollouts crashed; {result.get('wall_s', 0):.0f} s")
  out.append(f"files    {run_dir}/result.json (everything; --json prints the summary), metrics.csv, figures")
  if modules:
    host = [j for j in result.get("joints", []) if j not in modules]
    out.append(f"next     pidtune export --run {run_dir} --format hebi --out gains.xml   (the safety gate: nothing is "
               f"written if it refuses; {', '.join(modules)} ran on {'its' if len(modules) == 1 else 'their'} HEBI "
               f"module{'s' if len(modules) > 1 else ''}: the gains file holds their gains"
               + (f", --format ros2 the host's {', '.join(host)})" if host else ")"))
  else:
    out.append(f"next     pidtune export --run {run_dir} --format ros2 --out gains.yaml   "
               f"(the safety gate: nothing is written if it refuses)")
  return out
