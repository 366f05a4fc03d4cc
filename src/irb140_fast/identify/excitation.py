"""Excitation trajectories: finite Fourier series optimised for identification (Swevers 1997).

Joint j follows, with ω = 2π·base_frequency,
    q_j(t) = q0_j + Σ_l a_jl/(lω) sin(lωt) − b_jl/(lω) cos(lωt) + Σ_l b_jl/(lω)
so q(0) = q0 and the motion is periodic; Σ_l a_jl = 0 and Σ_l l·b_jl = 0 make it start
(and, after whole periods, end) at rest with zero acceleration, so it can be simulated
from rest. The coefficients maximise the excitation — minimise the condition number of the
column-normalised stacked base regressor — subject to position, velocity, acceleration and
torque limits on a time grid (scipy SLSQP); the result is sampled densely into quintic
segments (``irb.via_points``), a :class:`~irb140_fast.sim.trajectory.Trajectory` that
``irb.simulate`` runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ..sim.trajectory import Trajectory, via_points
from .base import BaseParameters, base_parameters
from .measurements import condition_number
from .parameters import DEFAULT_ACCELERATION, DEFAULT_SPEED, RegressorRobot, finite_or

#: Weight of the joints' mean log RMS speed in the objective (see ``_Problem.objective``).
AMPLITUDE_WEIGHT = 1.0
#: Trajectory knots per period of the highest harmonic (quintic segments between them).
KNOTS_PER_PERIOD = 40


@dataclass(frozen=True)
class FourierSeries:
    """A finite Fourier series trajectory: q0 (n,), a, b (n, L), base frequency Hz."""

    q0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    base_frequency: float

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd) at times t (N,): three (N, n) arrays, rad, rad/s, rad/s²."""
        w = 2 * np.pi * self.base_frequency
        lw = w * np.arange(1, self.a.shape[1] + 1)
        phase = np.asarray(t, dtype=float)[:, None] * lw  # (N, L)
        s, c = np.sin(phase), np.cos(phase)
        q = self.q0 + (s / lw) @ self.a.T - (c / lw) @ self.b.T + self.b @ (1 / lw)
        qd = c @ self.a.T + s @ self.b.T
        qdd = (-s * lw) @ self.a.T + (c * lw) @ self.b.T
        return q, qd, qdd


class Excitation(Trajectory):
    """A :class:`Trajectory` sampled from an optimised :class:`FourierSeries`.

    Attributes:
        series: the Fourier series (exact q, qd, qdd via ``series.evaluate``).
        condition_number: of the column-normalised stacked base regressor on the grid.
        initial_condition_number: the same for the starting (random, feasible) series.
    """

    def __init__(self, series: FourierSeries, duration: float, condition: float,
                 initial_condition: float) -> None:
        knots = int(np.ceil(duration * series.base_frequency * series.a.shape[1]
                            * KNOTS_PER_PERIOD)) + 1
        t = np.linspace(0.0, duration, knots)
        traj = via_points(t, *series.evaluate(t))
        super().__init__(traj.breaks, traj.coefficients)
        self.series = series
        self.condition_number = condition
        self.initial_condition_number = initial_condition

    def __repr__(self) -> str:
        return (f"Excitation(n={self.n}, duration={self.duration:g} s, "
                f"condition_number={self.condition_number:.4g})")


def excitation(robot: RegressorRobot, duration: float | None = None, harmonics: int = 5,
               base_frequency: float = 0.1, seed: int = 0, samples: int = 100,
               margin: float = 0.9, acceleration_limits: np.ndarray | float | None = None,
               maxiter: int = 50, base: BaseParameters | None = None) -> Excitation:
    """An excitation trajectory for ``robot`` within its limits.

    Args:
        robot: the nominal robot (limits; torques from its regressor and parameters).
        duration: s, a whole number of periods 1/base_frequency (default one period).
        harmonics: L, harmonics per joint (≥ 2: the rest conditions use one).
        base_frequency: Hz.
        seed: seed of the random starting coefficients.
        samples: grid points per period where the regressor and the limits are evaluated.
        margin: fraction of every limit the trajectory may use.
        acceleration_limits: (n,) or scalar, rad/s²; default DEFAULT_ACCELERATION.
        maxiter: SLSQP iterations (0: the random feasible starting series, unoptimised).
        base: base parameters (default ``base_parameters(robot)``).
    """
    if int(harmonics) != harmonics or harmonics < 2:
        raise ValueError(f"harmonics: expected an integer >= 2, got {harmonics!r}")
    if not (np.isfinite(base_frequency) and base_frequency > 0):
        raise ValueError(f"base_frequency: expected a positive frequency (Hz), got "
                         f"{base_frequency!r}")
    period = 1.0 / base_frequency
    duration = period if duration is None else float(duration)
    periods = duration / period
    if not (periods >= 1 and abs(periods - round(periods)) < 1e-9 * max(1.0, periods)):
        raise ValueError(f"duration: expected a whole number of periods of {period:g} s "
                         f"(1/base_frequency), got {duration!r}")
    base = base_parameters(robot) if base is None else base
    problem = _Problem(robot, base, int(harmonics), base_frequency, samples, margin,
                       acceleration_limits)
    x0 = problem.feasible_start(np.random.default_rng(seed))
    x = x0
    if maxiter > 0:  # 0: the random feasible series itself (e.g. a validation motion)
        sol = scipy.optimize.minimize(problem.objective, x0, method="SLSQP",
                                      constraints=[{"type": "ineq", "fun": problem.constraints}],
                                      options={"maxiter": int(maxiter)})
        # SLSQP ends on active limits within its tolerance: 1e-6 (rad, rad/s, N·m) is far
        # inside the margin kept from every limit
        x = sol.x if np.all(problem.constraints(sol.x) >= -1e-6) else x0
    return Excitation(problem.series(x), duration, problem.condition(x),
                      problem.condition(x0))


