"""Closed- and open-loop tracking of the paper's trajectory, checked against independent
oracles: Pinocchio's RNEA/ABA for the torques and the plant, a Python RK4 over Pinocchio for
the integration loop, and Pinocchio's energies for conservation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import irb140_fast as irb
from irb140_fast.robot import DEFAULT_URDF
from irb140_fast.sim import flat_feedback, flat_feedforward, pd


@pytest.fixture(scope="module")
def pinocchio_model() -> tuple:
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    return model, model.createData()


def test_flat_feedback_on_the_exact_model_tracks_to_1e_9_with_continuous_control(
        robot: irb.Robot, paper: irb.Trajectory) -> None:
    res = irb.simulate(robot, paper, flat_feedback(), dt=1e-3, integrator="rk4")
    assert res.status == "ok" and res.steps == 5000
    assert res.max_abs_error_rad <= 1e-9
    np.testing.assert_allclose(res.q[-1], paper(5.0), atol=1e-9)


def test_flat_feedback_at_1khz_zero_order_hold_tracks_to_1e_4(
        robot: irb.Robot, paper: irb.Trajectory) -> None:
    res = irb.simulate(robot, paper, flat_feedback(), dt=1e-3, control="zoh",
                       control_rate=1000.0)
    assert res.status == "ok"
    assert res.max_abs_error_rad <= 1e-4
    assert res.max_abs_error_rad > 1e-8  # the hold is visible: not the continuous run again


def test_recorded_torques_equal_pinocchio_rnea(robot: irb.Robot, paper: irb.Trajectory,
                                               pinocchio_model: tuple) -> None:
    model, data = pinocchio_model
    ff = irb.simulate(robot, paper, flat_feedforward(), dt=1e-3, duration=1.0)
    fb = irb.simulate(robot, paper, flat_feedback(), dt=1e-3, duration=1.0,
                      q0=paper(0.0) + 0.01)
    k0, k1 = 40.0, 400.0
    for i in range(0, ff.t.size, 97):
        q, qd, qdd, _ = paper.evaluate(ff.t[i])
        np.testing.assert_allclose(ff.tau[i], pin.rnea(model, data, q, qd, qdd), atol=1e-9)
        v = qdd - k1 * (fb.qd[i] - qd) - k0 * (fb.q[i] - q)
        np.testing.assert_allclose(fb.tau[i], pin.rnea(model, data, fb.q[i], fb.qd[i], v),
                                   atol=1e-9)


def test_pd_with_gravity_torque_formula(robot: irb.Robot, paper: irb.Trajectory,
                                        pinocchio_model: tuple) -> None:
    model, data = pinocchio_model
    res = irb.simulate(robot, paper, pd(kp=3.0, kd=0.01, gravity=True), duration=0.2,
                       q0=paper(0.0) + 0.02, saturate=False)
    assert res.ok
    for i in (0, 50, 200):
        q, qd = paper.evaluate(res.t[i])[:2]
        g = pin.computeGeneralizedGravity(model, data, res.q[i])
        expected = g - 3.0 * (res.q[i] - q) - 0.01 * (res.qd[i] - qd)
        np.testing.assert_allclose(res.tau[i], expected, atol=1e-10)


def _pinocchio_rk4(model: object, data: object, q: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                   h: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Textbook RK4 on Pinocchio's ABA with a constant torque: the loop's independent twin."""
    def f(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[6:], pin.aba(model, data, x[:6], x[6:], tau)])
    x = np.concatenate([q, qd])
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[:6], x[6:]


def test_the_c_loop_integrates_like_rk4_over_pinocchio(robot: irb.Robot,
                                                       pinocchio_model: tuple) -> None:
    model, data = pinocchio_model
    q0 = irb.paper_to_abb(np.array([0.0, 0.0, np.pi / 2, 0.0, -np.pi / 2, 0.0]))
    qd0 = np.array([0.1, -0.2, 0.3, 0.5, -0.4, 0.2])
    res = irb.simulate(robot, irb.hold(q0, 0.5), "zero", dt=1e-3, q0=q0, qd0=qd0)
    q, qd = _pinocchio_rk4(model, data, q0, qd0, np.zeros(6), 1e-3, 500)
    np.testing.assert_allclose(res.q[-1], q, atol=1e-10)
    np.testing.assert_allclose(res.qd[-1], qd, atol=1e-9)
    np.testing.assert_allclose(res.qdd[0], pin.aba(model, data, q0, qd0, np.zeros(6)),
                               atol=1e-9)


def test_zero_torque_conserves_pinocchio_energy(robot: irb.Robot, pinocchio_model: tuple) -> None:
    model, data = pinocchio_model
    q0 = irb.paper_to_abb(np.array([0.0, 0.3, 1.2, 0.2, -1.0, 0.0]))
    res = irb.simulate(robot, irb.hold(q0, 1.0), "zero", dt=5e-4, q0=q0)

    def energy(q: np.ndarray, qd: np.ndarray) -> float:
        return pin.computeKineticEnergy(model, data, q, qd) + \
            pin.computePotentialEnergy(model, data, q)
    e = np.array([energy(res.q[i], res.qd[i]) for i in range(0, res.t.size, 100)])
    swing = np.max(np.abs(res.qd))
    assert swing > 1.0  # the arm really falls
    assert np.max(np.abs(e - e[0])) < 1e-7 * max(1.0, abs(e[0]))


