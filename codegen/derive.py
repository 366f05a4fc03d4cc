"""``<prefix>_theta_derive``: theta's derived block (the regrouped inertial parameters) in C.

The dynamics kernels read the regrouped parameters θ_r = T θ[:10n] of
:mod:`irb140_fast.regroup` (in the dynamics frames of :mod:`irb140_fast.reframe`) from
theta[13n + 15 : 23n + 15]; this function writes them from
theta's inputs, once per model vector (Robot construction and ``with_parameters`` call it),
so the regrouping costs nothing per kernel call. Each entry is printed as the left-to-right
sum of :meth:`Regrouping.terms` (the extension builds with ``-std=c99``, so GCC does not
contract products and sums into FMAs), the float64 operations :meth:`Regrouping.__call__`
performs for ``<prefix>_theta0``: the generated theta0 and a re-derived one agree bit for bit.
"""

from __future__ import annotations

import sympy as sp

from irb140_fast.model import Chain
from irb140_fast.parameters import derived_slice
from irb140_fast.regroup import regrouping

from .c_printer import number

_DECL = """/* Fill theta's derived block theta[{lo}, {hi}) from the inertial parameters
 * theta[0, {ni}): the regrouped (base) inertial parameters the dynamics kernels read ({count}
 * of {ni} can be non-zero; same layout as theta[0, {ni}), about the origins of the dynamics
 * frames: the joint frames slid along their axes, see irb140_fast.reframe). Call it after writing
 * theta[0, {ni}) and before any kernel; theta0 is already derived. No checks; {ops}
 * operations, once per model vector. */
void {prefix}_theta_derive(double* theta);
"""

_DEFN = """void {prefix}_theta_derive(double* theta)
{{
{body}
}}
"""


def _sum(row: list[tuple[int, float]], ops: dict) -> str:
    """C text of Σ c_j θ_j, left to right, as :meth:`Regrouping.__call__` evaluates it."""
    if not row:
        return "0.0"
    out = ""
    for i, (j, c) in enumerate(row):
        t = f"theta[{j}]" if c in (1.0, -1.0) else f"{number(sp.Float(abs(c)))} * theta[{j}]"
        if c not in (1.0, -1.0):
            ops["mul"] += 1
        neg = c < 0
        if i == 0:
            out = f"-{t}" if neg else t
            ops["neg"] += int(neg)
        else:
            out += f" - {t}" if neg else f" + {t}"
            ops["add"] += 1
    return out


def derive_source(chain: Chain, prefix: str) -> tuple[str, str, dict]:
    """(declaration, definition, operation counts as a kernel's) of ``<prefix>_theta_derive``."""
    rg = regrouping(chain)
    n = chain.n
    block = derived_slice(n)
    ops = {"add": 0, "mul": 0, "neg": 0}
    lines = [f"    theta[{block.start + k}] = {_sum(row, ops)};"
             for k, row in enumerate(rg.terms())]
    counts = {k: v for k, v in sorted(ops.items()) if v}
    counts["total"] = sum(counts.values())
    fill = dict(prefix=prefix, lo=block.start, hi=block.stop, ni=10 * n, count=rg.count,
                ops=counts["total"])
    return _DECL.format(**fill), _DEFN.format(**fill, body="\n".join(lines)), counts
