"""A training run on disk: settings, metrics CSV, orbax checkpoints, resume, result.json, figures.

Layout of a run directory:
    settings.json        the full resolved settings
    metrics.csv          one row per update
    samples/NNNNNN.npz   every sampled gain set with its reward, per logging block
    checkpoints/         orbax checkpoints of the TrainState, one per logging block
    result.json          baseline / policy / best sample, measured as pidtune evaluate does
    *.png, coefficients.{csv,md}
"""

from __future__ import annotations

import csv
import hashlib
import io
import shutil
import time
from datetime import datetime
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp
from tqdm import tqdm

from pidtune import cliargs, xla
from pidtune import gains as G
from pidtune.files import InputError, complete_lines, read_json, write_atomic, write_json
from pidtune.run.training import prepare
from pidtune.run.config import RunConfig, check_new_run_dir, load_settings
from pidtune.sim.trajectory import plan
from pidtune.run import analysis, plots
from pidtune.tuners.a2c.train import TrainState, schedule


def _strong(state):
  """The state with every weakly typed array made strong: the fused update's outputs are strongly
  typed, so a first call on `init()`'s weak scalars (`jnp.array(0)`, ...) would compile the update
  a second time for the second block (measured: two compiles of `jit(_run)` per run). The same
  dtypes, so the same numbers (a resumed run, restored from strong arrays, already ran so)."""
  return jax.tree.map(lambda x: x if _is_key(x) or not getattr(x, "weak_type", False)
                      else jnp.array(x, dtype=x.dtype), state)


def _is_key(x) -> bool:
  return isinstance(x, jax.Array) and jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)


def _ckpt_state(state: TrainState) -> TrainState:
  """The state with every typed PRNG key as its key data (what orbax can write)."""
  return jax.tree.map(lambda x: jax.random.key_data(x) if _is_key(x) else x, state)


def _digest(state: TrainState) -> str:
  """sha256 over every array of the checkpointed state: a restore that reads back other numbers
  (a garbled chunk that still decompresses) is caught, not trained on."""
  h = hashlib.sha256()
  for leaf in jax.tree.leaves(_ckpt_state(state)):
    a = np.asarray(leaf)
    h.update(f"{a.dtype}{a.shape}".encode())
    h.update(np.ascontiguousarray(a).tobytes())
  return h.hexdigest()


def _sha256(path: Path) -> str:
  return hashlib.sha256(path.read_bytes()).hexdigest()


def _file_digests(folder: Path) -> dict[str, str]:
  """sha256 of every file orbax wrote into a checkpoint folder, by relative path."""
  return {str(f.relative_to(folder)): _sha256(f) for f in sorted(folder.rglob("*"))
          if f.is_file() and f.name != "pidtune.json"}


def read_metrics(run_dir: Path, fields) -> tuple[list[dict], bytes]:
  """The rows of a run directory's metrics.csv (every complete row; its columns `fields`) and its
  line ending; a torn last line (a kill mid-write) is left out. Anything else malformed names the
  file and line."""
  path = run_dir / "metrics.csv"
  if not path.is_file():
    return [], b"\r\n"
  complete, eol = complete_lines(path.read_bytes())
  try:
    text = complete.decode()
  except UnicodeDecodeError:
    raise InputError(f"metrics file {str(path)!r} is not text") from None
  reader = csv.DictReader(io.StringIO(text, newline=""))
  if reader.fieldnames != fields:
    raise InputError(f"metrics file {str(path)!r} has the header {reader.fieldnames!r}, "
                     f"expected {','.join(fields)}")
  rows = []
  for n, r in enumerate(reader, start=2):
    try:
      ok = None not in r and None not in r.values() and int(r["step"]) == len(rows) + 1
      [float(r[k]) for k in fields]
    except ValueError:
      ok = False
    if not ok:
      raise InputError(f"metrics file {str(path)!r}: line {n} is not update {len(rows) + 1}'s row")
    rows.append(r)
  return rows, eol

