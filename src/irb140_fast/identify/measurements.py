"""From sampled positions and torques to identified parameters.

States: zero-phase Butterworth low-pass (``sosfiltfilt``) of q, central differences for qd
and qdd. Then Gautier's parallel filtering, done on the regressor rather than on the
states: the base regressor Y(q, qd, qdd) is evaluated at every sample and its columns are
low-passed by the same filter as τ. Filtering is linear and β constant, so F(τ) = F(Y) β
holds exactly, however nonlinear Y is (Coulomb's sign(qd) included); filtering q and τ and
evaluating Y at the filtered states instead would leave F(Y(q)) − Y(F(q)) as a bias (0.05
N·m here on noise-free data). Edge samples are dropped (filter transients), the rest
decimated, the conditioning checked, then the weighted fit
(:func:`.least_squares.fit`) with the filtered noise's autocorrelation, so the reported
standard deviations account for the correlation of filtered samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.signal

from .base import BaseParameters, base_parameters
from .least_squares import Identification, fit
from .parameters import RegressorRobot

FILTER_ORDER = 4
#: Relative spread of the sampling interval accepted as uniform.
UNIFORM_SPACING = 1e-3
#: Condition number of the (column-normalised) stacked base regressor above which the data
#: cannot separate the base parameters.
MAX_CONDITION = 1e6


def condition_number(base: BaseParameters, q: np.ndarray, qd: np.ndarray,
                     qdd: np.ndarray) -> float:
    """Condition number of the stacked base regressor, columns scaled to unit norm (so it
    measures collinearity, not units).

    From the eigenvalues of the b x b Gram matrix: an SVD of the tall stack is ~100x slower
    here, and squaring is harmless for the condition numbers that matter (< 1e7)."""
    return stacked_condition(base.stacked(q, qd, qdd))


def stacked_condition(y: np.ndarray) -> float:
    """Condition number of a stacked regressor (rows, b), columns scaled to unit norm."""
    y = y.reshape(-1, y.shape[-1])
    norms = np.linalg.norm(y, axis=0)
    if np.any(norms == 0):
        return float("inf")
    y = y / norms
    eig = np.linalg.eigvalsh(y.T @ y)
    return float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else float("inf")

def from_measurements(robot: RegressorRobot, t: np.ndarray, q: np.ndarray, tau: np.ndarray,
                      cutoff: float = 10.0, decimate: int | None = None, trim: float = 0.05,
                      max_condition: float = MAX_CONDITION, state_cutoff: float | None = None,
                      **options: Any) -> Identification:
    """Identify ``robot`` from uniformly sampled positions and torques.

    Args:
        robot: the nominal robot.
        t: (N,) strictly increasing, uniformly spaced sample times, s.
        q: (N, n) measured joint positions, rad (m).
        tau: (N, n) measured joint torques, N·m (N).
        cutoff: low-pass cut-off of τ and of the regressor's columns, Hz (below Nyquist).
        decimate: keep every ``decimate``-th filtered sample (default: down to about
            5·cutoff samples per second).
        trim: time dropped at each end (filter and differentiation transients), s.
        max_condition: refuse data whose column-normalised base regressor is worse.
        state_cutoff: low-pass cut-off of q before differentiation, Hz (default: cutoff).
        **options: passed to :func:`.least_squares.fit` (weighted, consistent, base, ...).

    Raises:
        ValueError: for wrong shapes, NaN/inf, non-monotonic or non-uniform t, too few
            samples, a cut-off above Nyquist, or ill-conditioned (non-exciting) data.
    """
    t, q, tau = _check(robot.n, t, q, tau)
    dt = float(np.mean(np.diff(t)))
    fs = 1.0 / dt
    state_cutoff = cutoff if state_cutoff is None else state_cutoff
    for name, value in (("cutoff", cutoff), ("state_cutoff", state_cutoff)):
        if not 0 < value < 0.5 * fs:
            raise ValueError(f"{name}: expected in (0, {0.5 * fs:g}) Hz (below Nyquist of the "
                             f"{fs:g} Hz sampling), got {value!r}")
    step = max(1, int(fs / (5.0 * cutoff))) if decimate is None else int(decimate)
    if step < 1 or (decimate is not None and int(decimate) != decimate):
        raise ValueError(f"decimate: expected an integer >= 1, got {decimate!r}")
    sos = scipy.signal.butter(FILTER_ORDER, cutoff, fs=fs, output="sos")
    edge = int(np.ceil(trim * fs))
    minimum = 3 * (2 * sos.shape[0] + 1) + 2 * edge + 3
    if t.size <= minimum:
        raise ValueError(f"t: {t.size} samples are too short; expected more than {minimum} "
                         f"at {fs:g} Hz (filter padding and {trim} s trimmed at each end)")
    sos_q = scipy.signal.butter(FILTER_ORDER, state_cutoff, fs=fs, output="sos")
    qf = scipy.signal.sosfiltfilt(sos_q, q, axis=0)
    qd = np.gradient(qf, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    base: BaseParameters = options.pop("base", None) or base_parameters(robot)
    keep = slice(edge, t.size - edge, step)
    if len(range(t.size)[keep]) <= base.count:
        raise ValueError(f"t: too short: {len(range(t.size)[keep])} samples after trimming "
                         f"and decimating by {step}; expected more than the {base.count} "
                         "base parameters")
    y = np.asarray(base.regressor(qf, qd, qdd))
    yf = scipy.signal.sosfiltfilt(sos, y.reshape(t.size, -1), axis=0).reshape(y.shape)[keep]
    tauf = scipy.signal.sosfiltfilt(sos, tau, axis=0)[keep]
    cond = stacked_condition(yf)
    if not cond <= max_condition:
        raise ValueError(f"data: the motion does not excite the base parameters (condition "
                         f"number {cond:.3g} of the normalised regressor; expected <= "
                         f"{max_condition:.3g}); use an excitation trajectory")
    return fit(robot, base, yf, tauf, correlation=filtered_correlation(sos, step), **options)


def filtered_correlation(sos: np.ndarray, step: int, floor: float = 1e-4) -> np.ndarray:
    """Autocorrelation of white noise after ``sosfiltfilt(sos)``, at lags 0, step, 2·step, …
    samples, relative to lag 0, up to where it stays below ``floor``: (L,)."""
    length = 32
    while True:  # impulse response long enough to have decayed at both ends
        pulse = np.zeros(2 * length + 1)
        pulse[length] = 1.0
        h = scipy.signal.sosfiltfilt(sos, pulse, padtype=None)
        if np.abs(h[:length // 4]).max() < 1e-9 * np.abs(h).max() or length > 1 << 20:
            break
        length *= 2
    full = np.correlate(h, h, mode="full")[h.size - 1:]
    rho = full[::step] / full[0]
    above = np.flatnonzero(np.abs(rho) >= floor)
    return rho[:above[-1] + 1]


def _check(n: int, t: np.ndarray, q: np.ndarray,
           tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t: expected shape (N,), got {t.shape}")
    out = [t]
    for name, a in (("q", q), ("tau", tau)):
        a = np.asarray(a, dtype=float)
        if a.shape != (t.size, n):
            raise ValueError(f"{name}: expected shape ({t.size}, {n}) like t and the robot, "
                             f"got {a.shape}")
        out.append(a)
    for name, a in zip(("t", "q", "tau"), out, strict=True):
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a.reshape(t.size, -1)).all(axis=1))
            raise ValueError(f"{name}: contains NaN or inf (samples {bad[:5].tolist()}...); "
                             "expected finite measurements (drop or interpolate gaps)")
    if t.size < 2:
        raise ValueError(f"t: {t.size} samples are too short")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise ValueError(f"t: must be strictly increasing; t[{k + 1}] = {t[k + 1]} <= "
                         f"t[{k}] = {t[k]}")
    if np.ptp(dt) > UNIFORM_SPACING * np.mean(dt):
        raise ValueError(f"t: expected uniform sampling, intervals range {dt.min():g} to "
                         f"{dt.max():g} s (resample first)")
    return out[0], out[1], out[2]
