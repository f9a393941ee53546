"""Thesis 5.1.2: learn gains as a function of the apple; 100 training and 100 test apples.

    python experiments/multi_apple.py
    python experiments/multi_apple.py --preset thesis
    python experiments/multi_apple.py --resume runs/multi_apple-...
"""

import sys

from pidtune.run.presets import MultiApple, multi_config
from pidtune.run.runner import main

if __name__ == "__main__":
  sys.exit(main(MultiApple, multi_config, "multi_apple", description=__doc__))
