"""pidtune: a JAX-vectorised PID autotuner for the apple-harvesting arm of the 2020 thesis."""

__version__ = "0.1.0"
