"""Time-varying LQR along the flat reference: ``lqr_feedback(Q, R)``.

The flat reference (q*, q̇*, q̈*) is a trajectory of the controller's model with the
feedforward torque τ* = M(q*) q̈* + C(q*, q̇*) q̇* + G(q*). About it the error
δx = (q − q*, q̇ − q̇*) obeys, to first order, δẋ = A(t) δx + B(t) δτ with (A, B) the model's
``linearize`` at (q*, q̇*, τ*) (analytic derivatives). At the control period T (the
zero-order hold's) each sample k gets the exact ZOH discretisation
    [[A_k, B_k], [0, I]] = expm(T [[A(t_k), B(t_k)], [0, 0]]),
and a backward Riccati pass from the infinite-horizon solution at the final (rest) state,
    K_k = (R + B_kᵀ P_{k+1} B_k)⁻¹ B_kᵀ P_{k+1} A_k,
    P_k = Q + A_kᵀ P_{k+1} (A_k − B_k K_k),
gives the gains that minimise Σ δx_kᵀ Q δx_k + δτ_kᵀ R δτ_k of the linearised sampled loop.
The simulator applies τ = τ*(t) − K_k δx in C (``IRBF_CTRL_LQR``, the gain of the period in
force; before the reference its first, after it its last, the steady-state gain at rest).

Units: δx in rad and rad/s, δτ in N·m; Q (2n, 2n) in 1/rad², R (n, n) in 1/(N·m)². Example::

    import numpy as np, irb140_fast as irb
    robot, ref = irb.IRB140(), irb.paper_trajectory()
    ctrl = irb.sim.lqr_feedback(np.r_[np.full(6, 1e6), np.full(6, 1e2)], 1.0)
    res = irb.simulate(robot, ref, ctrl, control="zoh", control_rate=1000.0)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._typing import RobotLike
from .controllers import Controller
from .trajectory import Trajectory


def lqr_feedback(Q: ArrayLike, R: ArrayLike, *, model: RobotLike | None = None,
                 gravity: bool = True, name: str = "") -> Controller:
    """Time-varying LQR about the reference (see the module docstring).

    Args:
        Q: state weight on (q − q*, q̇ − q̇*): (2n, 2n) symmetric positive semidefinite, or its
            diagonal (2n,), 1/rad² and s²/rad².
        R: torque weight: (n, n) symmetric positive definite, its diagonal (n,), or a scalar,
            1/(N·m)².
        model: the controller's model (linearised, and the feedforward); None: the plant.
        gravity: include G(q*) in the feedforward (the linearisation always uses the full
            model torque, along which the reference is a trajectory of the model).
        name: label (default "lqr").
    """
    q = np.asarray(Q, dtype=float)
    r = np.asarray(R, dtype=float)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(r))):
        raise ValueError("Q, R: expected finite weights")
    return Controller("lqr", gravity=gravity, model=model, name=name or "lqr",
                      weights=(q, r))


def weight_matrices(ctrl: Controller, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(Q (2n, 2n), R (n, n)) of an "lqr" controller for n joints, checked."""
    assert ctrl.weights is not None  # Controller refuses an lqr without weights
    q, r = ctrl.weights
    q = np.diag(q) if q.ndim == 1 else q
    r = np.full((1, 1), float(r)) * np.eye(n) if r.ndim == 0 else np.diag(r) if r.ndim == 1 \
        else r
    if q.shape != (2 * n, 2 * n) or not np.allclose(q, q.T):
        raise ValueError(f"Q: expected a symmetric ({2 * n}, {2 * n}) matrix or its "
                         f"diagonal ({2 * n},), got shape {ctrl.weights[0].shape}")
    if np.linalg.eigvalsh(q).min() < -1e-12 * max(1.0, np.abs(q).max()):
        raise ValueError("Q: expected a positive semidefinite weight")
    if r.shape != (n, n) or not np.allclose(r, r.T) or np.linalg.eigvalsh(r).min() <= 0:
        raise ValueError(f"R: expected a symmetric positive definite ({n}, {n}) matrix, its "
                         f"diagonal ({n},) or a positive scalar, got {ctrl.weights[1]!r}")
    return q, r


