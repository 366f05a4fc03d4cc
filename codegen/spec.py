"""The kernel interface as data: names, arguments, shapes and docs (no sympy).

One source of truth read by the compiler (which kernels to build and how to declare them),
the runtime bindings (argument names, shapes of inputs and outputs, Robot method names) and
the benchmarks (which kernels to time). Shapes are tuples whose entries are ints or the
strings ``"n"`` / ``"n+1"`` / ``"13n"`` / ``"n_theta"`` (23n + 15, the run-time model vector of
ABI.md with its derived block), resolved for a robot of ``n`` joints by :meth:`Arg.dims`, or
``"n_base"`` (the robot's number of base parameters, not a function of n: given in ``sizes``,
from the generated ``<PREFIX>_NBASE``).

Every kernel takes the model vector ``theta`` first (:data:`THETA`, in ``KernelSpec.shared``):
one vector for a single state and for every row of a batch (never strided), not checked for
finiteness per call (the Python side validates it once per Robot).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from math import prod

Dim = int | str


def _dim(d: Dim, n: int, sizes: Mapping[str, int] | None = None) -> int:
    if isinstance(d, int):
        return d
    if d == "n_base":
        if not sizes or "n_base" not in sizes:
            raise ValueError("dimension 'n_base' depends on the robot, not only on n: pass "
                             "sizes={'n_base': b} (the generated <PREFIX>_NBASE)")
        return int(sizes["n_base"])
    if d == "n":
        return n
    if d == "n+1":
        return n + 1
    if d == "n_theta":
        return n_theta(n)
    if d == "13n":
        return n_regressor(n)
    raise ValueError(f"unknown dimension {d!r} (expected an int, 'n', 'n+1', '13n', "
                     "'n_theta' or 'n_base')")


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

    def dims(self, n: int, sizes: Mapping[str, int] | None = None) -> tuple[int, ...]:
        """The shape for a robot of ``n`` joints, e.g. ``(n, n)`` → ``(6, 6)``; ``sizes``
        gives the robot-dependent dimensions (``n_base``)."""
        return tuple(_dim(d, n, sizes) for d in self.shape)

    def length(self, n: int, sizes: Mapping[str, int] | None = None) -> int:
        """Number of float64 elements (the C array length)."""
        return prod(self.dims(n, sizes))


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
    KernelSpec("regressor_base",
               "Base regressor Y_b (n x n_base): the regressor's independent columns "
               "<prefix>_base_columns; Y_b @ beta = rnea for beta = B theta[:13n] "
               "(irb140_fast.identify.base_parameters).",
               (Q, QD, QDD), (Arg("Yb", ("n", "n_base"),
                                  "n x n_base row-major; column k is theta column "
                                  "<prefix>_base_columns[k]"),),
               ("regressor_base",)),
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


# The closed-form IK (generated when the chain has one, <prefix>_ik.h) ----------------------

IK_SOLUTIONS = 8
"""Branch solutions of one pose (``<PREFIX>_IK_SOLUTIONS``): 4·shoulder + 2·elbow + wrist."""


@dataclass(frozen=True)
class CArg:
    """One argument of a generated IK function: C name, C type, shape of one pose's part,
    meaning. ``optional``: NULL is accepted (a seed: zeros). ``per_row``: in a batch form
    there is one per row (False: one for the whole call, as theta and kmax). Shapes may use
    ``"kmax"``, the capacity the caller passes (:meth:`dims`)."""

    name: str
    ctype: str  # "const double*", "double*", "int*" or "int" (by value)
    shape: tuple[Dim, ...]
    doc: str
    optional: bool = False
    per_row: bool = True
    batch_name: str = ""  # its name in the batch form, when it differs (count → counts)

    def dims(self, n: int, kmax: int = 0) -> tuple[int, ...]:
        """The shape for a robot of ``n`` joints (``kmax`` rows where the shape says so)."""
        return tuple(kmax if d == "kmax" else _dim(d, n) for d in self.shape)

    @property
    def is_output(self) -> bool:
        return self.ctype in ("double*", "int*")


@dataclass(frozen=True)
class IKSpec:
    """A generated IK function ``<ret> <prefix>_<name>(theta, args...)``; with ``batch``
    also ``long <prefix>_<name>_batch(long count, theta, args...)`` (per-row arguments
    ``count`` times contiguous). ``batch_only``: the function itself takes ``count`` first
    and returns long (a path). Returns IRBF_OK / IRBF_ERR_INPUT or the IK codes of the
    header; a batch returns 0 or 1 + the first row with a non-finite input."""

    name: str
    doc: str
    args: tuple[CArg, ...]
    batch: bool = True
    batch_only: bool = False

    def symbol(self, prefix: str) -> str:
        return f"{prefix}_{self.name}"

    def batch_symbol(self, prefix: str) -> str:
        """The name of the batch form (the function itself when ``batch_only``)."""
        return self.symbol(prefix) if self.batch_only else f"{prefix}_{self.name}_batch"

    def arg(self, name: str) -> CArg:
        return next(a for a in self.args if a.name == name)

    def _params(self, batch: bool) -> list[str]:
        head = ["long count"] if batch else []
        args = [f"{a.ctype} {(batch and a.batch_name) or a.name}" for a in self.args]
        return head + [f"const double* {THETA.name}"] + args

    def declaration(self, prefix: str) -> str:
        """The C prototype of the single-pose function (or of the path function)."""
        if self.batch_only:
            return f"long {self.symbol(prefix)}({', '.join(self._params(True))});"
        return f"int {self.symbol(prefix)}({', '.join(self._params(False))});"

    def batch_declaration(self, prefix: str) -> str:
        """The C prototype of ``<name>_batch``."""
        return f"long {self.batch_symbol(prefix)}({', '.join(self._params(True))});"


POSE = CArg("T", "const double*", (4, 4), "tool pose in the base frame, 4x4 row-major (m)")
SEED = CArg("seed", "const double*", ("n",), "joint positions for the singular rules, or "
            "NULL (zeros)", optional=True)

IK_FUNCTIONS: tuple[IKSpec, ...] = (
    IKSpec("ik", "every branch solution of one pose",
           (POSE, SEED,
            CArg("q", "double*", (IK_SOLUTIONS, "n"), "8 solutions x n joints (rad)"),
            CArg("status", "int*", (IK_SOLUTIONS,), "status of each solution"))),
    IKSpec("ik_nearest", "the valid solution nearest the seed",
           (POSE, replace(SEED, doc="joint positions to be near (required)", optional=False),
            CArg("q", "double*", ("n",), "the solution (rad), NaN if none"),
            CArg("branch", "int*", (1,), "its branch 0..7, or -1"))),
    IKSpec("ik_track", "along a path, row i seeded with row i-1's solution",
           (POSE, replace(SEED, doc="the first row's seed", optional=False, per_row=False),
            CArg("q", "double*", ("n",), "the solutions (rad)"),
            CArg("branch", "int*", (1,), "their branches, -1 where none")),
           batch=False, batch_only=True),
    IKSpec("ik_all", "every valid solution of one pose, every whole turn",
           (POSE, SEED,
            CArg("kmax", "int", (), "capacity of q in rows", per_row=False),
            CArg("q", "double*", ("kmax", "n"), "solutions then NaN rows (NULL if kmax is 0)",
                 optional=True),
            CArg("count", "int*", (1,), "number of solutions", batch_name="counts"))),
    IKSpec("ik_reach", "how far a pose is outside the arm's reach",
           (POSE, CArg("excess", "double*", (1,), "distance outside the reach (m)")),
           batch=False),
)

IK_BY_NAME: dict[str, IKSpec] = {f.name: f for f in IK_FUNCTIONS}
