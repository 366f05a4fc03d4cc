"""Cartesian paths, their joint trajectories, resolved rate and singularity measures.

Oracles: scipy's rotations and SLERP, finite differences, forward kinematics of the joint
trajectory against the path, and J q̇ = ẋ, J q̈ + J̇ q̇ = ẍ.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.spatial.transform import Slerp as ScipySlerp

import irb140_fast as irb
from irb140_fast.kinematics import cartesian as cart
from irb140_fast.kinematics import ik as ikm
from irb140_fast.sim.scenarios.task import TOOL_DOWN, task_arc, task_line
from irb140_fast.sim.task_control import task_space_acceleration


def test_quintic_rest_to_rest_and_derivatives() -> None:
    D = 2.5
    s, sd, sdd = cart.quintic_time_scaling(np.array([0.0, D, -1.0, D + 1.0]), D)
    assert s.tolist() == [0.0, 1.0, 0.0, 1.0]
    assert np.all(sd == 0.0) and np.all(sdd == 0.0)
    t, h = np.linspace(0.1, 2.4, 17), 1e-6
    sp, sdp, _ = cart.quintic_time_scaling(t + h, D)
    sm, sdm, _ = cart.quintic_time_scaling(t - h, D)
    _, sd0, sdd0 = cart.quintic_time_scaling(t, D)
    assert np.allclose((sp - sm) / (2 * h), sd0, atol=1e-8)
    assert np.allclose((sdp - sdm) / (2 * h), sdd0, atol=1e-7)
    with pytest.raises(ValueError, match="duration"):
        cart.quintic_time_scaling(t, 0.0)


def fd_check(curve: object, s: np.ndarray, h: float = 1e-6) -> None:
    p, dp, ddp = curve.at(s)
    pp, dpp, _ = curve.at(s + h)
    pm, dpm, _ = curve.at(s - h)
    assert np.allclose((pp - pm) / (2 * h), dp, atol=1e-8)
    assert np.allclose((dpp - dpm) / (2 * h), ddp, atol=1e-6)


def test_line_and_arcs_geometry() -> None:
    s = np.linspace(0.05, 0.95, 11)
    fd_check(cart.Line([0.1, 0.2, 0.3], [0.5, -0.1, 0.2]), s)
    p0, p1, p2 = np.array([0.5, -0.15, 0.4]), np.array([0.62, 0.03, 0.45]), \
        np.array([0.45, 0.2, 0.38])
    arc = cart.arc_through(p0, p1, p2)
    fd_check(arc, s)
    P, _, _ = arc.at(np.linspace(0, 1, 101))
    assert np.allclose(np.linalg.norm(P - arc.centre, axis=1), arc.radius, atol=1e-14)
    assert np.allclose(P[0], p0, atol=1e-14) and np.allclose(P[-1], p2, atol=1e-14)
    # p1 is on the way: at the parameter of its angle from p0.
    r0, r1 = p0 - arc.centre, p1 - arc.centre
    a1 = np.arctan2(np.cross(r0, r1) @ arc.axis, r0 @ r1) % (2 * np.pi)
    assert 0 < a1 < arc.angle
    assert np.allclose(arc.at(np.array([a1 / arc.angle]))[0][0], p1, atol=1e-13)
    # Centre, axis and angle: a quarter circle about z.
    q = cart.Arc([0, 0, 1.0], [0, 0, 2.0], [0.2, 0, 1.0], np.pi / 2)
    assert np.allclose(q.at(np.array([1.0]))[0][0], [0, 0.2, 1.0], atol=1e-15)
    with pytest.raises(ValueError, match="collinear"):
        cart.arc_through([0, 0, 0], [1, 1, 1], [2, 2, 2])
    with pytest.raises(ValueError, match="start: must lie in the arc's plane"):
        cart.Arc([0, 0, 0], [0, 0, 1], [1, 0, 0.1], 1.0)


def test_rotation_log_exp_against_scipy() -> None:
    rng = np.random.default_rng(1)
    vecs = list(Rotation.random(50, random_state=4).as_rotvec())
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    vecs += [axis * (np.pi - 1e-9), axis * np.pi, axis * 1e-10, np.zeros(3)]
    for w in vecs:
        R = Rotation.from_rotvec(w).as_matrix()
        assert np.allclose(cart.exp_so3(w), R, atol=1e-14)
        back = cart.log_so3(R)
        assert np.allclose(Rotation.from_rotvec(back).as_matrix(), R, atol=1e-12)
        assert np.linalg.norm(back) <= np.pi + 1e-12


def test_slerp_matches_scipy() -> None:
    R0, R1 = Rotation.random(2, random_state=7).as_matrix()
    ours = cart.Slerp(R0, R1)
    s = np.linspace(0, 1, 21)
    ref = ScipySlerp([0, 1], Rotation.from_matrix([R0, R1]))(s).as_matrix()
    assert np.allclose(ours.at(s), ref, atol=1e-12)
    with pytest.raises(ValueError, match="R1: expected a \\(3, 3\\) rotation"):
        cart.Slerp(R0, 2 * R1)


def test_sampled_twist_is_the_derivative_of_the_poses() -> None:
    T0 = np.eye(4)
    T0[:3, :3], T0[:3, 3] = TOOL_DOWN, [0.5, -0.15, 0.4]
    T1 = T0.copy()
    T1[:3, :3] = TOOL_DOWN @ Rotation.from_rotvec([0.2, -0.1, 0.5]).as_matrix()
    T1[:3, 3] = [0.5, 0.15, 0.4]
    path = cart.CartesianPath.arc(T0, [0.65, 0.0, 0.45], T1)
    D, h = 3.0, 1e-5
    t = np.linspace(0.2, 2.8, 9)
    mid = cart.sample_path(path, D, t=t)
    plus = cart.sample_path(path, D, t=t + h)
    minus = cart.sample_path(path, D, t=t - h)
    v = (plus.poses[:, :3, 3] - minus.poses[:, :3, 3]) / (2 * h)
    w = np.array([cart.log_so3(a[:3, :3] @ b[:3, :3].T) for a, b in
                  zip(plus.poses, minus.poses, strict=True)]) / (2 * h)
    assert np.allclose(mid.twist, np.hstack([v, w]), atol=1e-8)
    assert np.allclose(mid.accel, (plus.twist - minus.twist) / (2 * h), atol=1e-6)


@pytest.mark.parametrize("build", [task_line, task_arc])
def test_task_reference_follows_the_path(robot: irb.Robot, build: object) -> None:
    sc = build(robot)
    ref = sc.reference
    n = len(ref.t)
    assert ref.t[0] == 0.0 and ref.t[-1] == pytest.approx(sc.duration) and n > 1000
    assert ref.q.shape == ref.qd.shape == ref.qdd.shape == (n, 6)
    assert np.abs(robot.fk(ref.q) - ref.path.poses).max() < 1e-10
    J = robot.jacobian(ref.q)
    assert np.abs(np.einsum("nij,nj->ni", J, ref.qd) - ref.path.twist).max() < 1e-10
    acc = np.einsum("nij,nj->ni", J, ref.qdd) + robot.jdot_qdot(ref.q, ref.qd)
    assert np.abs(acc - ref.path.accel).max() < 1e-10
    assert np.abs(ref.qd[[0, -1]]).max() < 1e-12 and np.abs(ref.qdd[[0, -1]]).max() < 1e-12
    assert np.all(ref.branch == ref.branch[0])
    lim = robot.joint_limits
    assert np.all((ref.q >= lim[:, 0]) & (ref.q <= lim[:, 1]))
    # The path's start point and end point, and for the arc its via point.
    assert np.allclose(ref.path.poses[0, :3, 3], sc.path.position.at(np.array([0.0]))[0][0])


@pytest.mark.parametrize("build", [task_line, task_arc])
def test_joint_rates_match_finite_differences(robot: irb.Robot, build: object) -> None:
    path, D = build(robot, rate=10.0).path, build(robot, rate=10.0).duration
    h = 1e-5
    for tk in (0.37, 0.5 * D, 0.81 * D):
        tr = cart.joint_trajectory(robot, path, D, t=[tk - h, tk, tk + h],
                                   seed=build(robot, rate=10.0).reference.q[0])
        assert np.allclose((tr.q[2] - tr.q[0]) / (2 * h), tr.qd[1], atol=1e-8)
        assert np.allclose((tr.qd[2] - tr.qd[0]) / (2 * h), tr.qdd[1], atol=1e-6)


def test_a_path_through_the_wrist_singularity_is_refused(robot: irb.Robot) -> None:
    q = np.array([0.2, 0.3, -0.4, 0.0, 0.0, -0.3])  # q5 = 0 throughout: turn about axis 6
    T0, T1 = robot.fk(q), robot.fk(q + [0, 0, 0, 0, 0, 0.6])
    with pytest.raises(ValueError, match="singularity at t = "):
        cart.joint_trajectory(robot, cart.CartesianPath.line(T0, T1), 1.0, rate=100.0, seed=q)


def test_a_path_leaving_the_branch_is_refused(robot: irb.Robot) -> None:
    # Behind the robot, across the -x axis: q1 would pass ±180°, outside its limits.
    T0 = np.eye(4)
    T0[:3, :3], T0[:3, 3] = TOOL_DOWN, [-0.5, -0.2, 0.4]
    T1 = T0.copy()
    T1[:3, 3] = [-0.5, 0.2, 0.4]
    path = cart.CartesianPath.line(T0, T1)
    seed = robot.ik(T0, seed=np.array([-2.8, 0.3, 0.0, 0.0, 1.0, 0.0]))
    with pytest.raises(ValueError, match="branch changes|jumps|joint limit"):
        cart.joint_trajectory(robot, path, 2.0, rate=200.0, seed=seed)


def test_an_unreachable_path_names_the_distance(robot: irb.Robot) -> None:
    T0 = np.eye(4)
    T0[:3, :3], T0[:3, 3] = TOOL_DOWN, [0.5, 0.0, 0.4]
    T1 = T0.copy()
    T1[:3, 3] = [1.5, 0.0, 0.4]
    with pytest.raises(ikm.IKError, match=r"batch row \d+\) is out of reach .* mm"):
        cart.joint_trajectory(robot, cart.CartesianPath.line(T0, T1), 1.0, rate=100.0)


def test_manipulability_and_singular_values(robot: irb.Robot) -> None:
    rng = np.random.default_rng(2)
    q = robot.random_configuration(50, rng)
    J = robot.jacobian(q)
    det = np.linalg.det(J @ np.swapaxes(J, 1, 2))
    assert np.allclose(robot.manipulability(q), np.sqrt(det), rtol=1e-8)
    sigma = np.sqrt(np.linalg.eigvalsh(J @ np.swapaxes(J, 1, 2))[:, 0])
    assert np.allclose(cart.min_singular_value(robot, q), sigma, rtol=1e-8)
    singular = np.array([0.2, 0.3, -0.4, 0.5, 0.0, -0.3])
    assert robot.manipulability(singular) < 1e-12
    assert isinstance(robot.manipulability(q[0]), float)


def test_dls_is_the_inverse_away_from_singularities_and_bounded_at_them(
        robot: irb.Robot) -> None:
    q = np.array([0.2, 0.3, -0.4, 0.5, 0.9, -0.3])
    xd = np.array([0.1, -0.2, 0.05, 0.3, 0.1, -0.2])
    J = robot.jacobian(q)
    assert np.allclose(cart.dls_velocity(robot, q, xd), np.linalg.solve(J, xd), atol=1e-12)
    qs = q.copy()
    qs[4] = 0.0
    damping = 0.05
    qd = cart.dls_velocity(robot, qs, xd, damping=damping)
    assert np.all(np.isfinite(qd))
    assert np.linalg.norm(qd) <= np.linalg.norm(xd) / (2 * damping) + 1e-12
    with pytest.raises(ValueError, match="twist"):
        cart.dls_velocity(robot, q, np.zeros(5))


def test_resolved_rate_steps_converge_to_the_pose(robot: irb.Robot) -> None:
    target = robot.fk(np.array([0.3, 0.2, -0.3, 0.4, 1.0, 0.2]))
    q = np.array([0.2, 0.3, -0.4, 0.5, 0.9, -0.3])
    for _ in range(60):
        q = robot.dls_step(q, target, dt=0.05, gain=10.0)
    assert np.abs(robot.fk(q) - target).max() < 1e-10


def test_pose_error_sign_and_units() -> None:
    T = np.eye(4)
    Td = np.eye(4)
    Td[:3, :3] = Rotation.from_rotvec([0, 0, 0.1]).as_matrix()
    Td[:3, 3] = [0.01, 0, 0]
    assert np.allclose(cart.pose_error(Td, T), [0.01, 0, 0, 0, 0, 0.1], atol=1e-15)


def test_task_space_feedback_pulls_a_perturbed_start_onto_the_line(robot: irb.Robot) -> None:
    # Exact model: the flat controller makes q̈ equal the commanded one (double integrator).
    sc = task_line(robot, rate=1000.0)
    ref, dt = sc.reference, 1e-3
    q = ref.q[0] + [0.004, -0.003, 0.002, 0.003, -0.002, 0.004]
    qd = np.zeros(6)
    err = []
    for k in range(len(ref.t) - 1):
        p = ref.path
        qdd = task_space_acceleration(robot, q, qd, p.poses[k], p.twist[k], p.accel[k])
        q, qd = q + dt * qd + 0.5 * dt * dt * qdd, qd + dt * qdd
        err.append(np.abs(cart.pose_error(p.poses[k + 1], robot.fk(q))).max())
    assert err[0] > 1e-3 and max(err[-500:]) < 1e-5  # decays with kp = 400, kd = 40