def test_feedforward_tracks_with_matching_initial_conditions(
        robot: irb.Robot, paper: irb.Trajectory) -> None:
    res = irb.simulate(robot, paper, flat_feedforward())
    assert res.ok and res.max_abs_error_rad < 1e-9


def test_feedforward_drifts_with_mismatched_initial_conditions(
        robot: irb.Robot, paper: irb.Trajectory) -> None:
    offset = 0.02
    res = irb.simulate(robot, paper, flat_feedforward(), q0=paper(0.0) + offset)
    assert res.ok
    assert res.max_abs_error_rad > 10 * offset  # open loop: nothing pulls it back
    assert np.max(res.final_error_rad_per_joint) > 5 * offset


def test_feedforward_without_gravity_lets_the_arm_fall(robot: irb.Robot,
                                                       paper: irb.Trajectory) -> None:
    res = irb.simulate(robot, paper, flat_feedforward(gravity=False))
    assert res.ok and res.max_abs_error_rad > 0.5


def test_flat_feedback_rejects_initial_error_with_the_slow_pole(
        robot: irb.Robot, paper: irb.Trajectory) -> None:
    # e'' + 400 e' + 40 e = 0 on the exact model: after the fast transient e ~ exp(-0.1 t).
    e0 = 0.01
    res = irb.simulate(robot, paper, flat_feedback(), q0=paper(0.0) + e0)
    fast, slow = np.sort(np.roots([1, 400, 40]).real)  # about -399.9 and -0.1 rad/s
    t = res.t  # e(0) = e0, e'(0) = 0
    expected = e0 * (slow * np.exp(fast * t) - fast * np.exp(slow * t)) / (slow - fast)
    np.testing.assert_allclose(res.error, expected[:, None] * np.ones(6), atol=1e-9)


def test_flat_feedback_with_gravity_omitted_sees_gravity_as_a_disturbance(
        robot: irb.Robot, paper: irb.Trajectory) -> None:
    exact = irb.simulate(robot, paper, flat_feedback())
    blind = irb.simulate(robot, paper, flat_feedback(gravity=False))
    assert blind.ok and blind.max_abs_error_rad > 1e6 * exact.max_abs_error_rad
    assert blind.max_abs_error_rad < 1.0  # the feedback still holds it


def test_saturation_clips_torques_and_is_timed(robot: irb.Robot, paper: irb.Trajectory) -> None:
    limits = np.full(6, 50.0)
    res = irb.simulate(robot, paper, flat_feedback(), saturate=limits)
    assert res.ok
    assert np.all(np.abs(res.tau) <= limits + 1e-12)
    assert res.saturation_time_s[1] > 0.1  # joint 2 holds ~120 N·m of gravity
    # one integrator step per sample: saturated samples (the last starts no step) x dt
    at_limit = np.abs(np.abs(res.tau[:-1]) - limits) < 1e-12
    np.testing.assert_allclose(res.saturation_time_s, at_limit.sum(axis=0) * 1e-3, atol=1e-12)
    assert res.max_abs_error_rad > 0.1
    unclipped = irb.simulate(robot, paper, flat_feedback(), saturate=False)
    np.testing.assert_array_equal(unclipped.saturation_time_s, 0.0)


def test_measurement_noise_is_seeded(robot: irb.Robot, paper: irb.Trajectory) -> None:
    kw = dict(control="zoh", duration=1.0, noise_q=1e-3)
    a = irb.simulate(robot, paper, flat_feedback(), seed=7, **kw)
    b = irb.simulate(robot, paper, flat_feedback(), seed=7, **kw)
    c = irb.simulate(robot, paper, flat_feedback(), seed=8, **kw)
    quiet = irb.simulate(robot, paper, flat_feedback(), control="zoh", duration=1.0)
    np.testing.assert_array_equal(a.q, b.q)
    assert np.max(np.abs(a.q - c.q)) > 1e-9
    assert np.max(np.abs(a.q - quiet.q)) > 1e-9
    zero = irb.simulate(robot, paper, flat_feedback(), control="zoh", duration=1.0, noise_q=0.0)
    np.testing.assert_array_equal(zero.q, quiet.q)


def test_joint_limit_violations_are_reported(robot: irb.Robot) -> None:
    rest = irb.paper_to_abb(np.array([0.0, 0.0, np.pi / 2, 0.0, -np.pi / 2, 0.0]))
    res = irb.simulate(robot, irb.hold(rest, 3.0), "zero", q0=rest)
    lower, upper = robot.joint_limits.T
    outside = (res.q < lower) | (res.q > upper)
    assert outside.any()  # the arm falls through its range (limits are not enforced)
    first_row = int(np.argmax(outside.any(axis=1)))
    t_first, joint = res.first_joint_limit
    assert abs(t_first - res.t[first_row]) <= 1e-3 + 1e-12
    assert outside[first_row, joint]
    np.testing.assert_allclose(res.joint_limit_time_s, outside.sum(axis=0) * 1e-3, atol=2e-3)
