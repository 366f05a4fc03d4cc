"""Is a fixed-step run resolvable at all? Linearised closed-loop stability per step.

The paper's PD gains (k1 = 400 N·m·s/rad) on a wrist of inertia ~1e-5 kg·m² put a loop pole
near −4e7 1/s: explicit RK4 at 1 ms is then unstable by a factor ~1e17 per step, and a
digital PD sampled at 1 kHz is unstable as a sampled-data loop. With torque saturation the
state may stay bounded while being meaningless (a limit cycle at the torque limits), so a
blow-up check alone cannot catch it. This module computes the spectral radius of the one-step
map of the loop linearised about the reference (error dynamics; gravity, Coriolis and
saturation neglected): above 1 the run's numbers are not a solution of the model.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._typing import RobotLike
from .controllers import Controller
from .trajectory import Trajectory

#: Spectral radius above which a one-step map is unstable (round-off margin).
UNSTABLE = 1.0 + 1e-9
#: Growth per step beyond the exact flow's exp(h max Re λ) that marks a step artefact.
EXCESS = 1e-7


def loop_blocks(plant: RobotLike, ctrl: Controller, q: np.ndarray) -> np.ndarray | None:
    """The (3n, 3n) error-dynamics matrix A of (e, ė, z) at q, or None for open loop.

    For the task-space controller e is the tool error (task coordinates, n = 6)."""
    n = plant.n
    if ctrl.kind not in ("flat", "pd", "task"):
        return None
    k0, k1, ki = ctrl.gains(n)
    if ctrl.kind in ("flat", "task") and _exact_model(plant, ctrl):
        b = np.eye(n)  # exact linearisation: the plant sees v itself
    elif ctrl.kind == "flat":  # tau = Mc v: the plant sees M^-1 Mc v
        assert ctrl.model is not None  # _exact_model: None is the plant itself
        b = np.linalg.solve(plant.mass_matrix(q), ctrl.model.mass_matrix(q))
    elif ctrl.kind == "task":  # the tool sees J M^-1 Mc J^-1 of the commanded acceleration
        assert ctrl.model is not None
        J = plant.jacobian(q)
        b = J @ np.linalg.solve(plant.mass_matrix(q), ctrl.model.mass_matrix(q)) \
            @ np.linalg.inv(J)
    else:
        b = np.linalg.inv(plant.mass_matrix(q))
    a = np.zeros((3 * n, 3 * n))
    a[:n, n:2 * n] = np.eye(n)
    a[n:2 * n, :n], a[n:2 * n, n:2 * n], a[n:2 * n, 2 * n:] = -b * k0, -b * k1, -b * ki
    a[2 * n:, :n] = np.eye(n)
    return a


def _exact_model(plant: RobotLike, ctrl: Controller) -> bool:
    return ctrl.model is None or ctrl.model is plant


def step_map(a: np.ndarray, n: int, integrator: str, control: str, h: float,
             period: float) -> np.ndarray:
    """One-step (continuous control) or one-period (zoh) map of ẋ = A x."""
    if control == "zoh":  # exact double integrator with the acceleration held over the period
        acc = a[n:2 * n]
        s = np.eye(3 * n)
        s[:n] += period * np.eye(3 * n)[n:2 * n] + 0.5 * period ** 2 * acc
        s[n:2 * n] += period * acc
        s[2 * n:, :n] += period * np.eye(n)
        return s
    if integrator == "euler":  # semi-implicit: v first, then x with the new v
        acc = a[n:2 * n]
        s = np.eye(3 * n)
        s[n:2 * n] += h * acc
        s[:n] += h * s[n:2 * n]
        s[2 * n:, :n] += h * np.eye(n)
        return s
    if integrator == "sdirk3":  # stage by stage on x' = A x: (I - γZ) K_i = Z (x + Σ a_ij K_j)
        return _sdirk3_map(h * a)
    z = h * a  # RK4: the stability polynomial of the matrix
    z2 = z @ z
    return np.eye(3 * n) + z + z2 / 2 + z2 @ z / 6 + z2 @ z2 / 24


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
               h: float, period: float, samples: int = 3) -> dict | None:
    """Worst spectral radius of the linearised loop's step map along the reference.

    Returns None for open-loop controllers, else a dict: ``spectral_radius``,
    ``exact_growth`` (exp(h max Re λ), the model's own growth per step),
    ``fastest_pole_per_s`` (largest |eigenvalue| of A), ``joint`` (0-based, dominating the
    runaway mode; None when stable), ``stable`` (False when the step map grows faster than
    the model: the run is an artefact), ``continuous_loop_stable`` and ``basis``.
    """
    worst: dict[str, Any] | None = None
    h_eff = period if control == "zoh" else h
    if ctrl.kind in ("flat", "task") and _exact_model(plant, ctrl):
        samples = 1  # A does not depend on q
    for t in np.linspace(traj.t_start, traj.t_end, samples):
        with np.errstate(over="ignore", invalid="ignore"):  # huge gains: checked below
            a = loop_blocks(plant, ctrl, traj(t))
            if a is None:
                return None
            s = step_map(a, plant.n, integrator, control, h, period)
        if not (np.isfinite(a).all() and np.isfinite(s).all()):
            return _overflowing(a, plant.n, integrator, control)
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
        mode = np.abs(vec[:, int(np.argmax(np.abs(mu)))]).reshape(3, plant.n)[:2].max(axis=0)
        worst["joint"] = int(np.argmax(mode))
    worst["basis"] = (("tool " if ctrl.kind == "task" else "")
                      + "error dynamics linearised along the reference; gravity, Coriolis and "
                      "saturation neglected; " + ("per control period (zoh)" if control == "zoh"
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
