"""Figures in the style of the paper's Figs. 7–13: joint angles against the reference, and
tracking errors on a log scale. Agg backend, no pyplot (no global state), lean on purpose.

What a reader can trust: exact zeros of an error are drawn on an "exact 0" band below the
data (never as a wall at a floor), curves that coincide say so in the legend and are drawn
dashed over a wider solid line, every reference has a legend entry, footers are wrapped and
the figure grows to hold them, panel names sit above the panels."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .curves import (
    LogCurve,
    coincidence_note,
    coincidences,
    column,
    log_curve,
    styles,
    zero_band,
)

if TYPE_CHECKING:
    from ..sim.scenarios.base import ScenarioReport


MAX_POINTS = 500  # per line: more only costs rasterising time at these sizes
COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf"]
WIDTH_IN, PANELS_IN = 10.0, 4.1  # figure width, height of the panel rows (inches)
LEGEND_PT, FOOTER_PT = 7.0, 6.0
ZERO_COLOR = "#666666"


def _joints(report: Any) -> int:
    """The robot's joint count (6 for the IRB 140), from the first run's samples."""
    runs = report.runs
    return int(np.shape(runs[0][1].q)[1]) if runs else 6


def _panels_in(n: int) -> float:
    """Height of the panel rows for n joints, three panels a row (inches)."""
    return PANELS_IN * max(1, math.ceil(n / 3)) / 2


def _figure(n: int = 6) -> tuple[Any, np.ndarray]:
    """A figure with one panel per joint, three per row (the IRB 140: two rows)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    rows = max(1, math.ceil(n / 3))
    fig = Figure(figsize=(WIDTH_IN, 5.2))  # fixed margins: constrained layout doubles the cost
    grid = fig.subplots(rows, 3, sharex=True).ravel()
    for ax in grid[n:]:  # 7 joints: the last row has one panel
        ax.remove()
    axes = grid[:n]
    for ax in axes:
        ax.yaxis.set_major_locator(MaxNLocator(5))
    return fig, axes


def _label(axes: np.ndarray, ylabel: str) -> None:
    # Panel names as plain text above the panel (never on the data); set_title would make
    # every draw re-measure the tick labels.
    for j, ax in enumerate(axes):
        ax.text(0.0, 1.02, f"joint {j + 1}", transform=ax.transAxes, fontsize=8,
                va="bottom", ha="left")
        ax.tick_params(labelsize=7)
    for ax in axes[::3]:
        ax.set_ylabel(ylabel, fontsize=7)
    for ax in axes[max(0, len(axes) - 3):]:  # the lowest panel of each column
        ax.set_xlabel("t (s)", fontsize=7)
        ax.xaxis.set_tick_params(labelbottom=True)


