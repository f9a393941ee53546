"""Files a user must never lose: atomic writes, checks before a file is touched, readers whose
errors name the file. No JAX here, so entry points can check their inputs before importing it."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path


class InputError(ValueError):
  """Bad input or a file that is not what it should be; entry points print it as one line."""


@contextlib.contextmanager
def atomic_paths(*paths: str | Path):
  """Temporary files beside each of `paths` (same folder, the umask's permissions rather than
  mkstemp's private 0600, the same suffix last so a writer that picks its format by it still
  can): on success each is renamed over its path, on any error they are all removed. A reader
  (or a killed writer) sees the old files or the new ones, never a torn one."""
  paths = [Path(p) for p in paths]
  tmps = []
  try:
    for p in paths:
      fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=f".tmp{p.suffix}")
      tmps.append(Path(tmp))
      os.fchmod(fd, 0o666 & ~current_umask())
      os.close(fd)
    yield tmps
    for t, p in zip(tmps, paths):
      os.replace(t, p)
  finally:
    for t in tmps:
      t.unlink(missing_ok=True)


def write_atomic(path: str | Path, data: str | bytes) -> Path:
  """Writes `data` to `path` through a temporary file in the same folder and an atomic rename
  (`atomic_paths`), flushed to disk before the rename."""
  with atomic_paths(path) as (tmp,):
    with open(tmp, "wb" if isinstance(data, bytes) else "w") as f:
      f.write(data)
      f.flush()
      os.fsync(f.fileno())
  return Path(path)


#: The folders this process holds `locked` (a count each: a nested hold of the same folder is free).
_HELD: dict[str, int] = {}


@contextlib.contextmanager
def locked(folder: str | Path):
  """Holds an exclusive lock on `folder` (its `.lock` file, `fcntl.flock`) for a read-modify-write
  of the study files in it: the processes of one study (its Ray workers, `pidtune.studies.cells`)
  append and rewrite them one at a time, so no reader sees a row another is writing. A killed
  holder's lock goes with its process (its torn row is a reader's to drop: `complete_lines`).
  Re-entrant within a process. Linux's NFS client takes flock as a lock on the server, so a
  cluster's shared folder works alike."""
  import fcntl

  key = str(Path(folder).resolve())
  if _HELD.get(key):
    _HELD[key] += 1
    try:
      yield
    finally:
      _HELD[key] -= 1
    return
  with open(Path(key) / ".lock", "a") as f:
    fcntl.flock(f.fileno(), fcntl.LOCK_EX)
    _HELD[key] = 1
    try:
      yield
    finally:
      _HELD.pop(key, None)
      fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def current_umask() -> int:
  """The process's umask (read by setting it and putting it back)."""
  mask = os.umask(0o022)
  os.umask(mask)
  return mask


def write_json(path: str | Path, obj, indent: int | None = 2) -> Path:
  return write_atomic(path, json.dumps(obj, indent=indent) + "\n")


def read_json(path: str | Path, what: str = "file"):
  """Parses a JSON file or raises `InputError` naming it (missing, unreadable or garbled)."""
  path = Path(path)
  if not path.is_file():
    raise InputError(f"{what} {str(path)!r} does not exist")
  try:
    return json.loads(path.read_bytes())
  except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
    raise InputError(f"{what} {str(path)!r} is not valid JSON ({type(err).__name__}: "
                     f"{str(err).splitlines()[0][:120]})") from None


def read_toml(path: str | Path, what: str) -> dict:
  """Parses a TOML file; `InputError` naming it (`what`: "robot file", ...), as `read_json`."""
  import tomllib

  path = Path(path)
  if not path.is_file():
    raise InputError(f"{what} {str(path)!r} does not exist")
  try:
    return tomllib.loads(path.read_text())
  except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
    raise InputError(f"{what} {str(path)!r}: not valid TOML ({err})") from None


def check_new_file(path: str | Path, overwrite: bool = False, flag: str = "--overwrite") -> Path:
  """Refuses to clobber an existing file unless asked, before any work is done."""
  path = Path(path)
  if path.is_dir():
    raise InputError(f"{str(path)!r} is a directory, not a file")
  if path.exists() and not overwrite:
    raise FileExistsError(f"{str(path)!r} already exists; pass {flag} to replace it")
  if not path.parent.is_dir():
    raise FileNotFoundError(f"directory {str(path.parent)!r} does not exist")
  return path


def line_ending(head: bytes) -> bytes:
  """The line ending of a file from its first bytes: `\\r\\n` if its first line has one, else `\\n`."""
  i = head.find(b"\n")
  return b"\r\n" if i > 0 and head[i - 1:i] == b"\r" else b"\n"


def complete_lines(raw: bytes) -> tuple[bytes, bytes]:
  """`(complete, eol)` of a stream a killed writer may have torn (a CSV of rows, a journal): the
  bytes of its complete lines, each ending at a newline (a torn last line left out), and its line
  ending (`line_ending`). Every resumable stream of pidtune is read through this one rule."""
  return raw[: raw.rfind(b"\n") + 1], line_ending(raw)


def resume_jsonl(path: str | Path, match: dict, key: str) -> dict:
  """A study's stream of one JSON object per line, for resuming: its complete rows whose fields
  equal `match`, by `row[key]`; the file is rewritten (atomically) to just those, so the partial
  last line of a killed write and the rows of other settings go."""
  path, done = Path(path), {}
  if path.is_file():
    for line in path.read_text().splitlines():
      try:
        row = json.loads(line)
      except json.JSONDecodeError:
        continue
      if isinstance(row, dict) and all(row.get(k) == v for k, v in match.items()):
        done[row[key]] = row
    write_atomic(path, "".join(json.dumps(r) + "\n" for r in done.values()))
  return done


def append_jsonl(path: str | Path, row: dict) -> None:
  """Appends one row to a study's stream (`resume_jsonl`), flushed to disk."""
  with Path(path).open("a") as f:
    f.write(json.dumps(row) + "\n")
    f.flush()
    os.fsync(f.fileno())
