"""SDIRK3's Newton policy (contraction-rate stopping and Jacobian refresh, the Newton matrix
kept as its inverse) on the robustness study's loop: PID + G with the paper's gains on a
plant that carries a payload the controller's model lacks, against Radau at tight
tolerances (an independent adaptive implicit method in scipy)."""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.sim import pd
from irb140_fast.sim.controllers import PAPER_KI


@pytest.mark.parametrize("payload_kg", [0.0, 6.0])
def test_sdirk3_pid_with_a_payload_matches_radau(robot: irb.Robot, paper: irb.Trajectory,
                                                 payload_kg: float) -> None:
    plant = robot.with_payload(payload_kg)
    ctrl = pd(ki=PAPER_KI, gravity=True, model=robot)
    kw = dict(duration=1.0, dt=1e-3)
    sdirk = irb.simulate(plant, paper, ctrl, integrator="sdirk3", **kw)
    radau = irb.simulate(plant, paper, ctrl, integrator="radau", rtol=1e-11, atol=1e-13, **kw)
    assert sdirk.ok and radau.ok, (sdirk.message, radau.message)
    # SDIRK3's own truncation error at 1 ms (1.5e-8 rad, 5e-6 rad/s with 6 kg; the Newton
    # tolerance, 1e-12 relative, is far below it)
    np.testing.assert_allclose(sdirk.q, radau.q, atol=3e-8)
    np.testing.assert_allclose(sdirk.qd, radau.qd, atol=1e-5)
    np.testing.assert_allclose(sdirk.max_abs_error_rad_per_joint,
                               radau.max_abs_error_rad_per_joint, rtol=1e-6, atol=1e-10)
    steps = len(sdirk.t) - 1
    # every stage of every step iterates at least once; the loop moves, so J is refreshed
    assert sdirk.notes["newton_iterations"] >= 3 * steps
    assert sdirk.notes["jacobians"] >= 2
    assert sdirk.notes["step_splits"] == 0  # no Newton failure on this smooth loop


def test_newton_tol_default_is_the_c_default(robot: irb.Robot, paper: irb.Trajectory) -> None:
    """newton_tol None and 1e-12 are the C default: the same bits and counters."""
    ctrl = pd(ki=PAPER_KI, gravity=True, model=robot)
    plant = robot.with_payload(3.0)
    kw = dict(duration=0.5, dt=1e-3, integrator="sdirk3")
    base = irb.simulate(plant, paper, ctrl, **kw)
    for tol in (None, 1e-12):
        res = irb.simulate(plant, paper, ctrl, newton_tol=tol, **kw)
        np.testing.assert_array_equal(res.q, base.q)
        np.testing.assert_array_equal(res.qd, base.qd)
        assert res.notes == base.notes


@pytest.mark.parametrize("payload_kg", [0.0, 6.0])
def test_a_looser_newton_tol_still_matches_radau(robot: irb.Robot, paper: irb.Trajectory,
                                                 payload_kg: float) -> None:
    """newton_tol 1e-9 (the robustness sweep's, there at 20 ms) at 1 ms stays within the
    bounds on q and qd against Radau that the default meets (the 1 ms step's truncation
    error), so the per-joint max |e| within the q bound too, with fewer iterations and
    Jacobians. (Its max |e| is not within the default's 1e-6 relative: measured 2.8e-6 on
    joint 1 with 6 kg, 1.1e-8 rad: at 1 ms the default 1e-12 is what to use.)"""
    plant = robot.with_payload(payload_kg)
    ctrl = pd(ki=PAPER_KI, gravity=True, model=robot)
    kw = dict(duration=1.0, dt=1e-3)
    loose = irb.simulate(plant, paper, ctrl, integrator="sdirk3", newton_tol=1e-9, **kw)
    tight = irb.simulate(plant, paper, ctrl, integrator="sdirk3", **kw)
    radau = irb.simulate(plant, paper, ctrl, integrator="radau", rtol=1e-11, atol=1e-13, **kw)
    assert loose.ok and radau.ok, (loose.message, radau.message)
    np.testing.assert_allclose(loose.q, radau.q, atol=3e-8)
    np.testing.assert_allclose(loose.qd, radau.qd, atol=1e-5)
    np.testing.assert_allclose(loose.max_abs_error_rad_per_joint,
                               radau.max_abs_error_rad_per_joint, atol=3e-8)
    assert loose.notes["newton_iterations"] < tight.notes["newton_iterations"]
    assert loose.notes["jacobians"] <= tight.notes["jacobians"]
    assert loose.notes["step_splits"] == 0


@pytest.mark.parametrize("tol", [0.0, -1e-9, 2e-3, float("nan"), float("inf"), "1e-9"])
def test_newton_tol_outside_its_range_is_refused(robot: irb.Robot, paper: irb.Trajectory,
                                                 tol: object) -> None:
    with pytest.raises((ValueError, TypeError), match="newton_tol"):
        irb.simulate(robot, paper, pd(), duration=0.01, integrator="sdirk3", newton_tol=tol)
