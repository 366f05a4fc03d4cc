"""Simulation faults are reported, located and bounded (test_sim_divergence.py and
test_sim_tracking.py cover blow-up detection, saturation timing and joint-limit reports).

Here: divergence all the way to inf/NaN (no blow-up bound to catch it first) and a
controller whose torque overflows, each with time, joint and quantity and no number from
the blown-up state; joint-limit violations in the summary and through the scipy reference
path; and no hang: runs needing more steps than ``max_steps`` are refused before any work,
and an explicit adaptive integrator on a stiff loop stops at its evaluation budget.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.sim import pd

N = 6
REST = irb.paper_to_abb(np.array([0.0, 0.0, np.pi / 2, 0.0, -np.pi / 2, 0.0]))


def _reported_without_numbers(res: irb.SimResult) -> None:
    assert res.status == "diverged"
    assert res.diverged_joint in range(N) and res.diverged_at_s >= 0.0
    assert res.diverged_quantity in ("q", "qd", "integral", "dynamics")
    name = res.joint_names[res.diverged_joint]
    assert f"diverged at t = {res.diverged_at_s:.6g} s" in res.message and name in res.message
    for a in (res.q, res.qd, res.qdd, res.tau):  # only the valid prefix is kept
        assert a.shape == (res.t.size, N) and np.all(np.isfinite(a))
    assert res.t.size == 0 or res.t[-1] < res.diverged_at_s
    summary = json.loads(json.dumps(res.summary()))  # valid JSON, no NaN
    assert summary["status"] == "diverged" and summary["max_abs_error_rad"] is None
    assert summary["diverged_joint"] == res.diverged_joint + 1  # 1-based in the summary


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_divergence_to_inf_is_caught_without_a_bound(robot: irb.Robot, paper: irb.Trajectory,
                                                     integrator: str) -> None:
    # blowup = 1.7e308: only a non-finite state (or dynamics overflowing) can stop the run
    res = irb.simulate(robot, paper, pd(), saturate=False, duration=1.0, dt=1e-3,
                       integrator=integrator, blowup=1.7e308)
    _reported_without_numbers(res)
    assert res.diverged_at_s < 0.05  # a few steps: the wrist mode grows ~1e17 per step
    assert res.diverged_joint in (3, 4, 5)  # the light wrist
    # the failed step is not committed; a committed state whose dynamics overflow at the
    # next sample is kept in st->x but not recorded
    assert res.steps - (res.t.size - 1) in (0, 1)


def test_overflowing_controller_torque_is_a_divergence_at_once(robot: irb.Robot,
                                                               paper: irb.Trajectory) -> None:
    # kp = 1e308: the first control evaluation off the reference overflows to inf
    res = irb.simulate(robot, paper, pd(kp=1e308, kd=1e308), saturate=False, duration=0.1,
                       q0=paper(0.0) + 0.1)
    _reported_without_numbers(res)
    assert res.diverged_at_s == 0.0 and res.t.size == 0 and res.steps == 0
    assert res.diverged_quantity == "dynamics"
    assert res.loop is not None and res.loop["stable"] is False  # the linearised loop, too


def test_joint_limit_violation_in_result_and_summary(robot: irb.Robot) -> None:
    res = irb.simulate(robot, irb.hold(REST, 2.0), "zero", q0=REST)
    lower, upper = robot.joint_limits.T
    outside = (res.q < lower) | (res.q > upper)
    rows = np.flatnonzero(outside.any(axis=1))
    assert rows.size  # the unpowered arm falls through its range
    t_first, joint = res.first_joint_limit
    # the C loop checks every step; samples are every step here: same row, same joint
    assert t_first == pytest.approx(res.t[rows[0]], abs=1e-12)
    assert outside[rows[0], joint] and not outside[rows[0], :joint].any()
    summary = res.summary()
    assert summary["first_joint_limit"] == {"time_s": t_first, "joint": joint + 1}
    np.testing.assert_allclose(summary["joint_limit_time_s_per_joint"],
                               outside.sum(axis=0) * 1e-3, atol=1e-3 + 1e-12)
    assert res.ok  # a limit violation is reported, not a failure of the run


def test_joint_limit_violation_through_the_scipy_reference(robot: irb.Robot) -> None:
    kw = dict(q0=REST, duration=1.0, dt=1e-3)
    fixed = irb.simulate(robot, irb.hold(REST, 1.0), "zero", **kw)
    ref = irb.simulate(robot, irb.hold(REST, 1.0), "zero", integrator="dop853", rtol=1e-10,
                       atol=1e-12, **kw)
    assert ref.first_joint_limit is not None
    assert ref.first_joint_limit[1] == fixed.first_joint_limit[1]
    assert abs(ref.first_joint_limit[0] - fixed.first_joint_limit[0]) <= 1e-3 + 1e-12


def test_torque_saturation_under_zero_order_hold(robot: irb.Robot,
                                                 paper: irb.Trajectory) -> None:
    # 1 kHz control held over 10 integrator steps: saturation is timed per control period
    limits = np.full(N, 50.0)
    res = irb.simulate(robot, paper, irb.sim.flat_feedback(), duration=1.0, dt=1e-4,
                       control="zoh", control_rate=1000.0, saturate=limits)
    assert res.ok and res.t.size == 1001
    assert np.all(np.abs(res.tau) <= limits)
    saturated = np.abs(res.tau[:-1]) == limits  # clipped samples hold exactly the limit
    np.testing.assert_allclose(res.saturation_time_s, saturated.sum(axis=0) * 1e-3,
                               atol=1e-12)
    assert res.saturation_time_s[1] > 0.5  # joint 2 holds ~120 N·m of gravity
    assert res.summary()["saturation_time_s_per_joint"] == list(res.saturation_time_s)


def test_runs_beyond_max_steps_are_refused_before_any_work(robot: irb.Robot,
                                                           paper: irb.Trajectory) -> None:
    with pytest.raises(ValueError, match=r"^duration/dt: 1e\+12 integrator steps exceed "
                                         r"max_steps=20000000"):
        irb.simulate(robot, paper, "flat", duration=1e3, dt=1e-9)
    with pytest.raises(ValueError, match="max_steps=999"):
        irb.simulate(robot, paper, "flat", duration=1.0, dt=1e-3, max_steps=999)
    assert irb.simulate(robot, paper, "flat", duration=1.0, dt=1e-3, max_steps=1000).ok
    with pytest.raises(ValueError, match="samples exceed"):
        irb.simulate(robot, paper, "flat", duration=3000.0, dt=1e-3)  # 3e6 samples


def test_explicit_adaptive_integrator_on_a_stiff_loop_stops_at_its_budget(
        robot: irb.Robot, paper: irb.Trajectory) -> None:
    # PD with the paper's gains has a ~-4e7 1/s wrist pole: RK45 would need ~1e9 steps
    with pytest.raises(ValueError, match=r"^max_steps: integrator='rk45' used its 20000 "
                                         r"right-hand-side evaluations by t = .*'radau'"):
        irb.simulate(robot, paper, pd(), integrator="rk45", saturate=False, max_steps=20_000)


def test_no_call_hangs() -> None:
    """The default budgets bound the worst requests (checked in a child with a timeout)."""
    script = textwrap.dedent("""
        import irb140_fast as irb, irb140_fast.sim.scipy_integration as reference, sys
        from irb140_fast.sim import pd
        robot, paper = irb.IRB140(), irb.paper_trajectory()
        simulate_module = sys.modules["irb140_fast.sim.simulate"]
        simulate_module.DEFAULT_MAX_EVALUATIONS = 30_000  # the default path, scaled down
        calls = [
            lambda: irb.simulate(robot, paper, "flat", duration=1e300, dt=1e-300),
            lambda: irb.simulate(robot, paper, "flat", control="zoh", control_rate=1e-300),
            lambda: irb.simulate(robot, paper, pd(), integrator="rk45", saturate=False),
            lambda: irb.simulate(robot, paper, pd(), integrator="dop853", saturate=False),
            lambda: irb.Stepper(robot, dt=1e300).step(robot.gravity(robot.random_configuration())),
        ]
        for call in calls:
            try:
                call()
                print("returned")
            except (ValueError, irb.SimulationDivergedError) as exc:
                print(type(exc).__name__, str(exc)[:60])
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 5, done.stdout
    assert lines[0].startswith("ValueError duration/dt") and "ValueError" in lines[1]
    assert lines[2].startswith("ValueError max_steps: integrator='rk45' used its 30000")
    assert lines[3].startswith("ValueError max_steps: integrator='dop853'")
    assert lines[4] == "returned" or lines[4].startswith("SimulationDivergedError")


