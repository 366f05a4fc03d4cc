"""The joint torque regressor Y(q, qd, qdd) (n x 13n): tau = Y @ theta[:13n].

RNEA is linear in each link's 10 inertial parameters: body i's wrench about its origin is
    f = m vd + wd × h + w × (w × h),   n = I wd + w × (I w) + h × vd,
and joint j ≤ i feels s_ji · (n, f), where s_ji = (a, l) is joint j's unit motion (axis a,
linear part l) carried out to frame i. So row j of body i's block is built from (a, l) and
body i's motion (w, wd, vd) alone:
    m:   l · vd
    h:   l × wd + (l × w) × w + vd × a                   (3 columns: x, y, z)
    I:   a_r wd_s + b_r w_s (+ the symmetric term), b = a × w   (6 columns)
This is the reverse-mode form of the tangent passes d tau / d theta_k: the joint axes are
carried outwards once (n(n+1)/2 motion transforms) instead of the ten basis wrenches of each
body being carried inwards (10 · n(n−1)/2 force transforms), several times fewer operations.
Armature, viscous and Coulomb columns are qdd_j, qd_j and sign(qd_j) on the diagonal.
"""

from __future__ import annotations

import sympy as sp

from irb140_fast.model import Chain

from .kinematics import Local
from .program import Program, add, cross, dot, matTvec
from .rnea import Motion, forward_pass
from .symbols import ZERO3, Symbols, const_vec

_PAIRS = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))  # Ixx Ixy Iyy Ixz Iyz Izz


def regressor(p: Program, chain: Chain, s: Symbols, loc: list[Local], qd: list,
              qdd: list) -> list[list[sp.Expr]]:
    """Y (n rows of 13n entries), columns in theta's order (10 per link, then armature,
    viscous and Coulomb per joint)."""
    n = chain.n
    motion = forward_pass(p, chain, s, loc, qd, qdd, khalil=False)
    Y = [[sp.Integer(0)] * (13 * n) for _ in range(n)]
    for j, joint in enumerate(chain.joints):
        axis = const_vec(joint.axis)
        a, l = (axis, list(ZERO3)) if joint.type == "revolute" else (list(ZERO3), axis)
        for i in range(j, n):
            if i > j:
                a, l = _carry(p, loc[i], a, l)
            Y[j][10 * i:10 * i + 10] = _block(p, a, l, motion[i])
        Y[j][10 * n + j] = qdd[j]
        Y[j][11 * n + j] = qd[j]
        Y[j][12 * n + j] = p.let(sp.sign(qd[j]))
    return Y


def _carry(p: Program, t: Local, a: list, l: list) -> tuple[list, list]:
    """A motion (a, l) at the parent frame's origin, in its axes, seen from frame t."""
    return matTvec(p, t.R, a), matTvec(p, t.R, add(p, l, cross(p, a, t.p)))


def _block(p: Program, a: list, l: list, mo: Motion) -> list[sp.Expr]:
    """The 10 regressor entries of one (joint, body) pair."""
    w, wd, vd = mo.w, mo.wd, mo.vd
    h = add(p, cross(p, l, wd), cross(p, cross(p, l, w), w), cross(p, vd, a))
    b = cross(p, a, w)
    inertia = []
    for r, c in _PAIRS:
        e = a[r] * wd[c] + b[r] * w[c]
        if r != c:
            e += a[c] * wd[r] + b[c] * w[r]
        inertia.append(p.let(e))
    return [dot(p, l, vd)] + h + inertia
