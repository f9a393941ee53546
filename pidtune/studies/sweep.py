"""Batch gain sweeps: a design of gain sets x the motions of a `Problem` (the thesis arm's apples,
or a task's targets), evaluated in bounded chunks and streamed to CSV, resumable, with the best
gains per motion and plots.

Row r of a sweep is motion `r // N`, gain set `r % N` (N gain sets): the order is fixed by the
design, so an interrupted sweep resumes at the first row missing from its CSV. A row's first
columns name its motion: `x, y, z` for an apple, `target` (its index in the task file) for a task.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from pidtune import gains as G, settings as S
from pidtune.files import complete_lines, write_json

#: The largest design a sweep accepts (rows = apples x gain sets): 1e7 rows is about 17 h at the
#: ~160 full-length motions/s of a 2-core CPU, and its gains array alone is 0.5-1 GB.
MAX_ROWS = 10_000_000


def check_size(n: int, what: str) -> int:
  if n > MAX_ROWS:
    raise ValueError(f"{what} has {n:,} rows, more than the {MAX_ROWS:,} a sweep accepts; "
                     f"split it into several sweeps (or use --samples)")
  return n


def gain_columns(joints) -> list[str]:
  return [f"{j}.{k}" for j in joints for k in S.GAIN_NAMES]


#: The motion columns of a sweep CSV: an apple's coordinates (m), or a task target's index.
XYZ, TARGET = ("x", "y", "z"), ("target",)


def columns(joints, keys=XYZ) -> list[str]:
  return [*keys, *gain_columns(joints), "reward", "crashed", *[f"{j}.error" for j in joints]]


def motion_keys(problem) -> tuple[np.ndarray, tuple[str, ...]]:
  """`(keys [A, k], key columns)` of the problem's motions: apples `[A, 3]`, or target indices."""
  if problem.task.kind == "apples":
    return np.asarray(problem.task.points, np.float64), XYZ
  return np.arange(len(problem), dtype=np.float64)[:, None], TARGET


def _gain_slot(name: str, joints) -> tuple[int, int]:
  joint, _, gain = name.partition(".")
  if joint not in joints:
    raise ValueError(f"{name!r}: joint {joint!r} is not among the swept joints {', '.join(joints)}")
  if gain not in S.GAIN_NAMES:
    raise ValueError(f"{name!r}: gain {gain!r} must be one of {', '.join(S.GAIN_NAMES)}")
  return joints.index(joint), S.GAIN_NAMES.index(gain)


def grid_design(specs, joints, robot=None) -> np.ndarray:
  """Full grid from `["J1.Kp=0:1000:41", ...]` (start:stop:points, inclusive, `numpy.linspace`);
  gains not named stay at the baseline. Returns `[N, J, 3]`."""
  joints = G.check_joints(joints, robot)
  base = G.baseline(joints, robot=robot)
  low, high = G.bounds(joints, robot)
  axes = []
  for spec in specs:
    name, sep, rng = spec.partition("=")
    parts = rng.split(":")
    if not sep or len(parts) != 3:
      raise ValueError(f"grid {spec!r} must read JOINT.GAIN=START:STOP:POINTS, e.g. J1.Kp=0:1000:41")
    j, k = _gain_slot(name.strip(), joints)
    try:
      lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
      raise ValueError(f"grid {spec!r}: START and STOP must be numbers, POINTS an integer") from None
    if n < 1:
      raise ValueError(f"grid {spec!r} has no points (POINTS = {n}, must be >= 1)")
    check_size(n, f"grid {spec!r}")
    for v in (lo, hi):
      if not low[j, k] <= v <= high[j, k]:
        raise ValueError(f"grid {spec!r}: {name} = {v:g} is outside its range "
                         f"[{low[j, k]:g}, {high[j, k]:g}]")
    if any(a[:2] == (j, k) for a in axes):
      raise ValueError(f"grid names {name} twice")
    axes.append((j, k, np.linspace(lo, hi, n)))
  if not axes:
    raise ValueError("a grid needs at least one JOINT.GAIN=START:STOP:POINTS")
  check_size(int(np.prod([float(len(a[2])) for a in axes])), f"the grid {' '.join(specs)}")
  mesh = np.meshgrid(*[a[2] for a in axes], indexing="ij")
  out = np.repeat(base[None], mesh[0].size, axis=0)
  for (j, k, _), m in zip(axes, mesh):
    out[:, j, k] = m.reshape(-1)
  return out


