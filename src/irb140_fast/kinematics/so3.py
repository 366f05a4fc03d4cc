"""SO(3) helpers: the cross-product matrix, the exponential and logarithm maps, pose errors.

Rotation vectors are in rad, axes of the base frame; matrices are (3, 3) rotations.
"""

from __future__ import annotations

import numpy as np

__all__ = ["skew", "exp_so3", "log_so3", "pose_error"]


def skew(w: np.ndarray) -> np.ndarray:
    """The cross-product matrix [w]ₓ of a 3-vector: (3,) → (3, 3), [w]ₓ v = w × v."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of rotation vector ``w`` (rad): (3,) → (3, 3) (Rodrigues)."""
    w = np.asarray(w, dtype=float)
    th = float(np.linalg.norm(w))
    K = skew(w)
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
