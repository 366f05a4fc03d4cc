"""An unrolled LDLᵀ factorisation on a Program: solves (forward dynamics: M qdd = rhs) and
the inverse M⁻¹ from the same factors."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .program import Program


@dataclass
class Factors:
    """M = L D Lᵀ: L unit lower triangular (n x n, strictly-lower entries used), 1/D (n,)."""

    L: list
    inv_d: list


def ldlt_factor(p: Program, M: list[list]) -> Factors:
    """Factor symmetric positive-definite M (n x n)."""
    n = len(M)
    L = [[sp.Integer(0)] * n for _ in range(n)]
    inv_d = [sp.Integer(0)] * n
    d = [sp.Integer(0)] * n
    for j in range(n):
        d[j] = p.let(M[j][j] - sum(L[j][k] ** 2 * d[k] for k in range(j)))
        inv_d[j] = p.let(1 / d[j])
        for i in range(j + 1, n):
            s = M[i][j] - sum(L[i][k] * L[j][k] * d[k] for k in range(j))
            L[i][j] = p.let(s * inv_d[j])
    return Factors(L, inv_d)


def ldlt_solve_factored(p: Program, f: Factors, b: list) -> list[sp.Expr]:
    """x (n,) with L D Lᵀ x = b."""
    n, L = len(b), f.L
    y: list[sp.Expr] = []
    for i in range(n):
        y.append(p.let(b[i] - sum(L[i][k] * y[k] for k in range(i))))
    z = [p.let(y[i] * f.inv_d[i]) for i in range(n)]
    x = [sp.Integer(0)] * n
    for i in reversed(range(n)):
        x[i] = p.let(z[i] - sum(L[k][i] * x[k] for k in range(i + 1, n)))
    return x


def ldlt_solve(p: Program, M: list[list], b: list) -> list[sp.Expr]:
    """Solve M x = b (x: (n,)) for symmetric positive-definite M (n x n) by LDLᵀ."""
    return ldlt_solve_factored(p, ldlt_factor(p, M), b)


def ldlt_inverse(p: Program, f: Factors) -> list[list]:
    """M⁻¹ = L⁻ᵀ D⁻¹ L⁻¹ (n x n, symmetric; the lower triangle is computed and mirrored).

    W = L⁻¹ is unit lower triangular (forward substitution of the identity's columns);
    (M⁻¹)[i][j] = Σ_{k ≥ max(i, j)} W[k][i] W[k][j] / D_k.
    """
    n, L = len(f.L), f.L
    W = [[sp.Integer(int(i == j)) for j in range(n)] for i in range(n)]
    for j in range(n):
        for i in range(j + 1, n):
            W[i][j] = p.let(-sum((L[i][k] * W[k][j] for k in range(j, i)), sp.Integer(0)))
    out = [[sp.Integer(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            out[i][j] = out[j][i] = p.let(sum(W[k][i] * W[k][j] * f.inv_d[k]
                                              for k in range(i, n)))
    return out
