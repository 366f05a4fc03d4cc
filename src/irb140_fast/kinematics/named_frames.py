"""Pose and geometric Jacobian of any named frame (a link or joint of the description).

A frame is rigidly attached to one joint frame (``Frame.body``; -1 the base) at a fixed
transform, so its pose is ``fk_all(q)[body] @ T_fixed`` and its Jacobian is built from the
joint frames' origins and axes: column k is (z_k × (p − o_k); z_k) for a revolute joint,
(z_k; 0) for a prismatic one, and zero for the joints after the frame's body.
"""

from __future__ import annotations

import numpy as np

from ..model import Chain, Frame, frame_table


class NamedFrames:
    """The frame table of one chain with its transforms and joint axes as arrays, built once
    per robot so a named-frame call costs the kernel plus a few array operations."""

    def __init__(self, chain: Chain) -> None:
        self.robot = chain.name
        self.table = frame_table(chain)
        self.fixed = {name: _homogeneous(f) for name, f in self.table.items()}
        self.axes = np.array([j.axis for j in chain.joints])[:, :, None]        # (n, 3, 1)
        self.revolute = np.array([float(j.type == "revolute") for j in chain.joints])  # (n,)
        self.prismatic = 1.0 - self.revolute
        self.n = chain.n

    def names(self) -> list[str]:
        """Every frame name, in the description's order."""
        return list(self.table)

    def get(self, name: str) -> Frame:
        """The frame called ``name``; ValueError listing the names otherwise."""
        try:
            return self.table[name]
        except (KeyError, TypeError):
            raise ValueError(f"robot {self.robot!r}: no frame {name!r}; the frames are "
                             f"{self.names()}") from None

    def pose(self, frames: np.ndarray, frame: Frame) -> np.ndarray:
        """Pose from ``fk_all``'s output (…, n+1, 4, 4): (…, 4, 4), m."""
        fixed = self.fixed[frame.name]
        if frame.body < 0:
            return np.broadcast_to(fixed, frames.shape[:-3] + (4, 4)).copy()
        return frames[..., frame.body, :, :] @ fixed

    def jacobian(self, frames: np.ndarray, frame: Frame) -> np.ndarray:
        """Geometric Jacobian at the frame's origin, base-frame axes, rows (linear; angular),
        from ``fk_all``'s output: (…, 6, n). Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian."""
        n, batch = self.n, frames.shape[:-3]
        frames = frames.reshape(-1, n + 1, 4, 4)  # one leading axis: plain indexing below
        p = self.pose(frames, frame)[:, :3, 3]                                  # (N, 3)
        z = np.matmul(frames[:, :n, :3, :3], self.axes)                         # (N, n, 3, 1)
        d = p[:, None, :] - frames[:, :n, :3, 3]                                # (N, n, 3)
        zx, zy, zz, dx, dy, dz = z[:, :, 0, 0], z[:, :, 1, 0], z[:, :, 2, 0], \
            d[:, :, 0], d[:, :, 1], d[:, :, 2]
        rev, pri = self.revolute, self.prismatic
        out = np.empty((len(frames), 6, n))
        out[:, 0] = rev * (zy * dz - zz * dy) + pri * zx  # z × (p − o) | z
        out[:, 1] = rev * (zz * dx - zx * dz) + pri * zy
        out[:, 2] = rev * (zx * dy - zy * dx) + pri * zz
        out[:, 3], out[:, 4], out[:, 5] = rev * zx, rev * zy, rev * zz
        out[:, :, frame.body + 1:] = 0.0  # joints after the frame's body do not move it
        return out.reshape(batch + (6, n))


def _homogeneous(frame: Frame) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = frame.rotation
    t[:3, 3] = frame.translation
    return t
