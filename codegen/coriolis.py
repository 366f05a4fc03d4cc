"""The Christoffel-consistent Coriolis matrix, from tangent passes over the mass matrix."""

from __future__ import annotations

import sympy as sp

from .program import Program


def coriolis(p: Program, M: list[list], q: list, qd: list) -> list[list]:
    """Coriolis matrix (n x n) from Christoffel symbols: C = ½(Ṁ + A − Aᵀ), A = ∂(M qd)/∂q.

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
