"""Partial derivatives of inverse and forward dynamics by tangent passes over the RNEA program.

∂τ/∂q_k are forward-mode tangents (:meth:`~.program.Program.tangent`) of the rigid-body RNEA
program seeded at q_k: n passes, each touching only the part of the program downstream of
joint k's sin/cos, with the partials of shared temporaries value-numbered once for all
passes. ∂τ/∂q̇ = 2C (the Christoffel Coriolis matrix, whose Γ_ijk is symmetric in j, k) plus
the viscous coefficients on the diagonal: 12 % fewer operations on the IRB 140 than n more
tangent passes over q̇. Armature multiplies q̈ only (no q or q̇ dependence); Coulomb friction
c·sign(q̇) has zero derivative away from q̇ = 0 and is left out.

Forward dynamics: at q̈ = FD(q, q̇, τ), ∂q̈/∂x = −M⁻¹ ∂τ/∂x|_{q̈ fixed}, with M⁻¹ from the
LDLᵀ factors that solved for q̈ (the q̈ temporaries are frozen for the tangent passes so that
they count as the RNEA's independent acceleration input).
"""

from __future__ import annotations

import sympy as sp

from irb140_fast.model import Chain

from .coriolis import coriolis
from .crba import crba
from .kinematics import Local
from .ldlt import ldlt_factor, ldlt_inverse, ldlt_solve_factored
from .program import Program
from .rnea import friction, rnea
from .symbols import Symbols

Matrix = list[list[sp.Expr]]


def rnea_partials(p: Program, chain: Chain, s: Symbols, loc: list[Local], qdd: list,
                  frozen: frozenset = frozenset(), M: Matrix | None = None
                  ) -> tuple[Matrix, Matrix]:
    """(∂τ/∂q, ∂τ/∂q̇), each n x n with [i][j] = ∂τ_i/∂x_j, at (s.q, s.qd, qdd); viscous
    friction included, Coulomb friction's (zero) derivative and armature's (none) omitted.

    ∂τ/∂q̇ is 2C + diag(viscous): C(q, q̇) q̇ = Σ Γ_ijk q̇_j q̇_k with Γ symmetric in (j, k), so
    ∂(C q̇)_i/∂q̇_j = 2 C_ij (C from the Christoffel symbols of M, ``M`` if already built);
    fewer operations than n tangent passes over q̇."""
    n = chain.n
    tau = rnea(p, chain, s, loc, s.qd, qdd)
    cols_q = [p.tangent(tau, {s.q[j]: sp.Integer(1)}, frozen) for j in range(n)]
    dq = [[cols_q[j][i] for j in range(n)] for i in range(n)]
    C = coriolis(p, crba(p, chain, s, loc) if M is None else M, s.q, s.qd)
    dqd = [[p.let(2 * C[i][j]) for j in range(n)] for i in range(n)]
    for i in range(n):
        dqd[i][i] = p.let(dqd[i][i] + s.viscous(i))
    return dq, dqd


def forward_partials(p: Program, chain: Chain, s: Symbols, loc: list[Local]
                     ) -> tuple[Matrix, Matrix, Matrix]:
    """(∂q̈/∂q, ∂q̈/∂q̇, M⁻¹) at q̈ = FD(q, q̇, τ), each n x n."""
    n = chain.n
    zero = [sp.Integer(0)] * n
    bias = rnea(p, chain, s, loc, s.qd, zero)
    fr = friction(p, s, s.qd)
    rhs = [p.let(t - b - f) for t, b, f in zip(s.tau, bias, fr)]
    M = crba(p, chain, s, loc)
    factors = ldlt_factor(p, M)
    qdd = [p.fresh(x) for x in ldlt_solve_factored(p, factors, rhs)]
    dq, dqd = rnea_partials(p, chain, s, loc, qdd, frozenset(qdd), M)
    minv = ldlt_inverse(p, factors)
    return _neg_product(p, minv, dq), _neg_product(p, minv, dqd), minv


def _neg_product(p: Program, a: Matrix, b: Matrix) -> Matrix:
    """−a b (n x n)."""
    n = len(a)
    return [[p.let(-sum((a[i][k] * b[k][j] for k in range(n)), sp.Integer(0)))
             for j in range(n)] for i in range(n)]
