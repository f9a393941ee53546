"""pidtune: a JAX-vectorised PID autotuner for robot arms (the apple-harvesting arm of the 2020
thesis and any MuJoCo robot). The library under the CLI - `tune`, `evaluate`, `calibrate`,
`export` and their settings - is `pidtune.api` (`from pidtune import api`); `import pidtune`
imports no JAX."""

from pidtune.version import __version__
