"""A stand-in for the coming ``Robot.regressor`` API, built on Pinocchio from a Chain.

The identification layer (``irb140_fast.identify``) needs only ``n``, ``regressor``,
``parameter_vector``, the three limit properties and (optionally) ``with_parameters``. Until
the generated regressor lands, :class:`PinRegressorRobot` provides them from Pinocchio, so
the lead's swap is replacing ``PinRegressorRobot(chain)`` by the compiled ``Robot``.

Parameters (13n,), the project's order: per link m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz,
Iyz, Izz (joint frame, I about the joint-frame origin: Pinocchio's toDynamicParameters),
then armature (n), viscous (n), Coulomb (n). Joint q here is the chain's q; Pinocchio's
joint variable is q + offset.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def _pin_model(chain, inertial: np.ndarray) -> pin.Model:
    """Pinocchio model of the chain's joints with the given (n, 10) inertial parameters."""
    model = pin.Model()
    parent = 0
    for j, p in zip(chain.joints, inertial, strict=True):
        axis = np.asarray(j.axis, dtype=float)
        joint = (pin.JointModelRevoluteUnaligned(axis) if j.type == "revolute"
                 else pin.JointModelPrismaticUnaligned(axis))
        placement = pin.SE3(np.asarray(j.rotation, dtype=float), np.asarray(j.translation))
        parent = model.addJoint(parent, joint, placement, j.name)
        model.appendBodyToJoint(parent, _inertia(np.asarray(p, dtype=float)),
                                pin.SE3.Identity())
    model.gravity.linear = np.asarray(chain.gravity, dtype=float)
    return model


def _inertia(p: np.ndarray) -> pin.Inertia:
    """pin.Inertia of 10 dynamic parameters, unvalidated (identified sets may be unphysical);
    massless links set field by field (FromDynamicParameters divides by the mass)."""
    if abs(p[0]) > 1e-12:
        return pin.Inertia.FromDynamicParameters(p)
    inertia = pin.Inertia.Zero()
    inertia.inertia = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    return inertia


def chain_parameters(chain) -> np.ndarray:
    """The chain's own (13n,) parameter vector."""
    inertial = [pin.Inertia(j.mass, np.asarray(j.com), np.asarray(j.inertia))
                .toDynamicParameters() for j in chain.joints]
    friction = [[j.armature for j in chain.joints], [j.viscous for j in chain.joints],
                [j.coulomb for j in chain.joints]]
    return np.concatenate([np.ravel(inertial), np.ravel(friction)])


class PinRegressorRobot:
    """``Robot``-like object with a regressor, from a Chain and a (13n,) parameter vector."""

    def __init__(self, chain, parameters: np.ndarray | None = None) -> None:
        self.chain = chain
        self.n = chain.n
        pi = chain_parameters(chain) if parameters is None else np.asarray(parameters, float)
        if pi.shape != (13 * self.n,):
            raise ValueError(f"parameters: expected shape ({13 * self.n},), got {pi.shape}")
        self._pi = pi.copy()
        self._pi.setflags(write=False)
        self.model = _pin_model(chain, pi[:10 * self.n].reshape(self.n, 10))
        self.data = self.model.createData()
        self._offset = np.array([j.offset for j in chain.joints])

    # the protocol ------------------------------------------------------------------------
    @property
    def joint_limits(self) -> np.ndarray:
        return np.array([[j.lower, j.upper] for j in self.chain.joints])

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.array([j.velocity_limit for j in self.chain.joints])

    @property
    def effort_limits(self) -> np.ndarray:
        return np.array([j.effort_limit for j in self.chain.joints])

    def parameter_vector(self) -> np.ndarray:
        return self._pi.copy()

    def with_parameters(self, inertial=None, friction=None) -> PinRegressorRobot:
        """Same chain, other parameters: inertial (n, 10), friction (n, 3)."""
        n = self.n
        pi = self._pi.copy()
        if inertial is not None:
            pi[:10 * n] = np.asarray(inertial, dtype=float).reshape(n, 10).ravel()
        if friction is not None:
            pi[10 * n:] = np.asarray(friction, dtype=float).reshape(n, 3).T.ravel()
        return PinRegressorRobot(self.chain, pi)

    def regressor(self, q, qd, qdd) -> np.ndarray:
        """(n, 13n), or (N, n, 13n) for (N, n) inputs."""
        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        if q.ndim == 2:
            return np.array([self.regressor(*row) for row in zip(q, qd, qdd, strict=True)])
        y = pin.computeJointTorqueRegressor(self.model, self.data, q + self._offset, qd, qdd)
        return np.hstack([y, np.diag(qdd), np.diag(qd), np.diag(np.sign(qd))])

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Pinocchio's RNEA plus armature and friction: (n,) or (N, n)."""
        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        if q.ndim == 2:
            return np.array([self.inverse_dynamics(*r) for r in zip(q, qd, qdd, strict=True)])
        n = self.n
        arm, vis, cou = self._pi[10 * n:].reshape(3, n)
        rigid = pin.rnea(self.model, self.data, q + self._offset, qd, qdd)
        return rigid + arm * qdd + vis * qd + cou * np.sign(qd)
