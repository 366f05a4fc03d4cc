"""The kernel interface as data: names, arguments, shapes and docs (no sympy).

One source of truth read by the compiler (which kernels to build and how to declare them),
the runtime bindings (argument names, shapes of inputs and outputs, Robot method names) and
the benchmarks (which kernels to time). Shapes are tuples whose entries are ints or the
strings ``"n"`` / ``"n+1"`` / ``"13n"`` / ``"n_theta"`` (23n + 15, the run-time model vector of
ABI.md with its derived block), resolved for a robot of ``n`` joints by :meth:`Arg.dims`.

Every kernel takes the model vector ``theta`` first (:data:`THETA`, in ``KernelSpec.shared``):
one vector for a single state and for every row of a batch (never strided), not checked for
finiteness per call (the Python side validates it once per Robot).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from math import prod

Dim = int | str


def _dim(d: Dim, n: int) -> int:
    if isinstance(d, int):
        return d
    if d == "n":
        return n
    if d == "n+1":
        return n + 1
    if d == "n_theta":
        return n_theta(n)
    if d == "13n":
        return n_regressor(n)
    raise ValueError(f"unknown dimension {d!r} (expected an int, 'n', 'n+1', '13n' or "
                     "'n_theta')")


def n_theta(n: int) -> int:
    """Length of the model vector theta of a robot with ``n`` joints (ABI.md): 23n + 15
    (13n + 15 inputs, then the 10n regrouped inertial parameters derived from them)."""
    return 23 * n + 15


def n_regressor(n: int) -> int:
    """Columns of the regressor: the 13n parameters it is linear in (inertial, armature,
    viscous, Coulomb)."""
    return 13 * n


@dataclass(frozen=True)
class Arg:
    """One float64 array argument: C name, shape (formula of n) and its meaning."""

    name: str
    shape: tuple[Dim, ...]
    doc: str

    def dims(self, n: int) -> tuple[int, ...]:
        """The shape for a robot of ``n`` joints, e.g. ``(n, n)`` → ``(6, 6)``."""
        return tuple(_dim(d, n) for d in self.shape)

    def length(self, n: int) -> int:
        """Number of float64 elements (the C array length)."""
        return prod(self.dims(n))


@dataclass(frozen=True)
class KernelSpec:
    """A generated function ``<prefix>_<name>(shared..., inputs..., outputs...)`` and its
    batch form ``<prefix>_<name>_batch(count, shared..., inputs..., outputs...)``; ``shared``
    arguments (theta) are the same for every batch row and not checked per call; ``methods``
    are the Robot method names that call it (the first is the documented one)."""

    name: str
    doc: str
    inputs: tuple[Arg, ...]
    outputs: tuple[Arg, ...]
    methods: tuple[str, ...]
    shared: tuple[Arg, ...] = ()


Q = Arg("q", ("n",), "joint positions (rad | m)")
QD = Arg("qd", ("n",), "joint velocities (rad/s | m/s)")
QDD = Arg("qdd", ("n",), "joint accelerations (rad/s^2 | m/s^2)")
TAU = Arg("tau", ("n",), "joint forces (N m | N)")
THETA = Arg("theta", ("n_theta",),
            "model vector, one for every batch row (layout: top of this header)")

KERNELS: tuple[KernelSpec, ...] = (
    KernelSpec("fk", "Forward kinematics: tool-frame pose in the base frame.", (Q,),
               (Arg("T", (4, 4), "4x4 homogeneous transform, row-major (m)"),), ("fk",)),
    KernelSpec("fk_all", "Pose of every joint frame (after its joint) and of the tool frame.",
               (Q,), (Arg("T", ("n+1", 4, 4),
                          "n+1 row-major 4x4 transforms, joints then tool"),), ("fk_all",)),
    KernelSpec("jacobian", "Geometric Jacobian of the tool frame, base-frame axes.", (Q,),
               (Arg("J", (6, "n"), "6 x n row-major, rows (linear; angular)"),),
               ("jacobian",)),
    KernelSpec("jdot_qdot", "Tool-frame acceleration bias dJ/dt qd (base-frame axes).",
               (Q, QD), (Arg("a", (6,), "(linear m/s^2; angular rad/s^2)"),),
               ("jdot_qdot",)),
    KernelSpec("rnea", "Inverse dynamics: tau = M qdd + C qd + G + friction (RNEA).",
               (Q, QD, QDD), (TAU,), ("inverse_dynamics", "rnea")),
    KernelSpec("mass_matrix", "Joint-space inertia matrix M(q), armature included (CRBA).",
               (Q,), (Arg("M", ("n", "n"), "n x n row-major, symmetric positive definite"),),
               ("mass_matrix", "crba")),
    KernelSpec("coriolis",
               "Coriolis matrix C(q, qd) (Christoffel symbols; dM/dt - 2C skew).",
               (Q, QD), (Arg("C", ("n", "n"), "n x n row-major"),), ("coriolis",)),
    KernelSpec("gravity", "Generalized gravity G(q).", (Q,), (Arg("g", ("n",), "N m | N"),),
               ("gravity",)),
    KernelSpec("nle", "Nonlinear effects C(q, qd) qd + G(q) (friction excluded).", (Q, QD),
               (Arg("h", ("n",), "N m | N"),), ("nonlinear_effects", "nle")),
    KernelSpec("forward_dynamics",
               "Forward dynamics: solves M qdd = tau - C qd - G - friction by LDL^T.",
               (Q, QD, TAU), (QDD,), ("forward_dynamics",)),
    KernelSpec("regressor",
               "Torque regressor Y (n x 13n): Y @ theta[:13n] = rnea (theta's gravity).",
               (Q, QD, QDD), (Arg("Y", ("n", "13n"),
                                  "n x 13n row-major; columns in theta's order"),),
               ("regressor",)),
    KernelSpec("rnea_derivatives",
               "Partial derivatives of inverse dynamics (tangent passes over the RNEA): "
               "dtau/dq, dtau/dqd (viscous friction included; Coulomb's sign contributes 0 "
               "away from qd = 0; dtau/dqdd = M is the mass_matrix kernel).",
               (Q, QD, QDD), (Arg("D", (2, "n", "n"),
                                  "D[0] = dtau/dq, D[1] = dtau/dqd, each n x n row-major, "
                                  "[i][j] = d tau_i / d x_j"),),
               ("rnea_derivatives_stacked",)),
    KernelSpec("forward_dynamics_derivatives",
               "Partial derivatives of forward dynamics at qdd = FD(q, qd, tau): "
               "dqdd/dx = -M^-1 dtau/dx, and M^-1 = dqdd/dtau (from the LDL^T factors).",
               (Q, QD, TAU), (Arg("D", (3, "n", "n"),
                                  "D[0] = dqdd/dq, D[1] = dqdd/dqd, D[2] = M^-1, each n x n "
                                  "row-major, [i][j] = d qdd_i / d x_j"),),
               ("forward_dynamics_derivatives_stacked",)),
)

# Every kernel takes theta first (ABI.md), kinematic ones included, for uniformity.
KERNELS = tuple(replace(k, shared=(THETA,)) for k in KERNELS)

BY_NAME: dict[str, KernelSpec] = {k.name: k for k in KERNELS}


def kernel(name: str) -> KernelSpec:
    """The spec of kernel ``name``; KeyError listing the known names otherwise."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise KeyError(f"no kernel {name!r}; known: {', '.join(BY_NAME)}") from None
