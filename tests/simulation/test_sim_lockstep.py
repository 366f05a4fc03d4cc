"""``simulate_many``: runs of one plant advanced together in C (irbf_sim_run_group), their
forward dynamics in lane batches, give every run exactly what ``simulate`` gives it alone:
ok, diverged, failed at a sample, unstable and open-loop runs, noise, saturation, several
substeps, group sizes around the lane width, plants with other payloads and masses, and runs
that cannot share a group."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.sim import flat_feedback, gravity_compensation, pd, simulate_many, zero_torque

THREE_LINK_URDF = """<robot name="three_link">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0 0 0.15"/><mass value="3.0"/>
    <inertia ixx="0.03" ixy="0.001" ixz="0" iyy="0.025" iyz="0.002" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0.01 0"/><mass value="2.0"/>
    <inertia ixx="0.004" ixy="0" ixz="0.0005" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.1 0 0.02"/><mass value="0.7"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/></inertial></link>
  <link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="80" velocity="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="60" velocity="3"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="30"
    velocity="3"/></joint>
  <joint name="tool" type="fixed"><parent link="l3"/><child link="tool0"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>
"""

ARRAYS = ("t", "q", "qd", "qdd", "tau", "q_ref", "saturation_time_s", "joint_limit_time_s")


def _same(a: irb.SimResult, b: irb.SimResult) -> None:
    """Every field of two results equal (bit for bit), but the wall time."""
    for f in dataclasses.fields(a):
        if f.name == "wall_time_s":
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name in ARRAYS:
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        elif f.name == "figures":
            assert (x is None) == (y is None)
            if x is not None:
                assert x.keys() == y.keys()
                for k in x:
                    np.testing.assert_array_equal(x[k], y[k], err_msg=f"figures[{k}]")
        else:
            assert x == y, f.name


def _check(calls: list[dict]) -> list[irb.SimResult]:
    alone = [irb.simulate(**c) for c in calls]
    together = simulate_many(calls)
    assert len(together) == len(calls)
    for a, b in zip(alone, together):
        assert isinstance(b, irb.SimResult)
        _same(a, b)
    return alone


@pytest.fixture(scope="module")
def short(paper: irb.Trajectory) -> irb.Trajectory:
    """The first 0.6 s of the paper's trajectory (a Trajectory of its own)."""
    t = np.linspace(paper.t_start, paper.t_start + 0.6, 13)
    q, qd, qdd = paper.evaluate(t)[:3]
    return irb.sim.via_points(t, q, qd, qdd)


def _zoh(robot: irb.Robot, traj: irb.Trajectory, ctrl, **kw) -> dict:
    return dict(robot=robot, trajectory=traj, controller=ctrl, control="zoh",
                control_rate=1000.0, record=False, **kw)


def test_gains_offsets_and_noise_match_single_runs(robot: irb.Robot,
                                                   short: irb.Trajectory) -> None:
    rng = np.random.default_rng(7)
    q0 = short(short.t_start)
    calls = []
    for i in range(19):  # two lane groups of 8 and a remainder (4-wide lanes: four and 3)
        ctrl = flat_feedback(k0=float(rng.uniform(100, 3000)), k1=float(rng.uniform(10, 90)))
        kw = {"q0": q0 + rng.uniform(-0.05, 0.05, robot.n), "seed": i}
        if i % 3 == 0:
            kw.update(noise_q=1e-4, noise_qd=1e-3)
        calls.append(_zoh(robot, short, ctrl, **kw))
    res = _check(calls)
    assert all(r.status == "ok" for r in res)
    assert len({float(r.figures["max_error"].max()) for r in res}) == len(res)  # all differ


def test_diverging_failing_and_unstable_runs_end_as_alone(robot: irb.Robot,
                                                         short: irb.Trajectory) -> None:
    calls = [
        _zoh(robot, short, flat_feedback()),
        _zoh(robot, short, pd(), saturate=False),             # diverges within steps
        _zoh(robot, short, pd()),                             # saturated: "unstable"
        _zoh(robot, short, flat_feedback(k0=1e300, k1=1e300), saturate=False,
             q0=short(short.t_start) + 0.01),                 # torque overflows at a sample
        _zoh(robot, short, flat_feedback(k1=1e4), saturate=False),
        _zoh(robot, short, gravity_compensation()),           # open loop: no stability check
        _zoh(robot, short, zero_torque(), blowup=2.0),        # falls until |q| > 2 rad
        _zoh(robot, short, flat_feedback(k0=50.0, k1=5.0)),
        _zoh(robot, short, flat_feedback(), q0=short(short.t_start) + 0.3),
    ]
    res = _check(calls)
    statuses = {r.status for r in res}
    assert {"ok", "diverged", "unstable"} <= statuses, statuses
    assert res[1].diverged_at_s is not None and res[1].diverged_at_s < 0.05
    assert res[3].status == "diverged" and res[3].steps == 0  # refused at the first sample
    assert res[6].status == "diverged" and res[6].diverged_quantity in ("q", "qd")


def test_substeps_saturation_and_joint_limits(robot: irb.Robot, short: irb.Trajectory) -> None:
    q0 = short(short.t_start)
    calls = [dict(_zoh(robot, short, flat_feedback(k1=float(k1)), q0=q0 + 0.02 * k),
                  control_rate=250.0, dt=1e-3) for k, k1 in enumerate((20, 40, 60, 80, 100))]
    calls += [_zoh(robot, short, flat_feedback(), q0=q0 + 0.4, saturate=np.full(robot.n, 5.0)),
              _zoh(robot, short, flat_feedback(), q0=np.array(robot.joint_limits[:, 1]) - 1e-3)]
    res = _check(calls)
    assert any(np.any(r.saturation_time_s > 0) for r in res)
    assert any(np.any(r.joint_limit_time_s > 0) for r in res)