def thin(t: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    """Every step-th sample, at most MAX_POINTS per line."""
    step = max(1, int(np.ceil(t.size / MAX_POINTS)))
    return (t[::step],) + tuple(y[::step] for y in ys)


def footer_lines(runs: list, width_in: float = WIDTH_IN) -> list[str]:
    """The runs not drawn and why, wrapped to the figure's width (never cut)."""
    bad = [f"{case.label}: {res.message}" for case, res in runs if not res.ok]
    if not bad:
        return []
    chars = int(width_in * 72 / (FOOTER_PT * 0.6))  # DejaVu Sans averages ~0.55 em
    lines = ["Not drawn (no valid numbers):"]
    for b in bad:
        lines += textwrap.wrap(b, chars, initial_indent="- ", subsequent_indent="  ")
    return lines


def footer(fig: Any, runs: list) -> int:
    """Write the footer at the figure's foot; returns its number of lines."""
    lines = footer_lines(runs, fig.get_size_inches()[0])
    if lines:
        fig.text(0.01, 0.01, "\n".join(lines), fontsize=FOOTER_PT, va="bottom", color="#a00")
    return len(lines)


def finish(fig: Any, title: str, handles: list, labels: list[str], runs: list,
           panels_in: float = PANELS_IN, left: float = 0.07, right: float = 0.99,
           wspace: float = 0.28, hspace: float = 0.38) -> None:
    """Title, legend and footer, the figure sized so all three fit around the panels."""
    width = fig.get_size_inches()[0]
    longest = max((len(s) for s in labels), default=1)
    ncol = max(1, min(4, len(labels), int(width * 72 / (LEGEND_PT * 0.55)) // (longest + 6)))
    rows = math.ceil(len(labels) / ncol) if labels else 0
    top_in = 0.32 + rows * LEGEND_PT * 1.45 / 72 + 0.28  # title, legend, panel names
    n_foot = footer_lines(runs, width)
    bottom_in = 0.45 + (len(n_foot) + 0.5) * FOOTER_PT * 1.25 / 72 * (1 if n_foot else 0)
    height = panels_in + top_in + bottom_in
    fig.set_size_inches(width, height)
    fig.subplots_adjust(left=left, right=right, top=1 - top_in / height,
                        bottom=bottom_in / height, wspace=wspace, hspace=hspace)
    fig.suptitle(title, fontsize=10, y=1 - 0.06 / height, va="top")
    if labels:  # outside the panels: "best" placement costs a search over every line
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1 - 0.3 / height),
                   ncol=ncol, fontsize=LEGEND_PT, frameon=False)
    footer(fig, runs)


def plot_angles(report: ScenarioReport, path: str | Path, dpi: int = 80) -> Path:
    """Write :func:`angles_figure` to ``path`` (PNG)."""
    return save(angles_figure(report), path, dpi)


def plot_errors(report: ScenarioReport, path: str | Path, dpi: int = 80) -> Path:
    """Write :func:`errors_figure` to ``path`` (PNG)."""
    return save(errors_figure(report), path, dpi)


def save(fig: Any, path: str | Path, dpi: int) -> Path:
    """Write ``fig`` to ``path`` at ``dpi``; returns the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path


def angles_figure(report: ScenarioReport) -> Any:
    """One panel per joint: every valid run's q(t), and each distinct reference (dashed, on
    top, in the legend with the runs it belongs to when there are several)."""
    sc, runs = report.scenario, report.runs
    show = sc.display or (lambda q: q)
    n_joints = _joints(report)
    fig, axes = _figure(n_joints)
    # (k, case, t, q, q*) per valid run
    valid: list[Any] = [(k, case, *thin(res.t, show(res.q), show(res.q_ref)))
             for k, (case, res) in enumerate(runs) if res.ok]
    refs: list[tuple[np.ndarray, np.ndarray, list[str], int]] = []  # t, q*, cases, color
    for k, case, t, _, qr in valid:
        match = [r for r in refs if r[1].shape == qr.shape and np.allclose(r[1], qr)]
        if match:
            match[0][2].append(case.label)
        else:
            refs.append((t, qr, [case.label], k))
    n = valid[0][3].shape[1] if valid else len(axes)
    ref_names = ["reference" if len(refs) == 1 else f"reference of {', '.join(r[2])}"
                 for r in refs]
    names = ref_names + [case.label for _, case, *_ in valid]
    ts = [r[0] for r in refs] + [v[2] for v in valid]
    panels = [[r[1][:, j] for j in range(n)] for r in refs] + \
             [[v[3][:, j] for j in range(n)] for v in valid]
    on_ref = [[i if i is not None and i < len(refs) else None for i in row]
              for row in coincidences(ts, panels)]  # references come first: found first
    on_run = coincidences(ts[len(refs):], panels[len(refs):])
    style = styles(on_run)
    run_names = names[len(refs):]
    handles, labels = [], []
    for m, (k, case, t, q, _) in enumerate(valid):
        for j, ax in enumerate(axes[:n]):
            line, = ax.plot(t, q[:, j], color=COLORS[k % len(COLORS)], **style[m])
        handles.append(line)
        labels.append(case.label + joined(coincidence_note(on_run[m], run_names),
                                          coincidence_note(on_ref[len(refs) + m], names)))
    for r, (t, qr, _, k) in enumerate(refs):  # on top: a run on its reference hides nothing
        color = "k" if r == 0 else COLORS[k % len(COLORS)]
        for j, ax in enumerate(axes[:n]):
            # dashes offset by half a period: coinciding references alternate colours
            line, = ax.plot(t, qr[:, j], ls=(4 * r, (4, 4)), color=color, lw=0.9, zorder=6)
        handles.append(line)
        labels.append(ref_names[r] + coincidence_note(on_ref[r], names))
    _label(axes, "rad" + (" (paper angles)" if sc.display else ""))
    finish(fig, f"{sc.title} ({sc.figure} of the paper): joint angles", handles, labels, runs,
           panels_in=_panels_in(n_joints))
    return fig


def joined(*notes: str) -> str:
    """Notes " (= A)" and " (= B on joint 2)" as one " (= A; = B on joint 2)"."""
    parts = [n.strip()[1:-1] for n in notes if n]
    return f" ({'; '.join(parts)})" if parts else ""


def log_panel(ax: Any, t: list[np.ndarray], curves: list[LogCurve], colors: list[str],
              style: list[dict]) -> float | None:
    """Draw log10 curves on one panel: the nonzero values as lines, exact zeros as dots on
    an "exact 0" band below the data (its own tick); returns the band's height or None."""
    band = zero_band(curves)
    for tk, c, color, st in zip(t, curves, colors, style, strict=True):
        ax.plot(tk, c.log, color=color, **st)
        if band is not None and c.zero.any():
            ax.plot(tk, np.where(c.zero, band, np.nan), color=color, marker="o", ms=2.2,
                    markevery=list(np.flatnonzero(isolated(c.zero))), lw=st["lw"],
                    ls=st["ls"], zorder=st["zorder"], clip_on=False)
    if band is not None:
        _zero_axis(ax, curves, band)
    return band