def truncate(run_dir: Path, fields, step: int) -> None:
  """Drops a run directory's metrics rows and sample blocks written after the checkpoint of
  `step` (a kill mid-block)."""
  rows, eol = read_metrics(run_dir, fields)
  path = run_dir / "metrics.csv"
  if len(rows) < step:
    raise InputError(f"metrics file {str(path)!r} holds {len(rows)} updates, the checkpoint {step}")
  buf = io.StringIO(newline="")
  w = csv.DictWriter(buf, fieldnames=fields, lineterminator=eol.decode())
  w.writeheader()
  w.writerows(rows[:step])
  if path.is_file() and buf.getvalue().encode() != path.read_bytes():
    write_atomic(path, buf.getvalue().encode())
  for p in (run_dir / "samples").glob("*.npz"):
    if int(p.stem) >= step:
      p.unlink()

def check_samples(run_dir: Path) -> None:
  """Every sample block of a run directory loads and holds the keys `Run.samples()` reads; named if not."""
  for p in sorted((run_dir / "samples").glob("*.npz")):
    if not p.stem.isdigit():
      raise InputError(f"sample file {str(p)!r} is not a pidtune sample block (name)")
    try:
      with np.load(p) as z:
        missing = {"step", "gains", "reward", "crashed", "idx"} - set(z.files)
        if not missing:
          [z[k] for k in z.files]
    except Exception as err:  # zipfile / pickle / OSError for a torn or garbled file
      raise InputError(f"sample file {str(p)!r} is corrupt ({type(err).__name__})") from None
    if missing:
      raise InputError(f"sample file {str(p)!r} lacks {', '.join(sorted(missing))}")


def _step_dirs(run_dir: Path) -> list[Path]:
  """A run directory's checkpoint folders (named by their step), oldest first."""
  root = Path(run_dir) / "checkpoints"
  return sorted(p for p in root.glob("*") if p.is_dir() and p.name.isdigit()) if root.is_dir() else []


def has_checkpoint(run_dir: Path) -> bool:
  """Whether `run_dir` holds a checkpoint that counts (a step folder with its `pidtune.json`,
  written last by `Run._save`): a run killed during its first save holds only orbax's temporary
  folder, and starts again rather than being resumed."""
  return any((p / "pidtune.json").is_file() for p in _step_dirs(run_dir))


