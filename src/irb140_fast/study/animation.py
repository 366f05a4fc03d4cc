"""An animated GIF of a run: the arm's links drawn from its kinematic chain (every joint
frame's origin from ``robot.fk_all``, then the tool), the reference tool path, the tool's
trace so far and the tool frame's axes. Works for any robot (URDF or DH).

Frames are blitted on matplotlib's Agg canvas (the floor, the reference path and the legend
drawn once, the arm over them per frame) and written by Pillow (a matplotlib dependency):
matplotlib.animation's PillowWriter redraws the whole figure for every frame and takes
about three times as long, which ``irb140-fast paper`` would pay three times."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .._typing import RobotLike
    from ..sim.result import SimResult
    from ..sim.scenarios.base import ScenarioReport


FRAMES = 40  # a GIF of 40 frames is ~0.15 MB and ~1 s to draw at the default size
SIZE_IN = (4.8, 4.4)
AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")  # tool x, y, z


def frame_indices(n_samples: int, frames: int = FRAMES) -> np.ndarray:
    """Sample indices of the frames: evenly spread, first and last included, no repeats."""
    if n_samples < 1:
        raise ValueError("animation: the run has no samples to draw")
    if frames < 2:
        raise ValueError(f"frames: expected at least 2, got {frames}")
    return np.unique(np.linspace(0, n_samples - 1, frames).round().astype(int))


def chain_points(robot: RobotLike, q: np.ndarray) -> np.ndarray:
    """(N, n+2, 3) points of the drawn arm: the base origin, every joint frame's origin,
    then the tool frame's origin (m, base frame)."""
    frames = robot.fk_all(np.ascontiguousarray(q, dtype=float))
    if frames.ndim == 3:  # a single posture
        frames = frames[None]
    origins = frames[:, :, :3, 3]
    base = np.zeros((origins.shape[0], 1, 3))
    return np.concatenate((base, origins), axis=1)


def _bounds(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and half-width of a cube holding every point (equal scales on x, y, z)."""
    flat = points.reshape(-1, 3)
    flat = flat[np.all(np.isfinite(flat), axis=1)]
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    return (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 0.05) * 1.08


def animate(robot: RobotLike, t: np.ndarray, q: np.ndarray, path: str | Path,
            q_ref: np.ndarray | None = None, title: str = "", dpi: int = 80,
            frames: int = FRAMES) -> Path:
    """Write a GIF of the arm moving through ``q`` and return its path.

    Args:
        robot: any Robot (``fk_all`` and ``fk`` are used).
        t: (N,) sample times, s.
        q: (N, n) joint positions, rad (the model's convention).
        path: the .gif to write.
        q_ref: (N, n) reference joint positions: its tool path is drawn dashed.
        title: a line above the axes (the frame's time is drawn below it, right).
        dpi: resolution; the figure is SIZE_IN inches.
        frames: number of frames (at most; the GIF plays in the run's time, 5–25 fps).
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401 - registers the 3d projection

    t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != t.size or q.shape[1] != robot.n:
        raise ValueError(f"animation: expected q of shape ({t.size}, {robot.n}), got "
                         f"{q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("animation: the run has non-finite joint positions (it diverged); "
                         "nothing to draw")
    idx = frame_indices(t.size, frames)
    arm = chain_points(robot, q[idx])
    tool = robot.fk(np.ascontiguousarray(q[idx]))
    tool = tool[None] if tool.ndim == 2 else tool
    ref = None if q_ref is None else robot.fk(np.ascontiguousarray(q_ref[idx]))[..., :3, 3]
    centre, half = _bounds(np.concatenate([arm.reshape(-1, 3)] +
                                          ([ref.reshape(-1, 3)] if ref is not None else [])))

    fig = Figure(figsize=SIZE_IN, dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.9)
    ax = fig.add_subplot(projection="3d")
    step = _axes(ax, centre, half)
    fig.text(0.99, 0.01, f"grid: the base plane z = 0, {step:g} m squares", ha="right", va="bottom",
             fontsize=6, color="#707070")
    if ref is not None:
        ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], ls=(0, (4, 3)), color="k", lw=0.9,
                label="reference tool path")
    trace, = ax.plot([], [], [], color="#9467bd", lw=1.2, label="tool path")
    links, = ax.plot([], [], [], "-o", color="#404a5a", lw=3.0, ms=3.5, mfc="#c0c8d0",
                     label="links (joint frame origins)")
    axes = [ax.plot([], [], [], color=c, lw=1.6)[0] for c in AXIS_COLORS]
    axes[0].set_label("tool frame: x red, y green, z blue")
    ax.legend(loc="upper left", fontsize=6, frameon=False, bbox_to_anchor=(0.0, 1.0))
    fig.text(0.5, 0.985, title, ha="center", va="top", fontsize=7)
    clock = fig.text(0.99, 0.93, "", ha="right", va="top", fontsize=7)  # text is slow:
    moving = [trace, links, *axes, clock]  # only the time is drawn per frame
    for artist in moving:  # drawn per frame over a background drawn once (blitting)
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    length = 0.22 * half  # tool frame axes, m
    images = []
    for f, i in enumerate(idx):
        canvas.restore_region(background)
        _pose(links, trace, axes, arm[f], tool[: f + 1], length)
        clock.set_text(f"t = {t[i]:.2f} s")
        for artist in moving:
            fig.draw_artist(artist)
        images.append(_image(canvas))
    path = Path(path)
    _write_gif(images, path, 1000.0 / _fps(t, idx))
    return path


def _pose(links: Any, trace: Any, axes: list, arm: np.ndarray, tool: np.ndarray,
          length: float) -> None:
    """Move the arm's artists to one frame: its chain points (k, 3), the tool poses so far
    (f, 4, 4), the last one's axes ``length`` m long."""
    links.set_data_3d(arm[:, 0], arm[:, 1], arm[:, 2])
    done = tool[:, :3, 3]
    trace.set_data_3d(done[:, 0], done[:, 1], done[:, 2])
    origin, rotation = tool[-1, :3, 3], tool[-1, :3, :3]
    for k, line in enumerate(axes):  # columns of R: the tool's x, y, z axes
        end = origin + length * rotation[:, k]
        line.set_data_3d([origin[0], end[0]], [origin[1], end[1]], [origin[2], end[2]])


def _image(canvas: Any) -> Any:
    from PIL import Image

    width, height = canvas.get_width_height()
    return Image.frombuffer("RGBA", (width, height), bytes(canvas.buffer_rgba()), "raw",
                            "RGBA", 0, 1).convert("RGB")


def _write_gif(images: list, path: Path, frame_ms: float) -> None:
    """One palette for every frame, taken from the last (it holds every colour: the whole
    trace, the arm, the axes): half the time of a palette per frame, a smaller file."""
    from PIL import Image

    palette = images[-1].quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:],
                   duration=round(frame_ms), loop=0, optimize=False)