def isolated(mask: np.ndarray) -> np.ndarray:
    """Where ``mask`` is true with both neighbours false: a dot, not a line, shows those."""
    before = np.concatenate(([False], mask[:-1]))
    after = np.concatenate((mask[1:], [False]))
    return mask & ~before & ~after


def _zero_axis(ax: Any, curves: list[LogCurve], band: float) -> None:
    from matplotlib.ticker import MaxNLocator

    finite = np.concatenate([c.log[np.isfinite(c.log)] for c in curves] + [np.zeros(0)])
    hi = float(finite.max()) if finite.size else band + 1.0
    lo = float(finite.min()) if finite.size else band + 1.0
    ticks = [v for v in MaxNLocator(4, integer=True).tick_values(lo, hi) if lo - 0.3 <= v
             <= hi + 0.3]
    ax.set_ylim(band - 0.08 * (hi - band), hi + 0.06 * (hi - band))
    ax.set_yticks([band] + ticks, ["exact 0"] + [f"{v:g}" for v in ticks])
    ax.axhline(band + 0.5, color=ZERO_COLOR, lw=0.5, ls=":", zorder=1)  # the axis break


def zero_handle() -> Any:
    """The legend entry of the exact-zero dots."""
    from matplotlib.lines import Line2D

    return Line2D([], [], color=ZERO_COLOR, marker="o", ms=2.2, ls="none")


def legend_line(color: str, style: dict) -> Any:
    """A legend entry drawn as a curve is (dash pattern and width included)."""
    from matplotlib.lines import Line2D

    return Line2D([], [], color=color, **{k: v for k, v in style.items() if k != "zorder"})


ZERO_LABEL = "on the 'exact 0' band: error exactly 0 (no log)"


def errors_figure(report: ScenarioReport) -> Any:
    """One panel per joint: |q − q*| on a log scale for every valid run."""
    sc, runs = report.scenario, report.runs
    n_joints = _joints(report)
    fig, axes = _figure(n_joints)
    valid: list[Any] = [(k, case, *thin(res.t, res.error)) for k, (case, res) in enumerate(runs)
             if res.ok]
    logs = [log_curve(e) for *_, e in valid]
    n = valid[0][3].shape[1] if valid else len(axes)
    bands: list[Any] = [zero_band([column(c, j) for c in logs]) for j in range(n)]
    ts = [v[2] for v in valid]
    panels = [[column(c, j).drawn(bands[j]) if bands[j] is not None else c.log[:, j]
               for j in range(n)] for c in logs]
    same = coincidences(ts, panels)
    style = styles(same)
    colors = [COLORS[k % len(COLORS)] for k, *_ in valid]
    for j, ax in enumerate(axes[:n]):
        log_panel(ax, ts, [column(c, j) for c in logs], colors, style)
    names = [case.label for _, case, *_ in valid]
    handles = [legend_line(c, s) for c, s in zip(colors, style, strict=True)]
    labels = [names[m] + coincidence_note(same[m], names) for m in range(len(valid))]
    if any(b is not None for b in bands):
        handles.append(zero_handle())
        labels.append(ZERO_LABEL)
    _label(axes, "log10 |e| (rad)")
    finish(fig, f"{sc.title} ({sc.figure} of the paper): |q − q*|, deviation from the "
           "reference", handles, labels, runs, panels_in=_panels_in(n_joints))
    return fig


PLOTTERS = {"angles": plot_angles, "errors": plot_errors}


def warm_up() -> None:
    """Import matplotlib (about half a second), e.g. in a thread while the C simulations run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.animation  # noqa: F401 - the study's GIFs
    import matplotlib.figure  # noqa: F401
    import matplotlib.lines  # noqa: F401
    import matplotlib.ticker  # noqa: F401
    import mpl_toolkits.mplot3d  # noqa: F401 - the task scenarios' 3-D paths


def plot_report(report: ScenarioReport, path: str | Path, dpi: int = 80) -> list[Path]:
    """Every joint-space figure of a scenario (``scenario.plots``): ``path`` itself for the
    first, ``<stem>-<kind>.png`` after."""
    path = Path(path)
    out = []
    for i, kind in enumerate(report.scenario.plots):
        target = path if i == 0 else path.with_name(f"{path.stem}-{kind}{path.suffix or '.png'}")
        out.append(PLOTTERS[kind](report, target, dpi=dpi))
    return out
