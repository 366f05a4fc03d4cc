"""Partial derivatives of inverse and forward dynamics from tangent passes over RNEA and CRBA.

Rigid-body inverse dynamics is τ = M(q) q̈ + h(q, q̇), h the RNEA at q̈ = 0 (Coriolis,
centrifugal, gravity). Every partial comes from forward-mode tangents
(:meth:`~.program.Program.tangent`) seeded at each q_k, each pass touching only the part of
the program downstream of joint k's sin/cos (the partials of shared temporaries are
value-numbered once for all passes):

* ∂h/∂q_k over the RNEA program at q̈ = 0 (the one forward dynamics solves with);
* ∂M/∂q_k over the CRBA program (lower triangle), zero wherever k ≤ min(i, j);

then contracted in the same straight-line program, so known zeros cost nothing::

    ∂τ/∂q[:, k] = ∂h/∂q_k + (∂M/∂q_k) q̈
    ∂τ/∂q̇      = Ṁ + A − Aᵀ + diag(viscous),  Ṁ = Σ_k (∂M/∂q_k) q̇_k,  A[:, j] = (∂M/∂q_j) q̇

(∂(C q̇)/∂q̇ = 2C for C from the Christoffel symbols of M, Γ_ijk symmetric in j, k). This is
fewer operations than n more tangent passes over q̇. Armature is constant on M's diagonal;
Coulomb friction c·sign(q̇) has zero derivative away from q̇ = 0 and is left out.

Forward dynamics (Carpentier & Mansard 2018): at q̈ = FD(q, q̇, τ), ∂q̈/∂x = −M⁻¹ ∂τ/∂x with
q̈ held, and ∂q̈/∂τ = M⁻¹. One program shares h and M between q̈ (LDLᵀ), M⁻¹ (from the same
factors) and the partials above. Only the two dense products −M⁻¹ ∂τ/∂x are left to a C
loop (:data:`TAILS`; ``irbf_neg_product`` in ``templates/robot.c.in``): unrolled, they were
a seventh of the kernel's operations and pushed its code (72 KB) out of the instruction
cache on every call; the loop vectorizes them in a few hundred bytes.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import sympy as sp

from irb140_fast.model import Chain

from .crba import crba
from .kinematics import Local
from .ldlt import ldlt_factor, ldlt_inverse, ldlt_solve_factored
from .program import Program
from .rnea import friction, rnea
from .symbols import Symbols

Matrix = list[list[sp.Expr]]


@dataclass(frozen=True)
class Tail:
    """C statements that finish a kernel after its straight-line program.

    The program's outputs go to local arrays (``scratch``: C name and length, in the build
    function's output order) instead of the kernel's output arguments; ``lines`` read them
    (and the kernel arguments named in ``reads``) and write the outputs. ``ops``: the
    floating-point operations the lines execute, for the manifest."""

    scratch: tuple[tuple[str, int], ...]
    lines: tuple[str, ...]
    ops: dict[str, int]
    reads: frozenset[str] = frozenset()

    def declarations(self) -> list[str]:
        return [f"    double {name}[{length}];" for name, length in self.scratch]


def forward_derivatives_tail(n: int) -> Tail:
    """``forward_dynamics_derivatives`` (output ``D``: ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹): the program
    fills ∂τ/∂q, ∂τ/∂q̇ and M⁻¹; D = (−M⁻¹ ∂τ/∂q, −M⁻¹ ∂τ/∂q̇, M⁻¹)."""
    nn = n * n
    lines = ("    irbf_neg_product(irbf_mi, irbf_dq, D);",
             f"    irbf_neg_product(irbf_mi, irbf_dqd, D + {nn});",
             f"    memcpy(D + {2 * nn}, irbf_mi, sizeof irbf_mi);")
    ops = {"mul": 2 * n ** 3, "add": 2 * n ** 3}
    return Tail((("irbf_dq", nn), ("irbf_dqd", nn), ("irbf_mi", nn)), lines, ops)


TAILS = {"forward_dynamics_derivatives": forward_derivatives_tail}

#: Kernels whose body is also compiled for AVX2 (``templates/kernel_wide.c.in``, the
#: ``IRBF_WIDE`` block of ``robot.c.in``): these, the largest, are instruction-cache bound.
WIDE_KERNELS = frozenset({"rnea_derivatives", "forward_dynamics_derivatives"})


def kernel_tail(name: str, n: int) -> Tail | None:
    """The tail of kernel ``name`` for a robot of ``n`` joints (None: straight-line only)."""
    make = TAILS.get(name)
    return make(n) if make else None


def tau_partials(p: Program, chain: Chain, s: Symbols, tau: list, M: Matrix,
                 qdd: list | None = None) -> tuple[Matrix, Matrix]:
    """(∂τ/∂q, ∂τ/∂q̇), n x n each with [i][j] = ∂τ_i/∂x_j, viscous friction included, from
    M = CRBA(q) and ``tau`` already on ``p``: the RNEA at (q, q̇, s.qdd) when ``qdd`` is
    None, else h = RNEA(q, q̇, 0), to which (∂M/∂q_k) qdd is added (qdd: temporaries of
    ``p``, e.g. forward dynamics' solution)."""
    n = chain.n
    dtau = [p.tangent(tau, {s.q[k]: sp.Integer(1)}) for k in range(n)]  # [k][i]
    dM = [_symmetric_tangent(p, M, s.q[k]) for k in range(n)]          # [k][i][j]

    def lin(terms: Iterable[sp.Expr]) -> sp.Expr:
        return p.let(sum(terms, sp.Integer(0)))

    acc = qdd if qdd is not None else [sp.Integer(0)] * n
    dq = [[lin([dtau[k][i]] + [dM[k][i][j] * acc[j] for j in range(n)]) for k in range(n)]
          for i in range(n)]
    A = [[lin(dM[j][i][k] * s.qd[k] for k in range(n)) for j in range(n)] for i in range(n)]
    mdot = [[sp.Integer(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            mdot[i][j] = mdot[j][i] = lin(dM[k][i][j] * s.qd[k] for k in range(n))
    dqd = [[p.let(mdot[i][j] + A[i][j] - A[j][i] + (s.viscous(i) if i == j else 0))
            for j in range(n)] for i in range(n)]
    return dq, dqd


def _symmetric_tangent(p: Program, M: Matrix, x: sp.Symbol) -> Matrix:
    """∂M/∂x for symmetric M (n x n): tangents of the lower triangle, mirrored."""
    n = len(M)
    d = iter(p.tangent([M[i][j] for i in range(n) for j in range(i + 1)], {x: sp.Integer(1)}))
    out = [[sp.Integer(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            out[i][j] = out[j][i] = next(d)
    return out


def rnea_partials(p: Program, chain: Chain, s: Symbols, loc: list[Local]
                  ) -> tuple[Matrix, Matrix]:
    """(∂τ/∂q, ∂τ/∂q̇) at (s.q, s.qd, s.qdd) (:func:`tau_partials`)."""
    tau = rnea(p, chain, s, loc, s.qd, s.qdd)
    return tau_partials(p, chain, s, tau, crba(p, chain, s, loc))


def forward_partials(p: Program, chain: Chain, s: Symbols, loc: list[Local]
                     ) -> tuple[Matrix, Matrix, Matrix]:
    """(∂τ/∂q, ∂τ/∂q̇, M⁻¹) at q̈ = FD(q, q̇, τ) (each n x n): the scratch of
    :func:`forward_derivatives_tail`, which multiplies the first two by −M⁻¹."""
    zero = [sp.Integer(0)] * chain.n
    h = rnea(p, chain, s, loc, s.qd, zero)
    fr = friction(p, s, s.qd)
    rhs = [p.let(t - b - f) for t, b, f in zip(s.tau, h, fr)]
    M = crba(p, chain, s, loc)
    factors = ldlt_factor(p, M)
    qdd = ldlt_solve_factored(p, factors, rhs)
    dq, dqd = tau_partials(p, chain, s, h, M, qdd)
    return dq, dqd, ldlt_inverse(p, factors)
