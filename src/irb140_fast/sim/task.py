"""Task space in the simulator: the tool reference in C and the tracking errors of a run in
millimetres and milliradians (the control law itself: :mod:`.task_control`).

A :class:`TaskReference` is a Cartesian path (a line or an arc, SLERP orientation) time-scaled
rest-to-rest by a quintic; the simulator evaluates it in C (``irbf_task_path_eval``) with
the same formulas as :func:`irb140_fast.kinematics.paths.sample_path`, at every integrator stage,
so continuous control sees the exact path, not samples of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._cconst import PATH_ARC, PATH_LINE, TASK_SINGULAR
from .._typing import RobotLike
from ..errors import SingularJacobianError  # re-exported: its old home
from ..kinematics.paths import Arc, CartesianPath, Line, PathSamples, sample_path

__all__ = ["TaskReference", "ToolErrors", "tool_errors", "rotation_angle",
           "SingularJacobianError", "PATH_KINDS", "TASK_SINGULAR"]

PATH_KINDS = {Line: PATH_LINE, Arc: PATH_ARC}


@dataclass(frozen=True)
class TaskReference:
    """The tool reference: ``path`` over [t0, t0 + duration] s, a quintic in time."""

    path: CartesianPath
    duration: float
    t0: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.path, CartesianPath):
            raise TypeError(f"path: expected a CartesianPath, got {type(self.path).__name__}")
        if type(self.path.position) not in PATH_KINDS:
            raise TypeError(f"path: the simulator evaluates lines and arcs, got a "
                            f"{type(self.path.position).__name__}")
        for name in ("duration", "t0"):
            v = getattr(self, name)
            if not isinstance(v, int | float | np.floating) or not np.isfinite(v):
                raise ValueError(f"{name}: expected a finite time (s), got {v!r}")
        if self.duration <= 0:
            raise ValueError(f"duration: expected a time > 0 s, got {self.duration!r}")
        object.__setattr__(self, "_structs", {})

    def sample(self, t: ArrayLike) -> PathSamples:
        """Poses (N, 4, 4), twists and twist rates (N, 6) at the times t (N,) s (Python)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ps = sample_path(self.path, self.duration, t=t - self.t0)
        return PathSamples(t, ps.poses, ps.twist, ps.accel)

    def c_struct(self, ffi: Any) -> Any:
        """An ``irbf_task_path*`` for the cffi module ``ffi`` (kept alive by this object)."""
        structs = self._structs  # type: ignore[attr-defined]
        if id(ffi) not in structs:
            structs[id(ffi)] = (ffi, self._build(ffi))
        return structs[id(ffi)][1]

    def _build(self, ffi: Any) -> Any:
        pos, rot = self.path.position, self.path.orientation
        s = ffi.new("irbf_task_path*")
        s.kind, s.t0, s.duration = PATH_KINDS[type(pos)], float(self.t0), float(self.duration)
        if isinstance(pos, Line):
            s.p0, s.p1 = list(pos.start), list(pos.end)
        else:
            assert isinstance(pos, Arc)  # __post_init__: a Line or an Arc
            s.p0, s.p1, s.axis, s.angle = list(pos.start), list(pos.centre), list(pos.axis), \
                pos.angle
        s.R0 = list(np.asarray(rot.R0, dtype=float).ravel())
        s.w = list(rot.w)
        return s

    def evaluate(self, robot: RobotLike, t: ArrayLike
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The C evaluation at times t (N,): poses (N, 4, 4), twists, twist rates (N, 6)."""
        ffi, lib = robot.c_library.ffi, robot.c_library.lib
        t = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=float)))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise ValueError(f"t: expected finite times of shape (N,), got shape {t.shape}")
        T, tw, acc = np.empty((t.size, 4, 4)), np.empty((t.size, 6)), np.empty((t.size, 6))
        buf = ffi.from_buffer
        bad = lib.irbf_task_path_eval_batch(self.c_struct(ffi), t.size, buf("double[]", t),
                                            buf("double[]", T), buf("double[]", tw),
                                            buf("double[]", acc))
        if bad:  # pragma: no cover - validated on construction
            raise RuntimeError(f"irbf_task_path_eval_batch failed at row {bad - 1}")
        return T, tw, acc


# Tracking errors of a run ---------------------------------------------------------------------

def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Angle (rad) of rotations R (N, 3, 3): |log R|, accurate for small angles."""
    v = 0.5 * np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0],
                        R[:, 1, 0] - R[:, 0, 1]], axis=1)
    c = 0.5 * (np.trace(R, axis1=1, axis2=2) - 1.0)
    return np.arctan2(np.linalg.norm(v, axis=1), c)


@dataclass(frozen=True)
class ToolErrors:
    """Tool tracking error along a run: t (N,) s; position (N,) m; orientation (N,) rad
    (angle of R* Rᵀ); the actual and desired tool positions (N, 3) m."""

    t: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    actual: np.ndarray
    desired: np.ndarray

    def summary(self) -> dict:
        """Max, RMS and final position error (mm) and orientation error (mrad)."""
        mm, mrad = 1e3 * self.position, 1e3 * self.orientation

        def rms(a: np.ndarray) -> float:
            return float(np.sqrt(np.mean(a ** 2)))

        return {"max_position_error_mm": float(mm.max()), "rms_position_error_mm": rms(mm),
                "final_position_error_mm": float(mm[-1]),
                "max_orientation_error_mrad": float(mrad.max()),
                "rms_orientation_error_mrad": rms(mrad),
                "final_orientation_error_mrad": float(mrad[-1])}


def tool_errors(robot: RobotLike, reference: TaskReference, t: np.ndarray,
                q: np.ndarray) -> ToolErrors:
    """Errors of the joint samples q (N, n) at times t (N,) against the tool reference:
    forward kinematics against the path sampled in Python (independent of the C loop)."""
    T = robot.fk(np.asarray(q, dtype=float))
    desired = reference.sample(t).poses
    pos = np.linalg.norm(T[:, :3, 3] - desired[:, :3, 3], axis=1)
    ang = rotation_angle(desired[:, :3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2))
    return ToolErrors(np.asarray(t, dtype=float), pos, ang, T[:, :3, 3], desired[:, :3, 3])
