"""A study's independent cells, run in this process or as Ray tasks (issue 41; README, "Studies on a cluster").

A study (the leaderboard and its oracle, the calibration recovery study, a sweep) is a list of
cells, each a call `fn(*args)` whose result the cell writes itself, atomically and resumably, as
the in-process loop always did (a run directory, a row appended under `pidtune.files.locked`).
`Pool("off")` calls them here one after another, in order: today's loop. `Pool("local")` starts
Ray on this machine (one worker per core, or `workers`); `Pool("auto")` joins the cluster
`ray start` made (or `RAY_ADDRESS`); any other value is an address (`ray://host:10001`). Ray runs
each cell as a task on a worker of its own; a worker that dies (killed, out of memory, its node
lost) has its cell re-run by Ray (`max_retries`), which resumes from what the cell wrote, so
nothing is counted twice. An error the cell raises (an `InputError`) is not retried: it reaches
the caller, the other cells already submitted finish first.

A worker is set up as the scripts set themselves up: pidtune's XLA flags (one host device per
core of its node, as an in-process run there), the persistent compilation cache in the driver's
cache directory (`PIDTUNE_JAX_CACHE`; on a cluster a shared folder, or each node compiles once).
So a cell's result is the in-process run's bit for bit on a node like the driver's machine. With
one host device per worker instead, the quick leaderboard's constrained CMA-ES on the multi task
came out 0.5 % apart (measured 2026-12-24): XLA's CPU code for another per-device batch rounds
differently, and a search amplifies the last bit. The workers import pidtune from their own environment: on a cluster, install
the same pidtune on every node (`pip install 'pidtune[cluster]'`).
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence

#: `--ray`'s words (anything else is taken as a cluster's address).
MODES = ("off", "local", "auto")
#: The niceness `Pool("local")` starts Ray's workers at (Ray's config `worker_niceness`, its default
#: 15: workers yield to the driver). A study's driver only waits on its cells, so 15 bought nothing
#: and cost the cells the machine whenever anything else ran: the scheduler's weight of nice 15 is
#: 36 against 1,024 at nice 0, and the suite's Ray tests, beside the other test worker, got a few
#: percent of a core (measured: `ps` read two leaderboard cells at nice 15 with 23 s of CPU in 13
#: minutes). A user's `RAY_worker_niceness` is kept.
WORKER_NICENESS = 0
#: Retries of a cell whose worker died (Ray's `max_retries`; errors the cell raises are not retried).
RETRIES = 3


def check(mode: str, workers: int | None = None) -> None:
  """One line (`InputError`) for a `--ray` the machine cannot serve, before any work: Ray not
  installed, `--workers` without `--ray local` or under 1 (`cliargs.ray_problem`)."""
  from pidtune.cliargs import ray_problem
  from pidtune.files import InputError

  msg = ray_problem(mode, workers)
  if msg:
    raise InputError(msg)


def _setup(cache_dir: str | None) -> None:
  """A worker's set-up before its first cell: XLA flags (as the scripts') before JAX, the cache."""
  from pidtune import xla

  xla.configure()
  if cache_dir:
    from pidtune.cache import enable_compilation_cache

    enable_compilation_cache(cache_dir)


def _call(cache_dir, fn, args):
  _setup(cache_dir)
  return fn(*args)


@dataclasses.dataclass
class Pool:
  """Where a study's cells run (module docstring). `run(fn, cells)` yields `(args, result)` per
  cell: in order in this process, as each finishes on Ray."""

  mode: str = "off"
  workers: int | None = None
  say: Callable[[str], None] = print

  def __post_init__(self):
    check(self.mode, self.workers)
    self._started = False

  @property
  def remote(self) -> bool:
    return self.mode != "off"

  def __enter__(self) -> "Pool":
    return self

  def __exit__(self, *exc) -> None:
    self.close()

  def _init(self) -> None:
    if self._started:
      return
    import ray

    from pidtune.cache import DEFAULT_DIR

    env = {"PIDTUNE_JAX_CACHE": str(os.environ.get("PIDTUNE_JAX_CACHE", DEFAULT_DIR))}
    for k in ("PIDTUNE_XLA_DEFAULTS", "JAX_PLATFORMS"):
      if k in os.environ:
        env[k] = os.environ[k]
    kw = dict(runtime_env={"env_vars": env}, log_to_driver=True)
    t = time.perf_counter()
    if self.mode == "local":
      # the workers at this process's priority (WORKER_NICENESS), set before the raylet starts: it
      # reads the variable once; a cluster `ray start` made keeps its own (README, "Studies on a cluster")
      os.environ.setdefault("RAY_worker_niceness", str(WORKER_NICENESS))
      ray.init(num_cpus=self.workers or os.cpu_count() or 1, include_dashboard=False, **kw)
    else:
      ray.init(address=self.mode, **kw)
    cpus = int(ray.cluster_resources().get("CPU", 0))
    self.say(f"ray {self.mode}: {cpus} workers ({time.perf_counter() - t:.1f} s to start)")
    self._cache = env["PIDTUNE_JAX_CACHE"]
    self._remote = ray.remote(num_cpus=1, max_retries=RETRIES, retry_exceptions=False)(_call)
    self._started = True

  def run(self, fn: Callable, cells: Iterable[Sequence]) -> Iterator[tuple[tuple, object]]:
    """`(args, result)` of every cell `fn(*args)`: on Ray every cell is submitted now and the
    results come as they finish; in this process each cell runs as the iterator reaches it."""
    cells = [tuple(c) for c in cells]
    if not self.remote:
      return ((c, fn(*c)) for c in cells)
    if not cells:
      return iter(())
    self._init()
    pending = {self._remote.remote(self._cache, fn, c): c for c in cells}
    return self._gather(pending)

  @staticmethod
  def _gather(pending: dict) -> Iterator[tuple[tuple, object]]:
    import ray

    error = None
    while pending:
      (ref,), _ = ray.wait(list(pending), num_returns=1)
      c = pending.pop(ref)
      try:
        result = ray.get(ref)
      except Exception as err:  # the cell's own error (a RayTaskError is also the cause's type)
        error = error or err
        continue
      if error is None:
        yield c, result
    if error is not None:
      cause = getattr(error, "cause", None)
      raise cause if isinstance(cause, BaseException) else error

  def close(self) -> None:
    if self._started:
      import ray

      ray.shutdown()
      self._started = False
