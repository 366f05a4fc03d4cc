"""The robustness study of ``irb140-fast paper --all``: flat control against PID + G when
the plant carries an unknown payload and the controllers' model has wrong masses.

One sweep (``irb140_fast.sweep``) of the tracking scenario, 1,000 runs on threads: the
plant carries a payload drawn uniformly in 0–6 kg at the tool (``Robot.with_payload``), the
controller's model has every link mass and inertia scaled by a factor drawn uniformly in
0.9–1.1 (``model_mass_scale``: a ±10 % mass error), and the two controllers alternate run
by run. Nothing compiles: every variant is a parameter vector on the same C.

Needs the ``sweep`` extra (pandas) and matplotlib; imported only by ``paper --all``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._typing import RobotLike
from ..robot import Robot
from ..sweep import Sweep, grid, uniform
from ..sweep.driver import run
from ..sweep.figures import distribution_figure, parameter_figure
from ..sweep.summary import QUANTILES

SCENARIO = "tracking-pid-vs-flat"
#: flat at its digital rate; PID + G continuous (its 1 kHz sampled loop is unstable on the
#: wrist, see the tracking scenario), both at a 1 ms step.
CASES = ("flat, 1 kHz zero-order hold", "PID + G, paper gains, SDIRK3 1 ms")
RUNS = 1000
PAYLOAD_KG = (0.0, 6.0)
MASS_ERROR = (0.9, 1.1)
PAYLOAD_BINS = (0.0, 2.0, 4.0, 6.0)
MASS_BINS = (0.9, 0.95, 1.0, 1.05, 1.1)


def robustness_sweep(runs: int = RUNS, seed: int = 0, robot: Robot | None = None) -> Sweep:
    """The declared sweep: ``runs`` runs, the cases alternating (a grid), on ``robot``
    (default the IRB 140)."""
    return Sweep(scenario=SCENARIO, case=CASES[0], runs=runs, seed=seed, robot=robot,
                 vary={"case": grid(list(CASES)), "payload_mass": uniform(*PAYLOAD_KG),
                       "model_mass_scale": uniform(*MASS_ERROR)})


def run_robustness(out: Path, runs: int = RUNS, workers: int | None = None,
                   dpi: int = 80, robot: RobotLike | None = None) -> dict[str, Any]:
    """Run the sweep on threads, write its two figures into ``out``; returns the summary
    entry (runs, times, figure names, per-controller figures, and the markdown section)."""
    if robot is not None and not isinstance(robot, Robot):
        raise TypeError(f"robot: expected a Robot (a sweep rebuilds it from its description), "
                        f"got {type(robot).__name__}")
    sweep = robustness_sweep(runs, robot=robot)
    start = time.perf_counter()
    table = run(sweep, executor="threads", workers=workers)
    sweep_s = time.perf_counter() - start
    figures = [distribution_figure(table, out / "robustness-errors.png", dpi).name,
               parameter_figure(table, sweep, out / "robustness-parameters.png", dpi).name]
    per_case = {case: _figures(group) for case, group in table.groupby("case", sort=False)}
    entry: dict[str, Any] = {
        "runs": len(table), "sweep_wall_time_s": sweep_s,
        "wall_time_s": time.perf_counter() - start,
        "simulation_time_s": float(table["wall_time_s"].sum()),
        "statuses": {str(k): int(v) for k, v in table["status"].value_counts().items()},
        "figures": figures, "per_controller": per_case,
    }
    entry["markdown"] = _markdown(table, entry)
    return entry


def _figures(group: pd.DataFrame) -> dict[str, Any]:
    ok = group[group["status"] == "ok"]
    e = ok["max_error_rad"].to_numpy(dtype=float)
    return {"runs": len(group), "ok": len(ok),
            "max_error_rad_quantiles": {f"{q:g}": float(np.quantile(e, q)) for q in QUANTILES}
            if e.size else {}}


def binned_table(table: pd.DataFrame, column: str, bins: tuple[float, ...],
                 label: str) -> str:
    """Markdown: per controller and ``column`` bin, runs, ok runs, median / 95 % / worst
    max |e| (rad) over the ok runs."""
    names = [f"{lo:g}–{hi:g}" for lo, hi in zip(bins[:-1], bins[1:])]
    binned = table.assign(bin=pd.cut(table[column], list(bins), labels=names,
                                     include_lowest=True))
    lines = [f"| controller | {label} | runs | ok | median max \\|e\\| (rad) | q95 | worst |",
             "|---|---|---|---|---|---|---|"]
    for (case, name), group in binned.groupby(["case", "bin"], sort=True, observed=True):
        e = group.loc[group["status"] == "ok", "max_error_rad"].to_numpy(dtype=float)
        cells = ([f"{np.median(e):.3g}", f"{np.quantile(e, 0.95):.3g}", f"{e.max():.3g}"]
                 if e.size else ["—"] * 3)
        lines.append(f"| {case} | {name} | {len(group)} | {e.size} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def _markdown(table: pd.DataFrame, entry: dict[str, Any]) -> str:
    lines = [
        f"## robustness: payload and mass errors ({entry['runs']} runs)", "",
        f"A sweep of `{SCENARIO}`: the plant carries a payload uniform in "
        f"{PAYLOAD_KG[0]:g}–{PAYLOAD_KG[1]:g} kg at the tool, which the controllers do not "
        f"know; their model has every link mass and inertia scaled by a factor uniform in "
        f"{MASS_ERROR[0]:g}–{MASS_ERROR[1]:g} (±10 %). Cases alternate run by run: "
        + ", ".join(f"`{c}`" for c in CASES) + ". The plant and model variants are "
        "parameter vectors on the same compiled code. "
        f"{entry['sweep_wall_time_s']:.2f} s wall for the sweep on threads "
        f"({entry['simulation_time_s']:.2f} s of simulations summed over runs); statuses "
        f"{entry['statuses']}.", "",
        binned_table(table, "payload_mass", PAYLOAD_BINS, "payload (kg)"), "",
        binned_table(table, "model_mass_scale", MASS_BINS, "model mass ×"), "",
    ]
    lines += [f"![robustness]({f})" for f in entry["figures"]] + [""]
    return "\n".join(lines)
