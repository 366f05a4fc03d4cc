"""Each kernel of :mod:`.spec` bound, by name, to the function that builds its program.

The spec says what a kernel is called, takes and returns (data, no sympy); this module only
says how to compute it. A build function fills a :class:`~.program.Program` and returns
one list of expressions per output argument, in the spec's order (for a kernel with a C
tail, :func:`.derivatives.kernel_tail`, one per scratch array of the tail instead).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from irb140_fast.model import Chain
from irb140_fast.regroup import regrouping

from . import spec
from .coriolis import coriolis
from .crba import crba
from .derivatives import forward_partials, rnea_partials
from .kinematics import (
    Local,
    forward_kinematics,
    homogeneous,
    jacobian,
    local_transforms,
    matrix_vector,
)
from .ldlt import ldlt_solve
from .program import Program
from .regressor import regressor
from .regressor_base import regressor_base
from .rnea import friction, rnea
from .spec import Arg, KernelSpec
from .symbols import Symbols

Build = Callable[[Program, Chain, Symbols], list[list[sp.Expr]]]


@dataclass(frozen=True)
class Kernel:
    """A kernel's spec and its build function (``build(program, chain, symbols)``)."""

    spec: KernelSpec
    build: Build

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def doc(self) -> str:
        return self.spec.doc

    @property
    def inputs(self) -> tuple[Arg, ...]:
        return self.spec.inputs

    @property
    def outputs(self) -> tuple[Arg, ...]:
        return self.spec.outputs


def _base(c: Chain, s: Symbols) -> tuple[Chain, Symbols]:
    """The dynamics frames (joint frames slid along their axes, :mod:`irb140_fast.reframe`)
    and symbols whose bodies are the regrouped parameters in those frames (theta's derived
    block): forces, and everything computed from them, depend on the inertial parameters
    only through these, and their structural zeros and the frames' zero offsets fold away."""
    rg = regrouping(c)
    return rg.frames, s.regrouped([bool(k) for k in rg.kept])


def _loc(p: Program, c: Chain, s: Symbols) -> list[Local]:
    return local_transforms(p, c, s.q)


def _frames(p: Program, c: Chain, s: Symbols) -> tuple[list[Local], Local]:
    return forward_kinematics(p, _loc(p, c, s), Local(*s.tool()))


def _fk(p: Program, c: Chain, s: Symbols) -> list[list]:
    _, tool = _frames(p, c, s)
    return [homogeneous(tool)]


def _fk_all(p: Program, c: Chain, s: Symbols) -> list[list]:
    frames, tool = _frames(p, c, s)
    return [sum((homogeneous(f) for f in frames + [tool]), [])]


def _jacobian(p: Program, c: Chain, s: Symbols) -> list[list]:
    frames, tool = _frames(p, c, s)
    return [sum(jacobian(p, c, frames, tool), [])]


def _jdot_qdot(p: Program, c: Chain, s: Symbols) -> list[list]:
    frames, tool = _frames(p, c, s)
    jqd = matrix_vector(p, jacobian(p, c, frames, tool), s.qd)
    return [p.tangent(jqd, dict(zip(s.q, s.qd)))]


def _rnea(p: Program, c: Chain, s: Symbols) -> list[list]:
    c, s = _base(c, s)
    tau = rnea(p, c, s, _loc(p, c, s), s.qd, s.qdd)
    fr = friction(p, s, s.qd)
    return [[p.let(t + f + s.armature(i) * x)
             for i, (t, f, x) in enumerate(zip(tau, fr, s.qdd))]]


def _gravity(p: Program, c: Chain, s: Symbols) -> list[list]:
    c, s = _base(c, s)
    zero = [sp.Integer(0)] * c.n
    return [rnea(p, c, s, _loc(p, c, s), zero, zero)]


def _nle(p: Program, c: Chain, s: Symbols) -> list[list]:
    c, s = _base(c, s)
    zero = [sp.Integer(0)] * c.n
    return [rnea(p, c, s, _loc(p, c, s), s.qd, zero)]


def _mass(p: Program, c: Chain, s: Symbols) -> list[list]:
    c, s = _base(c, s)
    return [sum(crba(p, c, s, _loc(p, c, s)), [])]


def _coriolis(p: Program, c: Chain, s: Symbols) -> list[list]:
    c, s = _base(c, s)
    M = crba(p, c, s, _loc(p, c, s))
    return [sum(coriolis(p, M, s.q, s.qd), [])]


def _forward(p: Program, c: Chain, s: Symbols) -> list[list]:
    c, s = _base(c, s)
    loc = _loc(p, c, s)
    zero = [sp.Integer(0)] * c.n
    h = rnea(p, c, s, loc, s.qd, zero)
    fr = friction(p, s, s.qd)
    rhs = [p.let(t - x - f) for t, x, f in zip(s.tau, h, fr)]
    return [ldlt_solve(p, crba(p, c, s, loc), rhs)]


def _regressor(p: Program, c: Chain, s: Symbols) -> list[list]:
    return [sum(regressor(p, c, s, _loc(p, c, s), s.qd, s.qdd), [])]


def _rnea_derivatives(p: Program, c: Chain, s: Symbols) -> list[list]:
    c, s = _base(c, s)
    dq, dqd = rnea_partials(p, c, s, _loc(p, c, s))
    return [sum(dq, []) + sum(dqd, [])]


def _forward_derivatives(p: Program, c: Chain, s: Symbols) -> list[list]:
    c, s = _base(c, s)
    # The scratch arrays of its C tail (derivatives.kernel_tail), which writes the output.
    return [sum(m, []) for m in forward_partials(p, c, s, _loc(p, c, s))]


BUILDERS: dict[str, Build] = {
    "fk": _fk, "fk_all": _fk_all, "jacobian": _jacobian, "jdot_qdot": _jdot_qdot,
    "rnea": _rnea, "mass_matrix": _mass, "coriolis": _coriolis, "gravity": _gravity,
    "nle": _nle, "forward_dynamics": _forward, "regressor": _regressor,
    "regressor_base": regressor_base,
    "rnea_derivatives": _rnea_derivatives, "forward_dynamics_derivatives": _forward_derivatives,
}


def _bind() -> tuple[Kernel, ...]:
    """Every spec entry with its builder, in the spec's order; both sets must be equal."""
    names = [k.name for k in spec.KERNELS]
    missing, extra = set(names) - set(BUILDERS), set(BUILDERS) - set(names)
    if missing or extra:
        raise RuntimeError(f"spec and builders disagree: no builder for {sorted(missing)}, "
                           f"no spec for {sorted(extra)}")
    return tuple(Kernel(k, BUILDERS[k.name]) for k in spec.KERNELS)


KERNELS: tuple[Kernel, ...] = _bind()
