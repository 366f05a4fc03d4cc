"""The closed loop's analytic Jacobian (irbf_sim_rhs_jacobian, ClosedLoop.jacobian).

Oracle: Richardson-extrapolated central differences of the C right-hand side itself
(ClosedLoop.rhs), O(h^4), on a plant with armature, viscous and Coulomb friction, for every
controller kind, with the controller on the exact model and on a mismatched one (its own
theta), with and without gravity, integral action, saturation and a held (ZOH) torque.
Then the uses: SDIRK3 runs with the analytic Newton matrix against the same runs with the
finite-difference one, and the stability report against its finite-difference version.
"""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.kinematics import cartesian as cart
from irb140_fast.sim.closed_loop import ClosedLoop
from irb140_fast.sim.controllers import PAPER_KI
from irb140_fast.sim.stability import check_loop
from irb140_fast.sim.task import TaskReference

JAC_RTOL = 1e-6  # per row, relative to the row's largest entry
#: A posture away from the wrist singularity (q5 = 0 at the paper's start), where the
#: task-space law is well conditioned.
Q_TASK = np.array([0.3, 0.2, -0.4, 0.5, 0.9, -0.3])
TOOL_STEP = np.array([[1, 0, 0, 0.05], [0, 1, 0, 0.02], [0, 0, 1, 0.03], [0, 0, 0, 1.0]])


@pytest.fixture(scope="module")
def plant(robot: irb.Robot) -> irb.Robot:
    rng = np.random.default_rng(7)
    fr = np.column_stack([rng.uniform(0.01, 0.5, robot.n), rng.uniform(0.1, 3.0, robot.n),
                          rng.uniform(0.1, 2.0, robot.n)])
    return robot.with_parameters(friction=fr)


@pytest.fixture(scope="module")
def mismatched(robot: irb.Robot) -> irb.Robot:
    return irb.sim.with_payload(irb.sim.scaled_inertia(robot, 1.15), 1.5, (0.0, 0.0, 0.05))


def _richardson(loop: ClosedLoop, t: float, x: np.ndarray, held: np.ndarray | None,
                h: float = 1e-4) -> np.ndarray:
    def central(step: float) -> np.ndarray:
        cols = []
        for j in range(x.size):
            xp, xm = x.copy(), x.copy()
            xp[j] += step
            xm[j] -= step
            cols.append((loop.rhs(t, xp, held)[0] - loop.rhs(t, xm, held)[0]) / (2 * step))
        return np.array(cols).T
    return (4 * central(h / 2) - central(h)) / 3


def _assert_jacobian(loop: ClosedLoop, t: float, x: np.ndarray,
                     held: np.ndarray | None = None) -> np.ndarray:
    a = loop.jacobian(t, x, held)
    ref = _richardson(loop, t, x, held)
    scale = np.abs(ref).max(axis=1, keepdims=True)
    assert np.all(scale[:12] > 0)  # q' and q'' rows are never identically zero
    err = np.abs(a - ref) / np.where(scale > 0, scale, 1.0)
    assert err.max() < JAC_RTOL, (err.max(), np.unravel_index(err.argmax(), err.shape))
    return a


def _joint_controllers(model: irb.Robot) -> dict[str, irb.sim.Controller]:
    return {
        "flat": irb.sim.flat_feedback(ki=3.0),
        "flat-no-gravity-mismatched": irb.sim.flat_feedback(gravity=False, ki=2.0, model=model),
        "pd": irb.sim.pd(),
        "pid-gravity-mismatched": irb.sim.pd(ki=5.0, gravity=True, model=model),
        "gravity-mismatched": irb.sim.gravity_compensation(model),
        "feedforward": irb.sim.flat_feedforward(),
        "zero": irb.sim.zero_torque(),
    }