def sobol_design(n: int, joints, seed: int = 0, robot=None) -> np.ndarray:
  """`n` scrambled Sobol points over every gain range of the swept joints, `[n, J, 3]`."""
  joints = G.check_joints(joints, robot)
  if n < 1:
    raise ValueError(f"--samples must be >= 1, got {n}")
  check_size(n, f"--samples {n}")
  from scipy.stats import qmc  # 0.5 s to import: only when a Sobol design is asked for
  u = qmc.Sobol(d=3 * len(joints), scramble=True, seed=seed).random(n)
  lo, hi = (b.reshape(-1) for b in G.bounds(joints, robot))
  return (lo + (hi - lo) * u).reshape(n, len(joints), 3)


def read_gains_csv(path, joints, robot=None) -> np.ndarray:
  """Gain sets from a CSV with the columns `J1.Kp, J1.Ki, J1.Kd, ...` of every swept joint."""
  joints = G.check_joints(joints, robot)
  path = Path(path)
  if not path.is_file():
    raise FileNotFoundError(f"gains CSV {str(path)!r} does not exist")
  with open(path, newline="") as f:
    reader = csv.DictReader(f)
    missing = [c for c in gain_columns(joints) if c not in (reader.fieldnames or [])]
    if missing:
      raise ValueError(f"gains CSV {str(path)!r} lacks the columns {', '.join(missing)}")
    rows = []
    for line, r in enumerate(reader, start=2):
      cells = [r.get(c) for c in gain_columns(joints)]
      try:
        rows.append([float(v) for v in cells])
      except (TypeError, ValueError):
        raise ValueError(f"gains CSV {str(path)!r}, line {line}: {', '.join(gain_columns(joints))} "
                         f"must all be numbers, got {cells}") from None
      check_size(len(rows), f"gains CSV {str(path)!r}")
  if not rows:
    raise ValueError(f"gains CSV {str(path)!r} has no rows")
  return G.check_gains(np.array(rows).reshape(len(rows), len(joints), 3), joints, robot)


def design_rows(apples: np.ndarray, gains: np.ndarray, start: int, stop: int):
  """`(apple_index [n], gain_index [n])` of rows start .. stop-1."""
  r = np.arange(start, stop)
  return r // len(gains), r % len(gains)


def process_block(total: int, index: int, count: int) -> tuple[int, int]:
  """Rows `[start, stop)` of process `index` of `count` (contiguous, sizes differ by at most 1)."""
  if not 0 <= index < count:
    raise ValueError(f"process index {index} must be in [0, {count})")
  return index * total // count, (index + 1) * total // count


@dataclasses.dataclass(frozen=True)
class Existing:
  """What an output CSV already holds: `rows` complete rows of this sweep in its first `keep`
  bytes (anything after is a torn last line), written with line ending `eol`."""

  rows: int = 0
  keep: int = 0
  size: int = 0
  eol: str = "\r\n"  # csv.writer's default


