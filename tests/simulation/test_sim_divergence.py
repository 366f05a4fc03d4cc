"""Stiff PD with the paper's gains: divergence is detected, located, and never reported as
numbers; the implicit reference integrator resolves the same loop."""

from __future__ import annotations

import json

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.sim import pd


def _assert_no_numbers(res: irb.SimResult) -> None:
    assert np.isnan(res.max_abs_error_rad) and np.isnan(res.rms_error_rad)
    assert np.all(np.isnan(res.max_abs_error_rad_per_joint))
    s = res.summary()
    for key in ("max_abs_error_rad", "max_abs_error_rad_per_joint", "rms_error_rad",
                "max_abs_torque_nm"):
        assert s[key] is None
    json.dumps(s)  # and the summary is valid JSON


def test_pd_paper_gains_rk4_1ms_unsaturated_diverges_and_says_where(
        robot: irb.Robot, paper: irb.Trajectory) -> None:
    res = irb.simulate(robot, paper, pd(), dt=1e-3, saturate=False)
    assert res.status == "diverged"
    assert 0 < res.diverged_at_s <= 0.01  # within a few steps
    assert res.diverged_joint in (3, 4, 5)  # a wrist joint: the light inertias
    assert res.diverged_quantity in ("q", "qd", "dynamics")
    assert "diverged at t =" in res.message and res.joint_names[res.diverged_joint] in res.message
    # what is kept is the valid prefix only
    assert res.t.size >= 1 and res.t[-1] < res.diverged_at_s
    for a in (res.q, res.qd, res.qdd, res.tau):
        assert np.all(np.isfinite(a)) and np.max(np.abs(a)) < 1e6
    _assert_no_numbers(res)


def test_pd_paper_gains_with_saturation_is_reported_unstable(robot: irb.Robot,
                                                             paper: irb.Trajectory) -> None:
    # Saturation keeps the state bounded (a limit cycle at ±25 N·m): no blow-up to detect,
    # but the linearised loop's RK4 step map grows by ~1e17 per step.
    res = irb.simulate(robot, paper, pd(), dt=1e-3)
    assert res.status == "unstable"
    assert res.loop["spectral_radius"] > 1e10 and res.loop["continuous_loop_stable"]
    assert res.loop["fastest_pole_per_s"] == pytest.approx(400 / 1e-5, rel=0.05)
    assert res.diverged_joint == 5
    _assert_no_numbers(res)


def test_pd_sampled_at_1khz_is_an_unstable_sampled_loop(robot: irb.Robot,
                                                        paper: irb.Trajectory) -> None:
    res = irb.simulate(robot, paper, pd(gravity=True), control="zoh", control_rate=1000.0)
    assert res.status in ("unstable", "diverged")
    assert "sampled at 1000 Hz" in res.message or res.status == "diverged"


def test_the_implicit_reference_resolves_the_stiff_pd(robot: irb.Robot,
                                                      paper: irb.Trajectory) -> None:
    kw = dict(duration=1.0, q0=paper(0.0) + 0.01)
    radau = irb.simulate(robot, paper, pd(gravity=True), integrator="radau", rtol=1e-9,
                         atol=1e-11, **kw)
    bdf = irb.simulate(robot, paper, pd(gravity=True), integrator="bdf", rtol=1e-9,
                       atol=1e-11, **kw)
    assert radau.ok and bdf.ok
    np.testing.assert_allclose(radau.q, bdf.q, atol=1e-6)  # two independent implicit methods
    assert radau.loop is None  # adaptive steps: no fixed-step stability question


def test_sdirk3_at_1ms_matches_radau_on_the_stiff_pd(robot: irb.Robot,
                                                    paper: irb.Trajectory) -> None:
    # The L-stable implicit step in C resolves what RK4 at the same step cannot.
    kw = dict(q0=paper(0.0) + 0.01, saturate=False)
    sdirk = irb.simulate(robot, paper, pd(gravity=True), integrator="sdirk3", dt=1e-3, **kw)
    radau = irb.simulate(robot, paper, pd(gravity=True), integrator="radau", dt=1e-3,
                         rtol=1e-11, atol=1e-13, **kw)
    assert sdirk.ok and sdirk.loop["stable"] and sdirk.loop["spectral_radius"] <= 1.0
    np.testing.assert_allclose(sdirk.q, radau.q, atol=1e-8)
    np.testing.assert_allclose(sdirk.max_abs_error_rad_per_joint,
                               radau.max_abs_error_rad_per_joint, rtol=1e-2)
    assert sdirk.notes["jacobians"] >= 1 and sdirk.notes["newton_iterations"] >= 3 * 5000
    rk4 = irb.simulate(robot, paper, pd(gravity=True), integrator="rk4", dt=1e-3, **kw)
    assert rk4.status == "diverged"


