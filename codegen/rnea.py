"""Recursive Newton–Euler (RNEA) on a :class:`~.program.Program`, and joint friction.

Forward pass of velocities and accelerations, backward pass of forces, all in joint frames
with link inertia as (m, h = m·c, I about the origin) (:class:`~.symbols.Body`), read from
the run-time model vector theta (:class:`~.symbols.Symbols`; the dynamics kernels pass the
regrouped parameters of theta's derived block, whose structural zeros fold away).

As in Khalil & Kleinfinger's customized Newton–Euler, each link's matrix
U = [ω̇]× + [ω]×[ω]× is formed once (15 operations) and serves twice: the acceleration of the
next joint's origin, v̇' = Rᵀ(v̇ + U p), and the link's force, f = U h + m v̇, where the
cross-product form spends about 30 operations on each.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from irb140_fast.model import Chain

from .kinematics import Local
from .program import Program, add, cross, dot, matTvec, matvec, scale
from .symbols import ZERO3, Symbols, const_vec


@dataclass
class Motion:
    """A link's angular velocity w, angular acceleration wd and the acceleration vd of its
    frame origin minus gravity, all in its joint frame; U = [wd]x + [w]x[w]x (3x3 rows), so
    that U r is the acceleration of a point at r relative to the origin."""

    w: list
    wd: list
    vd: list
    U: list | None


def u_matrix(p: Program, w: list, wd: list) -> list[list]:
    """[wd]x + [w]x[w]x (3x3 rows): 6 products, 9 additions (zeros of w, wd fold)."""
    sq = [p.let(x * x) for x in w]
    xy, xz, yz = p.let(w[0] * w[1]), p.let(w[0] * w[2]), p.let(w[1] * w[2])
    d = [p.let(-(sq[1] + sq[2])), p.let(-(sq[0] + sq[2])), p.let(-(sq[0] + sq[1]))]
    return [[d[0], p.let(xy - wd[2]), p.let(xz + wd[1])],
            [p.let(xy + wd[2]), d[1], p.let(yz - wd[0])],
            [p.let(xz - wd[1]), p.let(yz + wd[0]), d[2]]]


def forward_pass(p: Program, chain: Chain, s: Symbols, loc: list[Local], qd: list,
                 qdd: list, gravity: bool = True, khalil: bool = True) -> list[Motion]:
    """Velocities and accelerations of every link (gravity as a base acceleration −g).
    ``khalil=False``: the cross-product form, no U (the regressor's: it has no link force
    to share U with, and keeping its program keeps its values, bit for bit, and so the
    identification's excitation design, which SLSQP makes sensitive to the last bit)."""
    g = s.gravity() if gravity else ZERO3
    w, wd, vd = ZERO3, ZERO3, [-x for x in g]
    U: list | None = [ZERO3] * 3
    out = []
    for j, t, v1, a1 in zip(chain.joints, loc, qd, qdd):
        a = const_vec(j.axis)
        if khalil and U is not None:
            vd = matTvec(p, t.R, add(p, vd, matvec(p, U, t.p)))
        else:
            vd = matTvec(p, t.R, add(p, vd, cross(p, wd, t.p), cross(p, w, cross(p, w, t.p))))
        w_in, wd_in = matTvec(p, t.R, w), matTvec(p, t.R, wd)
        if j.type == "revolute":
            w = add(p, w_in, scale(p, v1, a))
            wd = add(p, wd_in, scale(p, a1, a), cross(p, w_in, scale(p, v1, a)))
        else:
            w, wd = w_in, wd_in
            vd = add(p, vd, scale(p, 2 * v1, cross(p, w, a)), scale(p, a1, a))
        U = u_matrix(p, w, wd) if khalil else None
        out.append(Motion(w, wd, vd, U))
    return out


def rnea(p: Program, chain: Chain, s: Symbols, loc: list[Local], qd: list, qdd: list,
         gravity: bool = True) -> list[sp.Expr]:
    """Joint forces (n,) for motion (q, qd, qdd), rigid bodies only (no friction, armature)."""
    axes = [const_vec(j.axis) for j in chain.joints]
    forces = []
    for mo, b in zip(forward_pass(p, chain, s, loc, qd, qdd, gravity), s.bodies()):
        w, wd, vd = mo.w, mo.wd, mo.vd
        assert mo.U is not None  # forward_pass(khalil=True)
        f = add(p, scale(p, b.m, vd), matvec(p, mo.U, b.h))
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


def friction(p: Program, s: Symbols, qd: list) -> list[sp.Expr]:
    """Joint friction forces (n,): viscous·qd + coulomb·sign(qd) (theta's coefficients)."""
    return [p.let(s.viscous(i) * v + s.coulomb(i) * sp.sign(v)) for i, v in enumerate(qd)]
