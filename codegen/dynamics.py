"""Recursive rigid-body algorithms written on a :class:`~.program.Program`.

Kinematics, recursive Newton–Euler (RNEA), the composite-rigid-body mass matrix (CRBA), the
Christoffel-consistent Coriolis matrix and an LDLᵀ forward-dynamics solve, all expressed in
joint frames so that axes along frame axes, zeros and ones fold away as the program is built.
Link inertia is carried as (m, h = m·c, I about the joint-frame origin), which saves the
centre-of-mass shifts of the textbook form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from irb140_fast.model import Chain

from .program import Program, add, cross, dot, matmul, matTvec, matvec, scale

ZERO3 = [sp.Integer(0)] * 3


def const(x: float) -> sp.Expr:
    """A model constant as a sympy number; values within 1e-15 of 0 or ±1 become exact."""
    x = float(x)
    for k in (0, 1, -1):
        if abs(x - k) < 1e-15:
            return sp.Integer(k)
    return sp.Float(x)


def const_vec(v: object) -> list[sp.Expr]:
    return [const(x) for x in np.asarray(v, dtype=float).ravel()]


def const_mat(m: object) -> list[list[sp.Expr]]:
    return [const_vec(row) for row in np.asarray(m, dtype=float)]


@dataclass
class Symbols:
    """Input symbols of a kernel: q, qd, qdd, tau, each a list of n symbols."""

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
class Local:
    """Joint i's frame in its parent's frame: rotation R (3x3) and origin p (3,)."""

    R: list
    p: list


def local_transforms(p: Program, chain: Chain, q: list) -> list[Local]:
    """Parent-to-joint transforms at configuration q (sin/cos of each joint once)."""
    out = []
    for j, qi in zip(chain.joints, q):
        rf, pf, axis = const_mat(j.rotation), const_vec(j.translation), const_vec(j.axis)
        arg = qi + const(j.offset)
        if j.type == "revolute":
            s, c = p.let(sp.sin(arg)), p.let(sp.cos(arg))
            out.append(Local(matmul(p, rf, _axis_rotation(p, axis, s, c)), pf))
        else:
            shift = matvec(p, rf, axis)
            out.append(Local(rf, add(p, pf, scale(p, p.let(arg), shift))))
    return out


def _axis_rotation(p: Program, a: list, s: sp.Expr, c: sp.Expr) -> list[list[sp.Expr]]:
    """Rodrigues: I + s·[a]x + (1 - c)·[a]x², folded for axes along frame axes."""
    k = [[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]
    k2 = [[sum(k[i][m] * k[m][j] for m in range(3)) for j in range(3)] for i in range(3)]
    omc = 1 - c if all(x in (0, 1, -1) for x in a) else p.let(1 - c)
    return [[p.let(sp.expand(int(i == j) + s * k[i][j] + omc * k2[i][j])) for j in range(3)]
            for i in range(3)]


def forward_kinematics(p: Program, chain: Chain, loc: list[Local]
                       ) -> tuple[list[Local], Local]:
    """World (base-frame) pose of every joint frame and of the tool frame."""
    frames, R, o = [], None, ZERO3
    for t in loc:
        if R is None:
            R, o = t.R, t.p
        else:
            o = add(p, o, matvec(p, R, t.p))
            R = matmul(p, R, t.R)
        frames.append(Local(R, o))
    tool_o = add(p, o, matvec(p, R, const_vec(chain.tool_translation)))
    tool_R = matmul(p, R, const_mat(chain.tool_rotation))
    return frames, Local(tool_R, tool_o)


def jacobian(p: Program, chain: Chain, frames: list[Local], tool: Local) -> list[list]:
    """Geometric Jacobian (6 x n) of the tool frame in base axes, rows (linear; angular)."""
    cols = []
    for j, f in zip(chain.joints, frames):
        z = matvec(p, f.R, const_vec(j.axis))
        if j.type == "revolute":
            arm = add(p, tool.p, [-x for x in f.p])
            cols.append(cross(p, z, arm) + z)
        else:
            cols.append(z + list(ZERO3))
    return [[cols[c][r] for c in range(len(cols))] for r in range(6)]


@dataclass
class Body:
    """Link inertia in its joint frame: mass, first moment h = m·c, inertia about origin."""

    m: sp.Expr
    h: list
    I: list


def bodies(chain: Chain) -> list[Body]:
    out = []
    for j in chain.joints:
        c, ic = np.asarray(j.com), np.asarray(j.inertia)
        io = ic + j.mass * (c @ c * np.eye(3) - np.outer(c, c))
        out.append(Body(const(j.mass), const_vec(j.mass * c), const_mat(io)))
    return out


def rnea(p: Program, chain: Chain, loc: list[Local], qd: list, qdd: list,
         gravity: bool = True) -> list[sp.Expr]:
    """Recursive Newton–Euler: joint forces for motion (q, qd, qdd), rigid bodies only."""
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
    f_up, n_up = None, None
    for i in reversed(range(chain.n)):
        f, n = forces[i]
        if f_up is not None:
            t = loc[i + 1]
            rf = matvec(p, t.R, f_up)
            f = add(p, f, rf)
            n = add(p, n, matvec(p, t.R, n_up), cross(p, t.p, rf))
        tau[i] = dot(p, axes[i], n if chain.joints[i].type == "revolute" else f)
        f_up, n_up = f, n
    return tau


def crba(p: Program, chain: Chain, loc: list[Local]) -> list[list[sp.Expr]]:
    """Composite-rigid-body mass matrix (n x n, symmetric), armature on the diagonal."""
    n = chain.n
    comp = bodies(chain)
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
        M[i][i] = p.let(M[i][i] + const(chain.joints[i].armature))
    return M


def _merge(p: Program, parent: Body, child: Body, t: Local) -> Body:
    """Add a child's body, given in its own frame at pose t, into the parent's frame."""
    rh = matvec(p, t.R, child.h)
    ri = matmul(p, matmul(p, t.R, child.I), [list(r) for r in zip(*t.R)])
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


def friction(p: Program, chain: Chain, qd: list) -> list[sp.Expr]:
    """Joint friction forces: viscous·qd + coulomb·sign(qd)."""
    return [p.let(const(j.viscous) * v + const(j.coulomb) * sp.sign(v))
            for j, v in zip(chain.joints, qd)]


def coriolis(p: Program, M: list[list], q: list, qd: list) -> list[list]:
    """Coriolis matrix from Christoffel symbols: C = ½(Ṁ + A − Aᵀ), A = ∂(M qd)/∂q.

    This choice makes Ṁ − 2C = Aᵀ − A skew-symmetric and C qd the Coriolis/centrifugal
    force. Ṁ and A are contractions of the partials ∂M/∂q_k from tangent passes.
    """
    n = len(q)
    flat = [M[i][j] for i in range(n) for j in range(i + 1)]
    dM = []
    for k in range(n):
        d = p.tangent(flat, {q[k]: sp.Integer(1)})
        full = [[sp.Integer(0)] * n for _ in range(n)]
        it = iter(d)
        for i in range(n):
            for j in range(i + 1):
                full[i][j] = full[j][i] = next(it)
        dM.append(full)
    mdot = [[p.let(sum(dM[k][i][j] * qd[k] for k in range(n))) for j in range(n)]
            for i in range(n)]
    A = [[p.let(sum(dM[j][i][k] * qd[k] for k in range(n))) for j in range(n)]
         for i in range(n)]
    return [[p.let((mdot[i][j] + A[i][j] - A[j][i]) / 2) for j in range(n)] for i in range(n)]


def ldlt_solve(p: Program, M: list[list], b: list) -> list[sp.Expr]:
    """Solve M x = b for symmetric positive-definite M by an unrolled LDLᵀ factorisation."""
    n = len(b)
    L = [[sp.Integer(0)] * n for _ in range(n)]
    inv_d = [sp.Integer(0)] * n
    d = [sp.Integer(0)] * n
    for j in range(n):
        d[j] = p.let(M[j][j] - sum(L[j][k] ** 2 * d[k] for k in range(j)))
        inv_d[j] = p.let(1 / d[j])
        for i in range(j + 1, n):
            s = M[i][j] - sum(L[i][k] * L[j][k] * d[k] for k in range(j))
            L[i][j] = p.let(s * inv_d[j])
    y = []
    for i in range(n):
        y.append(p.let(b[i] - sum(L[i][k] * y[k] for k in range(i))))
    z = [p.let(y[i] * inv_d[i]) for i in range(n)]
    x = [sp.Integer(0)] * n
    for i in reversed(range(n)):
        x[i] = p.let(z[i] - sum(L[k][i] * x[k] for k in range(i + 1, n)))
    return x


def matrix_vector(p: Program, A: list[list], v: list) -> list[sp.Expr]:
    """A (r x c) @ v (c,)."""
    return [p.let(sum(a * x for a, x in zip(row, v))) for row in A]


__all__ = ["Symbols", "local_transforms", "forward_kinematics", "jacobian", "rnea", "crba",
           "coriolis", "friction", "ldlt_solve", "matrix_vector"]