class _Problem:
    """The optimisation: variables x = (q0 (n), free a (n, L−1), free b (n, L−1))."""

    def __init__(self, robot: RegressorRobot, base: BaseParameters, harmonics: int,
                 frequency: float, samples: int, margin: float,
                 acceleration: np.ndarray | float | None) -> None:
        n = robot.n
        self.robot, self.base, self.n, self.L, self.frequency = robot, base, n, harmonics, frequency
        self.t = np.linspace(0.0, 1.0 / frequency, int(samples), endpoint=False)
        lim = np.clip(finite_or(robot.joint_limits, np.pi), -np.pi, np.pi)
        self.lower, self.upper = margin * lim[:, 0] + (1 - margin) * lim.mean(axis=1), \
            margin * lim[:, 1] + (1 - margin) * lim.mean(axis=1)
        self.vmax = margin * finite_or(robot.velocity_limits, DEFAULT_SPEED)
        acc = DEFAULT_ACCELERATION if acceleration is None else acceleration
        self.amax = margin * np.broadcast_to(np.asarray(acc, dtype=float), (n,))
        self.tmax = margin * np.asarray(robot.effort_limits, dtype=float)
        self.pi = np.asarray(robot.parameter_vector(), dtype=float)
        self._cache: dict = {}

    def series(self, x: np.ndarray) -> FourierSeries:
        n, L = self.n, self.L
        q0 = x[:n]
        a_free = x[n:n + n * (L - 1)].reshape(n, L - 1)
        b_free = x[n + n * (L - 1):].reshape(n, L - 1)
        a = np.hstack([-a_free.sum(axis=1, keepdims=True), a_free])
        # Σ l·b_l = 0 fixes b_1
        b = np.hstack([-(b_free * np.arange(2, L + 1)).sum(axis=1, keepdims=True), b_free])
        return FourierSeries(q0, a, b, self.frequency)

    def _evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray, float]:
        key = x.tobytes()
        if key not in self._cache:
            if len(self._cache) > 512:
                self._cache.clear()
            q, qd, qdd = self.series(x).evaluate(self.t)
            tau = (self.base.robot.regressor(q, qd, qdd) @ self.pi)
            cond = condition_number(self.base, q, qd, qdd)
            g = np.concatenate([(q - self.lower).ravel(), (self.upper - q).ravel(),
                                (self.vmax - np.abs(qd)).ravel(),
                                (self.amax - np.abs(qdd)).ravel(),
                                (self.tmax - np.abs(tau))[:, np.isfinite(self.tmax)].ravel()])
            speed = np.sqrt(np.mean(qd ** 2, axis=0)) / self.vmax
            self._cache[key] = (np.log(min(cond, 1e300)), g,
                                float(np.mean(np.log(np.maximum(speed, 1e-12)))))
        return self._cache[key]

    def objective(self, x: np.ndarray) -> float:
        """log of the condition number (smoother than the number itself), minus
        AMPLITUDE_WEIGHT times the mean log RMS speed per joint (relative to its limit): the
        column-normalised condition number is blind to a joint's amplitude, and a joint
        that barely moves has its parameters buried in the torque noise."""
        log_cond, _, log_speed = self._evaluate(x)
        return log_cond - AMPLITUDE_WEIGHT * log_speed

    def condition(self, x: np.ndarray) -> float:
        """The condition number of the column-normalised stacked base regressor at x."""
        return float(np.exp(self._evaluate(x)[0]))

    def constraints(self, x: np.ndarray) -> np.ndarray:
        """Every limit as g(x) >= 0 on the grid."""
        return self._evaluate(x)[1]

    def feasible_start(self, rng: np.random.Generator) -> np.ndarray:
        """Random coefficients scaled down until every limit holds."""
        n, L = self.n, self.L
        q0 = 0.5 * (self.lower + self.upper)
        coef = rng.normal(size=2 * n * (L - 1))
        for _ in range(60):
            x = np.concatenate([q0, coef])
            if np.all(self.constraints(x) >= 0):
                return x
            coef = 0.7 * coef
        raise ValueError("robot: no feasible excitation found even at tiny amplitude (is the "
                         "torque at rest above the effort limits at the mid-range posture?)")
