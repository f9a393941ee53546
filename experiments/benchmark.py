"""Benchmark: batched MJX closed loop vs C MuJoCo, side by side in one run (= `pidtune bench`).

    python experiments/benchmark.py            # full: the README table
    python experiments/benchmark.py --quick    # a few seconds of each stage (CI)

Writes bench.json and bench.md to --out. Timings are figures to read, not assertions.
"""

import sys

from pidtune.studies.report import main

# No use_all_cpu_cores() here: the report measures one device in this process and every core
# in a subprocess it starts itself, side by side.
if __name__ == "__main__":
  sys.exit(main(prog="benchmark.py"))
