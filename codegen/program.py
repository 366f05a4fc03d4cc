"""A straight-line program of sympy assignments, with common subexpressions shared as built.

Every intermediate quantity of a recursive algorithm (a rotation entry, a velocity component)
becomes one small assignment ``t_k = expr`` over inputs and earlier temporaries, so no
expression ever swells: this is the opposite of expanding M(q) in sines and cosines.
Identical right-hand sides are given the same temporary (``let``), constants fold because
sympy folds ``0*x`` and ``1*x``, and a forward-mode tangent pass differentiates the program
without leaving it (used for the Coriolis matrix and for J̇q̇).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TypeAlias

import sympy as sp

#: sympy ships no type information: an alias of Any to mypy, the sympy class at run time.
Expr: TypeAlias = sp.Expr


class Program:
    """An ordered list of assignments ``symbol = expr`` with value numbering."""

    def __init__(self, prefix: str = "t") -> None:
        self.prefix = prefix
        self.assigns: list[tuple[sp.Symbol, Expr]] = []
        self._memo: dict[Expr, Expr] = {}

    def let(self, expr: Expr | float) -> Expr:
        """Return a temporary equal to ``expr`` (an existing one when the value is known)."""
        e = sp.sympify(expr)
        if _is_trivial(e):
            return e
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        neg = self._memo.get(-e)
        if neg is not None:
            return -neg
        sym = sp.Symbol(f"{self.prefix}{len(self.assigns)}", real=True)
        self.assigns.append((sym, e))
        self._memo[e] = sym
        return sym

    def vec(self, items: Iterable[object]) -> list[Expr]:
        """``let`` each component of a vector."""
        return [self.let(x) for x in items]

    def tangent(self, outputs: Sequence[Expr], seeds: dict[sp.Symbol, Expr]) -> list[Expr]:
        """Directional derivative of ``outputs`` along ``seeds`` (input symbol → direction).

        Forward mode over the assignments in order; zero tangents are never stored, so a
        direction that touches one joint only costs the part of the program downstream of it.
        """
        dot: dict[sp.Symbol, Expr] = {s: sp.sympify(v) for s, v in seeds.items() if v != 0}
        for sym, e in live_assignments(self, outputs):
            d = self._d(e, dot)
            if d != 0:
                dot[sym] = self.let(d)
        return [self.let(self._d(sp.sympify(o), dot)) for o in outputs]

    def _d(self, e: Expr, dot: dict) -> Expr:
        total = sp.Integer(0)
        for s in sorted(e.free_symbols, key=lambda x: x.name):
            ds = dot.get(s)
            if ds is not None:
                total += self.let(sp.diff(e, s)) * ds
        return total


def _is_trivial(e: Expr) -> bool:
    if e.is_Atom:
        return True
    if e.is_Mul and len(e.args) == 2 and e.args[0] == -1 and e.args[1].is_Atom:
        return True
    return False


def live_assignments(prog: Program, outputs: Iterable[Expr]) -> list[tuple[sp.Symbol, Expr]]:
    """The assignments that ``outputs`` depend on, in program order (dead code removed)."""
    index = {sym: k for k, (sym, _) in enumerate(prog.assigns)}
    needed: set[int] = set()
    stack = [s for o in outputs for s in sp.sympify(o).free_symbols if s in index]
    while stack:
        k = index[stack.pop()]
        if k in needed:
            continue
        needed.add(k)
        stack.extend(s for s in prog.assigns[k][1].free_symbols if s in index)
    return [prog.assigns[k] for k in sorted(needed)]


# Vector helpers: every component is let-bound, so results stay small.

def matvec(p: Program, m: Sequence[Sequence[Expr]], v: Sequence[Expr]) -> list[Expr]:
    """m (3x3) @ v (3,)."""
    return p.vec(sum((m[i][k] * v[k] for k in range(3)), sp.Integer(0)) for i in range(3))


def matTvec(p: Program, m: Sequence[Sequence[Expr]], v: Sequence[Expr]) -> list[Expr]:
    """m.T (3x3) @ v (3,)."""
    return p.vec(sum((m[k][i] * v[k] for k in range(3)), sp.Integer(0)) for i in range(3))


def matmul(p: Program, a: Sequence[Sequence[Expr]], b: Sequence[Sequence[Expr]]
           ) -> list[list[Expr]]:
    """a (3x3) @ b (3x3)."""
    return [p.vec(sum((a[i][k] * b[k][j] for k in range(3)), sp.Integer(0))
                  for j in range(3)) for i in range(3)]


def cross(p: Program, a: Sequence[Expr], b: Sequence[Expr]) -> list[Expr]:
    """a × b."""
    return p.vec([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                  a[0] * b[1] - a[1] * b[0]])


def add(p: Program, *vs: Sequence[Expr]) -> list[Expr]:
    """Component-wise sum."""
    return p.vec(sum((v[i] for v in vs), sp.Integer(0)) for i in range(len(vs[0])))


def scale(p: Program, k: Expr, v: Sequence[Expr]) -> list[Expr]:
    """k · v."""
    return p.vec(k * x for x in v)


def dot(p: Program, a: Sequence[Expr], b: Sequence[Expr]) -> Expr:
    """a · b."""
    return p.let(sum((x * y for x, y in zip(a, b)), sp.Integer(0)))
