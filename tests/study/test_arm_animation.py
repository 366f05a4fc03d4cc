"""The GIF of the arm: its points come from the kinematic chain (checked against the
tool pose from ``fk``), it has the frames asked for and they move, it renders for a DH
robot as well as the IRB 140, and it refuses what it cannot draw."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageChops

from irb140_fast.study.animation import animate, chain_points, frame_indices

pytest.importorskip("matplotlib")
DATA = Path(__file__).resolve().parents[1] / "data"


def _sweep(robot, n: int = 50) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 2.0, n)
    limits = np.clip(robot.joint_limits, -np.pi, np.pi)  # DH tables may have none (inf)
    mid, half = limits.mean(axis=1), 0.3 * (limits[:, 1] - limits[:, 0]) / 2
    return t, mid + half * np.sin(np.outer(t, np.arange(1, robot.n + 1)))


def test_frame_indices_spread_first_to_last() -> None:
    assert frame_indices(101, 5).tolist() == [0, 25, 50, 75, 100]
    assert frame_indices(3, 40).tolist() == [0, 1, 2]  # never more frames than samples
    with pytest.raises(ValueError, match="no samples"):
        frame_indices(0)


def test_chain_points_are_the_base_every_joint_frame_and_the_tool(irb140) -> None:
    _, q = _sweep(irb140, 7)
    points = chain_points(irb140, q)
    assert points.shape == (7, irb140.n + 2, 3)
    assert np.all(points[:, 0] == 0.0)
    np.testing.assert_allclose(points[:, -1], irb140.fk(q)[:, :3, 3], atol=1e-12)
    lengths = np.linalg.norm(np.diff(points, axis=1), axis=2)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape),
                               atol=1e-12)  # rigid links


def _frames(path: Path) -> list:
    with Image.open(path) as gif:
        out = []
        for k in range(gif.n_frames):
            gif.seek(k)
            out.append(gif.convert("RGB"))
        return out


def test_irb140_animation_has_moving_frames(irb140, tmp_path: Path) -> None:
    t, q = _sweep(irb140)
    path = animate(irb140, t, q, tmp_path / "arm.gif", q_ref=q, title="sweep", dpi=30,
                   frames=6)
    frames = _frames(path)
    assert len(frames) == 6 and frames[0].size == (144, 132)
    assert ImageChops.difference(frames[0], frames[-1]).getbbox() is not None  # it moves
    assert 2_000 < path.stat().st_size < 200_000


def test_a_dh_robot_animates(robots, tmp_path: Path) -> None:
    puma = robots.dh_file(DATA / "puma560_standard.toml")
    t, q = _sweep(puma, 20)
    path = animate(puma, t, q, tmp_path / "puma.gif", dpi=30, frames=4)
    frames = _frames(path)
    assert len(frames) == 4
    assert ImageChops.difference(frames[0], frames[-1]).getbbox() is not None


def test_what_cannot_be_drawn_is_refused(irb140, tmp_path: Path) -> None:
    t, q = _sweep(irb140, 10)
    with pytest.raises(ValueError, match=r"shape \(10, 6\)"):
        animate(irb140, t, q[:, :5], tmp_path / "a.gif")
    q[4, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        animate(irb140, t, q, tmp_path / "a.gif")
    assert not (tmp_path / "a.gif").exists()
