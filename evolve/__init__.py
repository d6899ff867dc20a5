"""HyperNEAT evolution of construction controllers: ``python -m evolve`` and its Python API."""

from evolve.config import TASKS, ConfigError, EvolveConfig
from evolve.loop import Run, RunDirError, load_run, run
from evolve.matrix import matrix
from evolve.reevaluate import reevaluate
from evolve.sweep import sweep

__all__ = ["TASKS", "ConfigError", "EvolveConfig", "Run", "RunDirError", "load_run", "matrix",
           "reevaluate", "run", "sweep"]
