"""The library under the CLI (`pidtune.api`): docs/api.md's example runs as written, and its
results are the commands' (the same figures the files hold, the CLI's reward)."""

import json
import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_docs_example_runs_and_agrees_with_its_files(tmp_path, monkeypatch, capsys):
  block = re.search(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S).group(1)
  monkeypatch.chdir(ROOT)  # the example's paths are the repository's
  ns = {"OUT": str(tmp_path / "gains.yaml")}
  exec(compile(block, "docs/api.md", "exec"), ns)
  res, base = ns["res"], ns["base"]
  gate = json.loads(Path(f"{ns['OUT']}.gate.json").read_text())
  assert res.passed == gate["passed"] and res.written == os.path.exists(ns["OUT"]) == (gate["passed"])
  assert json.loads(Path(f"{ns['OUT']}.tune.json").read_text())["gains"] == res.gains == res.report["gains"]
  assert set(res.gains) == {"yaw", "pitch", "elbow"}

  # the CLI's evaluate prints the library's reward (the same function under it)
  from pidtune import cli

  capsys.readouterr()
  assert cli.main(["evaluate", "--robot", "tests/robots/three_link/three_link.toml", "--task",
                   "tests/robots/three_link/points.toml", "--plant", "ideal", "--json"]) == 0
  assert json.loads(capsys.readouterr().out)["reward"] == base.reward


def test_import_pidtune_is_light():
  """`import pidtune` imports no JAX (a CLI error answers fast); the library is `pidtune.api`."""
  import subprocess
  import sys

  code = ("import sys, pidtune; assert 'jax' not in sys.modules; from pidtune import api; "
          "assert api.export.__module__ == 'pidtune.export.commands'; print('ok')")
  assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "ok\n"


def test_a_hebi_file_is_checked_with_its_modules_before_the_search():
  """`pidtune tune --format hebi` on the thesis arm's realistic plant: the format's check before
  the search builds the file with the metadata naming the joints on their modules (it refused
  every such tune once, "J1, J2 were tuned on the host's PID")."""
  import dataclasses

  from pidtune import settings as S
  from pidtune.export import commands, source
  from pidtune.problem import load_problem

  problem = load_problem(sim=S.SimSettings(plant="realistic"))
  src = source.from_cli({}, "realistic", "slow", None, None)
  src = dataclasses.replace(src, sim=problem.sim, gains={j: [15.0, 0.0, 1.0] for j in problem.joints})
  import tempfile

  with tempfile.TemporaryDirectory() as tmp:
    out, report, _ = commands.check_export(src, S.ExportSettings(format="hebi", out=f"{tmp}/g.xml"), problem)
  assert str(out).endswith("g.xml") and str(report).endswith("g.xml.gate.json")
