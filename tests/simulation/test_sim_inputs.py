"""Bad inputs to simulate, controllers and scenarios give clear errors naming the argument."""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.sim import (
    error_poles,
    flat_feedback,
    gains_from_bandwidth,
    gains_from_poles,
)


def test_paper_gain_poles_are_about_minus_0_1_and_minus_400() -> None:
    p = error_poles(40.0, 400.0)
    assert p[0].real == pytest.approx(-399.9, abs=0.01)
    assert p[1].real == pytest.approx(-0.1000, abs=1e-4)  # a 10 s time constant


def test_gains_from_poles_and_bandwidth_round_trip() -> None:
    k0, k1 = gains_from_poles((-3.0, -7.0))
    assert (k0, k1) == (21.0, 10.0)
    np.testing.assert_allclose(np.sort(error_poles(k0, k1).real), [-7.0, -3.0])
    k0, k1 = gains_from_poles((-2 + 1j, -2 - 1j))
    assert (k0, k1) == pytest.approx((5.0, 4.0))
    k0, k1 = gains_from_bandwidth(20.0)  # critically damped: a double pole at -20
    assert (k0, k1) == (400.0, 40.0)
    np.testing.assert_allclose(error_poles(k0, k1).real, [-20.0, -20.0], atol=1e-6)


@pytest.mark.parametrize("call, match", [
    (lambda: gains_from_poles((1.0, -2.0)), "negative real parts"),
    (lambda: gains_from_poles((-1.0 + 1j, -2.0)), "conjugate"),
    (lambda: gains_from_poles((-1.0,)), "two poles"),
    (lambda: gains_from_bandwidth(0.0), "omega"),
    (lambda: gains_from_bandwidth(5.0, zeta=-1.0), "zeta"),
    (lambda: irb.sim.by_name("lqr"), "controller"),
    (lambda: irb.sim.Controller("mpc"), "kind"),
])
def test_bad_controller_arguments(call: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("kwargs, match", [
    (dict(dt=0.0), "dt"),
    (dict(dt=np.nan), "dt"),
    (dict(duration=-1.0), "duration"),
    (dict(control="hold"), "control"),
    (dict(integrator="verlet"), "integrator"),
    (dict(control="zoh", control_rate=300.0, dt=1e-3), "control_rate"),
    (dict(q0=np.zeros(5)), "q0"),
    (dict(qd0=[0, 0, 0, 0, 0, np.nan]), "qd0"),
    (dict(noise_q=-1.0), "noise_q"),
    (dict(saturate=np.zeros(6)), "saturate"),
    (dict(dt=1e-6, duration=100.0), "max_steps"),
    (dict(blowup=0.0), "blowup"),
    (dict(integrator="radau", noise_q=1e-3), "noise"),
])
def test_bad_simulate_arguments(robot: irb.Robot, paper: irb.Trajectory, kwargs: dict,
                                match: str) -> None:
    with pytest.raises(ValueError, match=match):
        irb.simulate(robot, paper, "flat", **kwargs)


def test_bad_simulate_types(robot: irb.Robot, paper: irb.Trajectory) -> None:
    with pytest.raises(TypeError, match="robot"):
        irb.simulate("irb140", paper, "flat")
    with pytest.raises(TypeError, match="trajectory"):
        irb.simulate(robot, np.zeros((10, 6)), "flat")
    with pytest.raises(TypeError, match="controller"):
        irb.simulate(robot, paper, 42)
    with pytest.raises(ValueError, match="joints"):
        irb.simulate(robot, irb.rest_to_rest(np.zeros(3), np.ones(3), 1.0), "flat")
    with pytest.raises(ValueError, match="k0"):
        irb.simulate(robot, paper, flat_feedback(k0=np.ones(3)))
    with pytest.raises(ValueError, match="k1"):
        irb.simulate(robot, paper, flat_feedback(k1=np.nan))


def test_bad_scenario_requests() -> None:
    with pytest.raises(ValueError, match="scenario"):
        irb.run_scenario("fig-99")
    with pytest.raises(ValueError, match="case"):
        irb.run_scenario("flat-feedforward", case="no such case")
    with pytest.raises(TypeError, match="simulation options"):
        irb.run_scenario("flat-feedforward", wobble=3)
