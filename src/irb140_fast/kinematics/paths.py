"""Cartesian tool paths in the path parameter s ∈ [0, 1], and their time scaling.

A :class:`CartesianPath` is a position curve (:class:`Line` or :class:`Arc`) and a SLERP
orientation; :func:`quintic_time_scaling` times it rest-to-rest and :func:`sample_path`
samples poses, twists and twist rates on a time grid. Twists are (linear; angular) in base
axes, matching :meth:`Robot.jacobian`; rotations are interpolated about a fixed base-frame
axis. Turning samples into joint positions is :mod:`.joint_paths`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from .so3 import log_so3, skew

__all__ = ["PositionCurve", "Line", "Arc", "arc_through", "Slerp", "CartesianPath",
           "quintic_time_scaling", "PathSamples", "sample_path"]


# Position curves and orientation ------------------------------------------------------------

class PositionCurve(Protocol):
    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """p, dp/ds, d²p/ds²: each (N, 3) for s (N,)."""


def _vec3(x: ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected a finite 3-vector (m), got {a.tolist()}")
    return a


@dataclass(frozen=True)
class Line:
    """Straight segment from ``start`` to ``end`` (m, base frame)."""

    start: np.ndarray
    end: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _vec3(self.start, "start"))
        object.__setattr__(self, "end", _vec3(self.end, "end"))

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.asarray(s, dtype=float)[:, None]
        d = self.end - self.start
        return self.start + s * d, np.broadcast_to(d, s.shape[:1] + (3,)).copy(), \
            np.zeros(s.shape[:1] + (3,))


@dataclass(frozen=True)
class Arc:
    """Circular arc: ``start`` turned by s·``angle`` (rad) about ``axis`` through ``centre``."""

    centre: np.ndarray
    axis: np.ndarray
    start: np.ndarray
    angle: float

    def __post_init__(self) -> None:
        c, a, p = _vec3(self.centre, "centre"), _vec3(self.axis, "axis"), _vec3(self.start,
                                                                                  "start")
        if np.linalg.norm(a) < 1e-12:
            raise ValueError("axis: expected a non-zero vector, got [0, 0, 0]")
        a = a / np.linalg.norm(a)
        r = p - c
        if abs(r @ a) > 1e-9 * max(1.0, float(np.linalg.norm(r))):
            raise ValueError(f"start: must lie in the arc's plane (offset {r @ a:.3g} m along "
                             "the axis from the centre)")
        if not np.isfinite(self.angle):
            raise ValueError(f"angle: expected a finite angle (rad), got {self.angle}")
        object.__setattr__(self, "centre", c)
        object.__setattr__(self, "axis", a)
        object.__setattr__(self, "start", p)
        object.__setattr__(self, "angle", float(self.angle))

    @property
    def radius(self) -> float:
        return float(np.linalg.norm(self.start - self.centre))

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.asarray(s, dtype=float)
        a, r0 = self.axis, self.start - self.centre
        u, v = r0, np.cross(a, r0)  # r(φ) = u cos φ + v sin φ
        phi = (s * self.angle)[:, None]
        r = u * np.cos(phi) + v * np.sin(phi)
        dr = self.angle * (-u * np.sin(phi) + v * np.cos(phi))
        return self.centre + r, dr, -self.angle ** 2 * r


def arc_through(p0: ArrayLike, p1: ArrayLike, p2: ArrayLike) -> Arc:
    """The circular arc from ``p0`` through ``p1`` to ``p2`` (m)."""
    a, b, c = _vec3(p0, "p0"), _vec3(p1, "p1"), _vec3(p2, "p2")
    u, v = b - a, c - a
    n = np.cross(u, v)
    nn = n @ n
    if nn < 1e-18 * max(u @ u, v @ v, 1e-300) ** 2:
        raise ValueError("p0, p1, p2: the three points are (nearly) collinear; no arc")
    centre = a + (np.cross(n, u) * (v @ v) + np.cross(v, n) * (u @ u)) / (2 * nn)
    axis = n / np.sqrt(nn)  # counter-clockwise about n goes p0 → p1 → p2
    r0, r2 = a - centre, c - centre
    angle = np.arctan2(np.cross(r0, r2) @ axis, r0 @ r2)
    if angle <= 0:
        angle += 2 * np.pi
    return Arc(centre, axis, a, float(angle))


@dataclass(frozen=True)
class Slerp:
    """Orientation from R0 to R1 along the geodesic: R(s) = exp(s w) R0, w = log(R1 R0ᵀ)."""

    R0: np.ndarray
    R1: np.ndarray

    def __post_init__(self) -> None:
        for name in ("R0", "R1"):
            R = np.asarray(getattr(self, name), dtype=float)
            if R.shape != (3, 3) or not np.all(np.isfinite(R)) or \
                    np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
                raise ValueError(f"{name}: expected a (3, 3) rotation matrix, got {R.tolist()}")
            object.__setattr__(self, name, R)

    @property
    def w(self) -> np.ndarray:
        """Rotation vector from R0 to R1, base axes (rad)."""
        return log_so3(self.R1 @ self.R0.T)

    def at(self, s: np.ndarray) -> np.ndarray:
        """(N, 3, 3) rotations."""
        s = np.asarray(s, dtype=float)
        w = self.w
        th = float(np.linalg.norm(w))
        if th == 0.0:
            return np.broadcast_to(self.R0, s.shape + (3, 3)).copy()
        K = skew(w / th)
        a = (s * th)[:, None, None]
        R = np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)
        return R @ self.R0


@dataclass(frozen=True)
class CartesianPath:
    """A tool path: position curve and orientation, both in s ∈ [0, 1]."""

    position: PositionCurve
    orientation: Slerp

    @classmethod
    def line(cls, T0: np.ndarray, T1: np.ndarray) -> CartesianPath:
        """Straight line between two poses, orientation by SLERP."""
        return cls(Line(T0[:3, 3], T1[:3, 3]), Slerp(T0[:3, :3], T1[:3, :3]))

    @classmethod
    def arc(cls, T0: np.ndarray, via: ArrayLike, T1: np.ndarray) -> CartesianPath:
        """Arc from pose T0 through point ``via`` to pose T1, orientation by SLERP."""
        return cls(arc_through(T0[:3, 3], via, T1[:3, 3]), Slerp(T0[:3, :3], T1[:3, :3]))

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Poses (N, 4, 4), d/ds (N, 6) and d²/ds² (N, 6) of (position; rotation)."""
        s = np.asarray(s, dtype=float)
        p, dp, ddp = self.position.at(s)
        T = np.zeros((len(s), 4, 4))
        T[:, :3, :3] = self.orientation.at(s)
        T[:, :3, 3] = p
        T[:, 3, 3] = 1.0
        w = self.orientation.w
        d1 = np.concatenate([dp, np.broadcast_to(w, dp.shape)], axis=1)
        d2 = np.concatenate([ddp, np.zeros_like(ddp)], axis=1)
        return T, d1, d2


