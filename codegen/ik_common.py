"""What every closed-form IK generator shares: the statement builder, C numbers, the
seeded fallbacks, the flange/tool step, the whole-turn tables and the template fill.

A generator (:mod:`.ik_opw`, :mod:`.ik_ur`) writes the body of ``<prefix>_ik_eval`` (the 8
branches of one flange pose, ``T`` being the FLANGE pose there) and of the reach function;
everything around it (input checks, the run-time tool, limits and whole turns, nearest
solution, every solution in C, batches) is ``templates/ik.c.in``, the same for every class.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager

import sympy as sp

from irb140_fast.model import Chain

from .c_printer import CPrinter, number
from .program import Program, live_assignments
from .templates import provenance, template

__all__ = ["LIMIT_TOL", "DUPLICATE_TOL", "Body", "sym", "seeded", "c_num", "printer",
           "flange_chain", "theta_tool_offset", "render"]

LIMIT_TOL = 1e-12  # rad of slack (then clamped) at the joint limits
DUPLICATE_TOL = 1e-9  # rad: branch solutions this close (mod 2π) are one solution
TURNS_CAP = 15  # whole-turn positions listed per joint (4 bits in the C's packed codes)
SORT_CAP = 4096  # solutions of one pose sorted through stack index arrays (beyond: in place)


def printer(prefix: str) -> CPrinter:
    """The shared printer, atan2 being the generated file's own (see ik.c.in)."""
    return CPrinter({sp.atan2: f"{prefix}_ik_atan2"})


class Body:
    """C statements of a function body, with operation counts weighted by how often they run."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.lines: list[str] = []
        self.ops: Counter = Counter()
        self.depth = 1
        self.mult: float = 1

    def line(self, text: str) -> None:
        self.lines.append("    " * self.depth + text)

    def expr(self, e: object) -> str:
        pr = printer(self.prefix)
        text = pr(sp.sympify(e))
        for key, count in pr.ops.items():
            self.ops[key] += count * self.mult  # type: ignore[assignment]  # weighted: float
        return text

    def let(self, name: str, e: sp.Expr | float) -> sp.Expr:
        """``const double name = e;`` unless e is a symbol or number (then e itself)."""
        e = sp.sympify(e)
        if e.is_Atom:
            return e
        self.line(f"const double {name} = {self.expr(e)};")
        return sp.Symbol(name, real=True)

    def assign(self, name: str, e: object) -> None:
        self.line(f"{name} = {self.expr(e)};")

    def program(self, prog: Program, outputs: dict[str, sp.Expr]) -> dict[str, sp.Expr]:
        """Emit the live part of ``prog`` for the named outputs."""
        for s, e in live_assignments(prog, list(outputs.values())):
            self.line(f"const double {s.name} = {self.expr(e)};")
        return {k: self.let(k, e) for k, e in outputs.items()}

    def prune(self) -> Body:
        """Drop ``const double x = ...;`` lines whose x is never read (a reach body shares
        the solver's steps but not all their outputs)."""
        decl = re.compile(r"^\s*const double (\w+) = ")
        while True:
            text = "\n".join(self.lines)
            dead = [k for k, ln in enumerate(self.lines) if (m := decl.match(ln))
                    and len(re.findall(rf"\b{m.group(1)}\b", text)) == 1]
            if not dead:
                return self
            self.lines = [ln for k, ln in enumerate(self.lines) if k not in set(dead)]

    @contextmanager
    def block(self, head: str, mult: float = 1) -> Iterator[None]:
        self.line(head + " {")
        self.depth += 1
        outer, self.mult = self.mult, self.mult * mult
        try:
            yield
        finally:
            self.mult = outer
            self.depth -= 1
            self.line("}")


def sym(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def seeded(j: int, offset: float) -> str:
    """C expression: the seed's θ_j (q_j + offset), 0 + offset without a seed."""
    base = f"(seed ? seed[{j}] : 0.0)"
    return f"{base} + {c_num(offset)}" if offset else base


def c_num(x: float) -> str:
    return number(sp.Float(x)) if math.isfinite(x) else ("INFINITY" if x > 0 else "-INFINITY")


def flange_chain(chain: Chain) -> Chain:
    """``chain`` without its tool: the generated IK solves for the last joint's frame and
    takes the tool at run time (theta, see :func:`theta_tool_offset`)."""
    return dataclasses.replace(chain, tool_translation=(0.0, 0.0, 0.0),
                               tool_rotation=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                              (0.0, 0.0, 1.0)))


def theta_tool_offset(n: int) -> int:
    """Index of the tool transform (R row-major, then p) in the run-time vector theta."""
    return 13 * n + 3


def _positions(lo: float, hi: float) -> int:
    """Most whole-turn positions a joint with limits [lo, hi] can have (1 if not wide)."""
    if not hi - lo > 2 * math.pi:
        return 1
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 1  # the turn nearest the seed only
    return int(math.floor((hi - lo + 2 * LIMIT_TOL) / (2 * math.pi))) + 1


def render(chain: Chain, prefix: str, body: Body, reach: Body, offsets: tuple, lower: tuple,
           upper: tuple, docs: dict[str, str]) -> tuple[str, str, dict]:
    """(header, source, op counts) from the two bodies and the class's documentation fields
    (``kind``, ``derivation``, ``geometry``, ``branches``, ``wrist``, ``arm``)."""
    ops = {k: int(v) for k, v in sorted(body.ops.items()) if v}
    ops["total"] = sum(ops.values())
    wide = [upper[j] - lower[j] > 2 * math.pi for j in range(6)]
    finite = [math.isfinite(lower[j]) and math.isfinite(upper[j]) for j in range(6)]
    positions = [min(_positions(lower[j], upper[j]), TURNS_CAP) for j in range(6)]
    most = 8 * math.prod(positions)
    fill = dict(
        provenance(chain, prefix), ops=ops["total"], limit_tol=c_num(LIMIT_TOL),
        dup_tol=c_num(DUPLICATE_TOL), offsets=", ".join(c_num(x) for x in offsets),
        lower=", ".join(c_num(x) for x in lower), upper=", ".join(c_num(x) for x in upper),
        wide=", ".join(str(int(w)) for w in wide),
        finite=", ".join(str(int(f)) for f in finite), most=most, turns_max=max(positions),
        sort_cap=min(most, SORT_CAP),
        tool_at=theta_tool_offset(chain.n), ntheta=13 * chain.n + 15,
        body="\n".join(body.lines), reach="\n".join(reach.lines), **docs)
    header = template("ik.h.in").substitute(fill)
    source = template("ik.c.in").substitute(fill)
    return header, source, ops
