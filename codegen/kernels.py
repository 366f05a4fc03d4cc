"""The kernel specs: name, documented inputs and outputs, and how to build each program.

A spec is data (like SymForce's ``Codegen`` object); the C printer and the file templates
never need to know what a kernel computes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from irb140_fast.model import Chain

from . import dynamics as dyn
from .program import Program


@dataclass(frozen=True)
class Arg:
    """One array argument: C name, length as a formula of n, and its meaning."""

    name: str
    size: str  # e.g. "n", "n*n", "16"
    doc: str


@dataclass(frozen=True)
class Kernel:
    """A generated function ``<prefix>_<name>(inputs..., outputs...)``."""

    name: str
    doc: str
    inputs: tuple[Arg, ...]
    outputs: tuple[Arg, ...]
    build: Callable[[Program, Chain, dyn.Symbols], list[list[sp.Expr]]]


Q = Arg("q", "n", "joint positions (rad | m)")
QD = Arg("qd", "n", "joint velocities (rad/s | m/s)")
QDD = Arg("qdd", "n", "joint accelerations (rad/s^2 | m/s^2)")
TAU = Arg("tau", "n", "joint forces (N m | N)")


def _fk(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    _, tool = dyn.forward_kinematics(p, c, dyn.local_transforms(p, c, s.q))
    return [_homogeneous(tool)]


def _fk_all(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    frames, tool = dyn.forward_kinematics(p, c, dyn.local_transforms(p, c, s.q))
    return [sum((_homogeneous(f) for f in frames + [tool]), [])]


def _homogeneous(t: dyn.Local) -> list:
    rows = [list(t.R[i]) + [t.p[i]] for i in range(3)]
    return sum(rows, []) + [0, 0, 0, 1]


def _jacobian(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    frames, tool = dyn.forward_kinematics(p, c, dyn.local_transforms(p, c, s.q))
    return [sum(dyn.jacobian(p, c, frames, tool), [])]


def _jdot_qdot(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    frames, tool = dyn.forward_kinematics(p, c, dyn.local_transforms(p, c, s.q))
    jqd = dyn.matrix_vector(p, dyn.jacobian(p, c, frames, tool), s.qd)
    return [p.tangent(jqd, dict(zip(s.q, s.qd)))]


def _rnea(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    loc = dyn.local_transforms(p, c, s.q)
    tau = dyn.rnea(p, c, loc, s.qd, s.qdd)
    fr = dyn.friction(p, c, s.qd)
    arm = [dyn.const(j.armature) for j in c.joints]
    return [[p.let(t + f + a * x) for t, f, a, x in zip(tau, fr, arm, s.qdd)]]


def _gravity(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    zero = [sp.Integer(0)] * c.n
    return [dyn.rnea(p, c, dyn.local_transforms(p, c, s.q), zero, zero)]


def _nle(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    zero = [sp.Integer(0)] * c.n
    return [dyn.rnea(p, c, dyn.local_transforms(p, c, s.q), s.qd, zero)]


def _mass(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    return [sum(dyn.crba(p, c, dyn.local_transforms(p, c, s.q)), [])]


def _coriolis(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    M = dyn.crba(p, c, dyn.local_transforms(p, c, s.q))
    return [sum(dyn.coriolis(p, M, s.q, s.qd), [])]


def _forward(p: Program, c: Chain, s: dyn.Symbols) -> list[list]:
    loc = dyn.local_transforms(p, c, s.q)
    zero = [sp.Integer(0)] * c.n
    h = dyn.rnea(p, c, loc, s.qd, zero)
    fr = dyn.friction(p, c, s.qd)
    rhs = [p.let(t - x - f) for t, x, f in zip(s.tau, h, fr)]
    return [dyn.ldlt_solve(p, dyn.crba(p, c, loc), rhs)]


KERNELS: tuple[Kernel, ...] = (
    Kernel("fk", "Forward kinematics: tool-frame pose in the base frame.", (Q,),
           (Arg("T", "16", "4x4 homogeneous transform, row-major (m)"),), _fk),
    Kernel("fk_all", "Pose of every joint frame (after its joint) and of the tool frame.",
           (Q,), (Arg("T", "(n+1)*16", "n+1 row-major 4x4 transforms, joints then tool"),),
           _fk_all),
    Kernel("jacobian", "Geometric Jacobian of the tool frame, base-frame axes.", (Q,),
           (Arg("J", "6*n", "6 x n row-major, rows (linear; angular)"),), _jacobian),
    Kernel("jdot_qdot", "Tool-frame acceleration bias dJ/dt qd (base-frame axes).", (Q, QD),
           (Arg("a", "6", "(linear m/s^2; angular rad/s^2)"),), _jdot_qdot),
    Kernel("rnea", "Inverse dynamics: tau = M qdd + C qd + G + friction (RNEA).",
           (Q, QD, QDD), (TAU,), _rnea),
    Kernel("mass_matrix", "Joint-space inertia matrix M(q), armature included (CRBA).", (Q,),
           (Arg("M", "n*n", "n x n row-major, symmetric positive definite"),), _mass),
    Kernel("coriolis", "Coriolis matrix C(q, qd) (Christoffel symbols; dM/dt - 2C skew).",
           (Q, QD), (Arg("C", "n*n", "n x n row-major"),), _coriolis),
    Kernel("gravity", "Generalized gravity G(q).", (Q,), (Arg("g", "n", "N m | N"),),
           _gravity),
    Kernel("nle", "Nonlinear effects C(q, qd) qd + G(q) (friction excluded).", (Q, QD),
           (Arg("h", "n", "N m | N"),), _nle),
    Kernel("forward_dynamics",
           "Forward dynamics: solves M qdd = tau - C qd - G - friction by LDL^T.",
           (Q, QD, TAU), (QDD,), _forward),
)
