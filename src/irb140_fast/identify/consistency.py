"""Physical consistency of link parameters: the pseudo-inertia and its log-Cholesky chart.

A link's 10 parameters (m, h = m·c, I about the frame origin) are physically consistent
(some mass density produces them) iff its 4x4 pseudo-inertia
    J = [[Σ, h], [hᵀ, m]],  Σ = ½ tr(I)·1 − I
is positive semi-definite (Wensing, Kim & Slotine 2017); PD for a density of full support.
Every PD J is U Uᵀ for exactly one upper-triangular U with positive diagonal; the log-Cholesky
coordinates θ = (α, d₁, d₂, d₃, s₁₂, s₂₃, s₁₃, t₁, t₂, t₃) of Rucker & Wensing (2022),
    U = e^α [[e^d₁, s₁₂, s₁₃, t₁], [0, e^d₂, s₂₃, t₂], [0, 0, e^d₃, t₃], [0, 0, 0, 1]],
map all of R¹⁰ onto the PD cone, so an unconstrained solver stays consistent.
"""

from __future__ import annotations

import numpy as np

_EXCHANGE = np.eye(4)[::-1]


def inertia_about_origin(params10: np.ndarray) -> np.ndarray:
    """The (3, 3) inertia about the frame origin of 10 link parameters, kg·m²."""
    p = np.asarray(params10, dtype=float)
    return np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])


def pseudo_inertia(params10: np.ndarray) -> np.ndarray:
    """The (4, 4) pseudo-inertia J of 10 link parameters (m, mc, Ixx, Ixy, Iyy, Ixz, Iyz, Izz).

    Raises:
        ValueError: when ``params10`` does not have 10 entries.
    """
    p = np.asarray(params10, dtype=float)
    if p.shape != (10,):
        raise ValueError(f"params10: expected shape (10,) (m, m·c, I), got {p.shape}")
    inertia = inertia_about_origin(p)
    j = np.empty((4, 4))
    j[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    j[:3, 3] = j[3, :3] = p[1:4]
    j[3, 3] = p[0]
    return j


def params_from_pseudo_inertia(j: np.ndarray) -> np.ndarray:
    """The 10 link parameters of a (4, 4) pseudo-inertia (inverse of :func:`pseudo_inertia`)."""
    sigma = j[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array([j[3, 3], *j[:3, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1],
                     inertia[0, 2], inertia[1, 2], inertia[2, 2]])


def is_physically_consistent(params10: np.ndarray, tol: float = 0.0) -> bool:
    """True when the link's pseudo-inertia is positive definite (smallest eigenvalue > tol·
    its largest; tol = 0: strictly positive)."""
    eig = np.linalg.eigvalsh(pseudo_inertia(params10))
    return bool(eig[0] > tol * max(eig[-1], 0.0)) and eig[-1] > 0


def inconsistent_links(inertial: np.ndarray) -> list[int]:
    """Indices (from 0) of the links of an (n, 10) array that are not physically consistent."""
    return [i for i, p in enumerate(np.asarray(inertial, dtype=float).reshape(-1, 10))
            if not is_physically_consistent(p)]


def log_cholesky_to_params(theta: np.ndarray) -> np.ndarray:
    """10 link parameters of log-Cholesky coordinates θ (10,): always consistent."""
    a, d1, d2, d3, s12, s23, s13, t1, t2, t3 = np.asarray(theta, dtype=float)
    u = np.exp(a) * np.array([[np.exp(d1), s12, s13, t1], [0.0, np.exp(d2), s23, t2],
                              [0.0, 0.0, np.exp(d3), t3], [0.0, 0.0, 0.0, 1.0]])
    return params_from_pseudo_inertia(u @ u.T)


def params_to_log_cholesky(params10: np.ndarray, floor: float = 1e-9) -> np.ndarray:
    """Log-Cholesky coordinates of the nearest PD pseudo-inertia (eigenvalues raised to at
    least ``floor``·the largest; the identity chart for a consistent link): (10,)."""
    j = pseudo_inertia(params10)
    eig, vec = np.linalg.eigh(j)
    top = max(eig[-1], 1e-12)
    j = (vec * np.maximum(eig, floor * top)) @ vec.T
    # J = U Uᵀ, U upper triangular  <=>  E J E = L Lᵀ with L = E U E lower triangular
    u = _EXCHANGE @ np.linalg.cholesky(_EXCHANGE @ j @ _EXCHANGE) @ _EXCHANGE
    scale = u[3, 3]
    v = u / scale
    return np.array([np.log(scale), np.log(v[0, 0]), np.log(v[1, 1]), np.log(v[2, 2]),
                     v[0, 1], v[1, 2], v[0, 2], v[0, 3], v[1, 3], v[2, 3]])


# position in U of each off-diagonal coordinate s12, s23, s13, t1, t2, t3
_OFF_DIAGONAL = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


def log_cholesky_jacobian(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Link parameters of θ (10,) and their Jacobian ∂params/∂θ (10, 10), analytically:
    dJ = dU Uᵀ + U dUᵀ and params is linear in J."""
    a, d1, d2, d3, s12, s23, s13, t1, t2, t3 = np.asarray(theta, dtype=float)
    ea = np.exp(a)
    u = ea * np.array([[np.exp(d1), s12, s13, t1], [0.0, np.exp(d2), s23, t2],
                       [0.0, 0.0, np.exp(d3), t3], [0.0, 0.0, 0.0, 1.0]])
    du = np.zeros((10, 4, 4))
    du[0] = u
    for k in range(3):
        du[1 + k, k, k] = u[k, k]
    for k, (i, j) in enumerate(_OFF_DIAGONAL):
        du[4 + k, i, j] = ea
    jac = np.empty((10, 10))
    for k in range(10):
        dj = du[k] @ u.T
        jac[:, k] = params_from_pseudo_inertia(dj + dj.T)
    return params_from_pseudo_inertia(u @ u.T), jac
