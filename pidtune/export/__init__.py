"""Tuned gains out of the simulator: the safety gate (`gate`), the file formats (`ros2_control`,
`hebi`, `plain`) with a reader for each, where the gains come from (`source`), and the video of a
motion (`video`). `write_text` / `read` dispatch on the format; no JAX here."""

from __future__ import annotations

from pathlib import Path

from pidtune.export import hebi, plain, ros2_control
from pidtune.export.gainset import GainFile
from pidtune.files import InputError

FORMATS = ("ros2", "hebi", "json", "yaml")
SUFFIX = {"ros2": ".yaml", "hebi": ".xml", "json": ".json", "yaml": ".yaml"}


def dumps(gf: GainFile, fmt: str, ros_distro: str = "jazzy", controller: str = ros2_control.DEFAULT_CONTROLLER) -> str:
  if fmt == "ros2":
    return ros2_control.dump(gf, ros_distro, controller)
  if fmt == "hebi":
    return hebi.dump(gf)
  if fmt == "json":
    return plain.dump_json(gf)
  if fmt == "yaml":
    return plain.dump_yaml(gf)
  raise InputError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")


def read(path: str | Path) -> GainFile:
  """Any exported file, its format told by its suffix and content; InputError naming the file."""
  path = Path(path)
  if not path.is_file():
    raise InputError(f"gain file {str(path)!r} does not exist")
  try:
    text = path.read_text()
  except (OSError, UnicodeDecodeError) as err:
    raise InputError(f"gain file {str(path)!r} cannot be read ({type(err).__name__})") from None
  suffix = path.suffix.lower()
  if suffix == ".xml":
    return hebi.load(text, path)
  if suffix == ".json":
    return plain.load(text, path, "json")
  if suffix in (".yaml", ".yml"):
    return ros2_control.load(text, path) if "ros__parameters" in text else plain.load(text, path, "yaml")
  raise InputError(f"gain file {str(path)!r}: unknown suffix {suffix!r} (.yaml, .yml, .xml or .json)")

