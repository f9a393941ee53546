"""pidtune as a library: the functions under the command line, typed settings in, result objects
out. `pidtune.tune(...)` and the others are these (the package forwards them lazily, so `import
pidtune` stays light); every command of the CLI parses its flags into these settings and calls one.

    import pidtune
    from pidtune import api

    problem = api.load_problem(robot="arm.toml", task="task.toml")            # host side, checked
    print(pidtune.evaluate(problem, {"shoulder": (60, 0.5, 5)}).reward)        # one rollout per motion
    res = pidtune.tune(api.TuneSettings(robot="arm.toml", task="task.toml"),   # search, gate, file
                       api.ExportSettings(format="ros2", out="gains.yaml"))
    print(res.passed, res.gains)

Every function checks its inputs before any simulation and raises `ValueError` (an `InputError`)
or `FileExistsError` with the line the CLI would print; progress goes to `log(line)` when given."""

from __future__ import annotations

from pidtune.evaluation import EvaluateResult, evaluate
from pidtune.export.commands import ExportResult, write as export
from pidtune.export.source import Source, from_cli, from_file, from_run, from_sweep
from pidtune.identify.commands import CalibrateSettings, CalibrationResult, calibrate_plant as calibrate
from pidtune.problem import load_problem
from pidtune.settings import (ExportSettings, GateLimits, GateSettings, Perturbations, SimSettings,
                              TrajectorySettings)
from pidtune.tuning import TuneResult, TuneSettings, tune

__all__ = ["CalibrateSettings", "CalibrationResult", "EvaluateResult", "ExportResult", "ExportSettings", "GateLimits",
           "GateSettings", "Perturbations", "SimSettings", "Source", "TrajectorySettings", "TuneResult", "TuneSettings",
           "calibrate", "evaluate", "export", "from_cli", "from_file", "from_run", "from_sweep", "load_problem", "tune"]
