"""Printing a kernel's program twice: per state (doubles) and across states (lane vectors).

Two jobs, both on the live assignments of one kernel (:func:`.program.live_assignments`):

* :func:`gather_trig` replaces every ``sin(a)`` / ``cos(a)`` by the entries ``irbf_s[k]`` /
  ``irbf_c[k]`` of arrays that one vectorised sincos fills (``irbf_vmath.h``), so a kernel
  computes all its joint sines and cosines together instead of one libm call per joint.
* :func:`vector_body` prints the same assignments for the batch kernels, where each state
  input (``q``, ``qd``…) is an array of ``irbf_vd`` lane vectors (IRBF_W states, one per
  lane); only the kernels in :data:`LANE_KERNELS` get one. A temporary that depends on no
  state input (a product of theta entries) stays a scalar double, computed once per group
  of states. The operations per lane are those of the
  scalar body, in the same order, so a batch row is bit-identical to a single-state call.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from .c_printer import CPrinter

Assign = tuple[sp.Symbol, sp.Expr]

# The kernels whose batch runs over lane vectors (kernel_lanes.c.in); every other kernel's
# batch is the per-row loop of kernel.c.in. Lanes pay where batches are the workload (the
# dynamics along trajectories and sweeps, the regressor in identification, kinematics over
# sampled configurations: a batch row of fk 57 -> 17 ns, jacobian 63 -> 23 ns, gravity
# 48 -> 17 ns, nle 91 -> 27 ns from Python). The lane body roughly doubles a kernel's
# compile time: lanes in all 13 kernels made irb140.c compile 2.6x longer than without them;
# adding fk, jacobian, gravity and nle to the four dynamics kernels took it from 8.5 to
# 9.8 s. The rest (fk_all, jdot_qdot, coriolis, the derivatives) are large or rarely batched.
LANE_KERNELS = frozenset({"fk", "jacobian", "gravity", "nle", "rnea", "mass_matrix",
                          "forward_dynamics", "regressor"})
# Kernels that also get a lane body with theta per lane (``<kernel>_batch_theta``): the plant
# dynamics of runs in lockstep whose plants differ in parameters only (payload, mass sweeps).
THETA_LANE_KERNELS = frozenset({"forward_dynamics"})


@dataclass(frozen=True)
class Trig:
    """The angles a kernel needs the sine and cosine of, in program order."""

    angles: tuple[sp.Expr, ...]

    def sin(self, k: int) -> sp.Symbol:
        return sp.Symbol(f"irbf_s[{k}]", real=True)

    def cos(self, k: int) -> sp.Symbol:
        return sp.Symbol(f"irbf_c[{k}]", real=True)


def gather_trig(live: Sequence[Assign], outputs: Sequence[sp.Expr]
                ) -> tuple[Trig, list[Assign], list[sp.Expr]]:
    """(angles, assignments, outputs) with every sin/cos replaced by a sincos array entry."""
    angles: list[sp.Expr] = []
    for e in [e for _, e in live] + list(outputs):
        for f in sorted(e.atoms(sp.sin, sp.cos), key=sp.default_sort_key):
            if f.args[0] not in angles:
                angles.append(f.args[0])
    trig = Trig(tuple(angles))
    subs = {}
    for k, a in enumerate(angles):
        subs[sp.sin(a)] = trig.sin(k)
        subs[sp.cos(a)] = trig.cos(k)
    live2 = [(s, e.xreplace(subs)) for s, e in live]
    return trig, live2, [sp.sympify(o).xreplace(subs) for o in outputs]


def scalar_trig(trig: Trig, pr: CPrinter) -> list[str]:
    """The single-state prologue: the angles into one array, one vectorised sincos."""
    n = len(trig.angles)
    if n == 0:
        return []
    pr.ops["sincos"] += n
    args = ", ".join(pr(a) for a in trig.angles)
    return [f"    const double irbf_a[{n}] = {{{args}}};",
            f"    double irbf_s[{n}], irbf_c[{n}];",
            f"    irbf_sincos_n(irbf_a, {n}, irbf_s, irbf_c);"]


def _base(s: sp.Symbol) -> str:
    return s.name.split("[")[0]


class VectorPrinter(CPrinter):
    """Prints lane-vector expressions: sign() becomes the lane-wise irbf_vsign."""

    FUNCS = {**CPrinter.FUNCS, sp.sign: "irbf_vsign"}


def vector_body(trig: Trig, live: Sequence[Assign], outputs: Sequence[tuple[str, list]],
                lane_inputs: Sequence[str]) -> list[str]:
    """The batch evaluation body: assignments and outputs over lane vectors.

    ``outputs``: (argument name, expressions) per output; ``lane_inputs``: the names of the
    per-state inputs (every other symbol, theta, is shared by all lanes).
    """
    lanes = set(lane_inputs) | {"irbf_s", "irbf_c"}
    lane_temps: set[sp.Symbol] = set()

    def is_lane(e: sp.Expr) -> bool:
        return any(s in lane_temps or _base(s) in lanes for s in sp.sympify(e).free_symbols)

    sp_pr, vec_pr = CPrinter(), VectorPrinter()
    lines = []
    n = len(trig.angles)
    if n:
        lines.append(f"    irbf_vd irbf_s[{n}], irbf_c[{n}];")
        lines += [f"    irbf_vsincos({vec_pr(a)}, irbf_s[{k}], irbf_c[{k}]);"
                  for k, a in enumerate(trig.angles)]
    for sym, e in live:
        if is_lane(e):
            lane_temps.add(sym)
            lines.append(f"    const irbf_vd {sym.name} = {vec_pr(e)};")
        else:
            lines.append(f"    const double {sym.name} = {sp_pr(e)};")
    for name, exprs in outputs:
        for i, e in enumerate(exprs):
            text = vec_pr(e) if is_lane(e) else f"irbf_vsplat({sp_pr(e)})"
            lines.append(f"    {name}[{i}] = {text};")
    return lines
