"""The README's commands run as written: every line of each fenced block the README marks
`quick` (```bash quick) runs as a user would type it, from a scratch folder that sees the
repository's `tests/` (the example robots) and `experiments/`, and must exit 0. The rest of the
README's commands are the long ones (the main job, a real search), run by their own tests."""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _quick_lines() -> list[str]:
  text = (ROOT / "README.md").read_text()
  blocks = re.findall(r"```bash quick\n(.*?)```", text, re.S)
  return [ln.split("  #")[0].strip() for b in blocks for ln in b.splitlines() if ln.strip()]


def test_the_readme_marks_quick_commands():
  lines = _quick_lines()
  assert len(lines) >= 2 and all(ln.startswith(("pidtune ", "python ")) for ln in lines), lines


def test_the_readmes_quick_commands_run_as_written(tmp_path):
  for d in ("tests", "experiments"):
    (tmp_path / d).symlink_to(ROOT / d)
  env = {**os.environ, "JAX_PLATFORMS": "cpu"}
  for line in _quick_lines():
    argv = shlex.split(line)
    exe = [sys.executable, "-m", "pidtune.cli"] if argv[0] == "pidtune" else [sys.executable]
    r = subprocess.run(exe + argv[1:], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"{line}\n{r.stderr[-2000:]}"
