"""From sampled positions and torques to identified parameters.

Zero-phase Butterworth low-pass (``sosfiltfilt``) of q and, identically, of τ (Gautier's
parallel filtering: both sides of τ = Y(q, qd, qdd) β see the same filter), central
differences for qd and qdd, edge samples dropped (filter transients), decimation, a
conditioning check, then :func:`.least_squares.least_squares`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.signal

from .base import BaseParameters, base_parameters
from .least_squares import Identification, least_squares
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
    y = base.stacked(q, qd, qdd)
    norms = np.linalg.norm(y, axis=0)
    if np.any(norms == 0):
        return float("inf")
    y = y / norms
    eig = np.linalg.eigvalsh(y.T @ y)
    return float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else float("inf")

def from_measurements(robot: RegressorRobot, t: np.ndarray, q: np.ndarray, tau: np.ndarray,
                      cutoff: float = 10.0, decimate: int | None = None, trim: float = 0.05,
                      max_condition: float = MAX_CONDITION, **options: Any) -> Identification:
    """Identify ``robot`` from uniformly sampled positions and torques.

    Args:
        robot: the nominal robot.
        t: (N,) strictly increasing, uniformly spaced sample times, s.
        q: (N, n) measured joint positions, rad (m).
        tau: (N, n) measured joint torques, N·m (N).
        cutoff: low-pass cut-off, Hz (below the sampling Nyquist frequency).
        decimate: keep every ``decimate``-th filtered sample (default: down to about
            5·cutoff samples per second).
        trim: time dropped at each end (filter and differentiation transients), s.
        max_condition: refuse data whose column-normalised base regressor is worse.
        **options: passed to :func:`least_squares` (weighted, consistent, base, ...).

    Raises:
        ValueError: for wrong shapes, NaN/inf, non-monotonic or non-uniform t, too few
            samples, a cut-off above Nyquist, or ill-conditioned (non-exciting) data.
    """
    t, q, tau = _check(robot.n, t, q, tau)
    dt = float(np.mean(np.diff(t)))
    fs = 1.0 / dt
    if not 0 < cutoff < 0.5 * fs:
        raise ValueError(f"cutoff: expected in (0, {0.5 * fs:g}) Hz (below Nyquist of the "
                         f"{fs:g} Hz sampling), got {cutoff!r}")
    step = max(1, int(fs / (5.0 * cutoff))) if decimate is None else int(decimate)
    if step < 1 or (decimate is not None and int(decimate) != decimate):
        raise ValueError(f"decimate: expected an integer >= 1, got {decimate!r}")
    sos = scipy.signal.butter(FILTER_ORDER, cutoff, fs=fs, output="sos")
    edge = int(np.ceil(trim * fs))
    minimum = 3 * (2 * sos.shape[0] + 1) + 2 * edge + 3
    if t.size <= minimum:
        raise ValueError(f"t: {t.size} samples are too short; expected more than {minimum} "
                         f"at {fs:g} Hz (filter padding and {trim} s trimmed at each end)")
    qf = scipy.signal.sosfiltfilt(sos, q, axis=0)
    tauf = scipy.signal.sosfiltfilt(sos, tau, axis=0)
    qd = np.gradient(qf, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    keep = slice(edge, t.size - edge, step)
    q_k, qd_k, qdd_k, tau_k = qf[keep], qd[keep], qdd[keep], tauf[keep]
    base: BaseParameters = options.pop("base", None) or base_parameters(robot)
    if q_k.shape[0] <= base.count:
        raise ValueError(f"t: too short: {q_k.shape[0]} samples after trimming and "
                         f"decimating by {step}; expected more than the {base.count} base "
                         "parameters")
    cond = condition_number(base, q_k, qd_k, qdd_k)
    if not cond <= max_condition:
        raise ValueError(f"data: the motion does not excite the base parameters (condition "
                         f"number {cond:.3g} of the normalised regressor; expected <= "
                         f"{max_condition:.3g}); use an excitation trajectory")
    return least_squares(robot, q_k, qd_k, qdd_k, tau_k, base=base, **options)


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
