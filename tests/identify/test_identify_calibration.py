"""The reported standard deviations are calibrated: over independent noise draws, the
estimation errors divided by the reported std have about unit spread.

The estimates come from low-passed, decimated samples, whose noise is correlated; a
white-noise covariance reported std several times too small (the errors were ~10 std), so
the bar below fails for it."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from irb140_fast.identify import from_measurements
from irb140_fast.identify.least_squares import fit
from irb140_fast.identify.measurements import filtered_correlation

pytest_plugins = ["support.identify_fixtures"]

SIGMA_TAU, SIGMA_Q, RATE, SEEDS = 0.5, 1e-5, 1000.0, 8


@pytest.fixture(scope="module")
def truth(irb140):
    scale = np.random.default_rng(4).uniform(0.9, 1.1, 6)[:, None]
    return irb140.with_parameters(inertial=irb140.inertial_parameters * scale,
                                  friction=np.tile([0.05, 1.0, 0.5], (6, 1)))


@pytest.fixture(scope="module")
def motion(exciting, truth):
    """Exact samples of the excitation at 1 kHz and the true torques there."""
    t = np.arange(0.0, exciting.duration, 1.0 / RATE)
    q, qd, qdd = exciting.series.evaluate(t)
    return t, q, qd, qdd, truth.inverse_dynamics(q, qd, qdd)


def _z(estimates, truth_beta):
    return np.array([(e.base - truth_beta) / e.std for e in estimates])


def _filtered(base, q, qd, qdd, tau, step=20):
    sos = scipy.signal.butter(4, 10.0, fs=RATE, output="sos")
    y = base.regressor(q, qd, qdd)
    keep = slice(50, q.shape[0] - 50, step)
    yf = scipy.signal.sosfiltfilt(sos, y.reshape(y.shape[0], -1), axis=0).reshape(y.shape)
    return yf[keep], scipy.signal.sosfiltfilt(sos, tau, axis=0)[keep], sos, step


def test_filtered_fit_std_is_calibrated(irb140, irb140_base, motion, truth):
    """Exact states, noisy torques, filtered and decimated: the sandwich covariance gives
    unit-spread normalised errors; the white-noise covariance on the same fits does not."""
    t, q, qd, qdd, tau = motion
    rng = np.random.default_rng(21)
    runs, white = [], []
    for _ in range(SEEDS):
        yf, tf, sos, step = _filtered(irb140_base, q, qd, qdd,
                                      tau + rng.normal(0, SIGMA_TAU, tau.shape))
        runs.append(fit(irb140, irb140_base, yf, tf, correlation=filtered_correlation(sos, step)))
        white.append(fit(irb140, irb140_base, yf, tf))
    truth_beta = irb140_base(truth.parameter_vector())
    z, zw = _z(runs, truth_beta), _z(white, truth_beta)
    print(f"filtered fit: rms z {np.sqrt(np.mean(z ** 2)):.3g}, median spread "
          f"{np.median(z.std(axis=0, ddof=1)):.3g}; white-noise covariance: rms z "
          f"{np.sqrt(np.mean(zw ** 2)):.3g}")
    assert 0.75 < np.sqrt(np.mean(z ** 2)) < 1.3, np.sqrt(np.mean(z ** 2))
    assert 0.7 < np.median(z.std(axis=0, ddof=1)) < 1.3
    assert np.sqrt(np.mean(zw ** 2)) > 1.25  # overconfident: the bar above fails for it
    assert np.median(runs[0].std / white[0].std) > 1.3


def test_from_measurements_std_is_calibrated(irb140, irb140_base, motion, truth):
    """The practitioner's path: noisy q and τ, states estimated from q."""
    t, q, _, _, tau = motion
    rng = np.random.default_rng(22)
    runs = [from_measurements(irb140, t, q + rng.normal(0, SIGMA_Q, q.shape),
                              tau + rng.normal(0, SIGMA_TAU, tau.shape), base=irb140_base)
            for _ in range(SEEDS)]
    z = _z(runs, irb140_base(truth.parameter_vector()))
    print(f"from_measurements: rms z {np.sqrt(np.mean(z ** 2)):.3g}, median spread "
          f"{np.median(z.std(axis=0, ddof=1)):.3g}, "
          f"rms mean {np.sqrt(np.mean(z.mean(0) ** 2)):.3g}")
    assert 0.7 < np.sqrt(np.mean(z ** 2)) < 1.4, np.sqrt(np.mean(z ** 2))
    assert 0.6 < np.median(z.std(axis=0, ddof=1)) < 1.4
