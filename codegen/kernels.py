"""Each kernel of :mod:`.spec` bound, by name, to the function that builds its program.

The spec says what a kernel is called, takes and returns (data, no sympy); this module only
says how to compute it. A build function fills a :class:`~.program.Program` and returns
one list of expressions per output argument, in the spec's order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from irb140_fast.model import Chain

from . import spec
from .coriolis import coriolis
from .crba import crba
from .kinematics import forward_kinematics, homogeneous, jacobian, local_transforms, matrix_vector
from .ldlt import ldlt_solve
from .program import Program
from .rnea import friction, rnea
from .spec import Arg, KernelSpec
from .symbols import Symbols, const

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


def _fk(p: Program, c: Chain, s: Symbols) -> list[list]:
    _, tool = forward_kinematics(p, c, local_transforms(p, c, s.q))
    return [homogeneous(tool)]


def _fk_all(p: Program, c: Chain, s: Symbols) -> list[list]:
    frames, tool = forward_kinematics(p, c, local_transforms(p, c, s.q))
    return [sum((homogeneous(f) for f in frames + [tool]), [])]


def _jacobian(p: Program, c: Chain, s: Symbols) -> list[list]:
    frames, tool = forward_kinematics(p, c, local_transforms(p, c, s.q))
    return [sum(jacobian(p, c, frames, tool), [])]


def _jdot_qdot(p: Program, c: Chain, s: Symbols) -> list[list]:
    frames, tool = forward_kinematics(p, c, local_transforms(p, c, s.q))
    jqd = matrix_vector(p, jacobian(p, c, frames, tool), s.qd)
    return [p.tangent(jqd, dict(zip(s.q, s.qd)))]


def _rnea(p: Program, c: Chain, s: Symbols) -> list[list]:
    tau = rnea(p, c, local_transforms(p, c, s.q), s.qd, s.qdd)
    fr = friction(p, c, s.qd)
    arm = [const(j.armature) for j in c.joints]
    return [[p.let(t + f + a * x) for t, f, a, x in zip(tau, fr, arm, s.qdd)]]


def _gravity(p: Program, c: Chain, s: Symbols) -> list[list]:
    zero = [sp.Integer(0)] * c.n
    return [rnea(p, c, local_transforms(p, c, s.q), zero, zero)]


def _nle(p: Program, c: Chain, s: Symbols) -> list[list]:
    zero = [sp.Integer(0)] * c.n
    return [rnea(p, c, local_transforms(p, c, s.q), s.qd, zero)]


def _mass(p: Program, c: Chain, s: Symbols) -> list[list]:
    return [sum(crba(p, c, local_transforms(p, c, s.q)), [])]


def _coriolis(p: Program, c: Chain, s: Symbols) -> list[list]:
    M = crba(p, c, local_transforms(p, c, s.q))
    return [sum(coriolis(p, M, s.q, s.qd), [])]


def _forward(p: Program, c: Chain, s: Symbols) -> list[list]:
    loc = local_transforms(p, c, s.q)
    zero = [sp.Integer(0)] * c.n
    h = rnea(p, c, loc, s.qd, zero)
    fr = friction(p, c, s.qd)
    rhs = [p.let(t - x - f) for t, x, f in zip(s.tau, h, fr)]
    return [ldlt_solve(p, crba(p, c, loc), rhs)]


BUILDERS: dict[str, Build] = {
    "fk": _fk, "fk_all": _fk_all, "jacobian": _jacobian, "jdot_qdot": _jdot_qdot,
    "rnea": _rnea, "mass_matrix": _mass, "coriolis": _coriolis, "gravity": _gravity,
    "nle": _nle, "forward_dynamics": _forward,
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
