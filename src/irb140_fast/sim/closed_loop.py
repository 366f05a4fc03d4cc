"""The closed loop as a function: x' = f(t, x) and its Jacobian, x = (q, q̇, z), in C.

The same right-hand side as the simulator (``irbf_sim_rhs``: reference, controller,
saturation, plant) without measurement noise, and its Jacobian ``irbf_sim_rhs_jacobian``:
analytic, the plant's ``forward_dynamics_derivatives`` (its parameters) chained through the
control law and the controller model's ``rnea_derivatives`` (its own parameters); the
task-space controller's joint acceleration and tool error by central differences. This is
the Jacobian SDIRK3's Newton iteration and the stability report use.
"""

from __future__ import annotations

import numpy as np

from .._typing import RobotLike
from ._cbind import CSim
from .controllers import Controller
from .trajectory import Trajectory


class ClosedLoop:
    """``robot`` under ``controller`` tracking ``trajectory`` (n joints).

    Args:
        robot: the plant (an irb140_fast Robot); the controller uses ``controller.model`` if
            set, else the plant.
        controller: a Controller (the task-space one with its ``task`` set).
        trajectory: the joint reference (for the task-space controller only recorded).
        tau_limit: (n,) torque limits N·m (|τ_j| clipped there), or None (no saturation).
        control_period: the control period, s: where the controller's gains depend on it
            (the LQR's gain table), else unused.
        fd_jacobian: ``jacobian`` by forward differences of ``rhs`` (3n + 1 evaluations, the
            simulator's former method) instead of analytically.
    """

    def __init__(self, robot: RobotLike, controller: Controller, trajectory: Trajectory, *,
                 tau_limit: np.ndarray | None = None, control_period: float = 1e-3,
                 fd_jacobian: bool = False) -> None:
        if not all(hasattr(robot, a) for a in ("c_library", "model_table", "n")):
            raise TypeError(f"robot: expected an irb140_fast Robot, got {type(robot).__name__}")
        if not isinstance(controller, Controller):
            raise TypeError(f"controller: expected a Controller, got "
                            f"{type(controller).__name__}")
        if not isinstance(trajectory, Trajectory) or trajectory.n != robot.n:
            raise TypeError(f"trajectory: expected a Trajectory of {robot.n} joints, got "
                            f"{trajectory!r}")
        self.n = robot.n
        if tau_limit is not None:
            tau_limit = np.asarray(tau_limit, dtype=float)
            if tau_limit.shape != (robot.n,) or not np.all(tau_limit > 0):
                raise ValueError(f"tau_limit: expected ({robot.n},) positive limits (N·m), "
                                 f"got {tau_limit!r}")
        self._csim = CSim(robot, controller, trajectory, integrator="rk4", mode="continuous",
                          dt=control_period, substeps=1, tau_limit=tau_limit,
                          noise_q=None, noise_qd=None, blowup=np.inf, fd_jacobian=fd_jacobian)

    def rhs(self, t: float, x: np.ndarray,
            tau_held: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(x' (3n,), applied torque (n,) N·m) at time t (s), x = (q, q̇, z) (3n,) (rad,
        rad/s, rad·s). tau_held (n,): that torque applied (zero-order hold, z' = 0); None:
        the controller evaluated at x and saturated."""
        return self._csim.rhs(t, x, tau_held)

    def jacobian(self, t: float, x: np.ndarray,
                 tau_held: np.ndarray | None = None) -> np.ndarray:
        """(3n, 3n) ∂x'_i/∂x_j of ``rhs`` at the same arguments. A saturated joint's torque
        and a held torque do not depend on x; Coulomb friction's sign has zero derivative
        (away from q̇ = 0)."""
        return self._csim.rhs_jacobian(t, x, tau_held)
