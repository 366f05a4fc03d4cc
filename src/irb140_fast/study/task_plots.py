"""Figures and tables of the task-space scenarios: the tool path in 3-D, desired against
actual, and the tool errors against time in mm and mrad (Agg backend, no pyplot)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..sim.task import TaskReference, ToolErrors, tool_errors
from .curves import coincidence_note, coincidences, log_curve, styles, zero_band
from .plots import (
    COLORS,
    ZERO_LABEL,
    finish,
    legend_line,
    log_panel,
    save,
    thin,
    zero_handle,
)
from .tables import status_cell

if TYPE_CHECKING:
    from ..sim.scenarios.base import ScenarioReport


PANELS = ["position errors", "orientation errors"]  # as the legend names them


def _errors(report: ScenarioReport, task: TaskReference) -> list[tuple[int, Any, ToolErrors]]:
    return [(k, case, tool_errors(case.robot, task, res.t, res.q))
            for k, (case, res) in enumerate(report.runs) if res.ok and res.t.size]


def _figure() -> tuple[Any, Any, Any, Any]:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401 - registers the 3d projection

    fig = Figure(figsize=(11, 5.2))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.1, 1.0))
    ax3 = fig.add_subplot(grid[:, 0], projection="3d")
    ax_p, ax_o = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1], sharex=None)
    return fig, ax3, ax_p, ax_o


def plot_task(report: ScenarioReport, path: str | Path, dpi: int = 80) -> list[Path]:
    """Write :func:`task_figure` of the scenario's path (``scenario.data["task"]``, a
    TaskReference) to ``path`` (PNG); returns [path]."""
    return [save(task_figure(report, report.scenario.data["task"]), path, dpi)]


def task_figure(report: ScenarioReport, task: TaskReference) -> Any:
    """One figure: the desired path and each valid run's tool path in 3-D (m), and the
    position (mm) and orientation (mrad) errors against time on log scales (exact zeros
    on an "exact 0" band; coinciding curves named in the legend)."""
    sc = report.scenario
    fig, ax3, ax_p, ax_o = _figure()
    runs = _errors(report, task)
    handles, labels = [], []
    if runs:
        desired = runs[0][2].desired
        line, = ax3.plot(*thin(desired[:, 0], desired[:, 1], desired[:, 2]), ls=(0, (4, 4)),
                         color="k", lw=1.0, zorder=6)
        handles.append(line)
        labels.append("desired tool path (3-D)")
        _equal_axes(ax3, desired)
    ts, logs = [], []
    for _, _, err in runs:
        t, pos, ang = thin(err.t, err.position, err.orientation)
        ts.append(t)
        logs.append((log_curve(pos, 1e3), log_curve(ang, 1e3)))  # m → mm, rad → mrad
    bands: list[Any] = [zero_band([c[j] for c in logs]) for j in range(2)]
    drawn = [[c[j].drawn(bands[j]) if bands[j] is not None else c[j].log for j in range(2)]
             for c in logs]
    same = coincidences(ts, drawn)
    style = styles(same)
    colors = [COLORS[k % len(COLORS)] for k, _, _ in runs]
    names = [case.label for _, case, _ in runs]
    for m, (_, case, err) in enumerate(runs):
        a = err.actual
        ax3.plot(*thin(a[:, 0], a[:, 1], a[:, 2]), color=colors[m], **style[m])
        handles.append(legend_line(colors[m], style[m]))
        labels.append(case.label + coincidence_note(same[m], names, PANELS))
    for j, ax in enumerate((ax_p, ax_o)):
        log_panel(ax, ts, [c[j] for c in logs], colors, style)
    if any(b is not None for b in bands):
        handles.append(zero_handle())
        labels.append(ZERO_LABEL)
    ax3.set_xlabel("x (m)", fontsize=7)
    ax3.set_ylabel("y (m)", fontsize=7)
    ax3.set_zlabel("z (m)", fontsize=7)
    ax3.tick_params(labelsize=6)
    for ax, label in ((ax_p, "log10 position error (mm)"),
                      (ax_o, "log10 orientation error (mrad)")):
        ax.set_ylabel(label, fontsize=7)
        ax.tick_params(labelsize=7)
    ax_o.set_xlabel("t (s)", fontsize=7)
    finish(fig, f"{sc.title} ({sc.figure} of the paper): tool path and tracking error",
           handles, labels, report.runs, left=0.02, right=0.98, wspace=0.25, hspace=0.35)
    return fig


def _equal_axes(ax3: Any, points: np.ndarray) -> None:
    """Same scale on x, y and z around the path (a flat arc must look flat)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-3) * 1.05
    ax3.set_xlim(centre[0] - half, centre[0] + half)
    ax3.set_ylim(centre[1] - half, centre[1] + half)
    ax3.set_zlim(centre[2] - half, centre[2] + half)
    ax3.set_box_aspect((1, 1, 1))
    from matplotlib.ticker import MaxNLocator

    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(4))  # fewer labels: text is most of the drawing


def _cell(value: float | None) -> str:
    return "—" if value is None or not np.isfinite(value) else f"{value:.3g}"


def task_table(report: ScenarioReport) -> str:
    """Markdown table: tool position error (mm) and orientation error (mrad), max / RMS and
    final, the largest joint error against the IK reference, peak torque, steps."""
    head = ["case", "controller", "integration", "status", "position max / RMS (mm)",
            "orientation max / RMS (mrad)", "final position (mm)", "final orientation (mrad)",
            "joint max \\|q − q_IK\\| (rad)", "peak \\|τ\\| (N·m)", "steps", "wall (ms)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for case, res in report.runs:
        tool = res.notes.get("tool") or {}
        how = res.integrator + ", " + (f"zoh {1 / res.sample_period_s:g} Hz"
                                       if res.control == "zoh" else "continuous")
        how += f", dt {res.dt:g} s" if res.integrator in ("rk4", "euler", "sdirk3") else ""
        pos = (f"{_cell(tool.get('max_position_error_mm'))} / "
               f"{_cell(tool.get('rms_position_error_mm'))}") if tool else "—"
        ang = (f"{_cell(tool.get('max_orientation_error_mrad'))} / "
               f"{_cell(tool.get('rms_orientation_error_mrad'))}") if tool else "—"
        cells = [case.label, res.controller, how, status_cell(res), pos, ang,
                 _cell(tool.get("final_position_error_mm")),
                 _cell(tool.get("final_orientation_error_mrad")),
                 _cell(res.max_abs_error_rad), _cell(res.max_abs_torque_nm), str(res.steps),
                 f"{res.wall_time_s * 1e3:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
