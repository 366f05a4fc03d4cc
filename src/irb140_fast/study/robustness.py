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
from ..sweep.runner import run_many, setup_of
from ..sweep.summary import QUANTILES
from .forked import Forked

SCENARIO = "tracking-pid-vs-flat"
#: The SDIRK3 step of the PID + G runs (s). L-stable, so the wrist's unresolved pole is damped
#: at any step; the error itself is smooth on the 5 s trajectory: on draws of the sweep its
#: max |e| agrees with the 1 ms run within MAX_ERROR_RTOL (tests/study/test_study_robustness,
#: and every study re-runs a few of its runs at 1 ms: ``step_check``) at 1/7 of the cost
#: (1/13 with NEWTON_TOL).
STIFF_STEP = 0.02
#: SDIRK3's Newton tolerance in the sweep (relative; the paper study's runs keep the C
#: default 1e-12): 100 times below the 20 ms step's truncation error (~1e-7 rad), and it
#: halves a PID + G run's cost (3.0 -> 1.65 ms: fewer iterations and Jacobians).
NEWTON_TOL = 1e-9
#: The sweep's options: the scenario builder's (its PID + G case at STIFF_STEP) and
#: simulate's (NEWTON_TOL; the flat runs, RK4, ignore it).
OPTIONS = {"stiff_step": STIFF_STEP, "newton_tol": NEWTON_TOL}
#: flat at its digital rate, 1 ms step; PID + G continuous (its 1 kHz sampled loop is
#: unstable on the wrist, see the tracking scenario) by SDIRK3 at STIFF_STEP.
CASES = ("flat, 1 kHz zero-order hold", f"PID + G, paper gains, SDIRK3 {STIFF_STEP * 1e3:g} ms")
#: The same case at the paper study's 1 ms step: the reference of ``step_check``.
REFERENCE_CASE = "PID + G, paper gains, SDIRK3 1 ms"
#: Relative agreement of the PID + G max |e| at STIFF_STEP and NEWTON_TOL with the 1 ms,
#: 1e-12 run (measured over the sweep's 500 PID + G runs: worst 1.9e-5, median 9e-8, worst
#: 1.8e-7 rad; mostly the max sampled at 50 Hz instead of 1 kHz).
MAX_ERROR_RTOL = 1e-4
#: Per joint, the step's truncation error (rad): it shows on the wrist's tiny errors (measured
#: ~1e-7 rad against Radau, tests/study/test_study_robustness.py); the max |e| the study
#: reports is a larger joint's.
JOINT_ATOL = 3e-7
#: Runs of the sweep re-run at 1 ms by ``step_check`` (the extreme payloads).
CHECKED_RUNS = 2
RUNS = 1000
PAYLOAD_KG = (0.0, 6.0)
MASS_ERROR = (0.9, 1.1)
PAYLOAD_BINS = (0.0, 2.0, 4.0, 6.0)
MASS_BINS = (0.9, 0.95, 1.0, 1.05, 1.1)


def robustness_sweep(runs: int = RUNS, seed: int = 0, robot: Robot | None = None) -> Sweep:
    """The declared sweep: ``runs`` runs, the cases alternating (a grid), on ``robot``
    (default the IRB 140)."""
    return Sweep(scenario=SCENARIO, case=CASES[0], runs=runs, seed=seed, robot=robot,
                 options=OPTIONS,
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
    # Its two figures side by side: the sweep's threads have ended, a child may fork.
    second = Forked(lambda: parameter_figure(table, sweep, out / "robustness-parameters.png",
                                             dpi).name)
    check = step_check(table, robot)
    figures = [distribution_figure(table, out / "robustness-errors.png", dpi).name,
               second.result()]
    per_case = {case: _figures(group) for case, group in table.groupby("case", sort=False)}
    entry: dict[str, Any] = {
        "runs": len(table), "sweep_wall_time_s": sweep_s,
        "wall_time_s": time.perf_counter() - start,
        "simulation_time_s": float(table["wall_time_s"].sum()),
        "statuses": {str(k): int(v) for k, v in table["status"].value_counts().items()},
        "figures": figures, "per_controller": per_case, "step_check": check,
    }
    entry["markdown"] = _markdown(table, entry)
    return entry


def step_check(table: pd.DataFrame, robot: Robot | None = None,
               runs: int = CHECKED_RUNS) -> dict[str, Any]:
    """Re-run ``runs`` of the sweep's ok PID + G runs (the lightest and heaviest payloads) at
    the 1 ms step: their max |e| and the worst relative difference from the sweep's."""
    pid = table[(table["case"] == CASES[1]) & (table["status"] == "ok")]
    pid = pid.sort_values("payload_mass", kind="stable")
    rows = pid.iloc[np.unique(np.linspace(0, len(pid) - 1, runs).round().astype(int))] \
        if len(pid) else pid
    values = [{"payload_mass": float(r.payload_mass),
               "model_mass_scale": float(r.model_mass_scale)} for r in rows.itertuples()]
    setup = setup_of(Sweep(scenario=SCENARIO, case=REFERENCE_CASE, robot=robot))
    done = run_many(setup, values, [False] * len(values))
    fine = np.array([row["max_error_rad"] for row, _ in done], dtype=float)
    coarse = rows["max_error_rad"].to_numpy(dtype=float)
    rel = np.abs(coarse / fine - 1.0) if fine.size else np.zeros(0)
    return {"runs": [int(r) for r in rows["run"]], "step_s": STIFF_STEP,
            "max_error_rad": coarse.tolist(), "max_error_rad_1ms": fine.tolist(),
            "worst_relative_difference": float(rel.max()) if rel.size else float("nan"),
            "rtol": MAX_ERROR_RTOL}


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


def _check_markdown(check: dict[str, Any]) -> str:
    """The sentence on the PID + G step: what it is and how it was checked."""
    step = check["step_s"] * 1e3
    rel = check["worst_relative_difference"]
    ok = "within" if rel <= check["rtol"] else "NOT within"
    return (f"The PID + G runs take SDIRK3 steps of {step:g} ms (samples every {step:g} ms; "
            f"Newton tolerance {NEWTON_TOL:g}; the paper study's scenario uses 1 ms and "
            "1e-12): L-stable, and the error is smooth on the 5 s trajectory. Check: runs "
            f"{check['runs']} (lightest and heaviest payload) re-run at 1 ms give max |e| "
            f"{_list(check['max_error_rad_1ms'])} rad against "
            f"{_list(check['max_error_rad'])} rad, a relative difference of {rel:.1e}, "
            f"{ok} the stated {check['rtol']:g} (per joint the step's truncation error is "
            "about 1e-7 rad, seen only on the wrist's tiny errors).")


def _list(values: list[float]) -> str:
    return ", ".join(f"{v:.6g}" for v in values)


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
        _check_markdown(entry["step_check"]), "",
        binned_table(table, "payload_mass", PAYLOAD_BINS, "payload (kg)"), "",
        binned_table(table, "model_mass_scale", MASS_BINS, "model mass ×"), "",
    ]
    lines += [f"![robustness]({f})" for f in entry["figures"]] + [""]
    return "\n".join(lines)
