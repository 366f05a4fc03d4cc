"""Least squares on simulated torques of a "true" IRB 140 that differs from the nominal one."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from support.pin_regressor import PinRegressorRobot
from support.random_robots import random_body, random_dh_doc, to_toml

from irb140_fast import ModelWarning, Robot
from irb140_fast.identify import (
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

#: the shared session fixtures (irb140_base, exciting), from tests/support (not a conftest)
pytest_plugins = ["support.identify_fixtures"]

SIGMA_TAU, SIGMA_Q = 0.5, 1e-5


@pytest.fixture(scope="module")
def nominal(irb140):
    return irb140


@pytest.fixture(scope="module")
def base(irb140_base):
    return irb140_base


@pytest.fixture(scope="module")
def truth(nominal):
    """The compiled robot, each link's 10 parameters scaled by 0.9–1.1 (stays consistent),
    plus friction: ``with_parameters``, so it runs the same C with another theta."""
    rng = np.random.default_rng(4)
    inertial = nominal.inertial_parameters * rng.uniform(0.9, 1.1, 6)[:, None]
    friction = np.column_stack([rng.uniform(0.01, 0.1, 6), rng.uniform(0.5, 2, 6),
                                rng.uniform(0.2, 1, 6)])
    return nominal.with_parameters(inertial=inertial, friction=friction)


def pin_torques(robot, q, qd, qdd) -> np.ndarray:
    """Pinocchio's RNEA (plus friction) on ``robot``'s parameters: the independent side."""
    return PinRegressorRobot(robot.chain, robot.parameter_vector()).inverse_dynamics(q, qd, qdd)


@pytest.fixture(scope="module")
def data(truth):
    rng = np.random.default_rng(8)
    q, qd, qdd = random_states(truth, 300, rng)
    return q, qd, qdd, truth.inverse_dynamics(q, qd, qdd)


@pytest.fixture(scope="module")
def validation(truth):
    q, qd, qdd = random_states(truth, 100, np.random.default_rng(9))
    return q, qd, qdd, pin_torques(truth, q, qd, qdd)


@pytest.fixture(scope="module")
def noisy(data):
    rng = np.random.default_rng(10)
    q, qd, qdd, tau = data
    return (q + rng.normal(0, SIGMA_Q, q.shape), qd, qdd,
            tau + rng.normal(0, SIGMA_TAU, tau.shape))


def test_truth_matches_pinocchio(truth, validation):
    q, qd, qdd, tau = validation
    np.testing.assert_allclose(truth.inverse_dynamics(q, qd, qdd), tau, rtol=0,
                               atol=1e-9 * np.abs(tau).max())


@pytest.mark.parametrize("weighted", [True, False])
def test_noise_free_reproduces_unseen_torques(nominal, base, data, validation, weighted):
    with pytest.warns(ModelWarning, match="not physically consistent"):
        res = least_squares(nominal, *data, weighted=weighted, base=base)
    q, qd, qdd, tau = validation
    scale = np.abs(tau).max()
    assert np.abs(res.predict(q, qd, qdd) - tau).max() < 1e-8 * scale
    np.testing.assert_allclose(base(res.parameters), res.base, rtol=0,
                               atol=1e-10 * np.abs(res.base).max())
    # the estimate as a compiled Robot (same code, its own theta), and the full parameter
    # vector behind it through an independent RNEA
    assert isinstance(res.robot, Robot) and res.robot.c_library.lib is nominal.c_library.lib
    np.testing.assert_array_equal(res.robot.parameter_vector(), res.parameters)
    assert np.abs(res.robot.inverse_dynamics(q, qd, qdd) - tau).max() < 1e-8 * scale
    assert np.abs(pin_torques(res.robot, q, qd, qdd) - tau).max() < 1e-8 * scale


def test_noise_free_on_a_random_dh_robot(robots):
    """The same on a compiled random robot (revolute and prismatic joints)."""
    robot = robots.dh_text(to_toml(random_dh_doc(np.random.default_rng(21), 4, "standard",
                                                 name="ls_random_4")), "ls_random_4")
    rng = np.random.default_rng(22)
    inertial = robot.inertial_parameters * rng.uniform(0.8, 1.2, robot.n)[:, None]
    truth = robot.with_parameters(inertial=inertial,
                                  friction=rng.uniform(0.01, 1.0, (robot.n, 3)))
    q, qd, qdd = random_states(truth, 200, rng)
    vq, vqd, vqdd = random_states(truth, 50, rng)
    want = pin_torques(truth, vq, vqd, vqdd)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        res = least_squares(robot, q, qd, qdd, truth.inverse_dynamics(q, qd, qdd))
    scale = np.abs(want).max()
    assert np.abs(res.predict(vq, vqd, vqdd) - want).max() < 1e-8 * scale
    assert np.abs(res.robot.inverse_dynamics(vq, vqd, vqdd) - want).max() < 1e-8 * scale


def test_relaxed_with_parameters_warns_naming_the_links(nominal):
    """An unphysical estimate: refused by default, accepted with validate=False and a
    ModelWarning naming every offending joint."""
    inertial = nominal.inertial_parameters
    inertial[1, 9] = -5.0  # Izz < 0 on link 2
    inertial[4, 0] = -1.0  # negative mass on link 5
    friction = nominal.friction_parameters
    friction[2, 1] = -0.3
    with pytest.raises(ValueError, match="joint_2|joint_5"):
        nominal.with_parameters(inertial=inertial)
    with pytest.warns(ModelWarning) as record:
        relaxed = nominal.with_parameters(inertial=inertial, friction=friction,
                                          validate=False)
    text = " ".join(str(w.message) for w in record)
    for name in ("joint_2", "joint_5", "joint_3"):
        assert repr(name) in text, text
    np.testing.assert_array_equal(relaxed.inertial_parameters, inertial)
    q, qd, qdd = random_states(nominal, 5, np.random.default_rng(1))
    # Pinocchio's regressor is linear in any parameters, physical or not
    want = PinRegressorRobot(nominal.chain).regressor(q, qd, qdd) @ relaxed.parameter_vector()
    np.testing.assert_allclose(relaxed.inverse_dynamics(q, qd, qdd), want, rtol=0,
                               atol=1e-9 * np.abs(want).max())
    with pytest.raises(ValueError, match="NaN"):
        nominal.with_parameters(inertial=np.full((6, 10), np.nan), validate=False)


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
    assert isinstance(res.robot, Robot)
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
