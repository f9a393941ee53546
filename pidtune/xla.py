"""XLA settings of pidtune's entry points: set in the environment before JAX is imported (the
scripts and the `pidtune` command call `configure` first thing; importing the package never does).

The flags, measured on this project's 2-core CPU (README, "Speed"; `python experiments/benchmark.py`
prints default and tuned side by side):

* `--xla_cpu_use_fusion_emitters=false`: XLA's CPU backend then compiles the fused loops of the
  MJX step with its older emitters, which run the small per-body arithmetic of this arm about 1.6x
  to 2x faster (B = 1024, 500 control steps); rewards agree with the default to float32 rounding
  and crashes are flagged the same (tests/sim/test_xla_flags.py). It also compiles faster: the
  thesis rollout (50 steps, B 16) cold in 6.6 s against 9.3 s, one actor-critic update in 10.4 s
  against 12.6 s (`python -m pidtune.studies.bench compile rollout|train_update 50 16`, an empty
  cache each). The tests run under it too (tests/conftest.py).
* not `--xla_cpu_enable_fast_math=true`: it gave no gain above the noise here (1.6 vs 1.7 s for the
  batch above, +5 %), and fast math lets the compiler assume no NaN or Inf, so it cannot guarantee
  the non-finite crash test of `pidtune.sim.law.crash`.

A flag the user already gave in XLA_FLAGS is kept as given; `PIDTUNE_XLA_DEFAULTS=1` turns the
tuned flags off (the benchmark's "default flags" row).
"""

from __future__ import annotations

import os
import sys

#: XLA CPU flags pidtune adds (see the module docstring for the measurements behind them).
TUNED_CPU_FLAGS = ("--xla_cpu_use_fusion_emitters=false",)


def _has(flags: str, flag: str) -> bool:
  name = flag.split("=", 1)[0]
  return any(f.split("=", 1)[0] == name for f in flags.split())


def flags_for(current: str, devices: int | None, tuned: bool = True) -> str:
  """XLA_FLAGS with pidtune's additions: `devices` host devices (None: leave it), the tuned CPU
  flags; a flag already in `current` is never overridden."""
  extra = []
  if devices is not None:
    extra.append(f"--xla_force_host_platform_device_count={devices}")
  if tuned:
    extra.extend(TUNED_CPU_FLAGS)
  add = [f for f in extra if not _has(current, f)]
  return " ".join([current.strip(), *add]).strip()


def configure(devices: int | None = None) -> None:
  """Sets XLA_FLAGS for this process (one host device per core by default). Must run before JAX is
  imported; once it is, this does nothing (the flags would not take effect)."""
  if "jax" in sys.modules:
    return
  tuned = os.environ.get("PIDTUNE_XLA_DEFAULTS", "") not in ("1", "true")
  os.environ["XLA_FLAGS"] = flags_for(os.environ.get("XLA_FLAGS", ""), devices or os.cpu_count() or 1, tuned)


def record() -> dict:
  """What a run directory and bench.json record of the XLA setup."""
  flags = os.environ.get("XLA_FLAGS", "")
  return {"XLA_FLAGS": flags, "tuned_cpu_flags": [f for f in TUNED_CPU_FLAGS if f in flags.split()]}
