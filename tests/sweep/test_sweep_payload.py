"""Plant and controller-model variations run on the same compiled code (run-time parameters:
``Robot.with_payload`` / ``with_parameters``), run by run equal to ``irb.simulate`` on
those robots.

These need the run-time parameter API (issue: parameters) — ``robot.with_payload``,
``robot.with_parameters``, ``robot.inertial_parameters``, ``robot.friction_parameters`` —
and fail until it is merged."""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb

pytest_plugins = ["support.dask_cluster"]

S = irb.sweep
RUNS = 16
DURATION = 1.0
ZOH = {"control": "zoh", "control_rate": 1000.0, "duration": DURATION}


def make_sweep(vary):
    return S.Sweep(scenario="tracking-pid-vs-flat", case="flat, 1 kHz zero-order hold",
                   options={"duration": DURATION}, vary=vary, runs=RUNS, seed=2)


@pytest.fixture
def no_compiling(monkeypatch):
    """Any compile path raises: plant variants must be new parameters, not new code."""
    def refuse(*args, **kwargs):
        raise AssertionError("a sweep variation compiled a robot")
    for name in ("from_chain", "from_urdf", "from_dh"):
        monkeypatch.setattr(irb.Robot, name, classmethod(refuse))


def check_rows(table, plant_of, model_of, robot):
    traj = irb.paper_trajectory()
    for row in table.itertuples():
        ctrl = irb.sim.flat_feedback(model=model_of(row))
        res = irb.simulate(plant_of(row), traj, ctrl, **ZOH)
        assert row.status == res.status
        got = [getattr(row, f"max_error_rad_j{j}") for j in range(1, 7)]
        np.testing.assert_array_equal(got, res.max_abs_error_rad_per_joint)
        np.testing.assert_equal(row.peak_torque_nm, res.max_abs_torque_nm)  # NaN if diverged


def test_payload_sweep_reproduces_with_payload(robot, no_compiling):
    table = S.run(make_sweep({"payload_mass": S.uniform(0.0, 6.0)}), workers=2)
    assert table["payload_mass"].between(0, 6).all()
    check_rows(table, lambda r: robot.with_payload(r.payload_mass), lambda r: robot, robot)
    # the payload matters: the flat controller on the nominal model tracks worse with it
    assert np.corrcoef(table["payload_mass"], table["max_error_rad"])[0, 1] > 0.5


def test_mass_scale_sweep_multiplies_inertial_parameters(robot, no_compiling):
    table = S.run(make_sweep({"mass_scale": S.normal(1.0, 0.05)}), workers=2)
    check_rows(table, lambda r: robot.with_parameters(
        inertial=robot.inertial_parameters * r.mass_scale), lambda r: robot, robot)


def test_model_mismatch_and_payload_together(robot, no_compiling):
    vary = {"payload_mass": S.grid([0.0, 3.0]), "model_mass_scale": S.uniform(0.9, 1.1),
            "mass_scale_j3": S.uniform(0.9, 1.1)}
    table = S.run(make_sweep(vary), workers=2)

    def plant(r):
        inertial = np.array(robot.inertial_parameters)
        inertial[2] *= r.mass_scale_j3
        scaled = robot.with_parameters(inertial=inertial)
        return scaled.with_payload(r.payload_mass) if r.payload_mass else scaled

    check_rows(table, plant, lambda r: robot.with_parameters(
        inertial=robot.inertial_parameters * r.model_mass_scale), robot)


def test_friction_sweep(robot, no_compiling):
    # Joint 6's inertia is 1e-5 kg m^2: viscous b makes an eigenvalue -b / 1e-5 1/s, and
    # RK4 at 1 ms is stable only for b below about 0.028 N m s/rad, so this range gives
    # rows of both kinds (the diverged ones are rows too, equal to simulate's status).
    table = S.run(make_sweep({"viscous": S.uniform(0.0, 0.05)}), workers=2)
    assert set(table["status"]) == {"ok", "diverged"}

    def plant(r):
        friction = np.array(robot.friction_parameters)
        friction[:, 1] = r.viscous
        return robot.with_parameters(friction=friction)

    check_rows(table, plant, lambda r: robot, robot)


def test_payload_on_a_cluster_equals_threads(robot, dask_client):
    sweep = make_sweep({"payload_mass": S.uniform(0.0, 6.0), "k1": S.grid([100.0, 400.0])})
    dask_client.wait_for_workers(2, timeout=120)
    remote = S.run(sweep, executor=dask_client)
    local = S.run(sweep, executor="threads", workers=2)
    assert remote.drop(columns="wall_time_s").equals(local.drop(columns="wall_time_s"))
