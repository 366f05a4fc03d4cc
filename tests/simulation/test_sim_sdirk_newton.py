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
