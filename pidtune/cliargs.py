"""Command-line plumbing shared by `pidtune` and the experiment scripts: a parser whose errors are
one line (`pidtune: error: ...`, exit 2), flags generated from a frozen settings dataclass (help
from the docstring under each field, as tyro and cleanrl write them), and the rewrite that lets a
negative coordinate follow its flag. Standard library only: imported before JAX, so `--help` and
bad flags are answered at once.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import re
import sys
import textwrap
import types
import typing
from pathlib import Path

# A value that starts with '-' but is a number or a list of numbers ("-0.3,0.6,0.5").
_NUMBERS = re.compile(r"^-\.?\d[\d.eE+-]*(,[-+]?[\d.eE+-]+)*$")


class Parser(argparse.ArgumentParser):
  """argparse with one-line errors: `pidtune: error: <what> ` on stderr, exit status 2."""

  def error(self, message: str):
    fail(message)


def error(message) -> None:
  """`pidtune: error: <message>` on stderr, on one line (however the message was wrapped)."""
  print(f"pidtune: error: {' '.join(str(message).split())}", file=sys.stderr)


def fail(message) -> typing.NoReturn:
  error(message)
  sys.exit(2)


def note(message: str) -> None:
  """`pidtune: note: <message>` on stderr: something the user should know; the job goes on."""
  print(f"pidtune: note: {message}", file=sys.stderr, flush=True)


def add_ray(parser: argparse.ArgumentParser) -> None:
  """A study's `--ray` and `--workers` (`pidtune.studies.cells`)."""
  parser.add_argument("--ray", default="off", metavar="off|local|auto|ADDRESS",
                      help="where the study's independent cells run: off (default) in this process; local: a Ray "
                           "started on this machine; auto: the running Ray cluster; or a cluster's address "
                           "(pip install 'pidtune[cluster]')")
  parser.add_argument("--workers", type=int, default=None, help="--ray local's workers (default: one per core)")


def ray_problem(mode: str, workers: int | None = None) -> str | None:
  """What is wrong with `--ray MODE --workers N` on this machine, in one line, or None: Ray not
  installed, `--workers` without `--ray local` or under 1 (`pidtune.studies.cells.check`)."""
  import importlib.util

  if workers is not None and workers < 1:
    return f"--workers must be >= 1, got {workers}"
  if mode == "off":
    return "--workers is the local Ray's size: give it with --ray local" if workers is not None else None
  if workers is not None and mode != "local":
    return "--workers is the local Ray's size; a cluster's workers are its nodes' cores"
  if importlib.util.find_spec("ray") is None:
    return f"--ray {mode} needs Ray: pip install 'pidtune[cluster]'"
  return None


def check_ray(args: argparse.Namespace) -> None:
  """`--ray` and `--workers` checked before any work: one line each (`ray_problem`)."""
  msg = ray_problem(args.ray, args.workers)
  if msg:
    fail(msg)


def join_negative_values(argv: list[str], options: set[str]) -> list[str]:
  """`--apple -0.3,0.6,0.5` -> `--apple=-0.3,0.6,0.5` for the given single-value options
  (argparse would read the value as a flag)."""
  out, i = [], 0
  while i < len(argv):
    if argv[i] in options and i + 1 < len(argv) and _NUMBERS.match(argv[i + 1]):
      out.append(f"{argv[i]}={argv[i + 1]}")
      i += 2
    else:
      out.append(argv[i])
      i += 1
  return out


def field_docs(cls) -> dict[str, str]:
  """The docstring written under each field of a dataclass (and its bases)."""
  docs: dict[str, str] = {}
  for klass in reversed(cls.__mro__[:-1]):
    try:
      tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
    except (OSError, TypeError):
      continue
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for stmt, nxt in zip(body, body[1:]):
      if (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)
          and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
          and isinstance(nxt.value.value, str)):
        docs[stmt.target.id] = " ".join(nxt.value.value.split())
  return docs


def _unwrap_optional(tp):
  args = typing.get_args(tp)
  if typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in args:
    rest = [a for a in args if a is not type(None)]
    return rest[0] if len(rest) == 1 else tp
  return tp


def add_dataclass(parser: argparse.ArgumentParser, cls) -> None:
  """One `--flag-name` per field of `cls`: bool -> a switch, Literal -> choices, `X | None`,
  int / float / str / Path, and `tuple[float, ...]` of fixed length -> that many numbers."""
  hints = typing.get_type_hints(cls)
  docs = field_docs(cls)
  for f in dataclasses.fields(cls):
    tp = _unwrap_optional(hints[f.name])
    flag = "--" + f.name.replace("_", "-")
    default = f.default
    help_ = docs.get(f.name, "")
    if tp is bool:
      parser.add_argument(flag, action="store_true", help=help_)
      continue
    kw: dict = {"default": default, "dest": f.name}
    if typing.get_origin(tp) is typing.Literal:
      kw["choices"] = list(typing.get_args(tp))
    elif typing.get_origin(tp) is tuple and typing.get_args(tp)[-1] is Ellipsis:
      kw.update(nargs="+", type=typing.get_args(tp)[0], metavar=f.name.rstrip("s").upper())
    elif typing.get_origin(tp) is tuple:
      items = typing.get_args(tp)
      kw.update(nargs=len(items), type=items[0], metavar=tuple(f.name[0].upper() + str(i)
                                                                for i in range(len(items))))
    elif tp in (int, float, str, Path):
      kw["type"] = tp
    else:  # pragma: no cover - a settings field of a type this helper does not know
      raise TypeError(f"{cls.__name__}.{f.name}: unsupported type {tp}")
    if default is not None and default is not dataclasses.MISSING:
      help_ += f" (default: {' '.join(map(str, default)) if isinstance(default, tuple) else default})"
    parser.add_argument(flag, help=help_, **kw)


def from_namespace(cls, ns: argparse.Namespace):
  values = {}
  for f in dataclasses.fields(cls):
    v = getattr(ns, f.name)
    values[f.name] = tuple(v) if isinstance(v, list) else v
  return cls(**values)
