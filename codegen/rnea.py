"""Recursive Newton–Euler (RNEA) on a :class:`~.program.Program`, and joint friction.

Forward pass of velocities and accelerations, backward pass of forces, all in joint frames
with link inertia as (m, h = m·c, I about the origin) (:class:`~.symbols.Body`).
"""

from __future__ import annotations

import sympy as sp

from irb140_fast.model import Chain

from .kinematics import Local
from .program import Program, add, cross, dot, matTvec, matvec, scale
from .symbols import ZERO3, bodies, const, const_vec


def rnea(p: Program, chain: Chain, loc: list[Local], qd: list, qdd: list,
         gravity: bool = True) -> list[sp.Expr]:
    """Joint forces (n,) for motion (q, qd, qdd), rigid bodies only (no friction, armature)."""
    axes = [const_vec(j.axis) for j in chain.joints]
    g = const_vec(chain.gravity) if gravity else ZERO3
    w, wd, vd = ZERO3, ZERO3, [-x for x in g]
    forces = []
    for j, t, a, b, v1, a1 in zip(chain.joints, loc, axes, bodies(chain), qd, qdd):
        vd = matTvec(p, t.R, add(p, vd, cross(p, wd, t.p), cross(p, w, cross(p, w, t.p))))
        w_in, wd_in = matTvec(p, t.R, w), matTvec(p, t.R, wd)
        if j.type == "revolute":
            w = add(p, w_in, scale(p, v1, a))
            wd = add(p, wd_in, scale(p, a1, a), cross(p, w_in, scale(p, v1, a)))
        else:
            w, wd = w_in, wd_in
            vd = add(p, vd, scale(p, 2 * v1, cross(p, w, a)), scale(p, a1, a))
        f = add(p, scale(p, b.m, vd), cross(p, wd, b.h), cross(p, w, cross(p, w, b.h)))
        iw = matvec(p, b.I, w)
        n = add(p, matvec(p, b.I, wd), cross(p, w, iw), cross(p, b.h, vd))
        forces.append((f, n))
    return _backward(p, chain, loc, axes, forces)


def _backward(p: Program, chain: Chain, loc: list[Local], axes: list,
              forces: list) -> list[sp.Expr]:
    tau = [sp.Integer(0)] * chain.n
    f_up: list[sp.Expr] | None = None
    n_up: list[sp.Expr] | None = None
    for i in reversed(range(chain.n)):
        f, n = forces[i]
        if f_up is not None:
            t = loc[i + 1]
            rf = matvec(p, t.R, f_up)
            f = add(p, f, rf)
            assert n_up is not None  # set with f_up
            n = add(p, n, matvec(p, t.R, n_up), cross(p, t.p, rf))
        tau[i] = dot(p, axes[i], n if chain.joints[i].type == "revolute" else f)
        f_up, n_up = f, n
    return tau


def friction(p: Program, chain: Chain, qd: list) -> list[sp.Expr]:
    """Joint friction forces (n,): viscous·qd + coulomb·sign(qd)."""
    return [p.let(const(j.viscous) * v + const(j.coulomb) * sp.sign(v))
            for j, v in zip(chain.joints, qd)]
