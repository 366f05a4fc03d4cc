"""Least squares on simulated torques of a "true" IRB 140 that differs from the nominal one."""

from __future__ import annotations

import numpy as np
import pytest
from support.pin_regressor import PinRegressorRobot
from support.random_robots import random_body

from irb140_fast import ModelWarning
from irb140_fast.description import load_urdf
from irb140_fast.identify import (
    base_parameters,
    inconsistent_links,
    is_physically_consistent,
    least_squares,
    pseudo_inertia,
)
from irb140_fast.identify.consistency import (
    log_cholesky_jacobian,
    log_cholesky_to_params,
    params_to_log_cholesky,
)
from irb140_fast.identify.parameters import random_states
from irb140_fast.robot import DEFAULT_URDF

SIGMA_TAU, SIGMA_Q = 0.5, 1e-5


@pytest.fixture(scope="module")
def nominal():
    return PinRegressorRobot(load_urdf(DEFAULT_URDF))


@pytest.fixture(scope="module")
def base(nominal):
    return base_parameters(nominal)


@pytest.fixture(scope="module")
def truth(nominal):
    """Each link's 10 parameters scaled by 0.9–1.1 (stays consistent), plus friction."""
    rng = np.random.default_rng(4)
    pi = nominal.parameter_vector()
    pi[:60] *= np.repeat(rng.uniform(0.9, 1.1, 6), 10)
    pi[60:] = np.concatenate([rng.uniform(0.01, 0.1, 6), rng.uniform(0.5, 2, 6),
                              rng.uniform(0.2, 1, 6)])
    return PinRegressorRobot(nominal.chain, pi)


@pytest.fixture(scope="module")
def data(truth):
    rng = np.random.default_rng(8)
    q, qd, qdd = random_states(truth, 300, rng)
    return q, qd, qdd, truth.inverse_dynamics(q, qd, qdd)


@pytest.fixture(scope="module")
def validation(truth):
    q, qd, qdd = random_states(truth, 100, np.random.default_rng(9))
    return q, qd, qdd, truth.inverse_dynamics(q, qd, qdd)


@pytest.fixture(scope="module")
def noisy(data):
    rng = np.random.default_rng(10)
    q, qd, qdd, tau = data
    return (q + rng.normal(0, SIGMA_Q, q.shape), qd, qdd,
            tau + rng.normal(0, SIGMA_TAU, tau.shape))


@pytest.mark.parametrize("weighted", [True, False])
def test_noise_free_reproduces_unseen_torques(nominal, base, data, validation, weighted):
    with pytest.warns(ModelWarning, match="not physically consistent"):
        res = least_squares(nominal, *data, weighted=weighted, base=base)
    q, qd, qdd, tau = validation
    scale = np.abs(tau).max()
    assert np.abs(res.predict(q, qd, qdd) - tau).max() < 1e-8 * scale
    # the full parameter vector behind the estimate, through an independent RNEA
    np.testing.assert_allclose(base(res.parameters), res.base, rtol=0,
                               atol=1e-10 * np.abs(res.base).max())
    assert np.abs(res.robot.inverse_dynamics(q, qd, qdd) - tau).max() < 1e-8 * scale


def test_noisy_validation_error_within_20_percent_of_the_noise(nominal, base, noisy,
                                                               validation):
    with pytest.warns(ModelWarning):
        res = least_squares(nominal, *noisy, base=base)
    q, qd, qdd, tau = validation
    measured = tau + np.random.default_rng(12).normal(0, SIGMA_TAU, tau.shape)
    rms = np.sqrt(np.mean((res.predict(q, qd, qdd) - measured) ** 2, axis=0))
    assert np.all(rms < 1.2 * SIGMA_TAU), rms
    np.testing.assert_allclose(res.noise_std, SIGMA_TAU, rtol=0.2)
    np.testing.assert_allclose(res.residual_rms, SIGMA_TAU, rtol=0.2)


def test_standard_deviations_cover_the_errors(nominal, base, noisy, truth):
    """The true base parameters lie within a few reported standard deviations."""
    with pytest.warns(ModelWarning):
        res = least_squares(nominal, *noisy, base=base)
    z = (res.base - base(truth.parameter_vector())) / res.std
    assert np.all(np.abs(z) < 5), z
    assert 0.5 < np.sqrt(np.mean(z ** 2)) < 1.5


