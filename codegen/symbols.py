"""The chain's numbers and the kernels' inputs as sympy: constants, input symbols, inertias.

Constants within 1e-15 of 0 or ±1 become exact integers so that axes along frame axes, zero
offsets and unit entries fold away while a program is built. Link inertia is carried as
(m, h = m·c, I about the joint-frame origin), which saves the centre-of-mass shifts of the
textbook form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from irb140_fast.model import Chain

ZERO3 = [sp.Integer(0)] * 3


def const(x: float) -> sp.Expr:
    """A model constant as a sympy number; values within 1e-15 of 0 or ±1 become exact."""
    x = float(x)
    for k in (0, 1, -1):
        if abs(x - k) < 1e-15:
            return sp.Integer(k)
    return sp.Float(x)


def const_vec(v: ArrayLike) -> list[sp.Expr]:
    """Every entry of ``v`` (flattened) through :func:`const`."""
    return [const(x) for x in np.asarray(v, dtype=float).ravel()]


def const_mat(m: ArrayLike) -> list[list[sp.Expr]]:
    """A matrix (rows of :func:`const_vec`)."""
    return [const_vec(row) for row in np.asarray(m, dtype=float)]


@dataclass
class Symbols:
    """Input symbols of a kernel: q, qd, qdd, tau, each a list of n symbols ``q[i]``…"""

    q: list
    qd: list
    qdd: list
    tau: list

    @classmethod
    def make(cls, n: int) -> Symbols:
        def arr(name: str) -> list:
            return [sp.Symbol(f"{name}[{i}]", real=True) for i in range(n)]
        return cls(arr("q"), arr("qd"), arr("qdd"), arr("tau"))


@dataclass
class Body:
    """Link inertia in its joint frame: mass, first moment h = m·c, inertia about origin."""

    m: sp.Expr
    h: list
    I: list


def bodies(chain: Chain) -> list[Body]:
    """Each link's :class:`Body` (inertia moved from the centre of mass to the joint origin)."""
    out = []
    for j in chain.joints:
        c, ic = np.asarray(j.com), np.asarray(j.inertia)
        io = ic + j.mass * (c @ c * np.eye(3) - np.outer(c, c))
        out.append(Body(const(j.mass), const_vec(j.mass * c), const_mat(io)))
    return out