SWITCHING = np.array([5.0, 5.0, 5.0, 1e9, 1e9, 1e9])  # the heavy joints clip on and off


def _switching(robot: irb.Robot, paper: irb.Trajectory, integrator: str,
               **kw: object) -> irb.SimResult:
    return irb.simulate(robot, paper, pd(gravity=True), duration=0.5, saturate=SWITCHING,
                        integrator=integrator, control_rate=1000.0, **kw)


@pytest.fixture(scope="module")
def radau_switching(robot: irb.Robot, paper: irb.Trajectory) -> irb.SimResult:
    res = _switching(robot, paper, "radau", rtol=1e-11, atol=1e-13)
    assert res.ok and np.all(res.saturation_time_s[:3] > 0.3)  # all three switch / hold
    return res


def test_sdirk3_integrates_a_loop_that_switches_saturation(
        robot: irb.Robot, paper: irb.Trajectory, radau_switching: irb.SimResult) -> None:
    """Simplified Newton cycles across the kinks of the clip; the damped full-Newton
    fallback solves those stages, and the solution converges to radau's as dt shrinks
    (first order or better: fixed steps straddle the kinks)."""
    errors = []
    for dt in (1e-3, 1.25e-4):
        sdirk = _switching(robot, paper, "sdirk3", dt=dt)
        assert sdirk.ok, sdirk.message
        np.testing.assert_array_equal(sdirk.t, radau_switching.t)  # the same sample grid
        np.testing.assert_allclose(sdirk.saturation_time_s, radau_switching.saturation_time_s,
                                   atol=2e-3)
        errors.append(np.max(np.abs(sdirk.q - radau_switching.q)))
    assert errors[0] < 2e-4 and errors[1] < 1e-5 and errors[1] < errors[0] / 8, errors


