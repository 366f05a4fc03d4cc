"""The study's figures as a reader sees them, drawn from small synthetic reports (fast,
and every property is known by construction): references and coinciding curves named in the
legend, exact zeros on their band, footers and panel names where they do not cut or cover.
One real study run checks the files `irb140-fast paper` writes."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from irb140_fast.study import plots
from irb140_fast.study.run import ANIMATED, run_study

matplotlib = pytest.importorskip("matplotlib")

LONG = ("unstable: the loop sampled at 1000 Hz (zero-order hold) is unstable for this "
        "controller (one-step spectral radius 4e+04; fastest loop pole 4e+07 1/s, joint 6 "
        "(joint_6)); the state stayed bounded only through torque saturation, so no figures "
        "are reported; " * 2)


def _run(label: str, q: np.ndarray, q_ref: np.ndarray, t: np.ndarray, ok: bool = True):
    res = SimpleNamespace(ok=ok, t=t, q=q, q_ref=q_ref, error=q - q_ref,
                          message="ok" if ok else LONG)
    return SimpleNamespace(label=label), res


def _report() -> SimpleNamespace:
    """Runs A and B identical (so coincident), C elsewhere on its own reference, D failed.
    A's and B's error is exactly zero on joint 2 and at t = 0."""
    t = np.linspace(0.0, 1.0, 201)
    ref = np.outer(t, np.arange(1.0, 7.0))
    q = ref + 0.3 * np.sin(6 * t)[:, None] * t[:, None]
    q[:, 1] = ref[:, 1]
    other_ref = ref + 1.0
    runs = [_run("A", q, ref, t), _run("B", q.copy(), ref, t),
            _run("C", other_ref + 0.3 * (t[:, None] + 0.1), other_ref, t),
            _run("D", q, ref, t, ok=False)]
    scenario = SimpleNamespace(title="Synthetic", figure="Fig. 0", display=None, kind="joint",
                               plots=("angles", "errors"))
    return SimpleNamespace(scenario=scenario, runs=runs)


def _drawn(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _legend_texts(fig) -> list[str]:
    return [t.get_text() for t in fig.legends[0].get_texts()]


def test_every_reference_and_every_coincidence_is_in_the_legend() -> None:
    labels = _legend_texts(plots.angles_figure(_report()))
    refs = [s for s in labels if s.startswith("reference")]
    assert len(refs) == 2 and any("A, B" in s for s in refs) and any("C" in s for s in refs)
    assert "A (= reference of A, B on joint 2)" in labels
    assert "B (= A; = reference of A, B on joint 2)" in labels
    assert "C" in labels and not any(s.startswith("D") for s in labels)  # D is in the footer


def test_exact_zeros_are_drawn_on_their_band_not_as_a_wall() -> None:
    report = _report()
    fig = plots.errors_figure(report)
    assert plots.ZERO_LABEL in _legend_texts(fig)
    assert "B (= A)" in _legend_texts(fig)
    errors = np.stack([res.error for _, res in report.runs[:3]])  # (run, t, joint)
    bands = []
    for j, ax in enumerate(fig.axes[:6]):
        ticks = {t.get_text(): t.get_position()[1] for t in ax.get_yticklabels()}
        assert "exact 0" in ticks  # every panel has a zero (t = 0)
        e = np.abs(errors[:, :, j])
        assert ticks["exact 0"] < np.log10(e[e > 0].min())  # below the data, apart
        ys = np.concatenate([np.asarray(line.get_ydata(), float) for line in ax.get_lines()])
        assert np.nanmin(ys) >= ticks["exact 0"] - 1e-12  # nothing below: no wall at a floor
        bands.append(ticks["exact 0"])
    joint2, band = fig.axes[1], bands[1]
    line_data = [np.asarray(line.get_ydata(), float) for line in joint2.get_lines()]
    assert any(np.all(d == band) for d in line_data)  # A's joint 2: zero throughout


def test_no_zero_band_without_zeros() -> None:
    report = _report()
    report.runs = report.runs[2:3]  # C: never zero
    fig = plots.errors_figure(report)
    assert all("exact 0" not in [t.get_text() for t in ax.get_yticklabels()]
               for ax in fig.axes[:6])
    assert plots.ZERO_LABEL not in _legend_texts(fig)


@pytest.mark.parametrize("figure", [plots.angles_figure, plots.errors_figure])
def test_footer_legend_and_panel_names_stay_clear(figure) -> None:
    fig = figure(_report())
    renderer = _drawn(fig)
    page = fig.bbox
    footer = [t for t in fig.texts if t.get_text().startswith("Not drawn")]
    assert len(footer) == 1 and LONG.split()[-1] in footer[0].get_text()  # wrapped, not cut
    box = footer[0].get_window_extent(renderer)
    assert box.x0 >= page.x0 and box.x1 <= page.x1 and box.y0 >= page.y0
    panels = fig.axes[:6]
    lowest_axes = min(ax.get_tightbbox(renderer).y0 for ax in panels)
    assert box.y1 <= lowest_axes  # the footer does not run into the x labels
    legend = fig.legends[0].get_window_extent(renderer)
    assert legend.x0 >= page.x0 and legend.x1 <= page.x1 and legend.y1 <= page.y1
    for ax in panels:
        name = [t for t in ax.texts if t.get_text().startswith("joint")][0]
        name_box = name.get_window_extent(renderer)
        assert name_box.y0 >= ax.bbox.y1  # above its panel, not on the data
    top_names = [t.get_window_extent(renderer) for ax in panels[:3] for t in ax.texts]
    assert all(b.y1 <= legend.y0 for b in top_names)  # legend above the panel names


def test_plot_report_writes_one_png_per_kind(tmp_path: Path) -> None:
    paths = plots.plot_report(_report(), tmp_path / "syn.png", dpi=40)
    assert [p.name for p in paths] == ["syn.png", "syn-errors.png"]
    for p in paths:
        with Image.open(p) as im:
            assert im.format == "PNG" and im.size[0] == 400 and 150 < im.size[1] < 400


def test_the_study_writes_its_figures_and_gif(tmp_path: Path) -> None:
    assert "task-line" in ANIMATED
    summary = run_study(tmp_path, names=["task-line", "open-loop-gravity-comp"],
                        progress=False, dpi=40)
    figures = {s["scenario"]: s["figures"] for s in summary["scenarios"]}
    assert figures == {"task-line": ["task-line.png", "task-line.gif"],
                       "open-loop-gravity-comp": ["open-loop-gravity-comp.png"]}
    for name in ("task-line.png", "open-loop-gravity-comp.png", "task-line.gif"):
        assert (tmp_path / name).stat().st_size > 5_000
    with Image.open(tmp_path / "task-line.gif") as gif:
        assert gif.n_frames > 1 and gif.size[0] == 192
    assert "(task-line.gif)" in (tmp_path / "summary.md").read_text()
    assert json.loads((tmp_path / "summary.json").read_text())["scenarios"][0]["figures"] \
        == figures["task-line"]
