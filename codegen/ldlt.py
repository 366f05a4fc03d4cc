"""An unrolled LDLᵀ solve on a Program (forward dynamics: M qdd = rhs)."""

from __future__ import annotations

import sympy as sp

from .program import Program


def ldlt_solve(p: Program, M: list[list], b: list) -> list[sp.Expr]:
    """Solve M x = b (x: (n,)) for symmetric positive-definite M (n x n) by LDLᵀ."""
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
    y: list[sp.Expr] = []
    for i in range(n):
        y.append(p.let(b[i] - sum(L[i][k] * y[k] for k in range(i))))
    z = [p.let(y[i] * inv_d[i]) for i in range(n)]
    x = [sp.Integer(0)] * n
    for i in reversed(range(n)):
        x[i] = p.let(z[i] - sum(L[k][i] * x[k] for k in range(i + 1, n)))
    return x
