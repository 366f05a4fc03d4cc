"""The tracking-lqr-vs-flat comparison (issue 12): run it and print its table.

Usage: python benchmarks/lqr_vs_flat.py
"""

from __future__ import annotations

from irb140_fast.sim.scenarios.base import run_cases
from irb140_fast.sim.scenarios.lqr import tracking_lqr_vs_flat
from irb140_fast.study import render


def main() -> None:
    sc = tracking_lqr_vs_flat()
    print(render.table(run_cases(sc, sc.cases)))


if __name__ == "__main__":
    main()
