"""Every fault case of issue 7 run as a user would, on a code tree: exit code, the last stderr
line, whether watched files changed, wall time. Run it on two checkouts to compare them:

    python experiments/fault_cases.py . after.json
    git worktree add /tmp/old 726a705 && python experiments/fault_cases.py /tmp/old before.json

(tests/test_faults.py checks the same cases on this tree; this script is for before/after tables.)
"""
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if len(sys.argv) != 3:
  sys.exit("usage: fault_cases.py TREE OUT.json")
TREE = Path(sys.argv[1]).resolve()
PY = sys.executable
ENV = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
ENV["PYTHONPATH"] = str(TREE)
W = Path(tempfile.mkdtemp(prefix="cases-"))
SINGLE, MULTI = str(TREE / "experiments/single_apple.py"), str(TREE / "experiments/multi_apple.py")
PID = [PY, "-m", "pidtune.cli"]
rows = []


def digest(paths):
  h = hashlib.sha256()
  for p in paths:
    p = Path(p)
    for f in sorted(p.rglob("*")) if p.is_dir() else [p]:
      if f.is_file():
        h.update(str(f).encode() + f.read_bytes())
      else:
        h.update(str(f).encode())
    h.update(str(p.exists()).encode())
  return h.hexdigest()


def case(name, cmd, watch=(), timeout=300, pre=None):
  if pre:
    pre()
  before = digest(watch)
  t0 = time.monotonic()
  try:
    p = subprocess.run(cmd, env=ENV, cwd=TREE, capture_output=True, text=True, timeout=timeout)
    rc, err = p.returncode, p.stderr
  except subprocess.TimeoutExpired as e:
    rc, err = "timeout", (e.stderr or b"").decode() if isinstance(e.stderr, bytes) else (e.stderr or "")
  wall = time.monotonic() - t0
  lines = [l for l in err.strip().splitlines() if l.strip() and not l.startswith(("WARNING", "  warnings"))]
  tb = any(l.startswith("Traceback") for l in lines)
  last = lines[-1][:200] if lines else ""
  rows.append({"case": name, "rc": rc, "traceback": tb, "stderr_lines": len(lines), "last": last,
               "unchanged": digest(watch) == before if watch else None, "wall_s": round(wall, 2)})
  print(json.dumps(rows[-1]), flush=True)


# -- a finished tiny run and a multi-apple run dir, made by this tree itself
run = W / "run"
print("making runs", flush=True)
subprocess.run([PY, SINGLE, "--joints", "J2", "--updates", "4", "--batch", "4", "--log-every", "2",
                "--run-dir", str(run), "--no-progress"], env=ENV, cwd=TREE, capture_output=True, check=True)
multi = W / "multi"
subprocess.run([PY, MULTI, "--n-train", "2", "--n-test", "2", "--epochs", "1", "--batch", "2",
                "--run-dir", str(multi), "--no-progress"], env=ENV, cwd=TREE, capture_output=True, check=True)