def _state(rng: np.random.Generator, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    return np.concatenate([q + rng.normal(scale=0.05, size=q.size),
                           qd + rng.normal(scale=0.3, size=q.size),
                           rng.normal(scale=0.02, size=q.size)])


@pytest.mark.parametrize("name", sorted(_joint_controllers(irb.IRB140())))
def test_joint_space_loop_jacobian_matches_central_differences(
        plant: irb.Robot, mismatched: irb.Robot, paper: irb.Trajectory, name: str) -> None:
    loop = ClosedLoop(plant, _joint_controllers(mismatched)[name], paper)
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    for t in rng.uniform(paper.t_start, paper.t_end, 4):
        q, qd = paper.evaluate(t)[:2]
        a = _assert_jacobian(loop, t, _state(rng, q, qd))
        np.testing.assert_array_equal(a[:6], np.eye(18)[6:12])  # q' = qd exactly
        zdot = a[12:]  # z' = q - q*
        np.testing.assert_array_equal(zdot, np.eye(18)[:6])


@pytest.mark.parametrize("exact", [True, False])
def test_task_space_loop_jacobian_matches_central_differences(
        plant: irb.Robot, mismatched: irb.Robot, exact: bool) -> None:
    task = TaskReference(cart.CartesianPath.line(plant.fk(Q_TASK), plant.fk(Q_TASK) @ TOOL_STEP),
                         1.0)
    ctrl = irb.sim.task_flat_feedback(task, ki=np.arange(1.0, 7.0)) if exact else \
        irb.sim.task_flat_feedback(task, gravity=False, model=mismatched)
    loop = ClosedLoop(plant, ctrl, irb.hold(Q_TASK, 1.0))
    rng = np.random.default_rng(11 + exact)
    for t in rng.uniform(0.0, 1.0, 4):
        _assert_jacobian(loop, t, _state(rng, Q_TASK, np.zeros(6)))


def test_a_held_torque_leaves_only_the_plant(plant: irb.Robot, paper: irb.Trajectory) -> None:
    loop = ClosedLoop(plant, irb.sim.pd(ki=5.0, gravity=True), paper)
    rng = np.random.default_rng(2)
    x = _state(rng, *paper.evaluate(1.3)[:2])
    tau = rng.normal(scale=5.0, size=6)
    a = _assert_jacobian(loop, 1.3, x, tau)
    dq, dqd, _ = plant.forward_dynamics_derivatives(x[:6], x[6:12], tau)
    np.testing.assert_allclose(a[6:12, :6], dq, rtol=1e-12, atol=1e-12 * np.abs(dq).max())
    np.testing.assert_allclose(a[6:12, 6:12], dqd, rtol=1e-12, atol=1e-12 * np.abs(dqd).max())
    assert not a[:, 12:].any() and not a[12:].any()  # z' = 0 and nothing depends on z


def test_a_saturated_joint_does_not_feed_back(plant: irb.Robot, paper: irb.Trajectory) -> None:
    ctrl = irb.sim.pd(ki=5.0, gravity=True)
    rng = np.random.default_rng(4)
    x = _state(rng, *paper.evaluate(2.0)[:2])
    tau = ClosedLoop(plant, ctrl, paper).rhs(2.0, x)[1]
    limit = np.where(np.arange(6) % 2 == 0, 0.5 * np.abs(tau), 10.0 * np.abs(tau) + 1.0)
    loop = ClosedLoop(plant, ctrl, paper, tau_limit=limit)
    a = _assert_jacobian(loop, 2.0, x)
    _, held_tau = loop.rhs(2.0, x)
    plant_only = loop.jacobian(2.0, x, held_tau)
    clipped = a[6:12] - plant_only[6:12]  # = M^-1 dtau/dx: only the unclipped joints' rows
    minv = plant.forward_dynamics_derivatives(x[:6], x[6:12], held_tau)[2]
    dtau = np.linalg.solve(minv, clipped)
    assert np.abs(dtau[0::2]).max() < 1e-9 * np.abs(dtau[1::2]).max()


def test_fd_switch_gives_the_former_jacobian(plant: irb.Robot, paper: irb.Trajectory) -> None:
    ctrl = irb.sim.flat_feedback(ki=3.0)
    x = _state(np.random.default_rng(9), *paper.evaluate(0.7)[:2])
    a = ClosedLoop(plant, ctrl, paper).jacobian(0.7, x)
    fd = ClosedLoop(plant, ctrl, paper, fd_jacobian=True).jacobian(0.7, x)
    ref = _richardson(ClosedLoop(plant, ctrl, paper), 0.7, x, None)
    scale = np.abs(ref).max(axis=1, keepdims=True)
    fd_err = (np.abs(fd - ref) / scale).max()
    assert 1e-12 < fd_err < 1e-4  # forward differences: about sqrt(eps), not exact
    assert (np.abs(a - ref) / scale).max() < fd_err  # the analytic one is closer


# The uses --------------------------------------------------------------------------------

SDIRK_CASES = {
    "pd-gravity": dict(controller=irb.sim.pd(gravity=True)),
    "pd": dict(controller=irb.sim.pd()),
    "pid-gravity": dict(controller=irb.sim.pd(ki=PAPER_KI, gravity=True)),
    "flat-noise": dict(controller=irb.sim.flat_feedback(), noise_q=1e-4, seed=3),
    "flat-zoh": dict(controller=irb.sim.flat_feedback(ki=1.0), control="zoh",
                     control_rate=1000.0),
}


@pytest.mark.parametrize("case", sorted(SDIRK_CASES))
def test_sdirk3_with_the_analytic_newton_matrix_gives_the_fd_run(
        robot: irb.Robot, paper: irb.Trajectory, case: str) -> None:
    kw = dict(SDIRK_CASES[case], integrator="sdirk3", dt=1e-3, duration=0.5,
              q0=paper(0.0) + 0.01)
    analytic = irb.simulate(robot, paper, **kw)
    fd = irb.simulate(robot, paper, jacobian="fd", **kw)
    assert analytic.status == fd.status
    np.testing.assert_allclose(analytic.q, fd.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(analytic.qd, fd.qd, rtol=0, atol=1e-6)
    assert analytic.notes["step_splits"] == fd.notes["step_splits"]


def test_sdirk3_task_space_with_the_analytic_newton_matrix(robot: irb.Robot) -> None:
    path = cart.CartesianPath.line(robot.fk(Q_TASK), robot.fk(Q_TASK) @ TOOL_STEP)
    kw = dict(integrator="sdirk3", dt=1e-3, duration=0.5, q0=Q_TASK)
    ctrl = irb.sim.task_flat_feedback(kp=1e4, kd=200.0)
    analytic = irb.simulate(robot, path, ctrl, **kw)
    fd = irb.simulate(robot, path, ctrl, jacobian="fd", **kw)
    assert analytic.ok and fd.ok
    np.testing.assert_allclose(analytic.q, fd.q, rtol=0, atol=1e-10)


def test_simulate_refuses_an_unknown_jacobian(robot: irb.Robot, paper: irb.Trajectory) -> None:
    with pytest.raises(ValueError, match="jacobian: expected 'analytic' or 'fd'"):
        irb.simulate(robot, paper, "pd", integrator="sdirk3", jacobian="exact")


@pytest.mark.parametrize("control", ["continuous", "zoh"])
@pytest.mark.parametrize("integrator", ["rk4", "euler", "sdirk3"])
def test_stability_report_analytic_matches_fd(robot: irb.Robot, mismatched: irb.Robot,
                                              paper: irb.Trajectory, integrator: str,
                                              control: str) -> None:
    for ctrl in (irb.sim.pd(ki=2.0, gravity=True), irb.sim.flat_feedback(model=mismatched),
                 irb.sim.pd(kp=50.0, kd=2.0, model=mismatched)):
        # one sample: with several the worst one is chosen by margins that may tie
        got = check_loop(robot, ctrl, paper, integrator, control, 1e-4, 1e-3, samples=1)
        ref = check_loop(robot, ctrl, paper, integrator, control, 1e-4, 1e-3, samples=1,
                         jacobian="fd")
        assert got is not None and ref is not None
        assert got["stable"] == ref["stable"] and got["joint"] == ref["joint"]
        assert got["spectral_radius"] == pytest.approx(ref["spectral_radius"], rel=1e-5)
        assert got["fastest_pole_per_s"] == pytest.approx(ref["fastest_pole_per_s"], rel=1e-5)
        assert "analytic" in got["basis"] and "finite-difference" in ref["basis"]


def test_stability_of_exact_flat_feedback_is_its_error_dynamics(robot: irb.Robot,
                                                                paper: irb.Trajectory) -> None:
    # On the exact model q'' = v: the loop's poles are those of s^2 + k1 s + k0 = 0 per joint,
    # gravity and Coriolis cancelled, so the linearisation must find exactly them.
    loop = check_loop(robot, irb.sim.flat_feedback(), paper, "rk4", "continuous", 1e-3, 1e-3)
    poles = irb.sim.error_poles(irb.sim.PAPER_K0, irb.sim.PAPER_K1)
    assert loop is not None
    assert loop["fastest_pole_per_s"] == pytest.approx(np.abs(poles).max(), rel=1e-9)
    assert loop["continuous_loop_stable"]
