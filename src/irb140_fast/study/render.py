"""The table and figures of a scenario report, by the scenario's ``kind``.

Scenarios (:mod:`irb140_fast.sim.scenarios`) are data and draw nothing; this registry maps
each kind to its markdown table and its figures (adding a kind is one entry here).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from .plots import plot_report
from .tables import scenario_table
from .task_plots import plot_task, task_table

if TYPE_CHECKING:
    from ..sim.scenarios.base import ScenarioReport

__all__ = ["Renderer", "RENDERERS", "table", "plot"]


class Renderer(NamedTuple):
    """How one kind of scenario is drawn."""

    table: Callable[[ScenarioReport], str]  # report -> markdown table
    plot: Callable[..., list[Path]]  # plot(report, path, dpi=…) -> the PNG paths written


RENDERERS: dict[str, Renderer] = {
    "joint": Renderer(scenario_table, plot_report),
    "task": Renderer(task_table, plot_task),
}


def _renderer(report: ScenarioReport) -> Renderer:
    kind = report.scenario.kind
    if kind not in RENDERERS:
        raise ValueError(f"scenario {report.scenario.name!r}: kind expected one of "
                         f"{sorted(RENDERERS)}, got {kind!r}")
    return RENDERERS[kind]


def table(report: ScenarioReport) -> str:
    """The markdown table of ``report`` (one row per run)."""
    return _renderer(report).table(report)


def plot(report: ScenarioReport, path: str | Path, dpi: int = 80) -> list[Path]:
    """Every figure of ``report``: ``path`` (PNG) for the first; returns the paths written."""
    return list(_renderer(report).plot(report, path, dpi=dpi))
