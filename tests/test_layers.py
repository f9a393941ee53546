"""The package's layers: every import inside `pidtune/` (module-level and lazy, inside functions)
runs down or across the layer order below, never back up. The order is the one the house's drawing
measures (docs/design.md): the settings and file helpers at the bottom, then the robot, the gains,
the simulation, the tuners and the Problem, the flags, the runs, the export and its gate's report,
the commands on top. A new arrow back up (say `sim/` importing `export/`) fails here, naming it."""

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "pidtune"

#: low to high; a module may import its own layer and any below
LAYERS = (
    {"settings", "files", "cliargs", "cache", "xla", "version", "__init__"},
    {"robots"},
    {"gains"},
    {"sim"},
    {"tuners", "problem"},
    {"flags"},
    {"run"},
    {"export"},
    {"identify", "studies"},
    {"api"},
    {"cli"},
)


def _layer(parts: list[str]) -> int:
  """The layer of the module `pidtune.<parts>` (its first component: a subpackage or a module)."""
  head = parts[0] if parts else "__init__"
  for i, names in enumerate(LAYERS):
    if head in names:
      return i
  raise AssertionError(f"pidtune.{'.'.join(parts)} is in no layer of tests/test_layers.py: give it one")


def _imports(path: Path):
  """`(line, imported module parts)` of every pidtune import in the file, lazy ones included."""
  tree = ast.parse(path.read_text())
  for node in ast.walk(tree):
    if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module.split(".")[0] == "pidtune":
      base = node.module.split(".")[1:]
      if base:
        yield node.lineno, base
      else:  # `from pidtune import flags, gains as G` (or a name of the package's own __init__)
        for alias in node.names:
          module = (PKG / alias.name).is_dir() or (PKG / f"{alias.name}.py").is_file()
          yield node.lineno, [alias.name if module else "__init__"]
    elif isinstance(node, ast.Import):
      for alias in node.names:
        if alias.name.split(".")[0] == "pidtune" and "." in alias.name:
          yield node.lineno, alias.name.split(".")[1:]


def test_no_import_runs_back_up_the_layers():
  back = []
  files = sorted(PKG.rglob("*.py"))
  assert len(files) > 50  # the scan reads the package, not an empty folder
  for path in files:
    rel = path.relative_to(PKG).with_suffix("").parts
    here = _layer(list(rel))
    for line, parts in _imports(path):
      there = _layer(parts)
      if there > here:
        back.append(f"pidtune/{'/'.join(rel)}.py:{line} imports pidtune.{'.'.join(parts)} (layer {there} > {here})")
  assert not back, "imports back up the layers:\n" + "\n".join(back)


def test_the_scan_sees_a_lazy_import_back_up(tmp_path):
  """The scan itself: a function-level import of export/ from sim/ is found."""
  f = tmp_path / "m.py"
  f.write_text("def g():\n  from pidtune.export import gate\n  return gate\n")
  assert [(ln, p) for ln, p in _imports(f)] == [(2, ["export"])]
  assert _layer(["export"]) > _layer(["sim", "rollout"])
