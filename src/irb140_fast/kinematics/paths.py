"""Cartesian paths and their joint trajectories; resolved-rate and singularity measures.

A :class:`CartesianPath` is a position curve (:class:`Line` or :class:`Arc`) and a SLERP
orientation, both in the path parameter s ∈ [0, 1]; :func:`quintic` time-scales it
rest-to-rest. :func:`joint_trajectory` turns it into (t, q, q̇, q̈) analytically: q by the
closed-form IK, each sample seeded by the previous one (branch continuity), q̇ = J⁻¹ ẋ and
q̈ = J⁻¹ (ẍ − J̇ q̇). Twists are (linear; angular) in base axes, matching
:meth:`Robot.jacobian`; rotations are interpolated about a fixed base-frame axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from . import ik as _ik
from ._arrays import as_array, as_scalar, as_vector

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["Line", "Arc", "arc_through", "Slerp", "CartesianPath", "quintic", "PathSamples",
           "JointTrajectory", "sample_path", "joint_trajectory", "pose_error", "log_so3",
           "exp_so3", "manipulability", "min_singular_value", "dls_velocity",
           "resolved_rate_step", "task_space_acceleration"]


# Rotations ------------------------------------------------------------------------------------

def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of rotation vector ``w`` (rad): (3,) → (3, 3) (Rodrigues)."""
    w = np.asarray(w, dtype=float)
    th = float(np.linalg.norm(w))
    K = _skew(w)
    if th < 1e-8:  # series to second order: exact to rounding at this size
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th ** 2 * K @ K


def log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, |w| ≤ π) of a rotation matrix: (3, 3) → (3,)."""
    R = np.asarray(R, dtype=float)
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = float(np.linalg.norm(v))  # sin θ
    c = 0.5 * (np.trace(R) - 1.0)  # cos θ
    th = float(np.arctan2(s, c))
    if c > -0.9:  # well away from π: the skew part is accurate
        return v * (th / s) if s > 1e-300 else v
    # Near π the axis comes from the symmetric part: R + Rᵀ = 2cI + 2(1 - c) a aᵀ.
    B = (R + R.T) / 2 - c * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    a = B[:, k] / np.sqrt(B[k, k] * (1.0 - c))
    a /= np.linalg.norm(a)
    if a @ v < 0:
        a = -a
    return a * th


def pose_error(T_des: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(6,) error taking T to T_des: (p_des − p; log(R_des Rᵀ)) in base axes, m and rad."""
    e = np.empty(6)
    e[:3] = T_des[:3, 3] - T[:3, 3]
    e[3:] = log_so3(T_des[:3, :3] @ T[:3, :3].T)
    return e


# Position curves and orientation ------------------------------------------------------------

class PositionCurve(Protocol):
    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """p, dp/ds, d²p/ds²: each (N, 3) for s (N,)."""


def _vec3(x: object, name: str) -> np.ndarray:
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
        if abs(r @ a) > 1e-9 * max(1.0, np.linalg.norm(r)):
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


def arc_through(p0: object, p1: object, p2: object) -> Arc:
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
        K = _skew(w / th)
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
    def arc(cls, T0: np.ndarray, via: object, T1: np.ndarray) -> CartesianPath:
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


