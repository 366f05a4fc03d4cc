"""Pose and geometric Jacobian of any named frame (a link or joint of the description).

A frame is rigidly attached to one joint frame (``Frame.body``; -1 the base) at a fixed
transform, so its pose is ``fk_all(q)[body] @ T_fixed`` and its Jacobian is built from the
joint frames' origins and axes: column k is (z_k × (p − o_k); z_k) for a revolute joint,
(z_k; 0) for a prismatic one, and zero for the joints after the frame's body.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model import Frame


def _fixed(frame: Frame) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = frame.rotation
    t[:3, 3] = frame.translation
    return t


def frame_pose(robot: Any, q: np.ndarray, frame: Frame) -> np.ndarray:
    """Pose of ``frame`` in the base frame: q (n,) → (4, 4); (N, n) → (N, 4, 4). m."""
    if frame.kind == "tool":
        return robot.fk(q)
    return _pose(robot.fk_all(q), frame)


def _pose(frames: np.ndarray, frame: Frame) -> np.ndarray:
    fixed = _fixed(frame)
    if frame.body < 0:
        return np.broadcast_to(fixed, frames.shape[:-3] + (4, 4)).copy()
    return frames[..., frame.body, :, :] @ fixed


def frame_jacobian(robot: Any, q: np.ndarray, frame: Frame) -> np.ndarray:
    """Geometric Jacobian at ``frame``'s origin, base-frame axes, rows (linear; angular):
    q (n,) → (6, n); (N, n) → (N, 6, n). Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian."""
    if frame.kind == "tool":
        return robot.jacobian(q)
    frames = robot.fk_all(q)
    n = robot.n
    p = _pose(frames, frame)[..., None, :3, 3]                     # (..., 1, 3)
    axes = np.array([j.axis for j in robot.chain.joints])          # (n, 3), joint frames
    z = np.einsum("...kij,kj->...ki", frames[..., :n, :3, :3], axes)
    revolute = np.array([j.type == "revolute" for j in robot.chain.joints])[:, None]
    linear = np.where(revolute, np.cross(z, p - frames[..., :n, :3, 3]), z)
    angular = np.where(revolute, z, 0.0)
    moves = (np.arange(n) <= frame.body)[:, None]                  # joints up to its body
    cols = np.concatenate([linear, angular], axis=-1) * moves      # (..., n, 6)
    return np.ascontiguousarray(np.swapaxes(cols, -1, -2))
