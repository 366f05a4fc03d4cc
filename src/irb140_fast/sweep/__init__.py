"""Sweeps: thousands of simulations declared once, run on every core or a Dask cluster.

    sweep = irb.sweep.Sweep(scenario="tracking-pid-vs-flat", case="flat, 1 kHz zero-order hold",
                            vary={"k1": irb.sweep.grid([100, 400]),
                                  "payload_mass": irb.sweep.uniform(0.0, 6.0)},
                            runs=1000, seed=0)
    table = irb.sweep.run(sweep, executor="threads")   # or "processes", or a dask Client

Declaring a sweep (``Sweep``, the distributions) needs numpy only; running one needs the
``sweep`` extra (pandas, pyarrow; dask.distributed for a cluster), imported on first use of
``run``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from .distributions import (
    choice,
    grid,
    latin_hypercube,
    log_uniform,
    normal,
    seeds,
    sobol,
    uniform,
)
from .plan import Plan
from .spec import RobotSpec, Sweep

if TYPE_CHECKING:  # what __getattr__ serves, for the type checker
    from .checkpoint import Checkpoint as Checkpoint
    from .driver import check as check
    from .driver import columns as columns
    from .driver import run as run
    from .figures import write_figures as write_figures
    from .summary import write_summary as write_summary

#: Names served by modules that import pandas (loaded on first use).
_LAZY = {"run": "driver", "check": "driver", "columns": "driver", "Checkpoint": "checkpoint",
         "write_summary": "summary", "write_figures": "figures"}

__all__ = ["Sweep", "RobotSpec", "Plan", "uniform", "normal", "log_uniform", "grid", "choice",
           "seeds", "latin_hypercube", "sobol", *_LAZY]


def __getattr__(name: str) -> object:
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
