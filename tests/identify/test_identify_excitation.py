"""Excitation trajectories: limits, rest at both ends, conditioning, and usable by simulate."""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.identify import excitation


def test_is_a_trajectory_following_the_series(exciting):
    assert isinstance(exciting, irb.Trajectory)
    t = np.linspace(0, exciting.duration, 777)
    q, qd, qdd, _ = exciting.evaluate(t)
    qs, qds, qdds = exciting.series.evaluate(t)
    np.testing.assert_allclose(q, qs, rtol=0, atol=1e-8)
    np.testing.assert_allclose(qd, qds, rtol=0, atol=1e-6)
    np.testing.assert_allclose(qdd, qdds, rtol=0, atol=1e-4 * np.abs(qdds).max())


def test_series_derivatives_are_consistent(exciting):
    """qd and qdd are the time derivatives of q (central differences)."""
    t, h = np.linspace(0.1, 4.9, 50), 1e-5
    s = exciting.series
    q_p, qd_p, _ = s.evaluate(t + h)
    q_m, qd_m, _ = s.evaluate(t - h)
    _, qd, qdd = s.evaluate(t)
    np.testing.assert_allclose((q_p - q_m) / (2 * h), qd, atol=1e-6 * np.abs(qd).max())
    np.testing.assert_allclose((qd_p - qd_m) / (2 * h), qdd, atol=1e-6 * np.abs(qdd).max())


def test_starts_and_ends_at_rest(exciting):
    for t in (0.0, exciting.duration):
        q, qd, qdd = (x[0] for x in exciting.series.evaluate(np.array([t])))
        np.testing.assert_allclose(qd, 0, atol=1e-12)
        np.testing.assert_allclose(qdd, 0, atol=1e-11)
        np.testing.assert_allclose(q, exciting.series.q0, atol=1e-12)


def test_within_limits_on_a_dense_grid(exciting, pin_irb140):
    q, qd, qdd = exciting.series.evaluate(np.linspace(0, exciting.duration, 2001))
    lim = pin_irb140.joint_limits
    assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1])
    assert np.all(np.abs(qd) <= pin_irb140.velocity_limits)
    assert np.all(np.abs(qdd) <= irb.identify.parameters.DEFAULT_ACCELERATION)
    tau = pin_irb140.inverse_dynamics(q, qd, qdd)  # Pinocchio's RNEA, not the regressor
    assert np.all(np.abs(tau) <= pin_irb140.effort_limits)


def test_condition_number_is_reported_and_improved(exciting, pin_irb140):
    """The reported number is the SVD condition number of the column-normalised stacked
    regressor's independent columns on the optimisation grid."""
    t = np.linspace(0, exciting.duration, 60, endpoint=False)
    y = np.vstack(pin_irb140.regressor(*exciting.series.evaluate(t)))
    base = irb.identify.base_parameters(pin_irb140)
    y = y[:, base.independent]
    assert exciting.condition_number == pytest.approx(np.linalg.cond(y / np.linalg.norm(y, axis=0)),
                                                      rel=1e-6)
    assert exciting.condition_number < exciting.initial_condition_number


def test_simulate_runs_it(exciting, irb140):
    res = irb.simulate(irb140, exciting, "flat")
    assert np.abs(res.q - exciting(res.t)).max() < 1e-3


def test_bad_arguments(pin_irb140, pin_irb140_base):
    with pytest.raises(ValueError, match="whole number of periods"):
        excitation(pin_irb140, duration=7.0, base_frequency=0.2, base=pin_irb140_base)
    with pytest.raises(ValueError, match="harmonics"):
        excitation(pin_irb140, harmonics=1, base=pin_irb140_base)
    with pytest.raises(ValueError, match="base_frequency"):
        excitation(pin_irb140, base_frequency=-1.0, base=pin_irb140_base)
