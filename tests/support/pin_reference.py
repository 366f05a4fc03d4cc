"""Pinocchio on the same URDF, with our (n,) joint vectors: the external reference.

Continuous joints have nq = 2 in Pinocchio (cos, sin); ``q_pin`` maps our angles to that.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin


class PinReference:
    """Pinocchio model + data of a URDF file or text, evaluated one state at a time."""

    def __init__(self, urdf: str | Path, tool: str = "tool0") -> None:
        if isinstance(urdf, Path) or "<" not in str(urdf):
            self.model = pin.buildModelFromUrdf(str(urdf))
        else:
            self.model = pin.buildModelFromXML(str(urdf))
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(tool)
        self.n = self.model.nv

    def q_pin(self, q: np.ndarray) -> np.ndarray:
        out = []
        for joint, x in zip(self.model.joints[1:], q, strict=True):
            out += [np.cos(x), np.sin(x)] if joint.nq == 2 else [x]
        return np.array(out)

    def rnea(self, q, qd, qdd):
        return pin.rnea(self.model, self.data, self.q_pin(q), qd, qdd).copy()

    def mass_matrix(self, q):
        m = np.array(pin.crba(self.model, self.data, self.q_pin(q))).reshape(self.n, self.n)
        return np.triu(m) + np.triu(m, 1).T  # Pinocchio fills the upper triangle

    def coriolis(self, q, qd):
        c = pin.computeCoriolisMatrix(self.model, self.data, self.q_pin(q), qd)
        return np.array(c).reshape(self.n, self.n)

    def gravity(self, q):
        return pin.computeGeneralizedGravity(self.model, self.data, self.q_pin(q)).copy()

    def nle(self, q, qd):
        return pin.nonLinearEffects(self.model, self.data, self.q_pin(q), qd).copy()

    def forward_dynamics(self, q, qd, tau):
        return pin.aba(self.model, self.data, self.q_pin(q), qd, tau).copy()

    def fk(self, q):
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(q))
        return self.data.oMf[self.frame].homogeneous.copy()

    def fk_all(self, q):
        """Every joint frame (oMi), then the tool frame: (n+1, 4, 4)."""
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(q))
        joints = [self.data.oMi[i].homogeneous.copy() for i in range(1, self.model.njoints)]
        return np.array(joints + [self.data.oMf[self.frame].homogeneous.copy()])

    def jacobian(self, q):
        j = pin.computeFrameJacobian(self.model, self.data, self.q_pin(q), self.frame,
                                     pin.LOCAL_WORLD_ALIGNED)
        return np.array(j).reshape(6, self.n)  # a (6, 1) Jacobian comes back as (6,)

    def jdot_qdot(self, q, qd):
        """Classical tool acceleration at qdd = 0 (linear; angular), base axes."""
        pin.forwardKinematics(self.model, self.data, self.q_pin(q), qd, np.zeros(self.n))
        pin.updateFramePlacements(self.model, self.data)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.frame,
                                                pin.LOCAL_WORLD_ALIGNED)
        return np.concatenate([acc.linear, acc.angular])

    def evaluate(self, name: str, *args: np.ndarray) -> np.ndarray:
        """Apply kernel ``name`` to each row of the batch arguments: (N, ...)."""
        f = getattr(self, name)
        return np.array([f(*row) for row in zip(*args, strict=True)])