def _existing_rows(path: Path, joints, apples, gains, first: int = 0, last: int | None = None,
                   keys=XYZ) -> Existing:
  """Checks, without changing a byte, that `path` holds this sweep's rows first, first+1, ...
  (a torn last line is allowed); refuses any other file."""
  if not path.exists():
    return Existing()
  if not path.is_file():
    raise ValueError(f"--out {str(path)!r} is not a file")
  raw = path.read_bytes()
  header = ",".join(columns(joints, keys))
  complete, eol = complete_lines(raw)
  keep = len(complete)
  if keep == 0:  # no complete line: empty, or our own torn header, or someone else's file
    if header.encode().startswith(raw.rstrip(b"\r")):
      return Existing(size=len(raw))
    raise ValueError(f"{str(path)!r} is not a sweep CSV (its first line is not this sweep's header); "
                     f"choose another --out")
  try:
    lines = complete.decode().splitlines()
  except UnicodeDecodeError:
    raise ValueError(f"{str(path)!r} is not a sweep CSV (not text); choose another --out") from None
  if lines[0] != header:
    raise ValueError(f"{str(path)!r} holds another sweep's rows (columns {lines[0][:80]!r}); "
                     f"choose another --out")
  n = len(lines) - 1
  last = len(apples) * len(gains) if last is None else last
  if n > last - first:
    raise ValueError(f"{str(path)!r} holds {n} rows, more than this sweep's {last - first}")
  if n:
    width = len(columns(joints, keys))
    try:
      data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    except ValueError:
      data = None
    if data is None or data.shape != (n, width):
      raise ValueError(f"{str(path)!r} has rows that are not {width} numbers; choose another --out")
    a, g = design_rows(apples, gains, first, first + n)
    want = np.concatenate([apples[a], gains[g].reshape(n, -1)], axis=1)
    if not np.allclose(data[:, :want.shape[1]], want, rtol=1e-12, atol=1e-12):
      raise ValueError(f"{str(path)!r} holds another sweep's rows (motions or gains differ); "
                       f"choose another --out")
  return Existing(rows=n, keep=keep, size=len(raw), eol=eol.decode())


def plant_record(path_out, record: dict, rows_done: int) -> Path:
  """Checks the sweep's plant record `OUT.plant.json` (the plant, motion and perturbations its
  rows were scored on) against `record`, before anything is written: a sweep resumes only on
  the plant it started on. A CSV with rows and no record predates the realistic plant: its rows
  are the ideal plant's. Returns the record's path (written by `write_plant_record`)."""
  from pidtune.files import read_json

  path = Path(str(path_out) + ".plant.json")
  if path.exists():
    have = read_json(path, "sweep plant record")
  elif rows_done:
    have = {"plant": "ideal", "motion": "slow", "randomize": False}
  else:
    return path
  keys = sorted(set(have) | set(record))
  diff = [k for k in keys if have.get(k) != record.get(k)]
  if diff:
    k = diff[0]
    raise ValueError(f"{str(path_out)!r} holds rows scored with {k} = {have.get(k)!r}, not {record.get(k)!r} "
                     f"({str(path)!r}); choose another --out or give the same plant flags")
  return path


def write_plant_record(path: Path, record: dict) -> None:
  if not path.exists():
    write_json(path, record)


def check_sweep(problem, gains, out, block: tuple[int, int] | None = None) -> int:
  """All validation of a sweep of `gains [N, J, 3]` over the problem's motions, before any
  simulation; reads `out`, never writes it. Returns the rows done.

  `block`: this process's rows `[start, stop)` of a multi-process sweep (default: all rows)."""
  return _check(problem, gains, out, block)[2].rows


def _check(problem, gains, out, block):
  keys, names = motion_keys(problem)
  problem.check_gains(gains)
  check_size(len(keys) * len(gains), "the sweep")
  out = Path(out)
  if not out.parent.is_dir():
    raise FileNotFoundError(f"directory {str(out.parent)!r} does not exist")
  first, last = block or (0, len(keys) * len(gains))
  return keys, out, _existing_rows(out, tuple(problem.joints), keys, gains, first, last, names)


@dataclasses.dataclass(frozen=True)
class Scoring:
  """How a sweep scores each row: with `perturb` on `samples` perturbed plants drawn for it,
  reduced by `objective` (mean, or p5: the 5th percentile); its noise (and plants) from `seed`."""

  perturb: S.Perturbations | None = None
  samples: int = 1
  objective: str = "mean"
  seed: int = 0