def _axes(ax: Any, centre: np.ndarray, half: float) -> float:
    """Equal scales, no tick labels (3-D tick text is most of a frame's drawing): a floor
    grid at z = 0 and the scale in the corner say where and how big. Returns the grid
    spacing, m."""
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    ax.view_init(elev=22, azim=-60)
    step = _grid_step(half)
    x0, x1 = centre[0] - half, centre[0] + half
    y0, y1 = centre[1] - half, centre[1] + half
    for x in np.arange(np.ceil(x0 / step) * step, x1, step):
        ax.plot([x, x], [y0, y1], [0.0, 0.0], color="#d0d0d0", lw=0.6, zorder=0)
    for y in np.arange(np.ceil(y0 / step) * step, y1, step):
        ax.plot([x0, x1], [y, y], [0.0, 0.0], color="#d0d0d0", lw=0.6, zorder=0)
    ax.plot([0.0], [0.0], [0.0], "s", color="#404a5a", ms=5)  # the base
    return step


def _grid_step(half: float) -> float:
    """A round floor-grid spacing, m: about 4–10 lines across the view."""
    raw = 2 * half / 6
    power = 10.0 ** np.floor(np.log10(raw))
    return float(min((m * power for m in (1, 2, 5, 10)), key=lambda s: abs(s - raw)))


def _fps(t: np.ndarray, idx: np.ndarray) -> float:
    """Frames per second so the GIF plays in about the run's time, within 5–25 fps."""
    duration = float(t[idx[-1]] - t[idx[0]])
    return float(np.clip((idx.size - 1) / duration, 5.0, 25.0)) if duration > 0 else 10.0


def animate_result(robot: RobotLike, result: SimResult, path: str | Path, dpi: int = 80,
                   frames: int = FRAMES, title: str | None = None) -> Path:
    """The GIF of a SimResult (its t, q and q_ref) on ``robot``, the plant it ran on."""
    if not result.ok:
        raise ValueError(f"animation: the run gave no valid numbers ({result.message})")
    label = title if title is not None else f"{result.scenario}: {result.case}"
    return animate(robot, result.t, result.q, path, q_ref=result.q_ref, title=label,
                   dpi=dpi, frames=frames)


def animate_report(report: ScenarioReport, path: str | Path, dpi: int = 80,
                   frames: int = FRAMES) -> Path | None:
    """The GIF of a scenario's first valid run; None if no run is valid."""
    for case, result in report.runs:
        if result.ok and result.t.size:
            return animate_result(case.robot, result, path, dpi=dpi, frames=frames,
                                  title=f"{report.scenario.name}: {case.label}")
    return None
