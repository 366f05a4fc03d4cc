"""``<prefix>_theta_derive``: theta's derived block (the regrouped inertial parameters) in C.

The dynamics kernels read the regrouped parameters θ_r = T θ[:10n] of
:mod:`irb140_fast.regroup` from theta[13n + 15 : 23n + 15]; this function writes them from
theta's inputs, once per model vector (Robot construction and ``with_parameters`` call it),
so the regrouping costs nothing per kernel call.
"""

from __future__ import annotations

import sympy as sp

from irb140_fast.model import Chain
from irb140_fast.parameters import derived_slice
from irb140_fast.regroup import regrouping

from .c_printer import CPrinter

_DECL = """/* Fill theta's derived block theta[{lo}, {hi}) from the inertial parameters
 * theta[0, {ni}): the regrouped (base) inertial parameters the dynamics kernels read ({count}
 * of {ni} can be non-zero; same layout as theta[0, {ni})). Call it after writing
 * theta[0, {ni}) and before any kernel; theta0 is already derived. No checks; {ops}
 * operations, once per model vector. */
void {prefix}_theta_derive(double* theta);
"""

_DEFN = """void {prefix}_theta_derive(double* theta)
{{
{body}
}}
"""


def derive_source(chain: Chain, prefix: str) -> tuple[str, str, dict]:
    """(declaration, definition, operation counts as a kernel's) of ``<prefix>_theta_derive``."""
    rg = regrouping(chain)
    n = chain.n
    block = derived_slice(n)
    theta = [sp.Symbol(f"theta[{k}]", real=True) for k in range(10 * n)]
    pr = CPrinter()
    lines = []
    for k, row in enumerate(rg.T):
        e = sum((sp.Float(float(c)) * theta[j] if c != 1 else theta[j]
                 for j, c in enumerate(row) if c != 0), sp.Integer(0))
        lines.append(f"    theta[{block.start + k}] = {pr(e) if e != 0 else '0.0'};")
    ops = dict(sorted(pr.ops.items()))
    ops["total"] = sum(pr.ops.values())
    fill = dict(prefix=prefix, lo=block.start, hi=block.stop, ni=10 * n, count=rg.count,
                ops=ops["total"])
    return _DECL.format(**fill), _DEFN.format(**fill, body="\n".join(lines)), ops
