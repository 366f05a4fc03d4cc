"""Figures of a sweep: the error distribution per controller, and the error against each
varied parameter (ok runs; the others are counted in the legend)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from .distributions import LogUniform
from .spec import Sweep

if TYPE_CHECKING:
    from matplotlib.figure import Figure

ERROR = "max_error_rad"


def _ok(table: pd.DataFrame) -> pd.DataFrame:
    ok = table[(table["status"] == "ok") & np.isfinite(table[ERROR])]
    return ok[ok[ERROR] > 0]  # a log axis


def _axes(columns: int) -> tuple[Figure, np.ndarray]:
    """A figure (no pyplot: no global state, safe beside other threads) and its row of
    ``columns`` axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0 * columns, 3.6))
    return fig, fig.subplots(1, columns, squeeze=False)[0]


def distribution_figure(table: pd.DataFrame, path: Path, dpi: int = 80) -> Path:
    """Empirical CDF of max |e| per controller (log axis)."""
    fig, (ax,) = _axes(1)
    ok = _ok(table)
    for name, group in table.groupby("controller", sort=True):
        values = np.sort(ok.loc[ok["controller"] == name, ERROR].to_numpy())
        bad = int((group["status"] != "ok").sum())
        label = f"{name} ({len(values)} ok" + (f", {bad} not ok)" if bad else ")")
        if values.size:
            ax.step(values, np.arange(1, values.size + 1) / len(group), where="post",
                    label=label)
        else:
            ax.plot([], [], label=label)
    ax.set_xscale("log")
    ax.set_xlabel("max |q − q*| over the run (rad)")
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0, 1.02)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Tracking error distribution per controller")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path


def parameter_figure(table: pd.DataFrame, sweep: Sweep, path: Path, dpi: int = 80) -> Path:
    """max |e| against each varied parameter (numeric ones scattered, names as categories)."""
    names = [k for k in sweep.vary if k in table.columns]
    fig, axes = _axes(max(1, len(names)))
    ok = _ok(table)
    for ax, name in zip(axes, names):
        numeric = pd.api.types.is_numeric_dtype(table[name])
        labels = sorted(ok[name].unique().tolist(), key=str) if not numeric else []
        for ctrl, group in ok.groupby("controller", sort=True):
            x = (group[name].to_numpy(dtype=float) if numeric
                 else np.array([labels.index(v) for v in group[name]], dtype=float))
            ax.scatter(x, group[ERROR], s=6, alpha=0.5, label=str(ctrl))
        if not numeric:
            ax.set_xticks(range(len(labels)), [str(v) for v in labels], rotation=20,
                          fontsize=7)
        dist = sweep.vary[name]
        if isinstance(dist, LogUniform) or getattr(dist, "log", False):
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(name)
        ax.set_ylabel("max |e| (rad)")
        ax.grid(True, which="both", alpha=0.3)
    if names and len(ok):
        axes[0].legend(fontsize=8, markerscale=2)
    fig.suptitle("Tracking error against each varied parameter (ok runs)")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path


def write_figures(table: pd.DataFrame, sweep: Sweep, out: str | Path,
                  dpi: int = 80) -> list[Path]:
    """``out/errors_by_controller.png`` and ``out/errors_by_parameter.png``."""
    out = Path(out)
    return [distribution_figure(table, out / "errors_by_controller.png", dpi),
            parameter_figure(table, sweep, out / "errors_by_parameter.png", dpi)]
