"""Integrator orders and the adaptive reference.

RK4 is checked for 4th-order convergence against scipy's DOP853 at tight tolerance and by
Richardson's ratio (no reference needed); semi-implicit Euler for 1st order; the zero-order
hold loop against solve_ivp integrating each held period.
"""

from __future__ import annotations

import numpy as np

import irb140_fast as irb
from irb140_fast.sim import flat_feedback, flat_feedforward


def _drifting(robot: irb.Robot, paper: irb.Trajectory, **kw: object) -> irb.SimResult:
    """Open-loop flat control from a wrong start: smooth, nonlinear, coupled dynamics."""
    return irb.simulate(robot, paper, flat_feedforward(), duration=1.0,
                        q0=paper(0.0) + 0.05, qd0=np.full(6, 0.1), **kw)


def test_rk4_converges_at_fourth_order_against_dop853(robot: irb.Robot,
                                                      paper: irb.Trajectory) -> None:
    ref = _drifting(robot, paper, integrator="dop853", dt=1e-2, rtol=1e-13, atol=1e-13)
    assert ref.ok
    errors = []
    for dt in (8e-3, 4e-3, 2e-3):
        res = _drifting(robot, paper, dt=dt)
        errors.append(np.max(np.abs(res.q[-1] - ref.q[-1])))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert errors[-1] < 1e-7
    assert np.all((ratios > 12) & (ratios < 20)), (errors, ratios)  # 2^4 = 16


def test_rk4_richardson_ratio_is_sixteen(robot: irb.Robot, paper: irb.Trajectory) -> None:
    finals = [_drifting(robot, paper, dt=dt).q[-1] for dt in (1e-2, 5e-3, 2.5e-3)]
    ratio = np.max(np.abs(finals[0] - finals[1])) / np.max(np.abs(finals[1] - finals[2]))
    assert 13 < ratio < 19


def test_semi_implicit_euler_is_first_order(robot: irb.Robot, paper: irb.Trajectory) -> None:
    ref = _drifting(robot, paper, integrator="dop853", dt=1e-2, rtol=1e-12, atol=1e-12)
    errors = [np.max(np.abs(_drifting(robot, paper, dt=dt, integrator="euler").q[-1]
                            - ref.q[-1])) for dt in (2e-3, 1e-3, 5e-4)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 1.6) & (ratios < 2.5)), (errors, ratios)


def test_substeps_refine_the_plant_within_a_control_period(robot: irb.Robot,
                                                           paper: irb.Trajectory) -> None:
    kw = dict(control="zoh", control_rate=250.0, duration=1.0)
    coarse = irb.simulate(robot, paper, flat_feedback(), dt=4e-3, **kw)
    fine = irb.simulate(robot, paper, flat_feedback(), dt=4e-3 / 8, **kw)
    ref = irb.simulate(robot, paper, flat_feedback(), integrator="dop853", rtol=1e-12,
                       atol=1e-12, **kw)
    assert coarse.t.size == fine.t.size == ref.t.size == 251
    assert fine.steps == 8 * coarse.steps
    e_coarse = np.max(np.abs(coarse.q - ref.q))
    e_fine = np.max(np.abs(fine.q - ref.q))
    assert e_fine < 1e-10 and e_fine < e_coarse / 100


def test_zoh_reference_matches_the_c_loop(robot: irb.Robot, paper: irb.Trajectory) -> None:
    kw = dict(control="zoh", control_rate=1000.0, duration=0.3)
    c_loop = irb.simulate(robot, paper, flat_feedback(), dt=1e-4, q0=paper(0.0) + 0.01, **kw)
    ref = irb.simulate(robot, paper, flat_feedback(), integrator="dop853", rtol=1e-12,
                       atol=1e-12, q0=paper(0.0) + 0.01, **kw)
    np.testing.assert_allclose(c_loop.t, ref.t, atol=1e-12)
    np.testing.assert_allclose(c_loop.q, ref.q, atol=1e-11)
    np.testing.assert_allclose(c_loop.tau, ref.tau, atol=1e-7)


def test_integral_state_matches_between_c_and_reference(robot: irb.Robot,
                                                        paper: irb.Trajectory) -> None:
    # Per-joint PID scaled by the inertia: s^3 + 10 s^2 + 50 s + 100 on every joint (stable).
    m = np.diag(robot.mass_matrix(paper(0.0)))
    pid = irb.sim.pd(kp=50 * m, kd=10 * m, ki=100 * m, gravity=True)
    flat_i = flat_feedback(k0=40.0, k1=20.0, ki=100.0)
    kw = dict(duration=0.5, q0=paper(0.0) + 0.02, saturate=False)
    for ctrl in (pid, flat_i):
        c_loop = irb.simulate(robot, paper, ctrl, dt=1e-3, **kw)
        ref = irb.simulate(robot, paper, ctrl, integrator="dop853", dt=1e-3, rtol=1e-12,
                           atol=1e-12, **kw)
        assert c_loop.ok and ref.ok
        np.testing.assert_allclose(c_loop.q, ref.q, atol=1e-8)
    no_i = irb.simulate(robot, paper, irb.sim.pd(kp=50 * m, kd=10 * m, gravity=True),
                        dt=1e-3, **kw)
    with_i = irb.simulate(robot, paper, pid, dt=1e-3, **kw)
    assert np.max(np.abs(with_i.q - no_i.q)) > 1e-4  # the integral term acts


def test_a_physically_unstable_loop_is_simulated_not_withheld(robot: irb.Robot,
                                                              paper: irb.Trajectory) -> None:
    # kd kp < M ki on the heavy joints: the PID loop itself is unstable (Routh), and RK4
    # resolves it: the result is the model's true growth, so it is reported as ok.
    res = irb.simulate(robot, paper, irb.sim.pd(kp=2.0, kd=0.05, ki=5.0, gravity=True),
                       dt=1e-4, duration=0.5, q0=paper(0.0) + 0.02, saturate=False)
    assert res.ok
    assert res.loop is not None and not res.loop["continuous_loop_stable"]
