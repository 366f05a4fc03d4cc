"""The task-space controller in C and the task-line / task-arc scenarios.

Oracles: the Python path sampling and ``cartesian.task_space_acceleration`` (themselves
checked against scipy's rotations and finite differences in kinematics/test_cartesian.py), the exact
solution of the linear tool-error dynamics, Pinocchio's RNEA for the applied torques,
scipy's DOP853 on the same right-hand side, and forward kinematics of the simulated joints
against the path sampled in Python.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.cli import main
from irb140_fast.errors import SingularJacobianError
from irb140_fast.kinematics import cartesian as cart
from irb140_fast.sim import flat_feedback, gains_from_bandwidth
from irb140_fast.sim.controllers import Controller, task_flat_feedback
from irb140_fast.sim.scenarios import SCENARIOS, scenario_report
from irb140_fast.sim.scenarios.task import task_arc, task_line
from irb140_fast.sim.task import TaskReference, tool_errors
from irb140_fast.sim.task_control import task_acceleration, task_space_acceleration
from irb140_fast.study import render

BUILDERS = {"task-line": task_line, "task-arc": task_arc}
DONE_WHEN_MM = 0.01  # issue 4: line and arc errors <= 0.01 mm, continuous control, exact model


@pytest.fixture(scope="module", params=sorted(BUILDERS))
def setup(request: pytest.FixtureRequest, robot: irb.Robot) -> tuple:
    """(name, TaskScenario, joint Trajectory, TaskReference) of one path."""
    sc = BUILDERS[request.param](robot)
    ref = sc.reference
    return (request.param, sc, irb.via_points(ref.t, ref.q, ref.qd, ref.qdd),
            TaskReference(sc.path, sc.duration))


# The reference in C ------------------------------------------------------------------------

def test_c_path_matches_the_python_sampling(robot: irb.Robot, setup: tuple) -> None:
    _, sc, _, task = setup
    t = np.concatenate([[-1.0], np.linspace(0.0, sc.duration, 101), [9.0]])
    T, twist, accel = task.evaluate(robot, t)
    ps = task.sample(t)
    assert np.abs(T - ps.poses).max() < 1e-14
    assert np.abs(twist - ps.twist).max() < 1e-14 and np.abs(accel - ps.accel).max() < 1e-14
    assert np.all(twist[[0, -1]] == 0.0) and np.all(accel[[0, -1]] == 0.0)  # at rest outside
    shifted = TaskReference(sc.path, sc.duration, t0=0.7)
    assert np.abs(shifted.evaluate(robot, t + 0.7)[0] - T).max() < 1e-13


def test_c_task_acceleration_matches_python(robot: irb.Robot, setup: tuple) -> None:
    _, sc, _, task = setup
    ctrl = task_flat_feedback(task)
    rng = np.random.default_rng(3)
    ref = sc.reference
    cases = [(k, rng.normal(scale=0.02, size=6), rng.normal(scale=0.2, size=6))
             for k in rng.integers(0, ref.t.size, 12)]
    big = np.zeros(6)
    big[5] = 3.0  # a 3 rad orientation error: log of a rotation near pi (the other branch)
    cases.append((ref.t.size // 2, big, np.zeros(6)))
    for k, dq, dqd in cases:
        q, qd, t = ref.q[k] + dq, ref.qd[k] + dqd, ref.t[k]
        v, e, cond = task_acceleration(robot, ctrl, t, q, qd)
        p = task.sample([t])
        expect = task_space_acceleration(robot, q, qd, p.poses[0], p.twist[0], p.accel[0],
                                              kp=400.0, kd=40.0)
        assert np.abs(v - expect).max() <= 1e-10 * max(1.0, np.abs(expect).max())
        assert np.allclose(e, -cart.pose_error(p.poses[0], robot.fk(q)), atol=1e-14)
        assert 1.0 <= cond < 1e4
    # the integral term: v(z) - v(0) = -J^-1 ki z
    with_ki = task_flat_feedback(task, ki=np.arange(1.0, 7.0))
    z = rng.normal(size=6)
    q, qd = ref.q[100], ref.qd[100]
    dv = task_acceleration(robot, with_ki, 0.1, q, qd, z)[0] \
        - task_acceleration(robot, with_ki, 0.1, q, qd)[0]
    assert np.allclose(dv, -np.linalg.solve(robot.jacobian(q), np.arange(1.0, 7.0) * z),
                       atol=1e-12)


def test_recorded_torques_are_pinocchio_rnea_of_the_task_acceleration(
        robot: irb.Robot, setup: tuple) -> None:
    import pinocchio as pin

    from irb140_fast.robot import DEFAULT_URDF

    _, sc, traj, task = setup
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    data = model.createData()
    q0 = sc.reference.q[0] + 0.01
    res = irb.simulate(robot, traj, task_flat_feedback(task), control="zoh",
                       control_rate=1000.0, duration=0.5, q0=q0, saturate=False)
    assert res.ok
    for k in (0, 7, 250, res.t.size - 1):
        p = task.sample([res.t[k]])
        v = task_space_acceleration(robot, res.q[k], res.qd[k], p.poses[0], p.twist[0],
                                         p.accel[0])
        tau = pin.rnea(model, data, res.q[k], res.qd[k], v)
        assert np.abs(res.tau[k] - tau).max() <= 1e-9 * max(1.0, np.abs(tau).max())


# Tracking ----------------------------------------------------------------------------------

def _tool(robot: irb.Robot, task: TaskReference, res: irb.SimResult) -> dict:
    assert res.ok, res.message
    return tool_errors(robot, task, res.t, res.q).summary()


@pytest.mark.parametrize("kind", ["joint", "task"])
def test_continuous_control_tracks_the_path_to_the_done_when_bound(
        robot: irb.Robot, setup: tuple, kind: str) -> None:
    name, _, traj, task = setup
    k0, k1 = gains_from_bandwidth(20.0)
    ctrl = flat_feedback(k0, k1) if kind == "joint" else task_flat_feedback(task, k0, k1)
    cont = _tool(robot, task, irb.simulate(robot, traj, ctrl))
    zoh = _tool(robot, task, irb.simulate(robot, traj, ctrl, control="zoh",
                                          control_rate=1000.0))
    assert cont["max_position_error_mm"] <= DONE_WHEN_MM
    # measured about 1e-9 mm / 1e-9 mrad: integration round-off, far inside the bound
    assert cont["max_position_error_mm"] < 1e-6 and cont["max_orientation_error_mrad"] < 1e-6
    # a 1 kHz hold costs micrometres: reported, bounded, far above the continuous figure
    assert 100 * cont["max_position_error_mm"] < zoh["max_position_error_mm"] < 0.05
    assert 100 * cont["max_orientation_error_mrad"] < zoh["max_orientation_error_mrad"] < 0.05


def test_the_c_zoh_loop_matches_dop853_on_the_same_rhs(robot: irb.Robot, setup: tuple) -> None:
    _, _, traj, task = setup
    ctrl = task_flat_feedback(task)
    kw = {"control": "zoh", "control_rate": 1000.0, "duration": 0.3}
    a = irb.simulate(robot, traj, ctrl, **kw)
    b = irb.simulate(robot, traj, ctrl, integrator="dop853", **kw)
    assert a.ok and b.ok and np.abs(a.q - b.q).max() < 1e-11


def test_task_space_control_recovers_from_an_offset_as_the_error_dynamics_predict(
        robot: irb.Robot, setup: tuple) -> None:
    # Exact model: the position error obeys e'' + 40 e' + 400 e = 0 exactly (the orientation
    # error only to first order), from e(0) = e0, e'(0) = 0 (the arm starts at rest):
    # e(t) = e0 (1 + 20 t) exp(-20 t).
    _, sc, traj, task = setup
    q0 = sc.reference.q[0] + np.array([0.005, -0.004, 0.003, 0.004, -0.003, 0.005])
    res = irb.simulate(robot, traj, task_flat_feedback(task), q0=q0)
    assert res.ok
    err = tool_errors(robot, task, res.t, res.q)
    e = robot.fk(res.q)[:, :3, 3] - task.sample(res.t).poses[:, :3, 3]
    predicted = e[0] * ((1 + 20 * res.t) * np.exp(-20 * res.t))[:, None]
    assert err.position[0] > 1e-3  # metres: a few mm off
    assert np.abs(e - predicted).max() < 1e-6 * err.position[0]
    assert err.position[-1] < 1e-9 and err.orientation[-1] < 1e-9  # back on the path


# Singularities -----------------------------------------------------------------------------

Q_SINGULAR = np.array([0.2, 0.3, -0.4, 0.5, 0.0, -0.3])  # q5 = 0: axes 4 and 6 aligned


def test_a_singular_jacobian_is_a_status_not_numbers(robot: irb.Robot, setup: tuple) -> None:
    _, _, traj, task = setup
    ctrl = task_flat_feedback(task)
    with pytest.raises(SingularJacobianError, match="singular .* condition number"):
        task_acceleration(robot, ctrl, 0.0, Q_SINGULAR, np.zeros(6))
    near = Q_SINGULAR.copy()
    near[4] = 1e-9
    with pytest.raises(SingularJacobianError):
        task_acceleration(robot, ctrl, 0.0, near, np.zeros(6))
    for integrator in ("rk4", "sdirk3", "dop853"):
        res = irb.simulate(robot, traj, ctrl, q0=Q_SINGULAR, duration=0.2, integrator=integrator)
        assert res.status == "singular" and res.diverged_at_s == 0.0
        assert res.diverged_joint is None and "Jacobian is singular" in res.message
        summary = res.summary()
        assert summary["max_abs_error_rad"] is None and summary["diverged_quantity"] == "jacobian"


def test_approaching_a_singularity_stops_where_the_condition_bound_is_crossed(
        robot: irb.Robot) -> None:
    # From q5 = 0.5 towards q5 = 0.01: cond_1(J) grows like 7 / q5, past 300 near q5 = 0.024.
    qa = np.array([0.2, 0.3, -0.4, 0.5, 0.5, -0.3])
    qb = qa.copy()
    qb[4] = 0.01
    task = TaskReference(cart.CartesianPath.line(robot.fk(qa), robot.fk(qb)), 1.0)
    bound = 300.0
    ctrl = task_flat_feedback(task, max_condition=bound)
    for control in ("continuous", "zoh"):
        res = irb.simulate(robot, irb.hold(qa, 1.0), ctrl, control=control, saturate=False)
        assert res.status == "singular" and 0.5 < res.diverged_at_s < 1.0
        assert np.all(np.isfinite(res.q)) and res.t[-1] < res.diverged_at_s
        last = task_acceleration(robot, task_flat_feedback(task), res.t[-1], res.q[-1],
                                 res.qd[-1])[2]
        assert 0.8 * bound < last <= bound
    assert irb.simulate(robot, irb.hold(qa, 1.0), task_flat_feedback(task)).ok


# Inputs ------------------------------------------------------------------------------------

def test_bad_task_inputs_are_refused_by_name(setup: tuple) -> None:
    _, sc, _, task = setup
    with pytest.raises(TypeError, match="task: expected a TaskReference"):
        task_flat_feedback(sc.path)
    # no task: the path comes with simulate(robot, path, ...); a joint trajectory has none
    with pytest.raises(ValueError, match="has no tool path: pass the Cartesian path"):
        irb.simulate(irb.IRB140(), irb.paper_trajectory(), Controller("task"))
    with pytest.raises(ValueError, match="max_condition"):
        task_flat_feedback(task, max_condition=0.5)
    with pytest.raises(ValueError, match="duration"):
        TaskReference(sc.path, 0.0)
    with pytest.raises(ValueError, match="t0"):
        TaskReference(sc.path, 1.0, t0=float("nan"))
    with pytest.raises(TypeError, match="path: expected a CartesianPath"):
        TaskReference("line", 1.0)
    with pytest.raises(ValueError, match="kp|k0"):
        task_flat_feedback(task, kp=np.ones(5)).gains(6)


# Scenarios, study and command line ---------------------------------------------------------

@pytest.mark.parametrize("name", sorted(BUILDERS))
def test_task_scenarios_report_tool_errors_in_mm_and_mrad(name: str, tmp_path: object) -> None:
    rep = scenario_report(name)
    kinds = {(c.controller.kind, r.control) for c, r in rep.runs}
    assert kinds >= {("flat", "continuous"), ("flat", "zoh"), ("task", "continuous"),
                     ("task", "zoh")}
    for case, res in rep.runs:
        tool = res.notes["tool"]
        assert res.ok and tool["max_position_error_mm"] >= tool["rms_position_error_mm"]
        if "off" not in case.label and res.control == "continuous":
            assert tool["max_position_error_mm"] <= DONE_WHEN_MM
        if "off" in case.label:
            assert tool["max_position_error_mm"] > 1.0 and tool["final_position_error_mm"] < 1e-6
    table = render.table(rep)
    assert "position max / RMS (mm)" in table and "orientation max / RMS (mrad)" in table
    assert table.count("\n") == len(rep.runs) + 1
    paths = render.plot(rep, tmp_path / f"{name}.png")
    assert len(paths) == 1 and paths[0].stat().st_size > 20_000


def test_cli_runs_a_task_scenario(tmp_path: object, capsys: object) -> None:
    out, fig = tmp_path / "arc.json", tmp_path / "arc.png"
    code = main(["simulate", "--scenario", "task-arc", "--controller", "task-flat", "--control",
                 "zoh", "--control-rate", "1000", "--json", str(out), "--plot", str(fig)])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["controller"] == "task-flat" and data["control"] == "zoh"
    assert 0 < data["notes"]["tool"]["max_position_error_mm"] < 0.05
    assert fig.stat().st_size > 20_000
    assert "(mm)" in capsys.readouterr().out
    assert "task-line" in SCENARIOS and "task-arc" in SCENARIOS
