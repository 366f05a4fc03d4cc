"""Every public exception of irb140_fast, in one place.

The modules that raise them re-export them under their old names (``irb140_fast.model``,
``irb140_fast.ik``, ``irb140_fast.sim.stepper``, ``irb140_fast.sim.task_control``), so
``except irb.ik.IKError`` and ``except irb.errors.IKError`` catch the same class.
"""

from __future__ import annotations

__all__ = ["ModelError", "ModelWarning", "IKError", "IKUnavailableError",
           "SimulationDivergedError", "SimulationNotConvergedError", "SingularJacobianError",
           "ScenarioRefusedError"]


# Descriptions and models -------------------------------------------------------------------

class ModelError(ValueError):
    """A robot description that cannot be used (the message names the joint or link)."""


class ModelWarning(UserWarning):
    """A robot description that is usable but physically implausible."""


# Inverse kinematics ------------------------------------------------------------------------

class IKError(ValueError):
    """A pose without a valid solution; the message says how far out of reach, or which limit."""


class IKUnavailableError(NotImplementedError):
    """The robot has no closed-form IK (not in the class); the message says why."""


# Simulation --------------------------------------------------------------------------------

class SimulationDivergedError(FloatingPointError):
    """The simulated state became non-finite or exceeded the blow-up bound.

    ``t`` (s), ``joint`` (0-based) and ``quantity`` ("q", "qd", …) say where."""

    def __init__(self, message: str, t: float, joint: int, quantity: str) -> None:
        super().__init__(message)
        self.t, self.joint, self.quantity = t, joint, quantity


class SimulationNotConvergedError(SimulationDivergedError):
    """The implicit integrator's Newton iteration failed (the state is valid, the step
    unsolved); a SimulationDivergedError so that existing handlers still catch it."""


class SingularJacobianError(ArithmeticError):
    """The task-space controller's Jacobian is singular (or too ill-conditioned)."""


class ScenarioRefusedError(ValueError):
    """A scenario cannot run on this robot: ``unmet`` lists the requirements that fail.

    ``scenario`` is its name, ``robot`` the robot's name; the message names both and every
    unmet requirement (a ValueError: bad input, not a failed run)."""

    def __init__(self, scenario: str, robot: str, unmet: list[str]) -> None:
        self.scenario, self.robot, self.unmet = scenario, robot, list(unmet)
        super().__init__(f"scenario {scenario!r} cannot run on robot {robot!r}: "
                         + "; ".join(self.unmet))