def _absurd(robot: irb.Robot, paper: irb.Trajectory, saturate: bool) -> irb.SimResult:
    """One 1000 s implicit step from 50 rad/s: no Newton iteration converges on it."""
    q0 = paper.evaluate(paper.t_start)[0] + 1.0
    return irb.simulate(robot, paper, pd(gravity=True), integrator="sdirk3", dt=1e3,
                        duration=1e3, q0=q0, qd0=np.full(N, 50.0), saturate=saturate,
                        blowup=1e300)


@pytest.mark.parametrize("saturate", [True, False])
def test_sdirk3_reports_a_newton_failure_as_not_converged(robot: irb.Robot,
                                                          paper: irb.Trajectory,
                                                          saturate: bool) -> None:
    res = _absurd(robot, paper, saturate)
    assert res.status == "not_converged" and not res.ok
    assert res.diverged_at_s == paper.t_start and res.steps == 0 and res.t.size == 1
    assert 0 <= res.diverged_joint < N and res.diverged_quantity in ("q", "qd", "integral")
    assert res.notes["step_splits"] == 5  # halved five times before giving up
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.qd))
    assert res.message.startswith("not converged at t = ") and "non-finite" not in res.message
    summary = res.summary()
    assert summary["status"] == "not_converged" and summary["max_abs_error_rad"] is None
    from irb140_fast.study.tables import status_cell
    assert status_cell(res).startswith("**not converged** (implicit solver) at t = ")


def test_stepper_raises_not_converged_on_an_absurd_implicit_step(robot: irb.Robot) -> None:
    stepper = irb.Stepper(robot, dt=1e3, integrator="sdirk3", qd0=np.full(N, 50.0),
                          blowup=1e300)
    with pytest.raises(irb.SimulationNotConvergedError, match="not converged at t = 0 s") as e:
        stepper.step(robot.gravity(stepper.q))
    assert isinstance(e.value, irb.SimulationDivergedError) and e.value.quantity in ("q", "qd")
    assert np.all(np.isfinite(stepper.q)) and stepper.steps == 0
