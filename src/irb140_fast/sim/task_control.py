"""The task-space control law: the Python formula, and the C controller at one state.

:func:`task_space_acceleration` is the law written out in numpy (the tests' oracle);
:func:`task_acceleration` evaluates the simulator's C controller (``irbf_task_acceleration``)
at one state, outside a run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._arrays import as_scalar, as_vector
from .._typing import RobotLike
from ..errors import SingularJacobianError
from ..kinematics.so3 import pose_error
from ._cbind import CSim
from .task import TASK_SINGULAR

if TYPE_CHECKING:
    from .controllers import Controller

__all__ = ["task_space_acceleration", "task_acceleration", "SingularJacobianError"]


def task_space_acceleration(robot: RobotLike, q: np.ndarray, qd: np.ndarray, T_des: np.ndarray,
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


def task_acceleration(robot: RobotLike, controller: Controller, t: float, q: np.ndarray,
                      qd: np.ndarray, z: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray, float]:
    """The C task-space controller at one state: (v (6,) rad/s², tool error e = x − x* (6,)
    m; rad, cond_1(J)). Raises SingularJacobianError where the controller would stop."""
    n = robot.n
    c = CSim(robot, controller, None, integrator="rk4", mode="continuous", dt=1.0, substeps=1,
             tau_limit=None, noise_q=None, noise_qd=None, blowup=1.0)
    q, qd = as_vector(q, "q", n), as_vector(qd, "qd", n)
    z = np.zeros(6) if z is None else as_vector(z, "z", 6)  # the C reads 6 values
    t = as_scalar(t, "t", " (s)")
    v, e = np.zeros(n), np.zeros(6)
    cond = c.ffi.new("double*")
    buf = c.ffi.from_buffer
    rc = c.lib.irbf_task_acceleration(c.sim.control, t, buf("double[]", q),
                                      buf("double[]", qd), buf("double[]", z),
                                      buf("double[]", v), buf("double[]", e), cond)
    if rc == TASK_SINGULAR:
        raise SingularJacobianError(f"q: the Jacobian is singular here (1-norm condition "
                                    f"number {cond[0]:.3g} > {controller.max_condition:g}); "
                                    f"q = {np.round(q, 6).tolist()}")
    if rc:
        raise ValueError(f"irbf_task_acceleration: status {rc} (non-finite input or output)")
    return v, e, float(cond[0])
