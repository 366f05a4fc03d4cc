"""Adaptive reference integration: scipy ``solve_ivp`` on the simulator's C right-hand side.

The same controller, trajectory, saturation and plant (``irbf_sim_rhs``) as the fixed-step
C loop, integrated to tight tolerances: the yardstick for integration error, and a way
through stiff cases (``"radau"``, ``"bdf"``) where explicit fixed steps blow up. Without
noise. With zero-order hold it integrates each control period separately.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._cconst import TASK_SINGULAR
from ._cbind import CSim
from .trajectory import Trajectory

SCIPY_METHODS = {"rk23": "RK23", "rk45": "RK45", "dop853": "DOP853", "radau": "Radau",
                 "bdf": "BDF", "lsoda": "LSODA"}
#: Right-hand-side evaluations allowed by default (~20 s): an explicit method on a stiff loop
#: (PD on the light wrist) would otherwise take hours of ~1e-7 s steps.
DEFAULT_MAX_EVALUATIONS = 1_000_000


@dataclass
class Outcome:
    """What an integration produced (shared by the C loop and the reference)."""

    arrays: dict
    steps: int
    divergence: tuple[float, int, str] | None
    saturation_time_s: np.ndarray
    joint_limit_time_s: np.ndarray
    first_joint_limit: tuple[float, int] | None
    notes: dict = field(default_factory=dict)
    failure: str | None = None  # the status when not inferred from divergence (C runs)



class _BudgetError(Exception):
    def __init__(self, t: float) -> None:
        super().__init__(f"evaluation budget exhausted at t = {t}")
        self.t = t


class _RhsError(ArithmeticError):
    def __init__(self, t: float, x: np.ndarray, rc: int | None = None) -> None:
        super().__init__(f"right-hand side failed at t = {t}")
        self.t, self.x, self.rc = t, x, rc

    @property
    def failed_at(self) -> tuple:
        return (self.t, self.x, self.rc)


class _Rhs:
    """x' = f(t, x) through irbf_sim_rhs; ``held`` (n,) torque or None (continuous)."""

    def __init__(self, csim: CSim, budget: int = DEFAULT_MAX_EVALUATIONS) -> None:
        self.csim, self.n = csim, csim.n
        self.budget, self.evaluations = budget, 0  # states evaluated for the integrator
        m = 3 * self.n
        buf = csim.ffi.from_buffer
        self.x, self.xdot, self.tau = np.empty(m), np.empty(m), np.empty(self.n)
        self.held = np.empty(self.n)
        self._px, self._pd, self._pt = buf("double[]", self.x), buf("double[]", self.xdot), \
            buf("double[]", self.tau)
        self._ph = buf("double[]", self.held)
        self.hold = False

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        lib, sim = self.csim.lib, self.csim.sim
        held = self._ph if self.hold else self.csim.ffi.NULL
        self.evaluations += 1 if x.ndim == 1 else x.shape[1]
        if self.evaluations > self.budget:
            raise _BudgetError(float(t))
        if x.ndim == 1:
            self.x[:] = x
            rc = lib.irbf_sim_rhs(sim, t, self._px, held, self._pd, self.csim.ffi.NULL)
            if rc:
                raise _RhsError(t, x, rc)
            return self.xdot.copy()
        xs = np.ascontiguousarray(x.T)  # vectorized calls (finite-difference Jacobians)
        out, _ = self.batch(np.full(xs.shape[0], float(t)), xs)
        return out.T

    def batch(self, ts: np.ndarray, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """xdot (k, 3n) and applied tau (k, n) for states xs (k, 3n) at times ts (k,)."""
        ffi, buf = self.csim.ffi, self.csim.ffi.from_buffer
        xs, ts = np.ascontiguousarray(xs), np.ascontiguousarray(ts, dtype=float)
        out, tau = np.empty_like(xs), np.empty((xs.shape[0], self.n))
        held = self._ph if self.hold else ffi.NULL
        bad = self.csim.lib.irbf_sim_rhs_batch(self.csim.sim, xs.shape[0], buf("double[]", ts),
                                               buf("double[]", xs), held, buf("double[]", out),
                                               buf("double[]", tau))
        if bad:  # the row again on its own, for its status
            t_bad, x_bad = float(ts[bad - 1]), xs[bad - 1]
            self.x[:] = x_bad
            rc = self.csim.lib.irbf_sim_rhs(self.csim.sim, t_bad, self._px, held, self._pd,
                                            ffi.NULL)
            raise _RhsError(t_bad, x_bad, rc or None)
        return out, (np.broadcast_to(self.held, tau.shape).copy() if self.hold else tau)

    def sample(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tau, qdd, zdot) at a sample, with the held torque if holding."""
        lib = self.csim.lib
        self.x[:] = x
        held = self._ph if self.hold else self.csim.ffi.NULL
        rc = lib.irbf_sim_rhs(self.csim.sim, t, self._px, held, self._pd, self._pt)
        if rc:
            raise _RhsError(t, x, rc)
        n = self.n
        tau = self.held.copy() if self.hold else self.tau.copy()
        return tau, self.xdot[n:2 * n].copy(), self.xdot[2 * n:].copy()


def _solve_ivp() -> Callable[..., Any]:
    try:
        from scipy.integrate import solve_ivp
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("the reference integrators need scipy: pip install "
                          "'irb140-fast[study]'") from None
    return solve_ivp


def run_reference(csim: CSim, traj: Trajectory, t0: float, period: float, periods: int,
                  q0: np.ndarray, qd0: np.ndarray, method: str, control: str, rtol: float,
                  atol: float, max_evaluations: int = DEFAULT_MAX_EVALUATIONS) -> Outcome:
    """Integrate with ``solve_ivp(method)``; samples every ``period`` from t0.

    Raises ValueError (naming max_steps) once the integrator has evaluated the right-hand
    side ``max_evaluations`` times, instead of running on for hours on a stiff loop."""
    n = csim.n
    x0 = np.zeros(3 * n)
    x0[:n], x0[n:2 * n] = q0, qd0
    t_grid = t0 + period * np.arange(periods + 1)
    rhs = _Rhs(csim, max_evaluations)
    run = _continuous if control == "continuous" else _zoh
    try:
        xs, taus, qdds, steps, failed_at = run(rhs, x0, t_grid, SCIPY_METHODS[method], rtol,
                                               atol)
    except _BudgetError as exc:
        raise ValueError(
            f"max_steps: integrator={method!r} used its {max_evaluations} right-hand-side "
            f"evaluations by t = {exc.t:.6g} s of [{t_grid[0]:g}, {t_grid[-1]:g}] s (a stiff "
            "loop for an explicit method?); use integrator='radau', 'bdf' or 'sdirk3', or "
            "raise max_steps") from None
    blowup = csim.sim.blowup
    bad = ~np.all(np.isfinite(xs[:, :2 * n]) & (np.abs(xs[:, :2 * n]) <= blowup), axis=1)
    count = int(np.argmax(bad)) if bad.any() else xs.shape[0]
    divergence = None
    if failed_at is not None and failed_at[2] == TASK_SINGULAR:  # not a state blow-up
        divergence = (float(failed_at[0]), -1, "jacobian")
    elif failed_at is not None or count < t_grid.size:
        t_bad = t_grid[count] if count < t_grid.size else failed_at[0]
        x_bad = xs[count] if count < t_grid.size else failed_at[1]
        mag = np.where(np.isfinite(x_bad[:2 * n]), np.abs(x_bad[:2 * n]), np.inf)
        worst = int(np.argmax(mag))
        divergence = (float(t_bad), worst % n, "q" if worst < n else "qd")
    xs, taus, qdds, t = xs[:count], taus[:count], qdds[:count], t_grid[:count]
    arrays = {"t": t, "q": xs[:, :n].copy(), "qd": xs[:, n:2 * n].copy(), "qdd": qdds,
              "tau": taus, "q_ref": traj(t) if t.size else np.empty((0, n))}
    sat, lim, first = _sample_statistics(csim, arrays, period)
    return Outcome(arrays, steps, divergence, sat, lim, first)


def _continuous(rhs: _Rhs, x0: np.ndarray, t_grid: np.ndarray, method: str, rtol: float,
                atol: float) -> tuple:
    solve_ivp = _solve_ivp()
    failed_at = None
    try:
        sol = solve_ivp(rhs, (t_grid[0], t_grid[-1]), x0, method=method, rtol=rtol, atol=atol,
                        dense_output=True, vectorized=True)
    except _RhsError as exc:
        return _empty_after(rhs, x0, t_grid, exc.failed_at)
    if not sol.success:
        failed_at = (float(sol.t[-1]), sol.y[:, -1], None)
    reached = t_grid <= sol.t[-1]
    xs = np.full((t_grid.size, x0.size), np.nan)
    xs[reached] = sol.sol(t_grid[reached]).T
    taus, qdds = _samples(rhs, t_grid, xs)
    return xs, taus, qdds, int(sol.t.size - 1), failed_at


def _empty_after(rhs: _Rhs, x0: np.ndarray, t_grid: np.ndarray, failed_at: tuple) -> tuple:
    xs = np.full((t_grid.size, x0.size), np.nan)
    taus, qdds = _samples(rhs, t_grid, xs)
    return xs, taus, qdds, 0, failed_at


def _samples(rhs: _Rhs, t_grid: np.ndarray, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Applied torque and plant acceleration at every valid sample (one C call)."""
    n = rhs.n
    taus, qdds = np.full((t_grid.size, n), np.nan), np.full((t_grid.size, n), np.nan)
    valid = np.all(np.isfinite(xs), axis=1)
    count = int(np.argmin(valid)) if not valid.all() else t_grid.size
    while count:
        try:
            xdot, tau = rhs.batch(t_grid[:count], xs[:count])
            break
        except _RhsError as exc:  # keep the rows before the one that failed
            count = int(np.searchsorted(t_grid, exc.t))
            xs[count:] = np.nan
    if count:
        taus[:count], qdds[:count] = tau, xdot[:, n:2 * n]
    return taus, qdds


def _zoh(rhs: _Rhs, x0: np.ndarray, t_grid: np.ndarray, method: str, rtol: float,
         atol: float) -> tuple:
    solve_ivp = _solve_ivp()
    n, period = rhs.n, t_grid[1] - t_grid[0]
    xs = np.full((t_grid.size, x0.size), np.nan)
    taus, qdds = np.full((t_grid.size, n), np.nan), np.full((t_grid.size, n), np.nan)
    x, steps = x0.copy(), 0
    for i, t in enumerate(t_grid):
        try:
            rhs.hold = False
            tau, _, e = rhs.sample(t, x)
            rhs.held[:] = tau
            rhs.hold = True
            _, qdd, _ = rhs.sample(t, x)
        except _RhsError as exc:
            return xs, taus, qdds, steps, (float(t), x, exc.rc)
        xs[i], taus[i], qdds[i] = x, tau, qdd
        if i + 1 == t_grid.size:
            break
        x = x.copy()
        x[2 * n:] += period * e  # the discrete controller's integrator
        try:
            sol = solve_ivp(rhs, (t, t_grid[i + 1]), x, method=method, rtol=rtol, atol=atol,
                            vectorized=True)
        except _RhsError as exc:
            return xs, taus, qdds, steps, exc.failed_at
        steps += sol.t.size - 1
        if not sol.success:
            return xs, taus, qdds, steps, (float(sol.t[-1]), sol.y[:, -1], None)
        x = sol.y[:, -1]
    return xs, taus, qdds, steps, None


def _sample_statistics(csim: CSim, arrays: dict, period: float) -> tuple:
    """Saturation and joint-limit times estimated from the samples (period each)."""
    n = csim.n
    tau, q, t = arrays["tau"], arrays["q"], arrays["t"]
    limit = np.full(n, np.inf)
    if csim.sim.tau_limit != csim.ffi.NULL:
        limit = np.array([csim.sim.tau_limit[j] for j in range(n)])
    sat = period * np.sum(np.abs(tau) >= limit * (1 - 1e-12), axis=0).astype(float)
    lo = np.array([csim.sim.q_lower[j] for j in range(n)])
    hi = np.array([csim.sim.q_upper[j] for j in range(n)])
    out = (q < lo) | (q > hi)
    first = None
    if out.any():
        i, j = np.argwhere(out)[0]
        first = (float(t[i]), int(j))
    return sat, period * np.sum(out, axis=0).astype(float), first
