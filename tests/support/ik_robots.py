"""Robots for the IK compiler tests: the IRB 140 chain, a general member of its closed-form
class and a near miss outside it (used by kinematics/test_ik_robots.py and
codegen/test_sanitize_generated.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import irb140_fast as irb
from irb140_fast.description import load_urdf
from irb140_fast.description.frames import rot_x, rot_y, rot_z
from irb140_fast.robot import DEFAULT_URDF


def irb140_chain() -> irb.Chain:
    return load_urdf(DEFAULT_URDF, tool="tool0")


def _m(r: np.ndarray) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in r)


def variant_chain() -> irb.Chain:
    """Every free parameter of the class away from the IRB 140's special values."""
    c = irb140_chain()
    js = list(c.joints)
    rep = dataclasses.replace
    beta = 0.3  # axis 6 tilted in the plane normal to axis 5
    js[0] = rep(js[0], rotation=_m(rot_x(0.2) @ rot_z(0.4)), translation=(0.1, -0.05, 0.2),
                offset=0.3)
    js[1] = rep(js[1], translation=(0.070, 0.05, 0.352), offset=-0.2)  # b = 0.05 m
    js[2] = rep(js[2], axis=(0.0, -1.0, 0.0), offset=0.1)  # axis 3 against axis 2
    js[3] = rep(js[3], offset=0.4)
    js[4] = rep(js[4], offset=-0.5)
    js[5] = rep(js[5], translation=(0.065 * math.cos(beta), 0.0, -0.065 * math.sin(beta)),
                axis=(math.cos(beta), 0.0, -math.sin(beta)), offset=0.25)
    return rep(c, name="opw_variant", joints=tuple(js), tool_translation=(0.01, 0.02, 0.1),
               tool_rotation=_m(rot_y(0.7) @ rot_x(0.2)))


def offset_wrist_chain() -> irb.Chain:
    """The IRB 140 with axis 6 moved 1 cm off the wrist centre: not spherical."""
    c = irb140_chain()
    js = list(c.joints)
    js[5] = dataclasses.replace(js[5], translation=(0.065, 0.01, 0.0))
    return dataclasses.replace(c, name="offset_wrist", joints=tuple(js))