def score_rows(simulator, gains, traj, joints, rows, scoring: Scoring = Scoring()):
  """`(reward [n], crashed [n], joint_error [n, J])` of gain sets `[n, J, 3]` on their
  trajectories, row r's noise (and plants) drawn from fold_in(key(scoring.seed), r): a row's score
  does not depend on how the sweep was chunked or resumed. With `scoring.perturb`: each row scored
  on its `samples` plants, reduced by `objective`; crashed if any of them crashed; the error is the
  mean over the plants."""
  import jax

  perturb, samples, objective, seed = scoring.perturb, scoring.samples, scoring.objective, scoring.seed

  base = jax.random.key(seed)
  keys = jax.vmap(lambda r: jax.random.fold_in(base, r))(np.asarray(rows))
  if perturb is None:
    res = simulator.rollout(gains, traj, joints, key=keys)
    return res.reward, res.crashed, res.joint_error
  n = len(rows)
  P = jax.vmap(lambda k: simulator.sample_plants(jax.random.fold_in(k, 1), samples, perturb))(keys)
  P = jax.tree.map(lambda a: np.asarray(a).reshape((n * samples,) + a.shape[2:]), P)
  noise = jax.vmap(lambda k: jax.random.split(jax.random.fold_in(k, 2), samples))(keys).reshape(-1)
  res = simulator.rollout(np.repeat(gains, samples, axis=0), traj.take(np.repeat(np.arange(n), samples)), joints,
                          params=P, key=noise)
  r = res.reward.reshape(n, samples).astype(np.float64)
  score = r.mean(-1) if objective == "mean" else np.percentile(r, 5, axis=-1)
  return score, res.crashed.reshape(n, samples).any(-1), res.joint_error.reshape(n, samples, -1).mean(1)


#: A Ray worker's problems, by the driver's key (`_remote_rows`): built once per worker process.
_PROBLEMS: dict = {}


def _remote_rows(key: str, remake, gains, a, start: int, stop: int, scoring: Scoring):
  """A Ray cell of a sweep: rows start .. stop-1 (`a` their motions, `gains` their sets) scored
  on the problem `remake()` builds (once per worker)."""
  if key not in _PROBLEMS:
    _PROBLEMS.clear()
    _PROBLEMS[key] = remake()
  problem = _PROBLEMS[key]
  r, c, e = score_rows(problem.simulator, gains, problem.traj.take(a), problem.joints, np.arange(start, stop), scoring)
  return np.asarray(r), np.asarray(c), np.asarray(e)