def test_consistent_estimate_is_physical_and_fits(nominal, base, noisy, validation):
    assert inconsistent_links(nominal.parameter_vector()[:60]) != []  # a point-like link
    res = least_squares(nominal, *noisy, base=base, consistent=True)
    inertial = res.parameters[:60].reshape(6, 10)
    for p in inertial:
        assert np.linalg.eigvalsh(pseudo_inertia(p))[0] > 0
    assert np.all(res.parameters[60:] >= 0)
    q, qd, qdd, tau = validation
    rms = np.sqrt(np.mean((res.robot.inverse_dynamics(q, qd, qdd) - tau) ** 2, axis=0))
    # against the true torques: measured ones would be off by sqrt(σ² + rms²) <= 1.2 σ
    assert np.all(np.hypot(SIGMA_TAU, rms) < 1.2 * SIGMA_TAU), rms


def test_pseudo_inertia_of_a_point_mass_and_a_box():
    m, c = 2.5, np.array([0.1, -0.2, 0.3])
    i_o = m * (c @ c * np.eye(3) - np.outer(c, c))
    point = np.array([m, *(m * c), i_o[0, 0], i_o[0, 1], i_o[1, 1], i_o[0, 2], i_o[1, 2],
                      i_o[2, 2]])
    x = np.append(c, 1.0)
    np.testing.assert_allclose(pseudo_inertia(point), m * np.outer(x, x), atol=1e-14)
    # uniform box a x b x h centred at the origin: Σ = ∫ r rᵀ dm = m/12 diag(a², b², h²)
    a, b, h = 0.3, 0.2, 0.5
    box = np.array([m, 0, 0, 0, m * (b * b + h * h) / 12, 0, m * (a * a + h * h) / 12, 0, 0,
                    m * (a * a + b * b) / 12])
    np.testing.assert_allclose(pseudo_inertia(box), np.diag([m * a * a / 12, m * b * b / 12,
                                                             m * h * h / 12, m]), atol=1e-14)


def test_consistency_check():
    rng = np.random.default_rng(0)
    for _ in range(20):
        m, c, i_c = random_body(rng)
        i_o = i_c + m * (c @ c * np.eye(3) - np.outer(c, c))
        p = np.array([m, *(m * c), i_o[0, 0], i_o[0, 1], i_o[1, 1], i_o[0, 2], i_o[1, 2],
                      i_o[2, 2]])
        assert is_physically_consistent(p)
    # principal moments (1, 1, 3) violate the triangle inequality: no density has them
    assert not is_physically_consistent(np.array([1.0, 0, 0, 0, 1, 0, 1, 0, 0, 3]))
    assert not is_physically_consistent(np.array([-1.0, 0, 0, 0, 1, 0, 1, 0, 0, 1]))
    with pytest.raises(ValueError, match="shape"):
        pseudo_inertia(np.zeros(9))


def test_log_cholesky_round_trip_and_jacobian():
    rng = np.random.default_rng(1)
    for _ in range(5):
        theta = rng.normal(size=10)
        p, jac = log_cholesky_jacobian(theta)
        np.testing.assert_allclose(p, log_cholesky_to_params(theta), rtol=1e-13)
        assert is_physically_consistent(p)
        np.testing.assert_allclose(params_to_log_cholesky(p, floor=0.0), theta, atol=1e-8)
        eps = 1e-6
        fd = np.array([(log_cholesky_to_params(theta + eps * e)
                        - log_cholesky_to_params(theta - eps * e)) / (2 * eps)
                       for e in np.eye(10)]).T
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-8 * np.abs(fd).max())


def test_bad_data(nominal, base, data):
    q, qd, qdd, tau = data
    with pytest.raises(ValueError, match="tau: expected shape"):
        least_squares(nominal, q, qd, qdd, tau[:, :5], base=base)
    bad = tau.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="tau: contains NaN"):
        least_squares(nominal, q, qd, qdd, bad, base=base)
    with pytest.raises(ValueError, match="more states than base parameters"):
        least_squares(nominal, q[:40], qd[:40], qdd[:40], tau[:40], base=base)
    with pytest.raises(ValueError, match="same number of rows"):
        least_squares(nominal, q, qd, qdd, tau[:-1], base=base)