def test_payload_and_mass_variants_share_a_group(robot: irb.Robot,
                                                 short: irb.Trajectory) -> None:
    """Plants differing in their parameter vectors only: forward_dynamics_batch_theta."""
    rng = np.random.default_rng(11)
    calls = []
    for i in range(21):
        plant = robot.with_payload(float(rng.uniform(0.0, 6.0)))
        if i % 2:
            plant = plant.with_parameters(inertial=robot.inertial_parameters
                                          * rng.uniform(0.9, 1.1))
        model = robot.with_parameters(inertial=robot.inertial_parameters * rng.uniform(0.9, 1.1))
        ctrl = flat_feedback(model=model) if i % 3 else flat_feedback()
        calls.append(_zoh(plant, short, ctrl, seed=i, noise_q=1e-5))
    calls.append(_zoh(robot.with_payload(1.0), short, pd(), saturate=False))  # diverges
    res = _check(calls)
    assert sum(r.status == "ok" for r in res) == 21 and res[-1].status == "diverged"


def test_runs_that_cannot_share_a_group_are_run_alone(robot: irb.Robot,
                                                      short: irb.Trajectory) -> None:
    payload = robot.with_payload(2.0)  # another theta: the same group
    calls = [
        _zoh(robot, short, flat_feedback()),
        _zoh(payload, short, flat_feedback()),
        _zoh(payload, short, flat_feedback(k1=40.0)),
        dict(_zoh(robot, short, flat_feedback()), record=True),
        dict(_zoh(robot, short, flat_feedback()), integrator="euler"),
        dict(_zoh(robot, short, flat_feedback()), integrator="sdirk3"),
        dict(robot=robot, trajectory=short, controller=flat_feedback(), record=False),
        dict(_zoh(robot, short, flat_feedback()), duration=0.3),
        _zoh(robot, short, flat_feedback(model=payload)),     # controller model differs: shares
        _zoh(robot, short, "flat"),
    ]
    _check(calls)


def test_another_robot(robots) -> None:
    arm = robots.urdf_text(THREE_LINK_URDF, "three_link")
    traj = irb.rest_to_rest(np.array([0.1, -0.4, 0.3]), np.array([1.0, 0.5, -0.6]), 0.8)
    rng = np.random.default_rng(3)
    calls = [_zoh(arm, traj, flat_feedback(k1=float(k1)), q0=traj(0.0) + rng.normal(0, 0.02, 3),
                  noise_q=1e-4, seed=int(k1)) for k1 in rng.uniform(10, 80, 11)]
    calls.append(_zoh(arm, traj, pd(kp=1e5, kd=1e4), saturate=False))
    res = _check(calls)
    assert sum(r.status == "ok" for r in res) >= 11


def test_errors_per_run(robot: irb.Robot, short: irb.Trajectory) -> None:
    calls = [_zoh(robot, short, flat_feedback()),
             _zoh(robot, short, flat_feedback(), dt=3e-4),      # does not divide the period
             _zoh(robot, short, flat_feedback(), q0=np.zeros(3))]
    out = simulate_many(calls, return_exceptions=True)
    _same(out[0], irb.simulate(**calls[0]))
    assert isinstance(out[1], ValueError) and "whole number" in str(out[1])
    assert isinstance(out[2], ValueError) and "q0" in str(out[2])
    with pytest.raises(ValueError, match="whole number"):
        simulate_many(calls)
    with pytest.raises(TypeError):
        simulate_many([{"robot": robot, "trajectory": short, "not_an_option": 1}])


def test_c_refuses_groups_that_do_not_qualify(robot: irb.Robot, short: irb.Trajectory) -> None:
    from irb140_fast.sim._cbind import CSim

    ffi, lib, _ = robot.c_library

    def csim(**kw):
        opts = dict(integrator="rk4", mode="zoh", dt=1e-3, substeps=1, tau_limit=None,
                    noise_q=None, noise_qd=None, blowup=1e6)
        c = CSim(kw.pop("plant", robot), flat_feedback(), short, **{**opts, **kw})
        c.reset(short(short.t_start), np.zeros(robot.n), short.t_start, 0)
        return c

    def run(group, periods=10):
        sims = ffi.new("const irbf_sim*[]", [c.sim for c in group])
        states = ffi.new("irbf_sim_state*[]", [c.state for c in group])
        written = ffi.new("long[]", max(len(group), 1))
        return lib.irbf_sim_run_group(sims, states, len(group), periods, written), written

    bad_setup = lib.IRBF_SIM_BAD_SETUP
    for other in (csim(dt=5e-4, substeps=2), csim(integrator="euler"),
                  csim(mode="continuous")):
        rc, _ = run([csim(), other])
        assert rc == bad_setup
    assert run([csim()], periods=-1)[0] == bad_setup
    assert lib.irbf_sim_run_group(ffi.NULL, ffi.NULL, 1, 10, ffi.NULL) == bad_setup
    assert run([])[0] == 0
    group = [csim(), csim(plant=robot.with_payload(1.0))]  # theta may differ
    rc, written = run(group, periods=10)
    assert rc == 0 and list(written) == [11, 11]
    assert [c.state.steps for c in group] == [10, 10]
