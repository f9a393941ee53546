"""Thesis 5.1.1: tune J1, J2 or both for the motion to one apple with batched A2C.

    python experiments/single_apple.py                 # both joints, default (batched) preset
    python experiments/single_apple.py --joints J1 --preset thesis
    python experiments/single_apple.py --resume runs/single_apple-both-...
"""

import sys

from pidtune.run.presets import SingleApple, single_config
from pidtune.run.runner import main

if __name__ == "__main__":
  sys.exit(main(SingleApple, single_config, "single_apple", description=__doc__))
