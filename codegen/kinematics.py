"""Kinematics on a :class:`~.program.Program`: joint transforms, forward kinematics, the
geometric Jacobian, written in joint frames so that zeros and ones fold as they are built.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from irb140_fast.model import Chain

from .program import Program, add, cross, matmul, matvec, scale
from .symbols import ZERO3, const, const_mat, const_vec


@dataclass
class Local:
    """A frame in another: rotation R (3x3) and origin p (3,), m. For a revolute joint about
    a frame axis, ``spin`` = (R_fixed (3x3), k, σ, sin, cos): R = R_fixed · Rot(σ e_k, q),
    which lets a symmetric product R I Rᵀ use double angles (:func:`rotate_symmetric`)."""

    R: list
    p: list
    spin: tuple | None = None


def local_transforms(p: Program, chain: Chain, q: list) -> list[Local]:
    """Parent-to-joint transforms at configuration q (sin/cos of each joint once)."""
    out = []
    for j, qi in zip(chain.joints, q):
        rf, pf, axis = const_mat(j.rotation), const_vec(j.translation), const_vec(j.axis)
        arg = qi + const(j.offset)
        if j.type == "revolute":
            s, c = p.let(sp.sin(arg)), p.let(sp.cos(arg))
            k = [i for i, x in enumerate(axis) if x != 0]
            spin = (rf, k[0], int(axis[k[0]]), s, c) \
                if len(k) == 1 and axis[k[0]] in (1, -1) else None
            out.append(Local(matmul(p, rf, _axis_rotation(p, axis, s, c)), pf, spin))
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


def rotate_symmetric(p: Program, I: list, t: Local) -> list[list]:
    """R I Rᵀ (3x3 rows) of a symmetric I, t's rotation R. About a frame axis e_k (with
    (u, v) the other two axes, C = cos 2q, S = σ sin 2q, shared by every product of the
    joint): I'_kk = I_kk, I'_ku = c I_ku − σ s I_kv, I'_kv = σ s I_ku + c I_kv,
    I'_uu = (I_uu + I_vv)/2 + C (I_uu − I_vv)/2 − S I_uv, I'_vv = I_uu + I_vv − I'_uu,
    I'_uv = S (I_uu − I_vv)/2 + C I_uv; then the fixed rotation (free when it permutes axes).
    About 20 operations for the rotating part against 36 for two matrix products."""
    if t.spin is None:
        return matmul(p, matmul(p, t.R, I), [list(r) for r in zip(*t.R)])
    rf, k, sigma, s, c = t.spin
    u, v = (k + 1) % 3, (k + 2) % 3
    C, S = p.let(c * c - s * s), p.let(2 * sigma * c * s)
    total = p.let(I[u][u] + I[v][v])
    half_diff = p.let(p.let(I[u][u] - I[v][v]) / 2)  # (a − b)/2: sympy would distribute
    J = [[sp.Integer(0)] * 3 for _ in range(3)]
    J[k][k] = I[k][k]
    J[k][u] = J[u][k] = p.let(c * I[k][u] - sigma * s * I[k][v])
    J[k][v] = J[v][k] = p.let(sigma * s * I[k][u] + c * I[k][v])
    J[u][u] = p.let(total / 2 + C * half_diff - S * I[u][v])
    J[v][v] = p.let(total - J[u][u])
    J[u][v] = J[v][u] = p.let(S * half_diff + C * I[u][v])
    return matmul(p, matmul(p, rf, J), [list(r) for r in zip(*rf)])


def forward_kinematics(p: Program, loc: list[Local], tool: Local
                       ) -> tuple[list[Local], Local]:
    """World (base-frame) pose of every joint frame and of the tool frame (``tool``: its
    pose in the last joint frame, run-time symbols of theta)."""
    frames, R, o = [], None, ZERO3
    for t in loc:
        if R is None:
            R, o = t.R, t.p
        else:
            o = add(p, o, matvec(p, R, t.p))
            R = matmul(p, R, t.R)
        frames.append(Local(R, o))
    assert R is not None  # a chain has at least one joint
    tool_o = add(p, o, matvec(p, R, tool.p))
    tool_R = matmul(p, R, tool.R)
    return frames, Local(tool_R, tool_o)


def homogeneous(t: Local) -> list:
    """The 16 entries of the row-major 4x4 transform of ``t``."""
    rows = [list(t.R[i]) + [t.p[i]] for i in range(3)]
    return sum(rows, []) + [0, 0, 0, 1]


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


def matrix_vector(p: Program, A: list[list], v: list) -> list[sp.Expr]:
    """A (r x c) @ v (c,), every entry let-bound."""
    return [p.let(sum(a * x for a, x in zip(row, v))) for row in A]