# 1. SIGKILL after the first checkpoint on the default batch (B = 64, two devices), then resume
k = W / "killed"
p = subprocess.Popen([PY, SINGLE, "--updates", "12", "--log-every", "2", "--run-dir", str(k), "--no-progress"],
                     env=ENV, cwd=TREE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
while not any((k / "checkpoints").glob("*/pidtune.json")):
  assert p.poll() is None, "the run to kill ended early"
  time.sleep(0.05)
p.send_signal(signal.SIGKILL)
p.wait()
case("1 resume after SIGKILL, B=64, 2 devices", [PY, SINGLE, "--resume", str(k), "--no-progress"], timeout=600)
try:
  import csv
  steps = [int(r["step"]) for r in csv.DictReader(open(k / "metrics.csv"))]
  rows[-1]["metrics_steps_once"] = steps == list(range(1, 13))
except Exception as e:
  rows[-1]["metrics_steps_once"] = repr(e)[:80]

# 2. sweep --out on files that are not this sweep's
rj = W / "result.json"
case("2a sweep --out result.json", [*PID, "sweep", "--grid", "J1.Kp=0:1000:2", "--out", str(rj), "--no-plots"],
     [rj], pre=lambda: shutil.copy(run / "result.json", rj))
txt = W / "one_line.txt"
case("2b sweep --out one-line text file", [*PID, "sweep", "--grid", "J1.Kp=0:1000:2", "--out", str(txt), "--no-plots"],
     [txt], pre=lambda: txt.write_text("my notes, no newline"))
crlf = W / "crlf.csv"
subprocess.run([*PID, "sweep", "--grid", "J1.Kp=0:1000:4", "--out", str(crlf), "--no-plots", "--no-progress"],
               env=ENV, cwd=TREE, capture_output=True)
full = crlf.read_bytes()
torn = full[: full.index(b"\n", full.index(b"\n") + 1) + 25]
case("2c torn sweep rerun (CRLF kept?)", [*PID, "sweep", "--grid", "J1.Kp=0:1000:4", "--out", str(crlf), "--no-plots",
                                        "--no-progress"], pre=lambda: crlf.write_bytes(torn))
rows[-1]["csv_identical_to_uninterrupted"] = crlf.read_bytes() == full

# 4. --resume on another experiment's run directory
case("4 single_apple.py --resume MULTI_DIR", [PY, SINGLE, "--resume", str(multi), "--no-progress"], [multi])

# 5. corrupt checkpoint / garbled settings / garbled checkpoint metadata
def corrupt_copy(dst, what):
  def pre():
    shutil.rmtree(dst, ignore_errors=True)
    shutil.copytree(run, dst)
    ck = sorted((dst / "checkpoints").glob("[0-9]*"))[-1]
    if what == "truncate":
      f = max((f for f in ck.rglob("*") if f.is_file()), key=lambda f: f.stat().st_size)
      os.truncate(f, f.stat().st_size // 2)
    elif what == "settings":
      (dst / "settings.json").write_text((dst / "settings.json").read_text()[:-40])
    else:
      (ck / "pidtune.json").write_text('{"step": 4, "wall')
  return pre

for what in ("truncate", "settings", "meta"):
  d = W / f"c_{what}"
  case(f"5 resume with {what} broken", [PY, SINGLE, "--resume", str(d), "--no-progress"], pre=corrupt_copy(d, what))

# 6. bad input
full_dir = W / "full"
full_dir.mkdir()
(full_dir / "x").write_text("x")
(W / "empty").mkdir()
two = W / "two.csv"
two.write_text("J1.Kp,J1.Ki,J1.Kd\n100,0\n")
chunk_out = W / "chunk.csv"
for name, cmd, watch in [
    ("6 --resume missing dir", [PY, SINGLE, "--resume", str(W / "missing")], []),
    ("6 --resume empty dir", [PY, SINGLE, "--resume", str(W / "empty")], [W / "empty"]),
    ("6 --run-dir non-empty", [PY, SINGLE, "--run-dir", str(full_dir)], [full_dir]),
    ("6 --batch 0", [PY, SINGLE, "--batch", "0", "--run-dir", str(W / "b0")], [W / "b0"]),
    ("6 apple out of range", [PY, SINGLE, "--apple", "0", "0.9", "0.5", "--run-dir", str(W / "a0")], [W / "a0"]),
    ("6 evaluate --sim-dt 0", [*PID, "evaluate", "--sim-dt", "0"], []),
    ("6 sweep --chunk -1", [*PID, "sweep", "--samples", "4", "--chunk", "-1", "--out", str(chunk_out), "--no-plots"], [chunk_out]),
    ("6 --gains-csv row of 2 cells", [*PID, "sweep", "--joints", "J1", "--gains-csv", str(two), "--out", str(W / "g.csv")], [W / "g.csv"]),
    ("6 grid 1e5 x 1e5", [*PID, "sweep", "--grid", "J1.Kp=0:1000:100000", "J1.Kd=0:100:100000", "--out", str(W / "h.csv")], [W / "h.csv"]),
    ("6 --samples 0", [*PID, "sweep", "--samples", "0", "--out", str(W / "s0.csv")], [W / "s0.csv"]),
    ("6 --gains J1 twice", [*PID, "evaluate", "--gains", "J1=1,0,0", "--gains", "J1=2,0,0"], []),
    ("6 single_apple.py --help", [PY, SINGLE, "--help"], []),
]:
  case(name, cmd, watch)

# 7. negative x
case("7 evaluate --apple -0.3,0.6,0.5", [*PID, "evaluate", "--apple", "-0.3,0.6,0.5", "--json"])
# 8. one gain set over two apples
one = W / "one.csv"
one.write_text("J1.Kp,J1.Ki,J1.Kd,J2.Kp,J2.Ki,J2.Kd\n800,0.5,5,800,0.2,5\n")
case("8 sweep one gain set x 2 apples", [*PID, "sweep", "--joints", "J1", "J2", "--gains-csv", str(one),
                                         "--apple=0.1,0.6,0.5", "--apple=-0.2,0.7,0.5", "--out", str(W / "f.csv"),
                                         "--no-progress"])
json.dump(rows, open(sys.argv[2], "w"), indent=1)
