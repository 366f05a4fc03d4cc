"""Sums and products regrouped by when their operands are ready, for a shorter critical path.

A single-state kernel is bound by its chains of dependent operations and its register
spills more than by its operation count: on the IRB 140, a mass matrix whose every call
waits for the previous one's result takes as long as one in a loop of independent calls,
and llvm-mca finds dependencies stalling two thirds of its cycles. C evaluates
``a + b + c + d`` left to right, three additions deep, and GCC may not reorder floating
point without -ffast-math. So every sum or product of three or more operands is split into
binary operations, each time combining the two operands that are ready first (a Huffman
merge on depth): the same operations, a different rounding order, fewer levels. Partial
results become temporaries named after the assignment they belong to.

Depth counts one level per addition or multiplication (both take 3-4 cycles on current
x86), more for division and calls; inputs, theta and the sines and cosines start at 0.
"""

from __future__ import annotations

import heapq
from collections import Counter
from collections.abc import Sequence

import sympy as sp

Assign = tuple[sp.Symbol, sp.Expr]

_DIV, _CALL = 4, 4  # latency of a division or a call, in additions


def _pow_cost(ex: sp.Expr) -> int:
    """Levels of x**ex: repeated products, or a division (and a sqrt call)."""
    cost = int(ex) - 1 if ex.is_Integer and ex > 0 else _DIV + (ex != -1) * _CALL
    return max(cost, 1)


class _Regroup:
    def __init__(self) -> None:
        self.depth: dict[sp.Symbol, int] = {}
        self.out: list[Assign] = []

    def assign(self, sym: sp.Symbol, e: sp.Expr) -> None:
        self._name, self._k = sym.name, 0
        expr, d = self._node(sp.sympify(e))
        self.out.append((sym, expr))
        self.depth[sym] = d

    def _temp(self, e: sp.Expr, d: int) -> sp.Symbol:
        sym = sp.Symbol(f"{self._name}_{self._k}", real=True)
        self._k += 1
        self.out.append((sym, e))
        self.depth[sym] = d
        return sym

    def _node(self, e: sp.Expr) -> tuple[sp.Expr, int]:
        if e.is_Symbol or e.is_Number:
            return e, self.depth.get(e, 0)
        if e.is_Add:
            return self._combine([self._node(t) for t in e.args], sp.Add)
        if e.is_Mul:
            coeff, rest = e.as_coeff_Mul()
            factors = list(rest.args) if rest.is_Mul else [rest]
            ops = [self._operand(*self._node(f)) for f in factors]
            if coeff not in (1, -1):
                ops.append((coeff, 0))
            expr, d = self._combine(ops, sp.Mul)
            return (-expr if coeff == -1 else expr), d
        if e.is_Pow:
            base, d = self._operand(*self._node(e.args[0]))
            return sp.Pow(base, e.args[1]), d + _pow_cost(e.args[1])
        args = [self._operand(*self._node(a)) for a in e.args]
        return e.func(*(a for a, _ in args)), max(d for _, d in args) + _CALL

    def _operand(self, e: sp.Expr, d: int) -> tuple[sp.Expr, int]:
        """A sum as a factor gets a name: sympy would distribute a number over it."""
        return (self._temp(e, d), d) if e.is_Add else (e, d)

    def _combine(self, ops: list[tuple[sp.Expr, int]], op: type) -> tuple[sp.Expr, int]:
        heap = [(d, k, e) for k, (e, d) in enumerate(ops)]
        heapq.heapify(heap)
        seq = len(heap)
        while len(heap) > 2:
            da, _, a = heapq.heappop(heap)
            db, _, b = heapq.heappop(heap)
            d = max(da, db) + 1
            heapq.heappush(heap, (d, seq, self._temp(op(a, b), d)))
            seq += 1
        if len(heap) == 1:
            return heap[0][2], heap[0][0]
        (da, _, a), (db, _, b) = heap
        return op(a, b), max(da, db) + 1


def _inline_sums(live: Sequence[Assign], outputs: Sequence[sp.Expr]) -> list[Assign]:
    """A sum used once, as a term of another sum, becomes terms of that sum, so the merge
    sees all of them (the programs build sums a vector at a time: f + R f' + p x R f')."""
    uses = Counter(s for e in [e for _, e in live] + [sp.sympify(o) for o in outputs]
                   for s in sp.preorder_traversal(e) if s.is_Symbol)
    sums: dict[sp.Symbol, sp.Expr] = {}
    absorbed: set[sp.Symbol] = set()
    out = []
    for sym, e in live:
        if e.is_Add:
            terms = []
            for t in e.args:
                sign, base = (-1, -t) if t.could_extract_minus_sign() else (1, t)
                if base in sums:
                    absorbed.add(base)
                    terms.extend(sp.Add.make_args(sign * sums[base]))
                else:
                    terms.append(t)
            e = sp.Add(*terms)
            if uses[sym] == 1:
                sums[sym] = e
        out.append((sym, e))
    return [(s, e) for s, e in out if s not in absorbed]


def reassociate(live: Sequence[Assign], outputs: Sequence[sp.Expr]
                ) -> tuple[list[Assign], list[sp.Expr]]:
    """(assignments, outputs) computing the same values with sums and products regrouped;
    each output that needs more than one operation gets a temporary ``irbf_o<k>``."""
    r = _Regroup()
    for sym, e in _inline_sums(live, outputs):
        r.assign(sym, e)
    flat = []
    for k, e in enumerate(outputs):
        e = sp.sympify(e)
        if e.is_Symbol or e.is_Number:
            flat.append(e)
            continue
        sym = sp.Symbol(f"irbf_o{k}", real=True)
        r.assign(sym, e)
        flat.append(sym)
    return r.out, flat


def critical_path(live: Sequence[Assign], outputs: Sequence[sp.Expr]) -> int:
    """The longest chain of dependent operations to any output, as C evaluates the
    assignments (left to right, terms in :class:`.c_printer.CPrinter`'s order), in the
    units of this module."""
    depth: dict[sp.Symbol, int] = {}

    def d(e: sp.Expr) -> int:
        if e.is_Symbol or e.is_Number:
            return depth.get(e, 0)
        if e.is_Add or e.is_Mul:
            args = sorted(e.args, key=lambda t: (t.could_extract_minus_sign(),
                                                 sp.default_sort_key(t)))  # as printed
            if e.is_Mul:
                coeff, rest = e.as_coeff_Mul()
                args = ([coeff] if coeff not in (1, -1) else []) + \
                    (list(rest.args) if rest.is_Mul else [rest])
            acc = d(args[0])
            for a in args[1:]:
                acc = max(acc, d(a)) + 1
            return acc
        if e.is_Pow:
            return d(e.args[0]) + _pow_cost(e.args[1])
        return max((d(a) for a in e.args), default=0) + _CALL

    for sym, e in live:
        depth[sym] = d(sp.sympify(e))
    return max((d(sp.sympify(o)) for o in outputs), default=0)
