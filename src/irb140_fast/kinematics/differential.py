"""Differential kinematics: singularity measures and damped-least-squares resolved rate.

Every function takes a robot (its ``jacobian`` and ``fk``) and joint positions in rad;
twists are (linear m/s; angular rad/s) in base axes, matching :meth:`Robot.jacobian`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._arrays import as_array, as_scalar, as_vector
from .ik import as_poses
from .so3 import pose_error

if TYPE_CHECKING:
    from .._typing import RobotLike

__all__ = ["manipulability", "min_singular_value", "dls_velocity", "resolved_rate_step"]


def manipulability(robot: RobotLike, q: np.ndarray) -> np.ndarray | float:
    """Yoshikawa's measure sqrt(det(J Jᵀ)) of the tool Jacobian: q (n,) → float,
    (N, n) → (N,). Zero at a singularity (J mixes m and rad: compare values, not units).

    Computed as the product of J's singular values, which keeps it accurate to rounding
    near a singularity (the determinant of J Jᵀ is not)."""
    w = np.linalg.svd(robot.jacobian(q), compute_uv=False).prod(axis=-1)
    return float(w) if np.ndim(w) == 0 else w


def min_singular_value(robot: RobotLike, q: np.ndarray) -> np.ndarray | float:
    """Smallest singular value of the tool Jacobian (distance to a singularity)."""
    s = np.linalg.svd(robot.jacobian(q), compute_uv=False)[..., -1]
    return float(s) if np.ndim(s) == 0 else s


def dls_velocity(robot: RobotLike, q: np.ndarray, twist: np.ndarray, damping: float = 0.05,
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


def resolved_rate_step(robot: RobotLike, q: np.ndarray, T_des: np.ndarray, dt: float,
                       twist: np.ndarray | None = None, gain: float = 10.0,
                       damping: float = 0.05, epsilon: float = 0.05) -> np.ndarray:
    """One resolved-rate step toward pose ``T_des``: q + dt · DLS(ẋ_des + gain · e), (n,).

    ``e`` is :func:`pose_error` (m; rad), ``gain`` 1/s, ``twist`` the feed-forward twist.
    """
    q = as_array(q, "q", (robot.n,))
    if q.ndim != 1:
        raise ValueError(f"q: expected one state ({robot.n},), got {q.shape}")
    T_des = as_poses(T_des, "T_des")  # a finite rigid transform
    if T_des.ndim != 2:
        raise ValueError(f"T_des: expected one pose (4, 4), got {T_des.shape}")
    dt, gain = as_scalar(dt, "dt", " (s)", positive=True), as_scalar(gain, "gain", " (1/s)")
    e = pose_error(T_des, robot.fk(q))
    ff = np.zeros(6) if twist is None else as_vector(twist, "twist", 6)
    return q + dt * dls_velocity(robot, q, ff + gain * e, damping, epsilon)
