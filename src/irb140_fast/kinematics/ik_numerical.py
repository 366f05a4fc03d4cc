"""The numerical IK in C (``csrc/ik_numerical.c``) for any chain: calls, options, results.

Levenberg–Marquardt on the pose error with the generated Jacobian, joint limits by
projection, a null-space pull towards a posture for redundant arms, random restarts inside
the limits (deterministic: ``rng_seed``). One C call solves a batch; every pose gets a
status and its residual (:class:`IKResult`). The closed-form dispatch and the errors live in
:mod:`.ik`.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._arrays import as_array, nonfinite_message

if TYPE_CHECKING:
    from .._typing import RobotLike

__all__ = ["CONVERGED", "UNREACHABLE", "JOINT_LIMITS", "NOT_CONVERGED", "STATUS_NAMES",
           "IKResult", "NumericalOptions", "solve"]

CONVERGED, UNREACHABLE, JOINT_LIMITS, NOT_CONVERGED = 0, 1, 2, 3
STATUS_NAMES = {CONVERGED: "solved", UNREACHABLE: "unreachable",
                JOINT_LIMITS: "outside the joint limits", NOT_CONVERGED: "not converged"}


@dataclass(frozen=True)
class NumericalOptions:
    """Settings of the numerical solver (the C defaults).

    tol_position m, tol_rotation rad: convergence (|p* − p| and the angle of R* Rᵀ);
    max_iterations: LM steps per attempt; max_attempts: the seed, then random restarts;
    posture_gain: null-space pull towards ``rest`` per step (redundant arms; 0 off);
    rng_seed: restarts of pose i draw from the stream rng_seed + i.
    """

    tol_position: float = 1e-10
    tol_rotation: float = 1e-10
    max_iterations: int = 60
    max_attempts: int = 200
    posture_gain: float = 0.1
    rng_seed: int = 0

    def __post_init__(self) -> None:
        for name in ("tol_position", "tol_rotation"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a finite number > 0, got {v!r}")
        for name in ("max_iterations", "max_attempts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v < 2**31:
                raise ValueError(f"{name}: expected an integer >= 1, got {v!r}")
        g = self.posture_gain
        if not (isinstance(g, (int, float)) and np.isfinite(g) and g >= 0):
            raise ValueError(f"posture_gain: expected a finite number >= 0, got {g!r}")
        r = self.rng_seed
        if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or not 0 <= r < 2**64:
            raise ValueError(f"rng_seed: expected an integer in [0, 2**64), got {r!r}")


@dataclass(frozen=True)
class IKResult:
    """Answer of :meth:`Robot.ik_info` for N poses (one pose: N = 1, arrays keep the axis).

    q (N, n) rad (NaN rows where no solution); status (N,) int: CONVERGED (0), UNREACHABLE
    (1), JOINT_LIMITS (2, closed form), NOT_CONVERGED (3, numerical); position_error (N,)
    m and rotation_error (N,) rad of FK(q) against the target (NaN without a solution);
    iterations (N,) LM steps (0 for the closed form); method "closed_form" or "numerical";
    best (N, n): the numerical solver's best attempt even where it failed (= q where solved).
    """

    q: np.ndarray
    status: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    iterations: np.ndarray
    method: str
    best: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool: the pose was solved."""
        return self.status == CONVERGED

    def summary(self) -> str:
        """'k of N solved' and the counts of each failure."""
        counts = {STATUS_NAMES[int(s)]: int(c) for s, c in
                  zip(*np.unique(self.status, return_counts=True)) if s != CONVERGED}
        rest = "".join(f", {c} {name}" for name, c in counts.items())
        return f"{int(self.ok.sum())} of {len(self.status)} poses solved ({self.method}){rest}"


class _Numerical:
    """The C entry points of one robot's module and its fixed arguments."""

    def __init__(self, robot: RobotLike, theta: np.ndarray) -> None:
        c = robot.c_library
        self.ffi, self.lib = c.ffi, c.lib
        self.model = getattr(c.lib, f"{c.prefix}_model")()
        self.theta = np.ascontiguousarray(theta, dtype=float)
        lim = robot.joint_limits
        self.lower = np.ascontiguousarray(lim[:, 0])
        self.upper = np.ascontiguousarray(lim[:, 1])
        self.n = robot.n
        self.fixed = [self.d(self.theta), self.d(self.lower), self.d(self.upper)]
        self.default = self.options(_DEFAULT)

    def d(self, a: np.ndarray) -> object:
        return self.ffi.from_buffer("double[]", a)

    def options(self, o: NumericalOptions) -> object:
        c = self.ffi.new("irbf_ikn_options*")
        c.tol_position, c.tol_rotation = o.tol_position, o.tol_rotation
        c.max_iterations, c.max_attempts = int(o.max_iterations), int(o.max_attempts)
        c.posture_gain, c.rng_seed = o.posture_gain, int(o.rng_seed)
        return c


_DEFAULT = NumericalOptions()
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _numerical(robot: RobotLike, theta: np.ndarray) -> _Numerical:
    s = _CACHE.get(robot)
    if s is None:
        s = _CACHE[robot] = _Numerical(robot, theta)
    return s


def solve(robot: RobotLike, theta: np.ndarray, T: np.ndarray, seeds: np.ndarray,
          rest: object = None, options: NumericalOptions | None = None,
          track: bool = False) -> IKResult:
    """Numerical IK of poses T (N, 4, 4) (checked rigid) from seeds (N, n) (or (n,) with
    ``track``: row i then starts from row i−1's answer), in one C call. ``theta``, the
    robot's model vector, is bound to the robot on its first call (a Robot is immutable)."""
    s = _numerical(robot, theta)
    if options is not None and not isinstance(options, NumericalOptions):
        raise TypeError(f"options: expected NumericalOptions, got {type(options).__name__}")
    rest_a = None if rest is None else _rest(rest, s.n)
    count = T.shape[0]
    q = np.empty((count, s.n))
    status = np.empty(count, dtype=np.intc)
    residual = np.empty((count, 2))
    iterations = np.zeros(count, dtype=np.intc)
    if count:
        seeds = np.ascontiguousarray(seeds, dtype=float)
        rc = s.lib.irbf_ikn_solve_batch(
            count, s.model, *s.fixed, s.default if options is None else s.options(options),
            s.d(T), s.d(seeds), int(track), s.ffi.NULL if rest_a is None else s.d(rest_a),
            s.d(q), s.ffi.from_buffer("int[]", status), s.d(residual),
            s.ffi.from_buffer("int[]", iterations))
        if rc:  # inputs were checked here: only the model itself can be refused
            raise ValueError(f"numerical IK refused row {rc - 1} of robot {robot.name!r} "
                             "(joint limits with lower > upper, or n > 16)")
    ok = status == CONVERGED
    answer = np.where(ok[:, None], q, np.nan)
    return IKResult(answer, status.astype(int), residual[:, 0], residual[:, 1],
                    iterations.astype(int), "numerical", q)


def _rest(rest: object, n: int) -> np.ndarray:
    a = as_array(rest, "rest", (n,))
    if a.ndim != 1:
        raise ValueError(f"rest: expected one posture of shape ({n},), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(nonfinite_message("rest", a, (n,)))
    return a
