"""Stepper: a Python controller on the C plant, one C call per control period."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pinocchio as pin
import pytest

import irb140_fast as irb
from irb140_fast.robot import DEFAULT_URDF


def test_python_flat_controller_reproduces_simulate_zoh(robot: irb.Robot) -> None:
    paper = irb.paper_trajectory()
    ref = irb.simulate(robot, paper, "flat", control="zoh", control_rate=1000.0, duration=1.0,
                       q0=paper(0.0) + 0.01)
    st = irb.Stepper(robot, dt=1e-3, q0=paper(0.0) + 0.01)
    q_ref, qd_ref, qdd_ref, _ = paper.evaluate(ref.t)
    for i in range(ref.t.size - 1):
        np.testing.assert_array_equal(st.q, ref.q[i])
        v = qdd_ref[i] - 400.0 * (st.qd - qd_ref[i]) - 40.0 * (st.q - q_ref[i])
        st.step(robot.rnea(st.q, st.qd, v))
    np.testing.assert_allclose(st.q, ref.q[-1], atol=1e-15)
    assert st.t == pytest.approx(1.0) and st.steps == 1000


def test_stepper_integrates_like_pinocchio_aba_with_substeps(robot: irb.Robot) -> None:
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    data = model.createData()
    q0, qd0, tau = np.full(6, 0.2), np.full(6, -0.1), np.array([1.0, 80.0, 10.0, 0.1, 0.1, 0.01])
    st = irb.Stepper(robot, dt=2e-3, substeps=4, q0=q0, qd0=qd0)
    for _ in range(50):
        st.step(tau)
    h, x = 5e-4, np.concatenate([q0, qd0])
    f = lambda x: np.concatenate([x[6:], pin.aba(model, data, x[:6], x[6:], tau)])  # noqa: E731
    for _ in range(200):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(st.q, x[:6], atol=1e-11)
    np.testing.assert_allclose(st.qd, x[6:], atol=1e-10)


def test_step_updates_views_in_place_without_allocating(robot: irb.Robot) -> None:
    st = irb.Stepper(robot)
    tau = robot.gravity(st.q)
    first = st.step(tau)
    assert first is st.q and not st.q.flags.writeable
    st.step(tau)
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for _ in range(2000):
        st.step(tau)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    assert grown < 4096  # bytes, over 2000 steps: nothing per step


def test_saturation_in_the_stepper(robot: irb.Robot) -> None:
    st = irb.Stepper(robot, saturate=np.full(6, 1.0))
    st.step(np.full(6, 100.0))
    np.testing.assert_allclose(st.saturation_time_s, 1e-3)
    free = irb.Stepper(robot, saturate=False)
    free.step(np.full(6, 100.0))
    assert np.max(np.abs(free.qd)) > np.max(np.abs(st.qd))


@pytest.mark.parametrize("tau, err, match", [
    (np.zeros(5), ValueError, "tau"),
    ([0, 0, 0, 0, 0, np.nan], ValueError, "NaN"),
    (np.array([0, 0, 0, 0, 0, np.inf]), ValueError, "NaN or inf"),
    ("torque", TypeError, "tau"),
])
def test_bad_torques_are_refused_and_the_state_is_kept(robot: irb.Robot, tau: object,
                                                       err: type, match: str) -> None:
    st = irb.Stepper(robot, q0=np.full(6, 0.1))
    with pytest.raises(err, match=match):
        st.step(tau)
    np.testing.assert_array_equal(st.q, 0.1)
    st.step(np.zeros(6))  # still usable


def test_bad_stepper_arguments(robot: irb.Robot) -> None:
    with pytest.raises(ValueError, match="integrator"):
        irb.Stepper(robot, integrator="leapfrog")
    with pytest.raises(ValueError, match="substeps"):
        irb.Stepper(robot, substeps=0)
    with pytest.raises(ValueError, match="dt"):
        irb.Stepper(robot, dt=-1e-3)
    with pytest.raises(ValueError, match="q0"):
        irb.Stepper(robot, q0=np.zeros(3))
