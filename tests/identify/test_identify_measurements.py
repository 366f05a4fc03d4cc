"""from_measurements: 1 kHz noisy positions and torques of an excitation, and bad data."""

from __future__ import annotations

import numpy as np
import pytest
from support.pin_regressor import PinRegressorRobot

from irb140_fast import ModelWarning
from irb140_fast.identify import from_measurements
from irb140_fast.identify.parameters import random_states

SIGMA_TAU, SIGMA_Q, RATE = 0.5, 1e-5, 1000.0


@pytest.fixture(scope="module")
def truth(pin_irb140):
    pi = pin_irb140.parameter_vector()
    pi[:60] *= np.repeat(np.random.default_rng(3).uniform(0.9, 1.1, 6), 10)
    pi[60:] = np.concatenate([np.full(6, 0.05), np.full(6, 1.0), np.full(6, 0.5)])
    return PinRegressorRobot(pin_irb140.chain, pi)


@pytest.fixture(scope="module")
def measured(exciting, truth):
    rng = np.random.default_rng(6)
    t = np.arange(0.0, exciting.duration, 1.0 / RATE)
    q, qd, qdd = exciting.series.evaluate(t)
    tau = truth.inverse_dynamics(q, qd, qdd)
    return (t, q + rng.normal(0, SIGMA_Q, q.shape), tau + rng.normal(0, SIGMA_TAU, tau.shape))


def test_identifies_from_noisy_samples(pin_irb140, pin_irb140_base, truth, measured, exciting):
    with pytest.warns(ModelWarning):
        res = from_measurements(pin_irb140, *measured, base=pin_irb140_base)
    # validation on states like the excitation's (other times, off the samples)
    q, qd, qdd = exciting.series.evaluate(np.random.default_rng(1).uniform(0, 5, 300))
    err = res.predict(q, qd, qdd) - truth.inverse_dynamics(q, qd, qdd)
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    assert np.all(np.hypot(SIGMA_TAU, rms) < 1.2 * SIGMA_TAU), rms


def test_consistent_option_is_passed_on(pin_irb140, pin_irb140_base, measured):
    res = from_measurements(pin_irb140, *measured, base=pin_irb140_base, consistent=True)
    assert res.consistent


@pytest.mark.parametrize("change, match", [
    (lambda t, q, tau: (t, q, tau[:, :3]), "tau: expected shape"),
    (lambda t, q, tau: (t, np.where(np.arange(q.size).reshape(q.shape) == 50, np.nan, q), tau),
     "q: contains NaN"),
    (lambda t, q, tau: (t, q, np.where(tau > 1e9, 0, np.full_like(tau, np.inf))),
     "tau: contains NaN or inf"),
    (lambda t, q, tau: (np.concatenate([t[:10], t[9:-1]]), q, tau), "strictly increasing"),
    (lambda t, q, tau: (t ** 1.01, q, tau), "uniform sampling"),
    (lambda t, q, tau: (t[:120], q[:120], tau[:120]), "too short"),
])
def test_bad_data_is_refused(pin_irb140, pin_irb140_base, measured, change, match):
    with pytest.raises(ValueError, match=match):
        from_measurements(pin_irb140, *change(*measured), base=pin_irb140_base)


def test_cutoff_above_nyquist(pin_irb140, pin_irb140_base, measured):
    with pytest.raises(ValueError, match="Nyquist"):
        from_measurements(pin_irb140, *measured, cutoff=600.0, base=pin_irb140_base)


def test_non_exciting_motion_is_refused(pin_irb140, pin_irb140_base, truth):
    """A robot held still (plus noise) cannot identify anything."""
    t = np.arange(0.0, 3.0, 1.0 / RATE)
    q0, _, _ = random_states(pin_irb140, 1, np.random.default_rng(2))
    q = np.repeat(q0, t.size, axis=0)
    tau = truth.inverse_dynamics(q, np.zeros_like(q), np.zeros_like(q))
    with pytest.raises(ValueError, match="does not excite"):
        from_measurements(pin_irb140, t, q, tau, base=pin_irb140_base)
