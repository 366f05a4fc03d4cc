"""Plant/controller model mismatch: variants of a robot's chain, compiled on first use.

The controller may use a model that differs from the plant (the paper treats gravity as a
disturbance; real robots carry payloads nobody told the controller about). These helpers
build such variants with ``dataclasses.replace`` and compile them (sympy + a C compiler, a few
seconds once, then cached).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._typing import RobotLike
from ..model import Chain
from ..robot import Robot


def with_payload(robot: RobotLike, mass_kg: float,
                 offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Robot:
    """The robot with a point mass ``mass_kg`` at the tool frame origin + ``offset_m``
    (tool axes, m), lumped into the last link (centre of mass and inertia updated)."""
    if not (np.isfinite(mass_kg) and mass_kg > 0):
        raise ValueError(f"mass_kg: expected a payload mass > 0 kg, got {mass_kg!r}")
    chain = robot.chain
    last = chain.joints[-1]
    r_tool = np.asarray(chain.tool_rotation, dtype=float)
    p = np.asarray(chain.tool_translation, dtype=float) + r_tool @ np.asarray(offset_m, float)
    m0, c0 = last.mass, np.asarray(last.com, dtype=float)
    m = m0 + mass_kg
    c = (m0 * c0 + mass_kg * p) / m
    inertia = np.asarray(last.inertia, dtype=float) + _shift(m0, c0 - c) + _shift(mass_kg, p - c)
    joint = dataclasses.replace(last, mass=float(m), com=tuple(map(float, c)),
                                inertia=tuple(tuple(map(float, row)) for row in inertia))
    variant = dataclasses.replace(chain, joints=chain.joints[:-1] + (joint,),
                                  name=f"{chain.name}_payload")
    return compile_chain(variant)


def scaled_inertia(robot: RobotLike, factor: float) -> Robot:
    """The robot with every link mass and inertia tensor multiplied by ``factor``."""
    if not (np.isfinite(factor) and factor > 0):
        raise ValueError(f"factor: expected a positive scale, got {factor!r}")
    joints = tuple(dataclasses.replace(
        j, mass=j.mass * factor,
        inertia=tuple(tuple(float(x) * factor for x in row) for row in j.inertia))
        for j in robot.chain.joints)
    return compile_chain(dataclasses.replace(robot.chain, joints=joints,
                                             name=f"{robot.chain.name}_scaled"))


def _shift(mass: float, d: np.ndarray) -> np.ndarray:
    """Parallel-axis term of a point mass at offset d from the new centre of mass."""
    return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def compile_chain(chain: Chain) -> Robot:
    """``Robot.from_chain``: generate and compile the variant (cached by content hash)."""
    return Robot.from_chain(chain)
