"""sympy → C99 expression printer with an operation counter (every generated file's).

Written for the narrow expression language the programs produce (sums, products, integer
and ±1/2 powers, sin/cos/sign/atan2 of expressions), so that output is byte-stable and every
float constant round-trips exactly (``repr`` of the double).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping

import sympy as sp


class CPrinter:
    """Print expressions; ``ops`` counts the floating-point operations printed.

    ``funcs`` overrides the C name of a sympy function (e.g. the IK's own atan2).
    """

    FUNCS = {sp.sin: "sin", sp.cos: "cos", sp.sign: "irbf_sign", sp.atan2: "atan2"}

    def __init__(self, funcs: Mapping[type, str] | None = None) -> None:
        self.ops: Counter = Counter()
        self.funcs = {**self.FUNCS, **(funcs or {})}

    def __call__(self, e: sp.Expr) -> str:
        return self._p(sp.sympify(e))

    def _p(self, e: sp.Expr) -> str:
        if e.is_Symbol:
            return e.name
        if e.is_Number or e is sp.zoo:  # zoo (1/0) is not is_Number
            return number(e)
        if e.is_Add:
            return self._add(e)
        if e.is_Mul:
            return self._mul(e)
        if e.is_Pow:
            return self._pow(e)
        for f, name in self.funcs.items():
            if isinstance(e, f):
                self.ops["call"] += 1
                return f"{name}({', '.join(self._p(a) for a in e.args)})"
        raise TypeError(f"cannot print {type(e).__name__}: {e}")

    def _add(self, e: sp.Expr) -> str:
        terms = sorted(e.args, key=lambda t: (_is_negative(t), sp.default_sort_key(t)))
        out = self._p(terms[0])
        for t in terms[1:]:
            self.ops["add"] += 1
            if _is_negative(t):
                out += f" - {self._factor(-t)}"
            else:
                out += f" + {self._p(t)}"
        return out

    def _mul(self, e: sp.Expr) -> str:
        coeff, rest = e.as_coeff_Mul()
        if coeff == -1:
            return f"-{self._factor(rest)}"
        factors = [coeff] if coeff != 1 else []
        factors += list(rest.args) if rest.is_Mul else [rest]
        self.ops["mul"] += len(factors) - 1
        return "*".join(self._factor(f) for f in factors)

    def _factor(self, e: sp.Expr) -> str:
        s = self._p(e)
        return f"({s})" if e.is_Add or (e.is_Number and e < 0) else s

    def _pow(self, e: sp.Expr) -> str:
        base, ex = e.args
        b = self._factor(base)
        if ex == -1:
            self.ops["div"] += 1
            return f"(1.0/{b})"
        if ex == 2:
            self.ops["mul"] += 1
            return f"({b}*{b})"
        if ex == sp.Rational(1, 2):
            self.ops["call"] += 1
            return f"sqrt({self._p(base)})"
        if ex == sp.Rational(-1, 2):
            self.ops["call"] += 1
            self.ops["div"] += 1
            return f"(1.0/sqrt({self._p(base)}))"
        if ex.is_Integer and ex > 0:
            self.ops["mul"] += int(ex) - 1
            return "(" + "*".join([b] * int(ex)) + ")"
        raise TypeError(f"cannot print power {e}")


def _is_negative(t: sp.Expr) -> bool:
    if t.is_Number:
        return bool(t < 0)
    return bool(t.is_Mul and t.as_coeff_Mul()[0] < 0)


def number(e: sp.Expr) -> str:
    """A sympy number as an exact C double literal.

    An undefined constant (1/0 folded from a massless chain's mass matrix) prints as C99's
    NAN so the kernel compiles and reports a non-finite result at run time.
    """
    if e is sp.nan or e is sp.zoo:
        return "NAN"
    x = float(e)
    if x in (float("inf"), float("-inf")):
        return "INFINITY" if x > 0 else "(-INFINITY)"
    text = repr(x)
    if "e" not in text and "." not in text and "inf" not in text and "nan" not in text:
        text += ".0"
    return text