def run_sweep(problem, gains, out, chunk: int | None = None, progress: bool = True,
              block: tuple[int, int] | None = None, scoring: Scoring = Scoring(), ray=None) -> dict:
  """Evaluates every (motion, gain set) row of `block` (default: all) not yet in `out`, streaming
  rows to it. A torn last line (an interrupted write) is cut off only after the rest of the file
  was checked to be this sweep's; rows keep the file's line ending. Rows are scored by
  `score_rows` (`scoring`) on `problem.simulator`.

  `ray`: `(pool, remake)`, a `pidtune.studies.cells.Pool` on Ray and the picklable call that
  builds this problem on a worker (its own simulator, once): each chunk a task; the rows are written
  in order as the chunks before them are in (a row's score does not depend on where it ran:
  `score_rows`), so a killed sweep still resumes at its first missing row.

  Returns `{"rows": rows of the block, "new_rows": evaluated now, "wall_s": s, "rows_per_s": ...}`.
  """
  joints = problem.joints
  gains = np.asarray(gains, np.float64)
  keys, out, existing = _check(problem, gains, out, block)
  done = existing.rows
  first, last = block or (0, len(keys) * len(gains))
  simulator = problem.simulator
  chunk = chunk or simulator.sim.chunk_size
  if chunk < 1:
    raise ValueError(f"chunk must be >= 1, got {chunk}")
  from tqdm import tqdm

  traj = problem.traj
  if existing.size > existing.keep:  # the torn tail of an interrupted write
    os.truncate(out, existing.keep)
  t0 = time.perf_counter()
  bar = tqdm(total=last - first, initial=done, unit="row", desc="sweep", disable=not progress)
  with open(out, "a", newline="") as f:
    w = csv.writer(f, lineterminator=existing.eol)
    if existing.keep == 0:
      w.writerow(columns(joints, motion_keys(problem)[1]))
    integer = keys.shape[1] == 1  # a target index

    def write(start, stop, a, g, reward, crashed, error):
      for i in range(stop - start):
        key = [str(int(keys[a[i], 0]))] if integer else [*map(repr, keys[a[i]].tolist())]
        w.writerow([*key, *map(repr, gains[g[i]].reshape(-1).tolist()),
                    repr(float(reward[i])), int(crashed[i]),
                    *map(repr, error[i].astype(float).tolist())])
      f.flush()
      bar.update(stop - start)

    spans = [(start, min(start + chunk, last)) for start in range(first + done, last, chunk)]
    if ray is not None:
      import hashlib
      import pickle

      pool, remake = ray
      tag = hashlib.sha256(pickle.dumps(remake)).hexdigest()[:16]
      cells = []
      for start, stop in spans:
        a, g = design_rows(keys, gains, start, stop)
        cells.append((tag, remake, gains[g], a, start, stop, scoring))
      ready, nxt = {}, spans[0][0] if spans else last
      for (_, _, _, _, start, stop, _), res in pool.run(_remote_rows, cells):
        ready[start] = (stop, res)
        while nxt in ready:  # the rows in order: each chunk once the ones before it are written
          stop, res = ready.pop(nxt)
          write(nxt, stop, *design_rows(keys, gains, nxt, stop), *res)
          nxt = stop
    else:
      for start, stop in spans:
        a, g = design_rows(keys, gains, start, stop)
        write(start, stop, a, g, *score_rows(simulator, gains[g], traj.take(a), joints, np.arange(start, stop),
                                             scoring))
  bar.close()
  wall = time.perf_counter() - t0
  new = last - first - done
  return {"rows": last - first, "new_rows": new, "wall_s": wall,
          "rows_per_s": new / wall if wall > 0 else None}


def load(out, joints) -> dict[str, np.ndarray]:
  """A sweep CSV as arrays: apples `[R, 3]` (a task's sweep: target indices `[R, 1]`), gains
  `[R, J, 3]`, reward, crashed, error `[R, J]`; `keys`: the motion columns' names."""
  with open(out, newline="") as f:
    k = 1 if f.readline().startswith(TARGET[0] + ",") else 3
  d = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
  J = len(joints)
  return {"apples": d[:, :k], "gains": d[:, k:k + 3 * J].reshape(-1, J, 3), "reward": d[:, k + 3 * J],
          "crashed": d[:, k + 1 + 3 * J].astype(bool), "error": d[:, k + 2 + 3 * J:],
          "keys": TARGET if k == 1 else XYZ}


def best_per_apple(data: dict, joints) -> list[dict]:
  """The best non-crashed gain set of each apple, apples in the order the sweep first met them."""
  uniq, first, inverse = np.unique(data["apples"], axis=0, return_index=True, return_inverse=True)
  inverse = inverse.reshape(-1)
  out = []
  for u in np.argsort(first):
    rows = np.flatnonzero(inverse == u)
    ok = rows[~data["crashed"][rows]]
    where = {"target": int(uniq[u][0])} if data.get("keys") == TARGET else {"apple": uniq[u].tolist()}
    entry = {**where, "rows": int(rows.size), "crashed": int(rows.size - ok.size)}
    if ok.size:
      b = ok[np.argmax(data["reward"][ok])]
      entry.update(gains=G.as_dict(data["gains"][b], joints), reward=float(data["reward"][b]),
                   joint_error={j: float(e) for j, e in zip(joints, data["error"][b])})
    out.append(entry)
  return out


def write_best(out, data: dict, joints) -> Path:
  """`OUT.best.json` from the sweep's rows (`load(out, joints)`)."""
  return write_json(Path(str(out) + ".best.json"), best_per_apple(data, joints))