class Run:
  """Creates (or resumes) a run directory and trains in it."""

  @classmethod
  def resume(cls, run_dir: Path, kind: str | None = None) -> "Run":
    """Continues the run in `run_dir` with the settings it was started with; `kind` (e.g.
    `single_apple`), when given, must be the kind of experiment that made it."""
    return cls(load_settings(run_dir, kind), run_dir, resume=True)

  def __init__(self, cfg: RunConfig, run_dir: Path, resume: bool = False, problem=None):
    """`problem`: the run's `Problem` (`pidtune.problem.from_config(cfg)`), when the caller has
    built it already (the scripts build it before JAX, to check every file first)."""
    cfg.validate()  # everything is checked before anything is created or written
    self.cfg, self.dir = cfg, Path(run_dir)
    self.joints = cfg.agent.joints
    if resume:
      if load_settings(self.dir).to_json() != cfg.to_json():
        raise InputError(f"cannot resume {str(self.dir)!r}: its settings.json differs from these settings")
      check_samples(self.dir)
    else:
      check_new_run_dir(self.dir)
    self.training = prepare(cfg, problem)
    t = self.training
    self.problem, self.sim, self.train_sim, self.data = t.problem, t.sim, t.train_sim, t.data
    self.train_traj, self.tuner, self.weld_report = t.train_traj, t.tuner, t.weld_report
    self.task = None if cfg.task is None else self.problem.task
    self.ckpt = ocp.StandardCheckpointer()
    if resume:
      self.state, self.wall_s = self._restore()
    else:
      self.dir.mkdir(parents=True, exist_ok=True)
      write_json(self.dir / "settings.json", {**cfg.to_json(), "environment": self._environment()})
      self.state, self.wall_s = _strong(self.tuner.init()), 0.0
    (self.dir / "samples").mkdir(exist_ok=True)

  def _environment(self) -> dict:
    """Recorded beside the settings (never compared on resume): the XLA flags, the devices, the
    joints the training model welds."""
    import jax

    return {**xla.record(), "devices": [str(d) for d in jax.local_devices()],
            "jax": jax.__version__, "train_model_welded": [list(w) for w in self.train_sim.weld],
            "weld_probe": self.weld_report}

  # ---- checkpoints ----------------------------------------------------------------------------

  def _ckpt_dir(self, step: int) -> Path:
    return (self.dir / "checkpoints" / f"{step:08d}").resolve()

  def _checkpoints(self) -> list[Path]:
    """Checkpoint folders (named by their step), oldest first."""
    return _step_dirs(self.dir)

  def _save(self, state: TrainState, wall: float) -> None:
    step = int(state.step)
    self.ckpt.save(self._ckpt_dir(step), _ckpt_state(state))
    self.ckpt.wait_until_finished()
    # Written last and atomically: a checkpoint counts only once its pidtune.json exists.
    write_json(self._ckpt_dir(step) / "pidtune.json",
               {"step": step, "wall_s": wall, "sha256": _digest(state),
                "files": _file_digests(self._ckpt_dir(step))}, indent=None)
    for old in self._checkpoints()[:-2]:  # keep the last two
      shutil.rmtree(old)

  def _restore_one(self, path: Path) -> tuple[TrainState, float]:
    meta = read_json(path / "pidtune.json", "checkpoint metadata")
    if not (isinstance(meta, dict) and isinstance(meta.get("step"), int)
            and isinstance(meta.get("wall_s"), (int, float))):
      raise InputError(f"checkpoint metadata {str(path / 'pidtune.json')!r} lacks step / wall_s")
    # Every file is checked against its sha256 before orbax reads it: a truncated or garbled
    # file is named here, instead of failing deep inside TensorStore (and its background
    # threads printing pages of tracebacks).
    for rel, want in meta.get("files", {}).items():
      f = path / rel
      if not f.is_file():
        raise InputError(f"checkpoint file {str(f)!r} is missing")
      if _sha256(f) != want:
        raise InputError(f"checkpoint file {str(f)!r} is damaged (its sha256 differs from pidtune.json)")
    fresh = self.tuner.init()
    target = jax.tree.map(ocp.utils.to_shape_dtype_struct, _ckpt_state(fresh))
    try:
      raw = self.ckpt.restore(path.resolve(), target)  # orbax takes absolute paths only
    except Exception as err:  # orbax raises many types for a corrupt or mismatched tree
      first = str(err).strip().splitlines()[0][:160] if str(err).strip() else ""
      raise InputError(f"checkpoint {str(path)!r} is corrupt or does not match these settings "
                       f"({type(err).__name__}: {first})") from None
    # Back to host and then to plain (uncommitted) device arrays, as a fresh `init()` makes them:
    # orbax commits what it restores to one device, which clashes with the batch's sharding over
    # every device inside the jitted update (the resume failure of issue 7).
    raw = jax.tree.map(lambda x: jnp.asarray(np.asarray(x)), raw)
    state = jax.tree.map(lambda t, r: jax.random.wrap_key_data(r) if _is_key(t) else r, fresh, raw)
    if int(state.step) != meta["step"]:
      raise InputError(f"checkpoint {str(path)!r} holds step {int(state.step)}, its metadata says {meta['step']}")
    if "sha256" in meta and _digest(state) != meta["sha256"]:
      raise InputError(f"checkpoint {str(path)!r} restores other numbers than were saved "
                       f"(sha256 differs from its pidtune.json)")
    return state, float(meta["wall_s"])

  def _restore(self) -> tuple[TrainState, float]:
    """The newest intact checkpoint; a corrupt newer one is moved to `corrupt/` with a note, and
    metrics / samples written after the restored step are dropped (they are redone)."""
    found = self._checkpoints()
    if not found:
      raise InputError(f"cannot resume: no checkpoint under {str(self.dir / 'checkpoints')!r}")
    errors = []  # (folder, why), newest first
    for path in reversed(found):
      try:
        state, wall = self._restore_one(path)
      except InputError as err:
        errors.append((path, str(err)))
        continue
      for bad, why in errors:
        dest = self.dir / "corrupt" / f"checkpoint-{bad.name}-{datetime.now():%Y%m%d-%H%M%S}"
        dest.parent.mkdir(exist_ok=True)
        bad.rename(dest)
        cliargs.note(f"{why}; resuming from the previous checkpoint (step {int(state.step)}); "
              f"the bad one is kept as {str(dest)!r}")
      truncate(self.dir, self.tuner.metric_fields(self.joints), int(state.step))
      return state, wall
    raise InputError("cannot resume: no intact checkpoint: " + "; ".join(why for _, why in errors))

  # ---- training -------------------------------------------------------------------------------

  def train(self, progress: bool = True, until: int | None = None) -> None:
    """Trains to `cfg.updates`, or to update `until` (the leaderboard's budgets; a test's
    interrupted run): blocks of `log_every` updates, the last one cut at the stop."""
    cfg = self.cfg
    stop = cfg.updates if until is None else min(until, cfg.updates)
    n_apples, B = len(self.train_traj), cfg.agent.batch
    path = self.dir / "metrics.csv"
    new_file = not path.is_file()
    start = int(self.state.step)
    t0 = time.perf_counter() - self.wall_s
    bar = tqdm(total=cfg.updates, initial=start, desc=cfg.experiment, disable=not progress,
               unit="update")
    with open(path, "a", newline="") as f:
      writer = csv.DictWriter(f, fieldnames=self.tuner.metric_fields(self.joints))
      if new_file:
        writer.writeheader()
      while int(self.state.step) < stop:
        step = int(self.state.step)
        k = min(cfg.log_every, stop - step)
        idx = schedule(n_apples, B, step, k, cfg.agent.seed)
        # the state replicated over the batch's mesh at every call: the update's outputs come back
        # sharded as its compiled program chose (some leaves over the batch axis), and inputs of
        # another sharding than the first call's would compile the update again
        state = jax.device_put(self.state, self.train_sim.replicated)
        self.state, m = self.tuner.run(state, self.data, idx)
        m = jax.tree.map(np.asarray, m)
        wall = time.perf_counter() - t0
        for i in range(k):
          row = {"step": step + i + 1, "reward_mean": m.reward_mean[i], "reward_max": m.reward_max[i],
                 "crash_rate": m.crash_rate[i], "wall_s": round(wall, 3), **self.tuner.metric_row(m, i)}
          writer.writerow(row)
        f.flush()
        buf = io.BytesIO()
        np.savez(buf, step=np.arange(step + 1, step + k + 1), gains=m.gains, reward=m.reward,
                 crashed=m.crashed, idx=m.idx)
        write_atomic(self.dir / "samples" / f"{step:08d}.npz", buf.getvalue())
        self._save(self.state, wall)
        bar.update(k)
        bar.set_postfix(reward=f"{m.reward_mean[-1]:.4f}", crash=f"{m.crash_rate[-1]:.2f}")
        if hasattr(self.tuner, "done") and self.tuner.done(self.state):  # early stopping (a2c's patience)
          break
    bar.close()
    self.wall_s = time.perf_counter() - t0

  def samples(self) -> dict[str, np.ndarray]:
    """All samples of the run, flattened: step `[N]`, gains `[N, J, 3]`, reward, crashed, idx."""
    blocks = [np.load(p) for p in sorted((self.dir / "samples").glob("*.npz"))]
    out = {}
    for key in ("gains", "reward", "crashed", "idx"):
      out[key] = np.concatenate([b[key].reshape((-1,) + b[key].shape[2:]) for b in blocks])
    out["step"] = np.concatenate([np.repeat(b["step"], b["reward"].shape[1]) for b in blocks])
    return out

  # ---- results --------------------------------------------------------------------------------

  def _eval(self, traj, i: int, gains) -> float:
    """The reward `pidtune evaluate` reports for these gains at apple i of `traj`: one rollout
    (B = 1, as the CLI runs it; a batched rollout may differ in the 7th digit). The padding of a
    shorter motion to the common length is masked out and leaves the reward unchanged."""
    res = self.sim.rollout(np.asarray(gains, np.float64)[None], traj.take([i]), self.joints)
    return float(res.reward[0])

  def finished(self) -> dict | None:
    """The run's `result.json` where it is whole and of this state (its update count and
    experiment this run's: nothing trained since `finish` wrote it), else None (missing, torn,
    garbled or older: `finish` must run). A resumed finished run reports it without simulating."""
    try:
      r = read_json(self.dir / "result.json", "result file")
    except InputError:
      return None
    whole = isinstance(r, dict) and all(k in r for k in ("baseline", "policy", "best_sample", "margins"))
    return r if whole and r.get("updates") == int(self.state.step) and r.get("experiment") == self.cfg.experiment else None

  def finish(self) -> dict:
    """Measures baseline / policy / best sample as `pidtune evaluate` does (one rollout each),
    writes result.json and the figures."""
    cfg, joints = self.cfg, self.joints
    smp = self.samples()
    base = G.baseline(joints, cfg.sim.pid, self.sim.arm, cfg.sim.term_columns)
    best_i = int(np.argmax(np.where(smp["crashed"], -np.inf, smp["reward"])))
    best_g = smp["gains"][best_i]
    summary = self.tuner.summary(self.state)
    per_rollout = cfg.plant_samples  # rollouts per scored gain set (1, or its plants)
    result = {"experiment": cfg.experiment, "joints": list(joints), "updates": int(self.state.step),
              "batch": cfg.agent.batch, "tuner": cfg.tuner, "plant": cfg.sim.plant, "motion": cfg.traj.motion,
              "randomize": cfg.randomize, "objective": cfg.objective, "train_model_welded": dict(self.train_sim.weld),
              "rollouts": (int(self.state.step) * cfg.agent.batch + summary.get("validation_checks", 0)
                           * cfg.agent.validation) * per_rollout + (len(joints) if cfg.tuner == "relay" else 0),
              **summary,
              "crash_rate": float(smp["crashed"].mean()),
              "wall_s": float(self.wall_s)}
    if self.task is not None:  # a task: one gain set for all its motions, scored on each
      feats = self.task.features(self.sim.arm)
      pol_all = np.asarray(self.tuner.recommend(self.state, feats))
      n = len(feats)
      for name, gs in (("baseline", [base] * n), ("policy", pol_all), ("best_sample", [best_g] * n)):
        r = [self._eval(self.train_traj, i, g) for i, g in enumerate(gs)]
        result[name] = {"gains": G.as_dict(np.mean(gs, axis=0), joints), "reward": float(np.mean(r)),
                        "per_target": r}
      result["policy"]["note"] = "gains: mean over the targets of the per-target policy gains"
      result["task"] = {"file": cfg.task, "targets": self.task.targets.tolist()}
      result["robot"] = self.sim.arm.robot.name
    elif not cfg.test_apples:  # single apple
      apple = cfg.train_apples[0]
      pol = np.asarray(self.tuner.recommend(self.state, np.array([apple])))[0]
      for name, g in (("baseline", base), ("policy", pol), ("best_sample", best_g)):
        result[name] = {"gains": G.as_dict(g, joints), "reward": self._eval(self.train_traj, 0, g)}
      result["apple"] = list(apple)
    else:
      test = np.array(cfg.test_apples)
      traj = plan(self.sim.arm, test, cfg.traj, cfg.sim.ctrl_dt)
      pol = np.asarray(self.tuner.recommend(self.state, test))
      rows = [{"apple": a.tolist(), "gains": G.as_dict(g, joints),
               "baseline_reward": self._eval(traj, i, base), "policy_reward": self._eval(traj, i, g)}
              for i, (a, g) in enumerate(zip(test, pol))]
      result["test"] = rows
      b_r = np.array([r["baseline_reward"] for r in rows])
      p_r = np.array([r["policy_reward"] for r in rows])
      result["test_improved"] = int((p_r > b_r).sum())
      result["test_total"] = len(rows)
      result["baseline"] = {"gains": G.as_dict(base, joints), "reward": float(b_r.mean())}
      result["policy"] = {"gains": G.as_dict(pol.mean(0), joints), "reward": float(p_r.mean()),
                          "note": "gains: mean over the test set of the per-apple policy gains"}
      s_r = np.array([self._eval(traj, i, best_g) for i in range(len(test))])
      result["best_sample"] = {"gains": G.as_dict(best_g, joints), "reward": float(s_r.mean())}
      # issue 22: a per-motion policy pays only if it beats one fixed set; the run's own best sample
      # is such a set (found at no extra budget; the leaderboard adds the best fixed set of a
      # fixed-gain tuner at the same budget and the per-apple oracle)
      for i, r in enumerate(rows):
        r["best_sample_reward"] = float(s_r[i])
      result["test_beats_best_sample"] = int((p_r > s_r).sum())
      plots.reward_over_apples(self.dir / "reward_over_apples_test.png", test, b_r, p_r, "test set")
      train = np.array(cfg.train_apples)  # Fig. 6.10: the same on the training apples
      pol_train = np.asarray(self.tuner.recommend(self.state, train))
      tb = np.array([self._eval(self.train_traj, i, base) for i in range(len(train))])
      tp = np.array([self._eval(self.train_traj, i, g) for i, g in enumerate(pol_train)])
      result["train_improved"] = int((tp > tb).sum())
      plots.reward_over_apples(self.dir / "reward_over_apples_train.png", train, tb, tp, "training set")
    result.update(self._margins_and_edges(result))
    write_json(self.dir / "result.json", result)
    self._figures(smp, result["baseline"]["reward"])
    return result

  def _margins_and_edges(self, result: dict) -> dict:
    """The policy's and the best sample's stability margins on the nominal plant (`pidtune
    margins`; the gate refuses a loop under its 30 deg) and each gain of theirs at its box's edge
    (`tuners.constrained.box_edges`: the robot file's box, the margin's bound for a top edge)."""
    from pidtune.tuners.constrained import box_edges

    names = [n for n in ("policy", "best_sample") if n in result]
    pb = self.problem
    g = np.stack([np.asarray([result[n]["gains"][j] for j in self.joints], np.float64) for n in names])
    m = pb.margins(g)
    return {"margins": {n: m.row(i) for i, n in enumerate(names)},
            "edges": {n: box_edges(pb, g[i]) for i, n in enumerate(names)}}

  def _figures(self, smp, baseline_reward: float) -> None:
    joints, d = self.joints, self.dir
    plots.reward_over_steps(d / "reward_over_steps.png", smp["step"], smp["reward"], smp["crashed"],
                            baseline_reward, f"{self.cfg.experiment}: reward over updates")
    low, high = G.bounds(joints, self.sim.arm, self.cfg.sim.term_columns)
    for a, j in enumerate(joints):
      plots.gains_over_steps(d / f"gains_over_steps_{j}.png", smp["step"], smp["gains"][:, a],
                             smp["crashed"], j, low[a], high[a])
      plots.gains_vs_reward(d / f"gains_vs_reward_{j}.png", smp["gains"][:, a], smp["reward"],
                            smp["crashed"], j)
    analysis.write_tables(analysis.regression(smp["gains"], smp["reward"], smp["crashed"], joints,
                                              self.cfg.sim.gain_names), d)