def quintic_time_scaling(t: ArrayLike, duration: float
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest time scaling s = 10τ³ − 15τ⁴ + 6τ⁵, τ = t/duration clipped to [0, 1].

    Returns s, ds/dt (1/s) and d²s/dt² (1/s²), each shaped like t.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: expected a positive time (s), got {duration}")
    tau = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)
    inside = (np.asarray(t) >= 0) & (np.asarray(t) <= duration)
    s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    sd = 30 * tau ** 2 * (1 - tau) ** 2 / duration * inside
    sdd = 60 * tau * (1 - tau) * (1 - 2 * tau) / duration ** 2 * inside
    return s, sd, sdd


# Sampling ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class PathSamples:
    """A time-scaled path on a grid: t (N,) s, poses (N, 4, 4), twist and its rate (N, 6)."""

    t: np.ndarray
    poses: np.ndarray
    twist: np.ndarray
    accel: np.ndarray


def _grid(duration: float, rate: float | None, t: ArrayLike | None) -> np.ndarray:
    if t is not None:
        g = np.asarray(t, dtype=float)
        if g.ndim != 1 or not np.all(np.isfinite(g)) or np.any(np.diff(g) <= 0):
            raise ValueError("t: expected a finite, strictly increasing 1-D time grid (s)")
        return g
    if rate is None or not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate: expected a positive sample rate (Hz), got {rate}")
    return np.arange(int(np.floor(duration * rate + 1e-9)) + 1) / rate


def sample_path(path: CartesianPath, duration: float, rate: float | None = 1000.0,
                t: ArrayLike | None = None) -> PathSamples:
    """Sample ``path`` time-scaled by :func:`quintic_time_scaling` over ``duration`` s, at
    ``rate`` Hz (from 0 to duration) or on the grid ``t``."""
    grid = _grid(duration, rate, t)
    s, sd, sdd = quintic_time_scaling(grid, duration)
    T, d1, d2 = path.at(s)
    twist = d1 * sd[:, None]
    accel = d2 * (sd ** 2)[:, None] + d1 * sdd[:, None]
    return PathSamples(grid, T, twist, accel)
