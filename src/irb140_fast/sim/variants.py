"""Plant/controller model mismatch: variants of a robot with other physical parameters.

The controller may use a model that differs from the plant (the paper treats gravity as a
disturbance; real robots carry payloads nobody told the controller about). A variant is the
same compiled robot with another model vector theta (``Robot.with_payload`` /
``Robot.with_parameters``): nothing is generated or compiled, a variant costs microseconds.
"""

from __future__ import annotations

import numpy as np

from .._typing import RobotLike


def with_payload(robot: RobotLike, mass_kg: float,
                 offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> RobotLike:
    """The robot with a point mass ``mass_kg`` at the tool frame origin + ``offset_m``
    (tool axes, m), lumped into the last link (``robot.with_payload``)."""
    if not (np.isfinite(mass_kg) and mass_kg > 0):
        raise ValueError(f"mass_kg: expected a payload mass > 0 kg, got {mass_kg!r}")
    return robot.with_payload(mass_kg, com=offset_m)


def scaled_inertia(robot: RobotLike, factor: float) -> RobotLike:
    """The robot with every link mass, first moment and inertia multiplied by ``factor``
    (centres of mass unchanged; friction and armature kept)."""
    if not (np.isfinite(factor) and factor > 0):
        raise ValueError(f"factor: expected a positive scale, got {factor!r}")
    return robot.with_parameters(inertial=robot.inertial_parameters * factor)
