"""Is a fixed-step run resolvable at all? Linearised closed-loop stability per step.

The paper's PD gains (k1 = 400 N·m·s/rad) on a wrist of inertia ~1e-5 kg·m² put a loop pole
near −4e7 1/s: explicit RK4 at 1 ms is then unstable by a factor ~1e17 per step, and a
digital PD sampled at 1 kHz is unstable as a sampled-data loop. With torque saturation the
state may stay bounded while being meaningless (a limit cycle at the torque limits), so a
blow-up check alone cannot catch it. This module computes the spectral radius of the one-step
map of the closed loop x = (q, q̇, z) linearised about the reference states (q*(t), q̇*(t), 0):
the analytic Jacobian of the C right-hand side (``irbf_sim_rhs_jacobian``: the plant's
``forward_dynamics_derivatives`` chained through the controller model's derivatives, gravity
and Coriolis included; saturation and noise left out). Above 1 the run's numbers are not a
solution of the model. ``jacobian="fd"`` uses forward differences of the right-hand side
instead (the former, reference method).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._typing import RobotLike
from .closed_loop import ClosedLoop
from .controllers import Controller
from .lqr import expm_batch
from .trajectory import Trajectory

#: Spectral radius above which a one-step map is unstable (round-off margin).
UNSTABLE = 1.0 + 1e-9
#: Growth per step beyond the exact flow's exp(h max Re λ) that marks a step artefact.
EXCESS = 1e-7
#: Controllers whose loop is checked (the others are open loop: nothing to resolve).
CLOSED_LOOP = ("flat", "pd", "task", "lqr")


def loop_jacobians(loop: ClosedLoop, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The linearised loop at (t, x): (A, A_held), each (3n, 3n).

    A is d x'/d x with the controller evaluated (continuous control); A_held the same with
    the controller's torque at x held constant (zero-order hold: only the plant varies)."""
    a = loop.jacobian(t, x)
    _, tau = loop.rhs(t, x)
    return a, loop.jacobian(t, x, tau_held=tau)


def step_map(a: np.ndarray, n: int, integrator: str, control: str, h: float,
             period: float, a_held: np.ndarray | None = None) -> np.ndarray:
    """One-step (continuous control) or one-period (zoh) map of ẋ = A x, x = (q, q̇, z).

    zoh: the plant A_held (default: the double integrator q̈ = 0) driven over the period by
    the acceleration the controller commanded at the sample, (A − A_held) x_k, held; the
    integral z gains period · ż(x_k). Exact (matrix exponential) for the linearised loop."""
    m = 3 * n
    eye = np.eye(m)
    if control == "zoh":
        return _zoh_map(a, n, period, a_held)
    if integrator == "euler":  # semi-implicit: v first, then x with the new v
        s = eye.copy()
        s[n:2 * n] += h * a[n:2 * n]
        s[:n] += h * s[n:2 * n]
        s[2 * n:] += h * a[2 * n:]
        return s
    if integrator == "sdirk3":  # stage by stage on x' = A x: (I - γZ) K_i = Z (x + Σ a_ij K_j)
        return _sdirk3_map(h * a)
    z = h * a  # RK4: the stability polynomial of the matrix
    z2 = z @ z
    return eye + z + z2 / 2 + z2 @ z / 6 + z2 @ z2 / 24


def _zoh_map(a: np.ndarray, n: int, period: float, a_held: np.ndarray | None) -> np.ndarray:
    m = 3 * n
    if a_held is None:
        a_held = np.zeros((m, m))
        a_held[:n, n:2 * n] = np.eye(n)
    aug = np.zeros((m + n, m + n))  # (x, held acceleration u): x' = A_held x + E u, u' = 0
    aug[:m, :m] = a_held
    aug[n:2 * n, m:] = np.eye(n)
    aug[2 * n:m, :] = 0.0  # the integral is updated once per period, below
    flow = expm_batch(period * aug)
    s = flow[:m, :m] + flow[:m, m:] @ (a - a_held)[n:2 * n]
    s[2 * n:] = np.eye(m)[2 * n:] + period * a[2 * n:]
    return s


_GAMMA = 0.43586652150845899942
_SDIRK_A = ((0.0, 0.0), (0.28206673924577050029, 0.0),
            (1.20849664917601007033, -0.64436317068446906975))