def discretize(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ẋ = A x + B u over ``period`` s: (A_d, B_d),
    batch (N, m, m), (N, m, p) as A, B (the exponential of the augmented matrix, batched)."""
    m, p = A.shape[-1], B.shape[-1]
    aug = np.zeros(A.shape[:-2] + (m + p, m + p))
    aug[..., :m, :m], aug[..., :m, m:] = period * A, period * B
    flow = expm_batch(aug)
    return flow[..., :m, :m], flow[..., :m, m:]


#: Most Taylor terms of expm_batch after scaling to a 1-norm <= 1/2: remainder < 0.5^19 / 19!.
_TAYLOR_TERMS = 18
#: The truncation bound each expm_batch series meets: float64's unit round-off.
_UNIT_ROUNDOFF = 2.0 ** -53


def _taylor_terms(norm: float) -> int:
    """Fewest terms K whose remainder bound ν^(K+1)/(K+1)! · 1/(1 − ν/(K+2)) is below the
    unit round-off, for a scaled 1-norm ν <= 1/2 (at most _TAYLOR_TERMS)."""
    bound = 1.0
    for k in range(1, _TAYLOR_TERMS + 1):
        bound *= norm / (k + 1)  # ν^(k+1) / (k+1)!
        if bound / (1.0 - norm / (k + 2)) <= _UNIT_ROUNDOFF:
            return k
    return _TAYLOR_TERMS


def expm_batch(a: np.ndarray) -> np.ndarray:
    """exp of each square matrix in ``a`` (..., m, m) by scaling and squaring with a Taylor
    series, in batched matrix products (scipy's expm loops over a batch in Python).

    Each matrix is scaled by its own power of two to a 1-norm <= 1/2 (an exact scaling) and
    squared back as often; the series has the terms the largest scaled norm needs to reach
    the unit round-off (small steps need few: a 1 ms step of the arm about 7, not 18)."""
    if a.size == 0:
        return np.broadcast_to(np.eye(a.shape[-1]), a.shape).copy()
    norms = np.abs(a).sum(axis=-2).max(axis=-1)  # (...,) each matrix's 1-norm
    with np.errstate(divide="ignore"):
        squarings = np.where(norms > 0.5, np.ceil(np.log2(np.where(norms > 0.5, norms, 1.0)))
                             + 1, 0).astype(int)
    x = a / np.ldexp(1.0, squarings)[..., None, None]
    out = np.broadcast_to(np.eye(a.shape[-1]), a.shape).copy()
    term, product = out.copy(), np.empty_like(out)
    for k in range(1, _taylor_terms(float((norms / np.ldexp(1.0, squarings)).max())) + 1):
        np.matmul(term, x, out=product)  # term = term @ x / k, without new arrays
        np.divide(product, k, out=term)
        out += term
    for level in range(int(squarings.max())):
        if np.all(squarings > level):
            out = out @ out
        else:  # only the matrices scaled down further than this are squared again
            more = squarings > level
            out[more] = out[more] @ out[more]
    return out


def riccati_backward(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                     P_final: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Backward Riccati pass of the time-varying discrete LQR x_{k+1} = A_k x_k + B_k u_k,
    cost Σ x_kᵀ Q x_k + u_kᵀ R u_k + x_Nᵀ P_final x_N.

    Args: A (N, m, m), B (N, m, p), Q (m, m), R (p, p), P_final (m, m).
    Returns (K (N, p, m), P (N + 1, m, m)): u_k = −K_k x_k, P_k the cost-to-go."""
    steps = A.shape[0]
    K = np.empty((steps, B.shape[2], A.shape[1]))
    P = np.empty((steps + 1,) + Q.shape)
    P[steps] = P_final
    for k in range(steps - 1, -1, -1):
        a, b, p = A[k], B[k], P[k + 1]
        bp = b.T @ p
        K[k] = np.linalg.solve(R + bp @ b, bp @ a)
        nxt = Q + a.T @ p @ (a - b @ K[k])
        P[k] = 0.5 * (nxt + nxt.T)  # keep it symmetric against round-off
    return K, P


def gain_table(robot: RobotLike, traj: Trajectory, Q: np.ndarray, R: np.ndarray,
               period: float) -> tuple[float, np.ndarray]:
    """(t0 s, K (N, n, 2n)) the LQR gains of ``robot`` along ``traj`` at the control period
    (s): K_k for [t0 + k period, t0 + (k + 1) period), N = the periods covering the reference
    plus one (the steady-state gain at its end)."""
    from scipy.linalg import solve_discrete_are

    steps = int(np.ceil((traj.t_end - traj.t_start) / period - 1e-9)) + 1
    t = traj.t_start + period * np.arange(steps)
    q, qd, qdd = traj.evaluate(t)[:3]
    tau = robot.inverse_dynamics(q, qd, qdd)
    A, B = discretize(*robot.linearize(q, qd, tau), period)
    P_final = solve_discrete_are(A[-1], B[-1], Q, R)
    K, _ = riccati_backward(A, B, Q, R, P_final)
    return float(traj.t_start), np.ascontiguousarray(K)
