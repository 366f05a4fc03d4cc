"""Small rigid-transform helpers shared by the description parsers (numpy, SI units)."""

from __future__ import annotations

import numpy as np


def rot_x(a: float) -> np.ndarray:
    """(3, 3) rotation by ``a`` rad about x."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """(3, 3) rotation by ``a`` rad about y."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """(3, 3) rotation by ``a`` rad about z."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(3, 3) URDF fixed-axis roll-pitch-yaw rotation: Rz(yaw) Ry(pitch) Rx(roll)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """(4, 4) transform from a rotation and a translation."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def translation(x: float, y: float, z: float) -> np.ndarray:
    """(4, 4) pure translation."""
    return homogeneous(np.eye(3), np.array([x, y, z], dtype=float))


def rotation(r: np.ndarray) -> np.ndarray:
    """(4, 4) pure rotation."""
    return homogeneous(r, np.zeros(3))


def combine_inertias(parts: list[tuple[float, np.ndarray, np.ndarray]]
                     ) -> tuple[float, np.ndarray, np.ndarray]:
    """Lump rigid bodies expressed in one frame into one body.

    Args:
        parts: (mass kg, com (3,) m, inertia about com (3, 3) kg·m²), all in the same frame.

    Returns:
        (mass, com, inertia about the combined com), same frame.
    """
    mass = sum(m for m, _, _ in parts)
    if mass <= 0:
        inertia = sum((i for _, _, i in parts), np.zeros((3, 3)))
        return 0.0, np.zeros(3), inertia
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i in parts:
        d = c - com
        inertia += i + m * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia  # type: ignore[return-value]  # sums of floats, (3,) arrays


def move_body(transform: np.ndarray, com: np.ndarray, inertia: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """Express a body's com and inertia in another frame; ``transform`` maps old to new."""
    r = transform[:3, :3]
    return r @ com + transform[:3, 3], r @ inertia @ r.T


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` rad about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)
