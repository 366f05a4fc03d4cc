"""Composite-rigid-body algorithm (CRBA): the joint-space mass matrix on a Program.

Composite bodies are merged from the tip inwards in joint frames; column i is the force of
a unit acceleration of joint i carried back to each joint k ≤ i.
"""

from __future__ import annotations

import sympy as sp

from irb140_fast.model import Chain

from .kinematics import Local, rotate_symmetric
from .program import Program, add, cross, dot, matvec, scale
from .symbols import Body, Symbols, const_vec


def crba(p: Program, chain: Chain, s: Symbols, loc: list[Local]) -> list[list[sp.Expr]]:
    """Mass matrix M(q) (n x n, symmetric), armature on the diagonal (inertias from theta)."""
    n = chain.n
    comp = s.bodies()
    for i in reversed(range(1, n)):
        comp[i - 1] = _merge(p, comp[i - 1], comp[i], loc[i])
    axes = [const_vec(j.axis) for j in chain.joints]
    M = [[sp.Integer(0)] * n for _ in range(n)]
    for i in range(n):
        b, a = comp[i], axes[i]
        if chain.joints[i].type == "revolute":
            nn, ff = matvec(p, b.I, a), cross(p, a, b.h)
        else:
            nn, ff = cross(p, b.h, a), scale(p, b.m, a)
        for k in reversed(range(i + 1)):
            if k < i:
                t = loc[k + 1]
                ff_new = matvec(p, t.R, ff)
                nn = add(p, matvec(p, t.R, nn), cross(p, t.p, ff_new))
                ff = ff_new
            val = dot(p, axes[k], nn if chain.joints[k].type == "revolute" else ff)
            M[i][k] = M[k][i] = val
        M[i][i] = p.let(M[i][i] + s.armature(i))
    return M


def _merge(p: Program, parent: Body, child: Body, t: Local) -> Body:
    """Add a child's body, given in its own frame at pose t, into the parent's frame."""
    rh = matvec(p, t.R, child.h)
    ri = rotate_symmetric(p, child.I, t)
    px, hx = _skew(t.p), _skew(rh)
    shift = [[p.let(-sum(px[i][k] * hx[k][j] + hx[i][k] * px[k][j]
                          + child.m * px[i][k] * px[k][j] for k in range(3)))
              for j in range(3)] for i in range(3)]
    inertia = [[p.let(parent.I[i][j] + ri[i][j] + shift[i][j]) for j in range(3)]
               for i in range(3)]
    h = add(p, parent.h, rh, scale(p, child.m, t.p))
    return Body(p.let(parent.m + child.m), h, inertia)


def _skew(v: list) -> list[list]:
    return [[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]
