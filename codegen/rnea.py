"""Recursive Newton–Euler (RNEA) on a :class:`~.program.Program`, and joint friction.

Forward pass of velocities and accelerations, backward pass of forces, all in joint frames
with link inertia as (m, h = m·c, I about the origin) (:class:`~.symbols.Body`), read from
the run-time model vector theta (:class:`~.symbols.Symbols`; the dynamics kernels pass the
regrouped parameters of theta's derived block, whose structural zeros fold away).

As in Khalil & Kleinfinger's customized Newton–Euler, each link's matrix
U = [ω̇]× + [ω]×[ω]× is formed once (15 operations) and serves twice: the acceleration of the
next joint's origin, v̇' = Rᵀ(v̇ + U p), and the link's force, f = U h + m v̇, where the
cross-product form spends about 30 operations on each; the products ω_i ω_j formed for U
also give the link's moment I ω̇ + ω × (I ω) in five products per component
(:func:`link_moment`). The joint frames are the dynamics frames of :mod:`irb140_fast.reframe`
(slid along the joint axes), where most joint offsets are zero.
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
    #: (ω_x², ω_y², ω_z², ω_xω_y, ω_xω_z, ω_yω_z), formed once for U (None without U).
    products: tuple | None = None


def u_matrix(p: Program, w: list, wd: list) -> tuple[list[list], tuple]:
    """[wd]x + [w]x[w]x (3x3 rows): 6 products, 9 additions (zeros of w, wd fold); and the
    products (ω_x², ω_y², ω_z², ω_xω_y, ω_xω_z, ω_yω_z) it is made of."""
    sq = [p.let(x * x) for x in w]
    xy, xz, yz = p.let(w[0] * w[1]), p.let(w[0] * w[2]), p.let(w[1] * w[2])
    d = [p.let(-(sq[1] + sq[2])), p.let(-(sq[0] + sq[2])), p.let(-(sq[0] + sq[1]))]
    return ([[d[0], p.let(xy - wd[2]), p.let(xz + wd[1])],
             [p.let(xy + wd[2]), d[1], p.let(yz - wd[0])],
             [p.let(xz - wd[1]), p.let(yz + wd[0]), d[2]]], (*sq, xy, xz, yz))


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
        U, products = u_matrix(p, w, wd) if khalil else (None, None)
        out.append(Motion(w, wd, vd, U, products))
    return out


def rnea(p: Program, chain: Chain, s: Symbols, loc: list[Local], qd: list, qdd: list,
         gravity: bool = True) -> list[sp.Expr]:
    """Joint forces (n,) for motion (q, qd, qdd), rigid bodies only (no friction, armature)."""
    axes = [const_vec(j.axis) for j in chain.joints]
    forces = []
    for mo, b in zip(forward_pass(p, chain, s, loc, qd, qdd, gravity), s.bodies()):
        vd = mo.vd
        assert mo.U is not None  # forward_pass(khalil=True)
        f = add(p, scale(p, b.m, vd), matvec(p, mo.U, b.h))
        n = add(p, link_moment(p, mo, b.I), cross(p, b.h, vd))
        forces.append((f, n))
    return _backward(p, chain, loc, axes, forces)


def link_moment(p: Program, mo: Motion, I: list) -> list[sp.Expr]:
    """I ω̇ + ω × (I ω) (3,) about the link origin, in the customized Newton–Euler's form:
    each component is five products of an inertia entry with an entry of U or a product
    ω_i ω_j already formed for U (Khalil & Dombre's K-vector), e.g.
    x: Ixx ω̇_x − Ixy U_zx + Ixz U_yx + Iyz (ω_y² − ω_z²) + (Izz − Iyy) ω_y ω_z,
    27 operations against 42 for I ω̇ and ω × (I ω) formed as products."""
    assert mo.U is not None and mo.products is not None  # forward_pass(khalil=True)
    U, (xx, yy, zz, xy, xz, yz) = mo.U, mo.products
    a, b, c = mo.wd
    ixx, iyy, izz, ixy, ixz, iyz = I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]
    return [p.let(ixx * a - ixy * U[2][0] + ixz * U[1][0] + iyz * p.let(yy - zz)
                  + p.let(izz - iyy) * yz),
            p.let(ixy * U[2][1] + iyy * b - iyz * U[0][1] + ixz * p.let(zz - xx)
                  + p.let(ixx - izz) * xz),
            p.let(iyz * U[0][2] - ixz * U[1][2] + izz * c + ixy * p.let(xx - yy)
                  + p.let(iyy - ixx) * xy)]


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