def test_sdirk3_is_third_order(robot: irb.Robot, paper: irb.Trajectory) -> None:
    from irb140_fast.sim import flat_feedforward

    kw = dict(duration=1.0, q0=paper(0.0) + 0.05, qd0=np.full(6, 0.1))
    ref = irb.simulate(robot, paper, flat_feedforward(), integrator="dop853", dt=1e-2,
                       rtol=1e-13, atol=1e-13, **kw)
    errors = [np.max(np.abs(irb.simulate(robot, paper, flat_feedforward(), dt=dt,
                                         integrator="sdirk3", **kw).q[-1] - ref.q[-1]))
              for dt in (1e-2, 5e-3, 2.5e-3)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 6) & (ratios < 10)), (errors, ratios)  # 2^3 = 8


def test_stability_maps_match_the_textbook_stability_functions() -> None:
    from irb140_fast.sim.stability import step_map

    for z in (-0.5, -3.0, -1e4):  # one scalar mode x' = λ x, hλ = z, as a 3x3 block
        a = np.zeros((3, 3))
        a[0, 1], a[1, 1], a[2, 0] = 1.0, z, 1.0  # e' = v, v' = z v: eigenvalues 0, z, 0
        rk4 = step_map(a, 1, "rk4", "continuous", 1.0, 1.0)
        r_z = 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24
        assert np.any(np.isclose(np.linalg.eigvals(rk4), r_z, rtol=1e-9, atol=0))
        sd = step_map(a, 1, "sdirk3", "continuous", 1.0, 1.0)
        assert np.max(np.abs(np.linalg.eigvals(sd))) <= 1.0 + 1e-12  # A-stable
    # L-stable: the unresolved mode is damped, not amplified
    big = np.zeros((3, 3))
    big[0, 1], big[1, 1], big[2, 0] = 1.0, -1e8, 1.0
    sd = step_map(big, 1, "sdirk3", "continuous", 1.0, 1.0)
    assert sorted(np.abs(np.linalg.eigvals(sd)))[0] < 1e-6


def test_explicit_rk4_resolves_the_pd_below_its_stability_bound(robot: irb.Robot,
                                                                paper: irb.Trajectory) -> None:
    # The same PD with a 1e-4 N·m·s/rad wrist-friendly derivative gain is not stiff at 1 ms.
    gentle = pd(kp=np.array([40, 40, 40, 0.01, 0.01, 0.001]),
                kd=np.array([400, 400, 40, 0.01, 0.001, 1e-4]), gravity=True)
    res = irb.simulate(robot, paper, gentle, dt=1e-3, duration=1.0)
    assert res.ok and res.loop["stable"]


def test_blowup_bound_is_configurable(robot: irb.Robot) -> None:
    q0 = irb.paper_to_abb(np.array([0.0, 0.0, np.pi / 2, 0.0, -np.pi / 2, 0.0]))
    res = irb.simulate(robot, irb.hold(q0, 2.0), "zero", q0=q0, blowup=2.0)
    assert res.status == "diverged" and res.diverged_quantity in ("q", "qd")
    assert np.all(np.abs(res.q) <= 2.0) and np.all(np.abs(res.qd) <= 2.0)


def test_stepper_raises_on_divergence_with_time_and_joint(robot: irb.Robot) -> None:
    st = irb.Stepper(robot, dt=1e-3, saturate=False)
    with pytest.raises(irb.SimulationDivergedError, match="diverged at t") as info:
        for _ in range(100):
            st.step(-400.0 * st.qd * 1e3)  # a derivative gain no explicit step survives
    assert info.value.joint in range(6) and info.value.t > 0
    with pytest.raises(irb.SimulationDivergedError):
        st.step(np.zeros(6))
    st.reset()
    st.step(np.zeros(6))  # usable again
