"""JAX's persistent compilation cache for scripts and benchmarks (called explicitly, never at import)."""

from __future__ import annotations

import os
from pathlib import Path

import jax

DEFAULT_DIR = Path(os.environ.get("PIDTUNE_JAX_CACHE", Path.home() / ".cache" / "pidtune" / "jax"))


def enable_compilation_cache(path: str | Path = DEFAULT_DIR) -> Path:
  """Caches every compiled XLA program under `path`; a second run of a script skips compilation."""
  path = Path(path)
  path.mkdir(parents=True, exist_ok=True)
  jax.config.update("jax_compilation_cache_dir", str(path))
  jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
  jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
  return path
