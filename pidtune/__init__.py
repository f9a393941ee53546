"""pidtune: a JAX-vectorised PID autotuner for robot arms (the apple-harvesting arm of the 2020
thesis and any MuJoCo robot). The library's functions - `pidtune.tune`, `pidtune.evaluate`,
`pidtune.calibrate`, `pidtune.export.write` - and their settings live in `pidtune.api`; the
first three are forwarded here on first use, so that `import pidtune` imports no JAX."""

from pidtune.version import __version__

_API = ("tune", "evaluate", "calibrate")


def __getattr__(name):
  if name in _API:
    from pidtune import api

    return getattr(api, name)
  raise AttributeError(f"module 'pidtune' has no attribute {name!r}")
