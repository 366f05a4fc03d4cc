"""The Robot API: a chain plus its compiled kernels and its model vector theta.

``Robot`` is the constant model (Pinocchio's Model); results are returned as fresh arrays, so
no call has hidden state. ``IRB140()`` uses the extension built by ``pip install``; robots
from other descriptions are generated and compiled on first use (see ``_cache``).

Geometry is compiled in; every physical number (inertias, friction, armature, gravity, the
tool transform) is the run-time vector ``theta`` (layout: :mod:`irb140_fast.parameters`).
``with_parameters``, ``with_payload`` and ``with_tool`` return a Robot sharing the compiled
module with a new theta: no compiler runs.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from functools import partial
from pathlib import Path
from types import MethodType, ModuleType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import parameters as _params
from ._arrays import KernelCall, as_integer, fast_kernel
from ._cache import compiled_module
from .codegen.spec import KERNELS, KernelSpec
from .description import load_dh, load_urdf
from .description.default import DATA, DEFAULT_PREFIX, DEFAULT_URDF  # noqa: F401 (DATA re-exported)
from .kinematics import differential, ik
from .kinematics.ik_numerical import IKResult, NumericalOptions
from .kinematics.named_frames import NamedFrames
from .model import Chain, Frame, immobile_joints, validate_chain


class CLibrary(NamedTuple):
    """The compiled cffi module of a robot, for C code and benchmarks that call it directly.

    ``lib.<prefix>_<kernel>`` are the generated functions (see the generated header) and
    ``lib.<prefix>_model()`` the ``irbf_model`` table; ``ffi`` converts arguments for them.
    """

    ffi: Any
    lib: Any
    prefix: str


class Robot:
    """A serial robot with generated C kinematics and dynamics.

    Every method takes one state of shape (n,) or a batch (N, n) and returns (…) or
    (N, …) accordingly; a batch is one C call. Units are SI, angles in radians.
    """

    def __init__(self, chain: Chain, module: ModuleType, prefix: str) -> None:
        self.chain = chain
        self.prefix = prefix
        self._ffi, self._lib = module.ffi, module.lib
        built = self._ffi.string(getattr(self._lib, f"{prefix}_chain_sha256")()).decode()
        if built != chain.content_hash():
            raise RuntimeError(
                f"compiled kernels for {chain.name!r} were generated from a different "
                "description (stale build): regenerate with `make generate` and reinstall")
        n = chain.n
        self.n: int = n
        theta0 = self._ffi.buffer(getattr(self._lib, f"{prefix}_theta0"))
        self._theta0 = np.frombuffer(theta0, dtype=np.float64).copy()
        # theta0's derived block was summed at generation time in theta_derive's own order,
        # so it is what theta_derive writes, bit for bit (tests/dynamics/test_regrouped.py)
        self._theta0.setflags(write=False)
        self._theta = self._theta0
        # Per-kernel cffi bindings (symbol lookups, signature checks) made once per module
        # and shared by every Robot derived from this one.
        self._calls = {spec.name: self._call(spec) for spec in KERNELS}
        self._bind()

    def _call(self, spec: KernelSpec) -> KernelCall:
        # Errors say who failed in the user's terms (robot, method), never the C symbol.
        return KernelCall(self._ffi, self._lib, f"{self.prefix}_{spec.name}",
                          [a.name for a in spec.inputs], (self.n,),
                          spec.outputs[0].dims(self.n, self.kernel_sizes), self._theta,
                          f"robot {self.chain.name!r} {spec.methods[0]}",
                          partial(_why_not_finite, self.chain))  # the chain: no cycle

    def _bind(self) -> None:
        """One direct-call object per kernel of the spec, bound to ``self._theta``. The
        documented methods below are shadowed per instance by these objects themselves: no
        Python frame between the caller and C (a frame is ~0.1 µs of a ~0.25 µs call)."""
        self._kernels = {spec.name: fast_kernel(self._calls[spec.name].with_theta(self._theta),
                                                spec.methods[0]) for spec in KERNELS}
        for spec in KERNELS:
            for method in spec.methods:
                setattr(self, method, self._kernels[spec.name])
        self._frame_options()

    def _frame_options(self) -> None:
        """fk(q, frame=...) and jacobian(q, frame=...): calls with more arguments than the
        kernel's inputs go to the documented methods; fk(q) stays the direct C path. Call it
        wherever the kernels are (re)bound."""
        fk: Any = self._kernels["fk"]  # fastcall Kernels (an untyped extension)
        jacobian: Any = self._kernels["jacobian"]
        fk.other = MethodType(Robot.fk, self)
        jacobian.other = MethodType(Robot.jacobian, self)

    def _derived(self, theta: np.ndarray) -> Robot:
        """A Robot on the same compiled module and chain with model vector ``theta``; its
        kernels are bound on first use (``__getattr__``), so deriving costs microseconds.
        Its derived block (the regrouped inertial parameters) is filled here, once."""
        derive = getattr(self._lib, f"{self.prefix}_theta_derive")
        derive(self._ffi.from_buffer("double[]", theta))
        theta.setflags(write=False)
        new = object.__new__(Robot)
        new.chain, new.prefix, new.n = self.chain, self.prefix, self.n
        new._ffi, new._lib, new._theta0 = self._ffi, self._lib, self._theta0
        new._calls, new._theta = self._calls, theta
        return new

    def __getattr__(self, name: str) -> object:
        # Only reached for attributes not set yet: a derived Robot's kernels.
        if name == "_kernels" and "_calls" in self.__dict__:
            self._bind()
            return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # Constructors ---------------------------------------------------------------------------

    @classmethod
    def from_urdf(cls, path: str | Path, tool: str | None = None,
                  locked: Mapping[str, float] | None = None, strict: bool = False) -> Robot:
        """Load a URDF, generating and compiling its kernels on first use (needs sympy).

        The chain runs from the root link to ``tool`` (a link name; ``None``: the deepest
        link; a name that is no link raises :class:`ModelError` listing the links). Movable
        joints off that path (a gripper's fingers, other arms) are locked, at the value in
        ``locked`` (joint name → rad or m), else following the joint they ``<mimic>``, else
        0; path joints named in ``locked`` are locked too and leave the chain. A locked
        joint's links are lumped rigidly into the body they hang from, as Pinocchio's
        ``buildReducedModel`` does; ``robot.chain.locked`` lists every (joint, value).
        Implausible links (and links moving no mass, which make M singular) warn with
        :class:`ModelWarning`, or raise under ``strict``.
        """
        return _compiled(load_urdf(path, tool=tool, locked=locked, strict=strict))

    @classmethod
    def from_dh(cls, path: str | Path, strict: bool = False) -> Robot:
        """Load a DH table (TOML), generating and compiling on first use (needs sympy)."""
        return _compiled(load_dh(path, strict=strict))

    @classmethod
    def from_chain(cls, chain: Chain, strict: bool = False) -> Robot:
        """Validate an in-memory chain, then compile (or fetch from the cache) its kernels."""
        return _compiled(validate_chain(chain, strict=strict))

    # Model data -----------------------------------------------------------------------------

    @property
    def name(self) -> str:
        return self.chain.name

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.chain.joints]

    @property
    def joint_limits(self) -> np.ndarray:
        """(n, 2) position limits [lower, upper], rad (m for prismatic joints)."""
        return np.array([[j.lower, j.upper] for j in self.chain.joints])

    @property
    def velocity_limits(self) -> np.ndarray:
        """(n,) speed limits, rad/s (m/s); inf where unknown."""
        return np.array([j.velocity_limit for j in self.chain.joints])

    @property
    def effort_limits(self) -> np.ndarray:
        """(n,) torque (force) limits, N·m (N); inf where unknown."""
        return np.array([j.effort_limit for j in self.chain.joints])

    @property
    def gravity_vector(self) -> np.ndarray:
        """(3,) gravity acceleration in the base frame, m/s²."""
        return self._theta[_params.gravity_slice(self.n)].copy()

    # Run-time parameters ---------------------------------------------------------------------

    @property
    def theta(self) -> np.ndarray:
        """The model vector every kernel runs on (read-only, (23n + 15,)): inertial (10n),
        armature, viscous, Coulomb (n each), gravity (3), tool R row-major (9) and p (3),
        then the derived regrouped inertial parameters (10n, filled by the generated
        ``theta_derive``); layout in :mod:`irb140_fast.parameters`. ``chain`` keeps the
        description's values."""
        return self._theta

    @property
    def inertial_parameters(self) -> np.ndarray:
        """(n, 10) per link: m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz (kg, kg·m,
        kg·m²), c and I in the joint frame, I about its origin (Pinocchio's
        ``toDynamicParameters``)."""
        return self._theta[:10 * self.n].reshape(self.n, 10).copy()

    @property
    def friction_parameters(self) -> np.ndarray:
        """(n, 3) per joint: armature (kg·m² | kg), viscous (N·m·s/rad | N·s/m), Coulomb
        (N·m | N)."""
        n = self.n
        return self._theta[10 * n:13 * n].reshape(3, n).T.copy()

    @property
    def tool_transform(self) -> np.ndarray:
        """(4, 4) tool frame in the last joint's frame (m)."""
        return _tool_matrix(self._theta, self.n)

    def parameter_vector(self) -> np.ndarray:
        """(13n,) inertial_parameters.ravel(), then armature, viscous, Coulomb (n each): the
        vector the regressor is linear in (``regressor(q, qd, qdd) @ parameter_vector()``
        is ``inverse_dynamics(q, qd, qdd)``)."""
        return self._theta[:13 * self.n].copy()

    def with_parameters(self, inertial: np.ndarray | None = None,
                        friction: np.ndarray | None = None, validate: bool = True) -> Robot:
        """This robot with other link inertias (n, 10) and/or friction (n, 3) (layouts of
        ``inertial_parameters`` / ``friction_parameters``); None keeps the current ones.

        Shares the compiled code (no compiler runs). Raises ValueError naming the joint for
        a wrong shape, NaN or inf, a negative mass or friction coefficient, or a link whose
        pseudo-inertia is not positive semi-definite (no mass distribution has it). With
        ``validate=False`` (an unconstrained identified model, used for inverse dynamics)
        the physical checks only warn (:class:`ModelWarning` naming the joints).
        """
        n, names = self.n, self.joint_names
        theta = self._theta.copy()
        if inertial is not None:
            theta[:10 * n] = _params.check_inertial(inertial, names, validate).ravel()
        if friction is not None:
            theta[10 * n:13 * n] = _params.check_friction(friction, names, validate).T.ravel()
        return self._derived(theta)

    def with_payload(self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0),
                     inertia: ArrayLike | None = None) -> Robot:
        """This robot carrying a rigid payload fixed to the tool frame: ``mass`` kg, centre
        of mass ``com`` (3,) m in tool axes, ``inertia`` (3, 3) kg·m² about that centre in
        tool axes (None: a point mass). Lumped into the last link; no compiler runs."""
        extra = _params.payload_parameters(mass, com, inertia, self.tool_transform)
        inertial = self.inertial_parameters
        inertial[-1] += extra
        return self.with_parameters(inertial=inertial)

    def with_tool(self, T: np.ndarray) -> Robot:
        """This robot with tool frame ``T`` (4, 4, rigid) given in the last joint's frame;
        fk, fk_all, jacobian, jdot_qdot and ik use it, dynamics do not change (a tool's
        mass is a payload: ``with_payload``). No compiler runs."""
        a = _params.rigid_transform(T, "T")
        theta = self._theta.copy()
        theta[_params.tool_slice(self.n)] = np.concatenate([a[:3, :3].ravel(), a[:3, 3]])
        return self._derived(theta)

    @property
    def c_library(self) -> CLibrary:
        """(ffi, lib, prefix) of the compiled kernels; read-only. Calls through it skip the
        argument checks of the methods: buffers must be float64, contiguous, of the sizes
        the generated header documents."""
        return CLibrary(self._ffi, self._lib, self.prefix)

    @property
    def model_table(self) -> int:
        """Address of the C ``irbf_model`` table (for C code that runs this robot)."""
        table = getattr(self._lib, f"{self.prefix}_model")()
        return int(self._ffi.cast("uintptr_t", table))

    def random_configuration(self, count: int | None = None,
                             rng: np.random.Generator | None = None) -> np.ndarray:
        """Uniform joint positions within limits (±π for unbounded joints): (n,) or (N, n)."""
        rng = np.random.default_rng() if rng is None else rng
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng: expected a numpy Generator, got {type(rng).__name__}")
        lim = np.clip(self.joint_limits, -np.pi, np.pi)
        shape = (self.n,) if count is None else (as_integer(count, "count", 0), self.n)
        return rng.uniform(lim[:, 0], lim[:, 1], size=shape)

    # Kernels ---------------------------------------------------------------------------------

    @property
    def frames(self) -> list[str]:
        """Names ``fk``/``jacobian`` take as ``frame``: every link and joint of the
        description (merged and locked ones too), and ``"tool"``."""
        return self._named().names()

    def frame(self, name: str) -> Frame:
        """The named frame: the joint frame it moves with (``body``, -1: base) and its fixed
        transform there. ValueError listing :attr:`frames` for an unknown name."""
        return self._named().get(name)

    def _named(self) -> NamedFrames:
        # built on first use and kept (in __dict__: robots derived without __init__ too)
        named = self.__dict__.get("_named_frames")
        if named is None:
            named = self.__dict__["_named_frames"] = NamedFrames(self.chain)
        return named

    def fk(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """Pose of ``frame`` (default: the tool) in the base frame: q (n,) → (4, 4);
        (N, n) → (N, 4, 4). m. ``frame`` is one of :attr:`frames`."""
        if frame is None:
            return self._kernels["fk"](q)
        named = self._named()
        f = named.get(frame)
        return self._kernels["fk"](q) if f.kind == "tool" else named.pose(self.fk_all(q), f)

    def fk_all(self, q: np.ndarray) -> np.ndarray:
        """Every joint frame, then the tool frame: q (n,) → (n+1, 4, 4); batch (N, n+1, 4, 4)."""
        return self._kernels["fk_all"](q)

    def jacobian(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """Geometric Jacobian at ``frame``'s origin (default: the tool), base axes, rows
        (linear; angular): (6, n); batch (N, 6, n). Columns of joints after the frame's
        body are zero (Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian)."""
        if frame is None:
            return self._kernels["jacobian"](q)
        named = self._named()
        f = named.get(frame)
        if f.kind == "tool":
            return self._kernels["jacobian"](q)
        return named.jacobian(self.fk_all(q), f)

    def jdot_qdot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Tool acceleration bias J̇(q, q̇) q̇ (linear m/s²; angular rad/s²): (6,)."""
        return self._kernels["jdot_qdot"](q, qd)

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques M qdd + C qd + G + friction (RNEA): (n,) N·m."""
        return self._kernels["rnea"](q, qd, qdd)

    rnea = inverse_dynamics

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q), armature included (CRBA): (n, n) kg·m²."""
        return self._kernels["mass_matrix"](q)

    crba = mass_matrix

    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, qd) with dM/dt − 2C skew-symmetric: (n, n) N·m·s."""
        return self._kernels["coriolis"](q, qd)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity torques G(q): (n,) N·m."""
        return self._kernels["gravity"](q)

    def nonlinear_effects(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + G(q), friction excluded: (n,) N·m."""
        return self._kernels["nle"](q, qd)

    nle = nonlinear_effects

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations solving M qdd = tau − C qd − G − friction: (n,) rad/s².

        One C kernel: RNEA for the bias, CRBA for M, an LDLᵀ solve (``aba`` is an alias)."""
        return self._kernels["forward_dynamics"](q, qd, tau)

    #: Alias kept for Pinocchio's name. The kernel is NOT the articulated-body algorithm:
    #: it is RNEA (for C q̇ + G + friction) + CRBA (M) + an LDLᵀ solve, O(n³), exact.
    aba = forward_dynamics

    def regressor(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torque regressor Y (n, 13n), batch (N, n, 13n): Y @ parameter_vector() ==
        inverse_dynamics(q, qd, qdd). Columns in parameter_vector()'s order (the first 10n
        are Pinocchio's ``computeJointTorqueRegressor``)."""
        return self._kernels["regressor"](q, qd, qdd)

    def regressor_base(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Base regressor Y_b (n, b), batch (N, n, b): the regressor's columns
        ``base_columns``, computed alone (generated C). With β = B π
        (``irb.identify.base_parameters``), Y_b @ β == inverse_dynamics(q, qd, qdd)."""
        return self._kernels["regressor_base"](q, qd, qdd)

    @property
    def base_columns(self) -> np.ndarray:
        """(b,) indices into parameter_vector() of the base regressor's columns (chosen
        when the code was generated, with the description's gravity)."""
        return np.array(list(getattr(self._lib, f"{self.prefix}_base_columns")), dtype=int)

    @property
    def kernel_sizes(self) -> dict[str, int]:
        """Robot-dependent kernel dimensions: ``{"n_base": b}`` (codegen.spec)."""
        return {"n_base": int(getattr(self._lib, f"{self.prefix.upper()}_NBASE"))}

    # Derivatives of the dynamics -------------------------------------------------------------

    def rnea_derivatives(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        """Partial derivatives of ``inverse_dynamics``: (∂τ/∂q, ∂τ/∂q̇), each (n, n), batch
        (N, n, n); element [i, j] is ∂τ_i/∂x_j (Pinocchio's ``dtau_dq``, ``dtau_dv``).
        N·m/rad and N·m·s/rad (N/m, N·s/m for prismatic joints).

        Viscous friction is included (its coefficient on the diagonal of ∂τ/∂q̇); Coulomb
        friction c·sign(q̇) has zero derivative away from q̇ = 0, where it is not
        differentiable, and contributes nothing. ∂τ/∂q̈ is ``mass_matrix(q)`` (armature
        included). Views of one (2, n, n) array (``rnea_derivatives_stacked``)."""
        d = self._kernels["rnea_derivatives"](q, qd, qdd)
        return d[..., 0, :, :], d[..., 1, :, :]

    def rnea_derivatives_stacked(self, q: np.ndarray, qd: np.ndarray,
                                 qdd: np.ndarray) -> np.ndarray:
        """``rnea_derivatives`` as one array (2, n, n), batch (N, 2, n, n): [0] ∂τ/∂q,
        [1] ∂τ/∂q̇ (one C call, no tuple)."""
        return self._kernels["rnea_derivatives"](q, qd, qdd)

    def forward_dynamics_derivatives(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray
                                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Partial derivatives of ``forward_dynamics``: (∂q̈/∂q, ∂q̈/∂q̇, M⁻¹ = ∂q̈/∂τ), each
        (n, n), batch (N, n, n); element [i, j] is ∂q̈_i/∂x_j (Pinocchio's ``ddq_dq``,
        ``ddq_dv``, ``Minv``). 1/s², 1/s, 1/(kg·m²).

        ∂q̈/∂x = −M⁻¹ ∂τ/∂x at q̈ = FD(q, q̇, τ), in one C kernel (M⁻¹ from the LDLᵀ factors
        of M). Viscous friction and armature are included; Coulomb friction's sign has zero
        derivative away from q̇ = 0 (see ``rnea_derivatives``). Views of one (3, n, n)
        array (``forward_dynamics_derivatives_stacked``)."""
        d = self._kernels["forward_dynamics_derivatives"](q, qd, tau)
        return d[..., 0, :, :], d[..., 1, :, :], d[..., 2, :, :]

    def forward_dynamics_derivatives_stacked(self, q: np.ndarray, qd: np.ndarray,
                                             tau: np.ndarray) -> np.ndarray:
        """``forward_dynamics_derivatives`` as one array (3, n, n), batch (N, 3, n, n):
        [0] ∂q̈/∂q, [1] ∂q̈/∂q̇, [2] M⁻¹ (one C call, no tuple)."""
        return self._kernels["forward_dynamics_derivatives"](q, qd, tau)

    def linearize(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Linearisation of ẋ = f(x, τ), x = (q, q̇), at (q, q̇, τ): ẋ ≈ f + A δx + B δτ with
        A = [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]] (2n, 2n) and B = [[0], [M⁻¹]] (2n, n); batch
        (N, 2n, 2n), (N, 2n, n). From ``forward_dynamics_derivatives`` (same friction
        rules: Coulomb's sign contributes nothing)."""
        d = self._kernels["forward_dynamics_derivatives"](q, qd, tau)
        n = self.n
        lead = d.shape[:-3]
        A = np.zeros(lead + (2 * n, 2 * n))
        B = np.zeros(lead + (2 * n, n))
        A[..., :n, n:] = np.eye(n)
        A[..., n:, :n] = d[..., 0, :, :]
        A[..., n:, n:] = d[..., 1, :, :]
        B[..., n:, :] = d[..., 2, :, :]
        return A, B

    # Inverse kinematics and Jacobian tools (bodies in kinematics/) ----------------------

    def ik(self, T: np.ndarray, seed: np.ndarray | None = None, all: bool = False,
           method: str = "auto", errors: str = "raise", rest: np.ndarray | None = None,
           options: NumericalOptions | None = None
           ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Inverse kinematics: the solution nearest ``seed`` (default 0), rad (m).

        T (4, 4) → (n,); (N, 4, 4) → (N, n). ``method="auto"`` uses the generated closed
        form where the chain has one (OPW or UR class), else the numerical solver in C
        (Levenberg–Marquardt with restarts; ``rest``: posture of redundant arms; ``options``:
        :class:`irb140_fast.ik.NumericalOptions`); "closed_form" or "numerical" force one.
        With ``all=True`` (closed form): every valid solution (k, n), nearest the seed first,
        including the extra whole turns of joints with a range over 2π; for a batch
        ``(q, counts)``: q (N, k_max, n) NaN-padded, counts (N,). A pose without a solution
        raises :class:`irb140_fast.ik.IKError` (``err.result``: every pose's status and the
        solutions found), or with ``errors="nan"`` gets a NaN row. ``method="closed_form"``
        on a robot outside the class raises :class:`irb140_fast.ik.IKUnavailableError`.
        Rules (branches, wrist singularity): :mod:`irb140_fast.ik`.
        """
        return ik.ik(self, T, seed=seed, all=all, method=method, errors=errors, rest=rest,
                     options=options)

    def ik_info(self, T: np.ndarray, seed: np.ndarray | None = None, method: str = "auto",
                rest: np.ndarray | None = None,
                options: NumericalOptions | None = None) -> IKResult:
        """:meth:`ik` with its report: an :class:`irb140_fast.ik.IKResult` (q, status,
        position and rotation residuals, iterations, the method that answered); never
        raises for a pose without a solution (its q row is NaN)."""
        return ik.ik_info(self, T, seed=seed, method=method, rest=rest, options=options)

    def manipulability(self, q: np.ndarray) -> np.ndarray | float:
        """Yoshikawa's sqrt(det(J Jᵀ)): q (n,) → float, (N, n) → (N,); 0 at a singularity."""
        return differential.manipulability(self, q)

    def dls_step(self, q: np.ndarray, T_des: np.ndarray, dt: float,
                 twist: np.ndarray | None = None, gain: float = 10.0,
                 damping: float = 0.05) -> np.ndarray:
        """One damped-least-squares resolved-rate step toward pose T_des: next q (n,).

        q + dt · Jᵀ (J Jᵀ + λ² I)⁻¹ (twist + gain · pose error); λ grows from 0 to
        ``damping`` near singularities (:func:`irb140_fast.cartesian.dls_velocity`).
        """
        return differential.resolved_rate_step(self, q, T_des, dt, twist=twist, gain=gain,
                                               damping=damping)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n={self.n}, prefix={self.prefix!r})"


def _why_not_finite(chain: Chain) -> str:
    """Why a kernel gave a non-finite result for a finite state (for its error)."""
    idle = immobile_joints(chain)
    if not idle:
        return "the state overflows (or the mass matrix is singular at this state)"
    joints = [chain.joints[k] for k in idle]
    return (f"the mass matrix is singular: links {', '.join(j.link for j in joints)} "
            f"(moved by joints {', '.join(j.name for j in joints)}) have no mass or "
            "inertia; add <inertial> masses to the description")


def IRB140() -> Robot:
    """The ABB IRB 140 from the packaged URDF, on the prebuilt extension (ABB joint angles)."""
    module = importlib.import_module("irb140_fast._irb140")
    return Robot(load_urdf(DEFAULT_URDF, tool="tool0"), module, DEFAULT_PREFIX)


def _tool_matrix(theta: np.ndarray, n: int) -> np.ndarray:
    t = theta[_params.tool_slice(n)]
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = t[:9].reshape(3, 3), t[9:]
    return out


def _compiled(chain: Chain) -> Robot:
    module, prefix = compiled_module(chain)
    return Robot(chain, module, prefix)
