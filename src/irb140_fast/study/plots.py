"""Figures in the style of the paper's Figs. 7–13: joint angles against the reference, and
tracking errors on a log scale. Agg backend, no pyplot (no global state), lean on purpose."""

from __future__ import annotations

from pathlib import Path

import numpy as np

MAX_POINTS = 500  # per line: more only costs rasterising time at these sizes
COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf"]


def _figure(title: str) -> tuple[object, np.ndarray]:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(10, 5.2))  # fixed margins: constrained layout doubles the cost
    fig.subplots_adjust(left=0.07, right=0.99, top=0.84, bottom=0.16, wspace=0.28, hspace=0.3)
    axes = fig.subplots(2, 3, sharex=True).ravel()
    for ax in axes:
        ax.yaxis.set_major_locator(MaxNLocator(5))
    fig.suptitle(title, fontsize=10, y=0.99)
    return fig, axes


def _legend(fig: object, axes: np.ndarray) -> None:
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:  # outside the panels: "best" placement costs a search over every line
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.945),
                   ncol=min(4, len(handles)), fontsize=7, frameon=False)


def _label(axes: np.ndarray, ylabel: str) -> None:
    # Panel names as plain text: set_title makes every draw re-measure the tick labels.
    for j, ax in enumerate(axes):
        ax.text(0.02, 0.97, f"joint {j + 1}", transform=ax.transAxes, fontsize=8, va="top")
        ax.tick_params(labelsize=7)
    for ax in axes[::3]:
        ax.set_ylabel(ylabel, fontsize=7)
    for ax in axes[3:]:
        ax.set_xlabel("t (s)", fontsize=7)



def thin(t: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    step = max(1, int(np.ceil(t.size / MAX_POINTS)))
    return (t[::step],) + tuple(y[::step] for y in ys)


def footer(fig: object, runs: list) -> None:
    bad = [f"{case.label}: {res.message}" for case, res in runs if not res.ok]
    if bad:
        text = "\n".join(b if len(b) < 150 else b[:147] + "..." for b in bad)
        fig.text(0.01, 0.01, "Not drawn (no valid numbers):\n" + text, fontsize=6,
                 va="bottom", color="#a00")


def plot_angles(report: object, path: str | Path, dpi: int = 80) -> Path:
    """One panel per joint: every valid run's q(t) and the reference (dashed)."""
    sc, runs = report.scenario, report.runs
    show = sc.display or (lambda q: q)
    fig, axes = _figure(f"{sc.title} ({sc.figure} of the paper): joint angles")
    drawn: list[np.ndarray] = []
    for k, (case, res) in enumerate(runs):
        if not res.ok:
            continue
        t, q, qr = thin(res.t, show(res.q), show(res.q_ref))
        new_ref = not any(r.shape == qr.shape and np.allclose(r, qr) for r in drawn)
        color = COLORS[k % len(COLORS)]
        for j, ax in enumerate(axes[:q.shape[1]]):
            ax.plot(t, q[:, j], color=color, lw=1.0, label=case.label if j == 0 else None)
            if new_ref:  # each distinct reference once, dashed (black for the first)
                ax.plot(t, qr[:, j], "--", color="k" if not drawn else color, lw=0.8,
                        label=("reference" if not drawn else None) if j == 0 else None)
        if new_ref:
            drawn.append(qr)
    _label(axes, "rad" + (" (paper angles)" if sc.display else ""))
    _legend(fig, axes)
    footer(fig, runs)
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path


def plot_errors(report: object, path: str | Path, dpi: int = 80) -> Path:
    """One panel per joint: |q − q*| on a log scale for every valid run."""
    sc, runs = report.scenario, report.runs
    fig, axes = _figure(f"{sc.title} ({sc.figure} of the paper): |q − q*|, deviation from "
                        "the reference")
    for k, (case, res) in enumerate(runs):
        if not res.ok:
            continue
        # log10 on a linear axis: log-scale tick labels (mathtext) cost most of the drawing
        t, e = thin(res.t, np.log10(np.maximum(np.abs(res.error), 1e-16)))
        for j, ax in enumerate(axes[:e.shape[1]]):
            ax.plot(t, e[:, j], color=COLORS[k % len(COLORS)], lw=1.0,
                    label=case.label if j == 0 else None)
    _label(axes, "log10 |e| (rad)")
    _legend(fig, axes)
    footer(fig, runs)
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path


PLOTTERS = {"angles": plot_angles, "errors": plot_errors}


def warm_up() -> None:
    """Import matplotlib (about half a second), e.g. in a thread while the C simulations run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.figure  # noqa: F401
    import matplotlib.ticker  # noqa: F401
    import mpl_toolkits.mplot3d  # noqa: F401 - the task scenarios' 3-D paths


def plot_report(report: object, path: str | Path, dpi: int = 80) -> list[Path]:
    """Every figure of a scenario: ``path`` itself for the first, ``<stem>-<kind>.png`` after.

    A scenario with its own ``plot`` function draws itself.
    """
    if report.scenario.plot is not None:
        return list(report.scenario.plot(report, path, dpi=dpi))
    path = Path(path)
    out = []
    for i, kind in enumerate(report.scenario.plots):
        target = path if i == 0 else path.with_name(f"{path.stem}-{kind}{path.suffix or '.png'}")
        out.append(PLOTTERS[kind](report, target, dpi=dpi))
    return out