def _sdirk3_map(z: np.ndarray) -> np.ndarray:
    eye = np.eye(z.shape[0])
    solve = np.linalg.inv(eye - _GAMMA * z) @ z
    ks: list[np.ndarray] = []
    for i in range(3):
        ks.append(solve @ (eye + sum(_SDIRK_A[i][j] * ks[j] for j in range(i))))
    b = (_SDIRK_A[2][0], _SDIRK_A[2][1], _GAMMA)
    return eye + sum(bj * kj for bj, kj in zip(b, ks))


def check_loop(plant: RobotLike, ctrl: Controller, traj: Trajectory, integrator: str, control: str,
               h: float, period: float, samples: int = 3,
               jacobian: str = "analytic") -> dict | None:
    """Worst spectral radius of the linearised loop's step map along the reference.

    The loop is linearised at ``samples`` reference states (q*(t), q̇*(t), 0) spread over the
    trajectory (the task-space controller: at the path's start only, where its joint state
    is on the tool path), without saturation or noise. ``jacobian``: "analytic" or "fd".

    Returns None for open-loop controllers, else a dict: ``spectral_radius``,
    ``exact_growth`` (exp(h max Re λ), the model's own growth per step),
    ``fastest_pole_per_s`` (largest |eigenvalue| of A), ``joint`` (0-based, dominating the
    runaway mode; None when stable), ``stable`` (False when the step map grows faster than
    the model: the run is an artefact), ``continuous_loop_stable`` and ``basis``.
    """
    if ctrl.kind not in CLOSED_LOOP:
        return None
    n = plant.n
    loop = ClosedLoop(plant, ctrl, traj, control_period=period, fd_jacobian=jacobian == "fd")
    worst: dict[str, Any] | None = None
    h_eff = period if control == "zoh" else h
    times = [traj.t_start] if ctrl.kind == "task" else np.linspace(traj.t_start, traj.t_end,
                                                                    samples)
    for t in times:
        x = np.concatenate([traj(t), traj.evaluate(t)[1], np.zeros(n)])
        with np.errstate(over="ignore", invalid="ignore"):  # huge gains: checked below
            try:
                a, a_held = loop_jacobians(loop, t, x)
            except ArithmeticError:  # the loop cannot even be evaluated on its reference
                return _overflowing(np.full((3 * n, 3 * n), np.inf), n, integrator, control)
            s = step_map(a, n, integrator, control, h, period, a_held) \
                if np.isfinite(a).all() and np.isfinite(a_held).all() else a
        if not (np.isfinite(a).all() and np.isfinite(s).all()):
            return _overflowing(a, n, integrator, control)
        lam = np.linalg.eigvals(a)
        rho = float(np.max(np.abs(np.linalg.eigvals(s))))
        # The exact flow grows by exp(h max Re λ) per step: only growth beyond that is an
        # artefact of the step (or of the sampling), not the model's own (in)stability.
        exact = float(np.exp(h_eff * np.max(lam.real)))
        if worst is None or rho - exact > worst["spectral_radius"] - worst["exact_growth"]:
            worst = {"spectral_radius": rho, "exact_growth": exact,
                     "fastest_pole_per_s": float(np.max(np.abs(lam))), "joint": None,
                     "stable": not (rho > UNSTABLE and rho > exact + EXCESS),
                     "continuous_loop_stable": bool(np.max(lam.real) <= 0.0), "_s": s}
    assert worst is not None  # samples >= 1
    s = worst.pop("_s")
    if not worst["stable"]:  # name the joint that dominates the runaway mode
        mu, vec = np.linalg.eig(s)
        mode = np.abs(vec[:, int(np.argmax(np.abs(mu)))]).reshape(3, n)[:2].max(axis=0)
        worst["joint"] = int(np.argmax(mode))
    worst["basis"] = ("closed loop linearised at the reference states ("
                      + ("analytic" if jacobian == "analytic" else "finite-difference")
                      + " Jacobian; saturation and noise left out); "
                      + ("per control period (zoh)" if control == "zoh"
                         else f"per {integrator} step"))
    return worst


def _overflowing(a: np.ndarray, n: int, integrator: str, control: str) -> dict:
    """The verdict when the linearised loop itself overflows (gains near 1e308): unstable,
    blamed on the joint with the largest feedback entry."""
    gains = np.abs(a[n:2 * n])
    row = np.where(np.isfinite(gains), gains, np.inf).max(axis=1)
    return {"spectral_radius": float("inf"), "exact_growth": float("nan"),
            "fastest_pole_per_s": float("inf"), "joint": int(np.argmax(row)), "stable": False,
            "continuous_loop_stable": False,
            "basis": "the linearised loop overflows float64 (" + ("per control period (zoh)"
                                                                  if control == "zoh" else
                                                                  f"per {integrator} step)")}
