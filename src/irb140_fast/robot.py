"""The Robot API: a chain plus its compiled kernels.

``Robot`` is the constant model (Pinocchio's Model); results are returned as fresh arrays, so
no call has hidden state. ``IRB140()`` uses the extension built by ``pip install``; robots
from other descriptions are generated and compiled on first use (see ``_cache``).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np

from ._arrays import KernelCall, as_integer, fast_kernel
from ._cache import compiled_module
from .description import load_dh, load_urdf
from .description.default import DATA, DEFAULT_PREFIX, DEFAULT_URDF  # noqa: F401 (DATA re-exported)
from .kinematics import differential, ik
from .model import Chain, validate_chain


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
        k = self._kernel
        self._fk = k("fk", ("q",), (4, 4))
        self._fk_all = k("fk_all", ("q",), (n + 1, 4, 4))
        self._jacobian = k("jacobian", ("q",), (6, n))
        self._jdot_qdot = k("jdot_qdot", ("q", "qd"), (6,))
        self._rnea = k("rnea", ("q", "qd", "qdd"), (n,))
        self._mass = k("mass_matrix", ("q",), (n, n))
        self._coriolis = k("coriolis", ("q", "qd"), (n, n))
        self._gravity = k("gravity", ("q",), (n,))
        self._nle = k("nle", ("q", "qd"), (n,))
        self._fd = k("forward_dynamics", ("q", "qd", "tau"), (n,))
        # The documented methods below are shadowed per instance by the kernel closures
        # themselves: one Python frame less is ~0.1 µs of a ~1.7 µs single-state call.
        for names, call in _FAST_METHODS(self):
            for name in names:
                setattr(self, name, call)

    def _kernel(self, name: str, ins: tuple[str, ...], out: tuple[int, ...]):
        return fast_kernel(KernelCall(self._ffi, self._lib, f"{self.prefix}_{name}", ins,
                                      (self.n,), out))

    # Constructors ---------------------------------------------------------------------------

    @classmethod
    def from_urdf(cls, path: str | Path, tool: str = "tool0", strict: bool = False) -> Robot:
        """Load a URDF, generating and compiling its kernels on first use (needs sympy)."""
        return _compiled(load_urdf(path, tool=tool, strict=strict))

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
        return np.array(self.chain.gravity)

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

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tool-frame pose in the base frame: q (n,) → (4, 4); (N, n) → (N, 4, 4). m."""
        return self._fk(q)

    def fk_all(self, q: np.ndarray) -> np.ndarray:
        """Every joint frame, then the tool frame: q (n,) → (n+1, 4, 4); batch (N, n+1, 4, 4)."""
        return self._fk_all(q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric tool-frame Jacobian, base axes, rows (linear; angular): (6, n)."""
        return self._jacobian(q)

    def jdot_qdot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Tool acceleration bias J̇(q, q̇) q̇ (linear m/s²; angular rad/s²): (6,)."""
        return self._jdot_qdot(q, qd)

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques M qdd + C qd + G + friction (RNEA): (n,) N·m."""
        return self._rnea(q, qd, qdd)

    rnea = inverse_dynamics

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q), armature included (CRBA): (n, n) kg·m²."""
        return self._mass(q)

    crba = mass_matrix

    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, qd) with dM/dt − 2C skew-symmetric: (n, n) N·m·s."""
        return self._coriolis(q, qd)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity torques G(q): (n,) N·m."""
        return self._gravity(q)

    def nonlinear_effects(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + G(q), friction excluded: (n,) N·m."""
        return self._nle(q, qd)

    nle = nonlinear_effects

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations solving M qdd = tau − C qd − G − friction: (n,) rad/s².

        One C kernel: RNEA for the bias, CRBA for M, an LDLᵀ solve (``aba`` is an alias)."""
        return self._fd(q, qd, tau)

    #: Alias kept for Pinocchio's name. The kernel is NOT the articulated-body algorithm:
    #: it is RNEA (for C q̇ + G + friction) + CRBA (M) + an LDLᵀ solve, O(n³), exact.
    aba = forward_dynamics

    # Inverse kinematics and Jacobian tools (bodies in kinematics/) ----------------------

    def ik(self, T: np.ndarray, seed: np.ndarray | None = None, all: bool = False,
           method: str = "auto", errors: str = "raise", rest: np.ndarray | None = None,
           options: ik.NumericalOptions | None = None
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
                options: ik.NumericalOptions | None = None) -> ik.IKResult:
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


def _FAST_METHODS(r: Robot) -> list[tuple[tuple[str, ...], object]]:
    return [(("fk",), r._fk), (("fk_all",), r._fk_all), (("jacobian",), r._jacobian),
            (("jdot_qdot",), r._jdot_qdot), (("inverse_dynamics", "rnea"), r._rnea),
            (("mass_matrix", "crba"), r._mass), (("coriolis",), r._coriolis),
            (("gravity",), r._gravity), (("nonlinear_effects", "nle"), r._nle),
            (("forward_dynamics", "aba"), r._fd)]


def IRB140() -> Robot:
    """The ABB IRB 140 from the packaged URDF, on the prebuilt extension (ABB joint angles)."""
    module = importlib.import_module("irb140_fast._irb140")
    return Robot(load_urdf(DEFAULT_URDF, tool="tool0"), module, DEFAULT_PREFIX)


def _compiled(chain: Chain) -> Robot:
    module, prefix = compiled_module(chain)
    return Robot(chain, module, prefix)
