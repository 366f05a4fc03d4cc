"""The chain's geometry and the kernels' inputs as sympy: constants, input symbols, inertias.

Geometry constants within 1e-15 of 0 or ±1 become exact integers so that axes along frame
axes, zero offsets and unit entries fold away while a program is built. Every physical
number (inertia, friction, armature, gravity, tool) is a run-time input: an entry of the
model vector ``theta`` (layout in :mod:`irb140_fast.parameters`). Link inertia is carried as
(m, h = m·c, I about the joint-frame origin), which saves the centre-of-mass shifts of the
textbook form and makes every kernel's program linear in theta's inertial entries.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from irb140_fast.parameters import n_theta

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
    """Input symbols of a kernel: q, qd, qdd, tau, each a list of n symbols ``q[i]``…, and
    the model vector theta (23n + 15 symbols ``theta[k]``) with accessors by meaning.

    ``kept`` (10n booleans, or None) switches :meth:`body` to the regrouped parameters of
    theta's derived block (:mod:`irb140_fast.regroup`): an entry not kept is the exact
    integer 0, so the products it would enter fold away while the program is built."""

    q: list
    qd: list
    qdd: list
    tau: list
    theta: list
    kept: tuple | None = None

    @classmethod
    def make(cls, n: int) -> Symbols:
        def arr(name: str, size: int = n) -> list:
            return [sp.Symbol(f"{name}[{i}]", real=True) for i in range(size)]
        return cls(arr("q"), arr("qd"), arr("qdd"), arr("tau"), arr("theta", n_theta(n)))

    @property
    def n(self) -> int:
        return len(self.q)

    def regrouped(self, kept: Sequence[bool]) -> Symbols:
        """The same symbols with bodies read from the derived (regrouped) block."""
        if len(kept) != 10 * self.n:
            raise ValueError(f"kept: expected {10 * self.n} flags, got {len(kept)}")
        return replace(self, kept=tuple(bool(k) for k in kept))

    def body(self, i: int) -> Body:
        """Link i's inertia (m, h, Ixx Ixy Iyy Ixz Iyz Izz): theta[10i : 10i + 10], or with
        ``kept`` the regrouped values at theta[13n + 15 + 10i ...] (0 where not kept)."""
        if self.kept is None:
            vals = self.theta[10 * i:10 * i + 10]
        else:
            at = 13 * self.n + 15 + 10 * i
            vals = [t if k else sp.Integer(0)
                    for t, k in zip(self.theta[at:at + 10], self.kept[10 * i:10 * i + 10])]
        m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = vals
        return Body(m, [hx, hy, hz], [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    def bodies(self) -> list[Body]:
        return [self.body(i) for i in range(self.n)]

    def armature(self, i: int) -> sp.Symbol:
        return self.theta[10 * self.n + i]

    def viscous(self, i: int) -> sp.Symbol:
        return self.theta[11 * self.n + i]

    def coulomb(self, i: int) -> sp.Symbol:
        return self.theta[12 * self.n + i]

    def gravity(self) -> list:
        """Gravity acceleration (3,) in the base frame, m/s²."""
        return self.theta[13 * self.n:13 * self.n + 3]

    def tool(self) -> tuple[list[list], list]:
        """Tool frame in the last joint frame: rotation (3x3 rows), origin (3,)."""
        t = self.theta[13 * self.n + 3:13 * self.n + 15]
        return [t[0:3], t[3:6], t[6:9]], t[9:12]


@dataclass
class Body:
    """Link inertia in its joint frame: mass, first moment h = m·c, inertia about origin."""

    m: sp.Expr
    h: list
    I: list