def quintic(t: object, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


# Sampling and the joint trajectory ------------------------------------------------------------

@dataclass(frozen=True)
class PathSamples:
    """A time-scaled path on a grid: t (N,) s, poses (N, 4, 4), twist and its rate (N, 6)."""

    t: np.ndarray
    poses: np.ndarray
    twist: np.ndarray
    accel: np.ndarray


@dataclass(frozen=True)
class JointTrajectory:
    """Joint reference on a time grid: t (N,) s; q, qd, qdd (N, n) rad, rad/s, rad/s²;
    branch (N,) the IK branch of each sample; path: the Cartesian samples it follows."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    branch: np.ndarray
    path: PathSamples


def _grid(duration: float, rate: float | None, t: object) -> np.ndarray:
    if t is not None:
        g = np.asarray(t, dtype=float)
        if g.ndim != 1 or not np.all(np.isfinite(g)) or np.any(np.diff(g) <= 0):
            raise ValueError("t: expected a finite, strictly increasing 1-D time grid (s)")
        return g
    if rate is None or not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate: expected a positive sample rate (Hz), got {rate}")
    return np.arange(int(np.floor(duration * rate + 1e-9)) + 1) / rate


def sample_path(path: CartesianPath, duration: float, rate: float | None = 1000.0,
                t: object = None) -> PathSamples:
    """Sample ``path`` time-scaled by :func:`quintic` over ``duration`` s, at ``rate`` Hz
    (from 0 to duration) or on the grid ``t``."""
    grid = _grid(duration, rate, t)
    s, sd, sdd = quintic(grid, duration)
    T, d1, d2 = path.at(s)
    twist = d1 * sd[:, None]
    accel = d2 * (sd ** 2)[:, None] + d1 * sdd[:, None]
    return PathSamples(grid, T, twist, accel)


def joint_trajectory(robot: Robot, path: CartesianPath | PathSamples, duration: float = 0.0,
                     rate: float | None = 1000.0, t: object = None, seed: object = None,
                     min_sigma: float = 1e-3) -> JointTrajectory:
    """The joint reference that moves the tool along ``path`` (analytic, no integration).

    Args:
        robot: a robot with a closed-form IK.
        path: a path (time-scaled here by a quintic over ``duration`` s, sampled at ``rate``
            Hz or on ``t``), or samples from :func:`sample_path`.
        seed: (n,) joint positions the first sample is nearest to (its branch and turns are
            kept along the path); default 0.
        min_sigma: smallest singular value of J accepted (a singularity closer than this
            makes q̇ = J⁻¹ ẋ meaningless).

    Raises:
        IKError: a sample has no valid IK solution.
        ValueError: the path passes a singularity, or the IK branch or a joint jumps
            (the path leaves the seed's branch, e.g. at a joint limit).
    """
    ps = path if isinstance(path, PathSamples) else sample_path(path, duration, rate, t)
    q, branch = _ik.track(robot, ps.poses, seed)
    J = robot.jacobian(q)
    sigma = np.linalg.svd(J, compute_uv=False)[:, -1]
    near = np.flatnonzero(sigma < min_sigma)
    if near.size:
        k = int(near[0])
        raise ValueError(f"path: passes a singularity at t = {ps.t[k]:.6g} s (smallest "
                         f"singular value of J {sigma[k]:.3g} < min_sigma = {min_sigma:g}); "
                         f"q = {np.round(q[k], 6).tolist()}")
    qd = np.linalg.solve(J, ps.twist[:, :, None])[:, :, 0]
    qdd = np.linalg.solve(J, (ps.accel - robot.jdot_qdot(q, qd))[:, :, None])[:, :, 0]
    _check_continuity(ps.t, q, qd, qdd, branch)
    return JointTrajectory(ps.t, q, qd, qdd, branch, ps)


def _check_continuity(t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                      branch: np.ndarray) -> None:
    """Every step must agree with the Taylor bound |Δq − q̇ Δt| ≤ max|q̈| Δt² (+1e-9)."""
    if len(t) < 2:
        return
    jump = np.flatnonzero(branch[1:] != branch[:-1])
    if jump.size:
        k = int(jump[0]) + 1
        raise ValueError(f"path: the IK branch changes from {branch[k - 1]} to {branch[k]} at "
                         f"t = {t[k]:.6g} s (a joint limit or singularity on the way)")
    dt = np.diff(t)[:, None]
    amax = np.maximum(np.abs(qdd[1:]), np.abs(qdd[:-1]))
    step = q[1:] - q[:-1]
    err = np.abs(step - qd[:-1] * dt) - (amax * dt ** 2 + 1e-6 * np.abs(step) + 1e-9)
    bad = np.argwhere(err > 0)
    if bad.size:
        k, j = int(bad[0, 0]) + 1, int(bad[0, 1])
        raise ValueError(f"path: joint {j + 1} jumps by {q[k, j] - q[k - 1, j]:.6g} rad at "
                         f"t = {t[k]:.6g} s (more than its velocity allows: a discontinuous "
                         "branch or turn)")


# Jacobian tools ------------------------------------------------------------------------------

def manipulability(robot: Robot, q: np.ndarray) -> np.ndarray | float:
    """Yoshikawa's measure sqrt(det(J Jᵀ)) of the tool Jacobian: q (n,) → float,
    (N, n) → (N,). Zero at a singularity (J mixes m and rad: compare values, not units).

    Computed as the product of J's singular values, which keeps it accurate to rounding
    near a singularity (the determinant of J Jᵀ is not)."""
    w = np.linalg.svd(robot.jacobian(q), compute_uv=False).prod(axis=-1)
    return float(w) if np.ndim(w) == 0 else w


def min_singular_value(robot: Robot, q: np.ndarray) -> np.ndarray | float:
    """Smallest singular value of the tool Jacobian (distance to a singularity)."""
    s = np.linalg.svd(robot.jacobian(q), compute_uv=False)[..., -1]
    return float(s) if np.ndim(s) == 0 else s


def dls_velocity(robot: Robot, q: np.ndarray, twist: np.ndarray, damping: float = 0.05,
                 epsilon: float = 0.05) -> np.ndarray:
    """Damped-least-squares joint velocity q̇ = Jᵀ (J Jᵀ + λ² I)⁻¹ ẋ, (n,) rad/s.

    λ is zero while the smallest singular value σ of J is at least ``epsilon`` (so the
    result is J⁻¹ ẋ there) and grows smoothly to ``damping`` at σ = 0:
    λ² = (1 − (σ/ε)²) damping² (Nakamura–Hanafusa / Chiaverini), which bounds |q̇| near
    singularities at the price of a twist error there.
    """
    J = robot.jacobian(q)
    if J.ndim != 2:
        raise ValueError(f"q: expected one state ({robot.n},), got a batch {np.shape(q)}")
    x = as_vector(twist, "twist", 6)
    damping, epsilon = as_scalar(damping, "damping"), as_scalar(epsilon, "epsilon")
    if damping < 0 or epsilon <= 0:
        raise ValueError(f"damping, epsilon: expected damping ≥ 0 and epsilon > 0, got "
                         f"{damping}, {epsilon}")
    sigma = np.linalg.svd(J, compute_uv=False)[-1]
    lam2 = 0.0 if sigma >= epsilon else (1 - (sigma / epsilon) ** 2) * damping ** 2
    return J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), x)


def resolved_rate_step(robot: Robot, q: np.ndarray, T_des: np.ndarray, dt: float,
                       twist: np.ndarray | None = None, gain: float = 10.0,
                       damping: float = 0.05, epsilon: float = 0.05) -> np.ndarray:
    """One resolved-rate step toward pose ``T_des``: q + dt · DLS(ẋ_des + gain · e), (n,).

    ``e`` is :func:`pose_error` (m; rad), ``gain`` 1/s, ``twist`` the feed-forward twist.
    """
    q = as_array(q, "q", (robot.n,))
    if q.ndim != 1:
        raise ValueError(f"q: expected one state ({robot.n},), got {q.shape}")
    T_des = _ik._poses(T_des, "T_des")  # a finite rigid transform
    if T_des.ndim != 2:
        raise ValueError(f"T_des: expected one pose (4, 4), got {T_des.shape}")
    dt, gain = as_scalar(dt, "dt", " (s)", positive=True), as_scalar(gain, "gain", " (1/s)")
    e = pose_error(T_des, robot.fk(q))
    ff = np.zeros(6) if twist is None else as_vector(twist, "twist", 6)
    return q + dt * dls_velocity(robot, q, ff + gain * e, damping, epsilon)


def task_space_acceleration(robot: Robot, q: np.ndarray, qd: np.ndarray, T_des: np.ndarray,
                            twist_des: np.ndarray, accel_des: np.ndarray, kp: float = 400.0,
                            kd: float = 40.0) -> np.ndarray:
    """Joint acceleration closing the loop on the Cartesian error through J⁻¹, (n,) rad/s².

    q̈ = J⁻¹ (ẍ_d + kd (ẋ_d − J q̇) + kp e − J̇ q̇), e = :func:`pose_error` (m; rad). Fed to
    an exact inverse-dynamics (flat) controller τ = M q̈ + h, the tool error obeys
    ë + kd ė + kp e = 0 (to first order in the rotation error): kp 1/s², kd 1/s.
    """
    J = robot.jacobian(q)
    e = pose_error(np.asarray(T_des, dtype=float), robot.fk(q))
    rhs = (np.asarray(accel_des, dtype=float) + kd * (np.asarray(twist_des, dtype=float)
                                                      - J @ qd) + kp * e
           - robot.jdot_qdot(q, qd))
    return np.linalg.solve(J, rhs)
