"""The standard parameter vector π (13n): names, batch regressor stacking, random states.

Order (issue 11, ABI.md): per link i, m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz
(joint frame, I about the joint-frame origin), then armature (n), viscous (n), Coulomb (n).

The identification layer needs of a robot only: ``n``, ``regressor(q, qd, qdd)`` ((n, 13n)
or (N, n, 13n)), ``parameter_vector()`` (13n,), ``joint_limits`` (n, 2), ``velocity_limits``
(n,), ``effort_limits`` (n,), and optionally ``with_parameters(inertial, friction)``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

INERTIAL_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
FRICTION_NAMES = ("Ia", "fv", "fc")  # armature, viscous, Coulomb
#: Speed and acceleration scales for random states where a robot gives no limit.
DEFAULT_SPEED = 2.0  # rad/s (m/s)
DEFAULT_ACCELERATION = 10.0  # rad/s² (m/s²)


class RegressorRobot(Protocol):
    """What identification needs of a robot (``irb140_fast.Robot`` once it has a regressor)."""

    n: int

    def regressor(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray: ...

    def parameter_vector(self) -> np.ndarray: ...

    @property
    def joint_limits(self) -> np.ndarray: ...

    @property
    def velocity_limits(self) -> np.ndarray: ...

    @property
    def effort_limits(self) -> np.ndarray: ...


def parameter_names(n: int) -> list[str]:
    """Names of the 13n standard parameters, links numbered from 1: m_1, mx_1, …, fc_n."""
    inertial = [f"{p}_{i + 1}" for i in range(n) for p in INERTIAL_NAMES]
    return inertial + [f"{p}_{i + 1}" for p in FRICTION_NAMES for i in range(n)]


def stacked_regressor(robot: RegressorRobot, q: np.ndarray, qd: np.ndarray,
                      qdd: np.ndarray) -> np.ndarray:
    """Regressors of N states stacked state after state: (N·n, 13n)."""
    q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
    y = np.asarray(robot.regressor(q, qd, qdd), dtype=float)
    return y.reshape(-1, y.shape[-1])


def finite_or(values: np.ndarray, default: float) -> np.ndarray:
    """``values`` with every non-finite entry replaced by ``default``."""
    v = np.asarray(values, dtype=float).copy()
    v[~np.isfinite(v)] = default
    return v


def random_states(robot: RegressorRobot, count: int,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, qd, qdd), each (count, n): q uniform in the limits (±π where unbounded), speeds
    uniform in ± the velocity limits, accelerations uniform in ± DEFAULT_ACCELERATION."""
    n = robot.n
    lim = np.clip(finite_or(robot.joint_limits, np.pi), -np.pi, np.pi)
    speed = finite_or(robot.velocity_limits, DEFAULT_SPEED)
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(count, n))
    qd = rng.uniform(-speed, speed, size=(count, n))
    qdd = rng.uniform(-DEFAULT_ACCELERATION, DEFAULT_ACCELERATION, size=(count, n))
    return q, qd, qdd
