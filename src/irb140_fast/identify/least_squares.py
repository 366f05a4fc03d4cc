"""Least-squares identification of the base parameters, and a full parameter set behind them.

Ordinary least squares on the stacked base regressor, then (``weighted``) Gautier's weighted
least squares: each joint's rows divided by that joint's noise standard deviation estimated
from the first pass's residuals, σ_j² = ‖ρ_j‖² / (N − b).

``consistent=True`` fits the full standard parameters instead, every link kept physically
consistent through the log-Cholesky chart (see :mod:`.consistency`) and friction kept
non-negative as squares, with ``scipy.optimize.least_squares``; a small penalty towards the
nominal parameters picks the unidentifiable directions. We use this smooth unconstrained
chart rather than a semidefinite program (Wensing et al.'s LMI form) because it needs only
scipy, which the study extra already brings; an SDP would add a solver dependency (cvxpy +
an SDP backend) for one optional feature.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from ..errors import ModelWarning
from .base import BaseParameters, base_parameters
from .consistency import inconsistent_links, log_cholesky_jacobian, params_to_log_cholesky
from .parameters import RegressorRobot

#: Smallest pseudo-inertia eigenvalue, relative to the largest, of the regularisation prior.
PD_FLOOR = 1e-4
MAX_EVALUATIONS = 300
#: Friction coefficients start at least here (θ = √f: a zero start would have zero gradient).
FRICTION_FLOOR = 1e-6


@dataclass(frozen=True)
class Identification:
    """The result of :func:`least_squares`.

    Attributes:
        base: (b,) estimated base parameters β.
        std: (b,) their standard deviations (from the residual noise estimate).
        residual_rms: (n,) RMS torque residual per joint on the data, N·m (N).
        parameters: (13n,) standard parameters π with B π = base (closest to the nominal
            ones; physically consistent when ``consistent``).
        noise_std: (n,) per-joint noise standard deviation estimated from the residuals.
        base_parameters: the :class:`BaseParameters` used.
        robot: ``robot.with_parameters(..., validate=False)`` carrying ``parameters`` (a
            compiled Robot sharing the nominal one's code); ``None`` for a robot-like
            object without ``with_parameters``.
        consistent: whether ``parameters`` were constrained to be physically consistent.
    """

    base: np.ndarray
    std: np.ndarray
    residual_rms: np.ndarray
    parameters: np.ndarray
    noise_std: np.ndarray
    base_parameters: BaseParameters
    robot: object
    consistent: bool

    def predict(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Torques of the identified model: (N, n) for (N, n) states."""
        y = self.base_parameters.regressor(np.atleast_2d(q), np.atleast_2d(qd),
                                           np.atleast_2d(qdd))
        return y @ self.base


def least_squares(robot: RegressorRobot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                  tau: np.ndarray, weighted: bool = True, consistent: bool = False,
                  base: BaseParameters | None = None,
                  regularization: float = 1e-3) -> Identification:
    """Identify ``robot``'s parameters from N states and the torques measured at them.

    Args:
        robot: the nominal robot (structure, limits, nominal parameters).
        q, qd, qdd: (N, n) joint positions rad, velocities rad/s, accelerations rad/s².
        tau: (N, n) joint torques, N·m (N for prismatic joints).
        weighted: Gautier's weighted least squares (per-joint noise from a first OLS pass).
        consistent: fit physically consistent full parameters (log-Cholesky, scipy).
        base: base parameters to use (default: ``base_parameters(robot)``).
        regularization: weight of the pull towards the nominal parameters (``consistent``
            only), relative to one whitened torque residual.

    Raises:
        ValueError: on wrong shapes, non-finite data, or fewer equations than unknowns.
    """
    q, qd, qdd, tau = _check_data(robot.n, q, qd, qdd, tau)
    base = base_parameters(robot) if base is None else base
    y = base.regressor(q, qd, qdd)
    return fit(robot, base, y, tau, weighted=weighted, consistent=consistent,
               regularization=regularization)


def fit(robot: RegressorRobot, base: BaseParameters, y: np.ndarray, tau: np.ndarray,
        weighted: bool = True, consistent: bool = False, regularization: float = 1e-3,
        correlation: np.ndarray | None = None) -> Identification:
    """:func:`least_squares` on a given base regressor: ``y`` (N, n, b) and ``tau`` (N, n),
    e.g. both low-pass filtered and decimated (:func:`.measurements.from_measurements`).

    ``correlation`` (L,) is the noise autocorrelation at lags 0, 1, …, L−1 samples relative
    to lag 0 (None: white noise). Filtered samples are correlated, and a white-noise
    covariance would then report standard deviations several times too small; with it the
    covariance is the sandwich (AᵀA)⁻¹ Aᵀ R A (AᵀA)⁻¹ of the whitened rows A.
    """
    n, b = robot.n, base.count
    y = np.asarray(y, dtype=float)
    tau = np.asarray(tau, dtype=float)
    count = y.shape[0]
    if y.shape != (count, n, b) or tau.shape != (count, n):
        raise ValueError(f"y, tau: expected shapes (N, {n}, {b}) and (N, {n}), got "
                         f"{y.shape} and {tau.shape}")
    if count <= b:
        raise ValueError(f"data: {count} states for {b} base parameters; expected more "
                         "states than base parameters")
    y2, t = y.reshape(count * n, b), tau.ravel()
    rho = np.ones(1) if correlation is None else np.asarray(correlation, dtype=float)
    beta, sigma = _weighted_fit(y2, t, n, count, b, weighted)
    std = np.sqrt(np.diag(_covariance(y / sigma[None, :, None], rho)))
    rows = np.tile(1.0 / sigma, count)
    nominal = np.asarray(robot.parameter_vector(), dtype=float)
    if consistent:
        start = nominal + np.linalg.pinv(base.matrix) @ (beta - base(nominal))
        pi = _consistent_fit(base, y2 * rows[:, None], t * rows, nominal, start,
                             regularization)
        beta = base(pi)
    else:
        pi = nominal + np.linalg.pinv(base.matrix) @ (beta - base(nominal))
    residual = (t - y2 @ beta).reshape(count, n)
    return Identification(beta, std, np.sqrt(np.mean(residual ** 2, axis=0)), pi, sigma,
                          base, _robot_with(robot, pi), consistent)


def _covariance(a: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Covariance of the LS estimate on whitened rows ``a`` (N, n, b) whose noise (unit
    variance) has autocorrelation ``rho`` along N: (AᵀA)⁻¹ (Σ_m ρ_m Σ_j A_jᵀ S_m A_j) (AᵀA)⁻¹,
    S_m the shift by m samples (both ways)."""
    count, _, b = a.shape
    flat = a.reshape(-1, b)
    inv = np.linalg.pinv(flat.T @ flat)
    if rho.size == 1:
        return inv
    middle = rho[0] * (flat.T @ flat)
    for m in range(1, min(rho.size, count)):
        cross = np.einsum("kjb,kjc->bc", a[:-m], a[m:])
        middle += rho[m] * (cross + cross.T)
    return inv @ middle @ inv


def _check_data(n: int, *arrays: np.ndarray) -> list[np.ndarray]:
    out = []
    for name, a in zip(("q", "qd", "qdd", "tau"), arrays, strict=True):
        a = np.atleast_2d(np.asarray(a, dtype=float))
        if a.ndim != 2 or a.shape[1] != n:
            raise ValueError(f"{name}: expected shape (N, {n}), got {np.shape(a)}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: contains NaN or inf (rows "
                             f"{np.flatnonzero(~np.isfinite(a).all(axis=1))[:5].tolist()}...)")
        out.append(a)
    if len({a.shape[0] for a in out}) != 1:
        raise ValueError(f"q, qd, qdd, tau: expected the same number of rows, got "
                         f"{[a.shape[0] for a in out]}")
    return out


def _weighted_fit(y: np.ndarray, t: np.ndarray, n: int, count: int, b: int,
                  weighted: bool) -> tuple[np.ndarray, np.ndarray]:
    """β and the per-joint noise σ (n,): OLS, then rows scaled by 1/σ_j (Gautier)."""
    beta = np.linalg.lstsq(y, t, rcond=None)[0]
    resid = (t - y @ beta).reshape(count, n)
    if not weighted:
        pooled = np.sqrt(np.sum(resid ** 2) / (count * n - b))
        return beta, np.full(n, max(pooled, np.finfo(float).tiny))
    sigma = np.sqrt(np.sum(resid ** 2, axis=0) / (count - b))
    # a noise-free joint would get infinite weight: floor at a tiny fraction of the largest
    sigma = np.maximum(sigma, 1e-12 * max(sigma.max(), np.finfo(float).tiny))
    rows = np.tile(1.0 / sigma, count)
    beta = np.linalg.lstsq(y * rows[:, None], t * rows, rcond=None)[0]
    return beta, sigma


def _consistent_fit(base: BaseParameters, yw: np.ndarray, tw: np.ndarray,
                    nominal: np.ndarray, start: np.ndarray,
                    regularization: float) -> np.ndarray:
    """Full parameters, every link PD, friction ≥ 0, fitting the whitened data; the search
    starts from ``start`` (the unconstrained estimate) made consistent."""
    n = nominal.size // 13
    # ‖Yw β − tw‖² = ‖R β − Qᵀ tw‖² + const: fit on the b-row triangular factor
    qmat, r = scipy.linalg.qr(yw, mode="economic")
    rhs = qmat.T @ tw
    scale = _parameter_scales(nominal)

    def chart(pi: np.ndarray) -> np.ndarray:
        return np.concatenate([np.ravel([params_to_log_cholesky(p, PD_FLOOR)
                                         for p in pi[:10 * n].reshape(n, 10)]),
                               np.sqrt(np.maximum(pi[10 * n:], FRICTION_FLOOR))])

    def full(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """π(θ) and ∂π/∂θ (block diagonal: one 10x10 block a link, then friction = θ²)."""
        dpi = np.diag(np.concatenate([np.zeros(10 * n), 2.0 * theta[10 * n:]]))
        links = []
        for i, x in enumerate(theta[:10 * n].reshape(n, 10)):
            p, dpi[10 * i:10 * i + 10, 10 * i:10 * i + 10] = log_cholesky_jacobian(x)
            links.append(p)
        return np.concatenate([np.ravel(links), theta[10 * n:] ** 2]), dpi

    # pull towards the nominal link made strictly PD: a semidefinite or inconsistent nominal
    # link would otherwise draw θ off to infinity
    prior = full(chart(nominal))[0]
    fit = np.vstack([r @ base.matrix, np.diag(regularization / scale)])
    target = np.concatenate([rhs, regularization * prior / scale])

    def residual(theta: np.ndarray) -> np.ndarray:
        return fit @ full(theta)[0] - target

    def jacobian(theta: np.ndarray) -> np.ndarray:
        return fit @ full(theta)[1]

    with np.errstate(over="ignore", invalid="ignore"):  # LM's rejected trial steps
        sol = scipy.optimize.least_squares(residual, chart(start), jac=jacobian, method="lm",
                                           x_scale="jac", max_nfev=MAX_EVALUATIONS)
    return full(sol.x)[0]


def _parameter_scales(nominal: np.ndarray) -> np.ndarray:
    """Per-parameter scale for the regularisation: |π₀|, floored at 1 % of the largest
    nominal value of the same kind (so zero nominal values still get a finite scale)."""
    n = nominal.size // 13
    kinds = np.concatenate([np.tile(np.arange(10), n), np.repeat(np.arange(10, 13), n)])
    scale = np.abs(nominal).copy()
    for k in range(13):
        sel = kinds == k
        floor = 1e-2 * np.abs(nominal[sel]).max()
        scale[sel] = np.maximum(scale[sel], floor if floor > 0 else 1e-3)
    return scale


def _robot_with(robot: RegressorRobot, pi: np.ndarray) -> object:
    """``robot.with_parameters`` on π, validation relaxed (an unconstrained estimate need not
    be physical), with one ModelWarning naming the inconsistent links; None if unavailable."""
    make = getattr(robot, "with_parameters", None)
    if make is None:
        return None
    n = robot.n
    bad = inconsistent_links(pi[:10 * n])
    negative = sorted({int(i) % n + 1 for i in np.flatnonzero(pi[10 * n:] < 0)})
    if bad or negative:
        warnings.warn(f"identified parameters are not physically consistent: links "
                      f"{[i + 1 for i in bad]} (pseudo-inertia not positive definite), "
                      f"negative friction or armature on joints {negative}; use "
                      "consistent=True for a physical model", ModelWarning, stacklevel=3)
    with warnings.catch_warnings():  # said above, once, in the identification's words
        warnings.simplefilter("ignore", ModelWarning)
        return make(inertial=pi[:10 * n].reshape(n, 10), friction=pi[10 * n:].reshape(3, n).T,
                    validate=False)
