"""Trajectories in the flat output: the paper's coefficients, boundary conditions, derivatives.

Oracles: the numbers printed in the paper (Section 4.1), a confluent Vandermonde system
solved by numpy, finite differences, and the affine angle map applied pointwise.
"""

from __future__ import annotations

from math import factorial

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.sim import hermite_coefficients

# Printed in the paper, Section 4.1: x1j* = a3 t^3 + a4 t^4 + a5 t^5 (t in s, over 5 s).
PAPER_PRINTED = np.array([
    [-0.1257, 0.0377, -0.0030],
    [0.0, 0.0, 0.0],
    [0.1257, -0.0377, 0.0030],
    [-0.2513, 0.0754, -0.0060],
    [0.0838, -0.0251, 0.0020],
    [0.2513, -0.0754, 0.0060],
])


def test_paper_coefficients_to_their_four_printed_digits() -> None:
    c = irb.paper_trajectory("paper").coefficients[0]  # (6, 6) ascending powers of t
    np.testing.assert_array_equal(np.round(c[:, 3:], 4), PAPER_PRINTED)
    np.testing.assert_allclose(c[:, :3], 0.0, atol=1e-15)


def test_printed_polynomials_are_in_seconds_not_normalised_time() -> None:
    # The paper writes tau = (t - t1)/(t2 - t1), but its numbers only reach the goal at t = 5 s.
    goal = np.array([-np.pi / 2, 0, np.pi / 2, -np.pi, np.pi / 3, np.pi])
    at = lambda t: PAPER_PRINTED @ np.array([t ** 3, t ** 4, t ** 5])  # noqa: E731
    np.testing.assert_allclose(at(5.0), goal, rtol=0.05)  # 4 printed digits, times 3125
    assert np.max(np.abs(at(1.0) - goal)) > 1.0


def test_rest_to_rest_meets_its_boundary_conditions() -> None:
    tr = irb.paper_trajectory("paper")
    goal = np.array([-np.pi / 2, 0, np.pi / 2, -np.pi, np.pi / 3, np.pi])
    for t, q_expected in ((0.0, np.zeros(6)), (5.0, goal)):
        q, qd, qdd, _ = tr.evaluate(t)
        np.testing.assert_allclose(q, q_expected, rtol=0, atol=1e-14)
        np.testing.assert_allclose(qd, 0.0, atol=1e-14)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-13)


def test_quintic_with_general_conditions_meets_them() -> None:
    rng = np.random.default_rng(3)
    q0, q1, v0, v1, a0, a1 = rng.normal(size=(6, 4))
    tr = irb.quintic(q0, q1, 2.5, qd0=v0, qd1=v1, qdd0=a0, qdd1=a1, t0=1.0)
    for t, expected in ((1.0, (q0, v0, a0)), (3.5, (q1, v1, a1))):
        got = tr.evaluate(t)[:3]
        for g, e in zip(got, expected):
            np.testing.assert_allclose(g, e, rtol=1e-12, atol=1e-12)


def _vandermonde_oracle(T: float, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Solve the confluent Vandermonde system for one joint directly."""
    m = len(start) + len(end)
    rows, rhs = [], []
    for t, conds in ((0.0, start), (T, end)):
        for k, value in enumerate(conds):
            row = [factorial(p) / factorial(p - k) * t ** (p - k) if p >= k else 0.0
                   for p in range(m)]
            rows.append(row)
            rhs.append(value)
    return np.linalg.solve(np.array(rows), np.array(rhs))


@pytest.mark.parametrize("orders", [(3, 3), (4, 4), (2, 3), (1, 1)])
def test_newton_hermite_coefficients_match_a_vandermonde_solve(orders: tuple) -> None:
    rng = np.random.default_rng(sum(orders))
    start, end = rng.normal(size=(orders[0], 3)), rng.normal(size=(orders[1], 3))
    c = hermite_coefficients(1.7, start, end)
    for j in range(3):
        np.testing.assert_allclose(c[j], _vandermonde_oracle(1.7, start[:, j], end[:, j]),
                                   rtol=1e-10, atol=1e-12)


def test_derivatives_up_to_jerk_match_finite_differences() -> None:
    tr = irb.paper_trajectory()
    t, h = np.linspace(0.3, 4.7, 9), 1e-4
    q, qd, qdd, qddd = tr.evaluate(t)
    qp, qdp, qddp, _ = tr.evaluate(t + h)
    qm, qdm, qddm, _ = tr.evaluate(t - h)
    np.testing.assert_allclose(qd, (qp - qm) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(qdd, (qdp - qdm) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(qddd, (qddp - qddm) / (2 * h), atol=1e-8)


def test_via_points_pass_through_and_are_c2_continuous() -> None:
    times = [0.0, 1.0, 2.5, 4.0]
    pts = np.array([[0.0, 1.0], [0.5, 0.8], [1.2, -0.3], [0.7, 0.0]])
    tr = irb.via_points(times, pts)
    np.testing.assert_allclose(tr(np.array(times)), pts, atol=1e-13)
    c = tr.coefficients
    for k in range(1, len(times) - 1):  # segment k-1 at its end == segment k at its start
        dt = times[k] - times[k - 1]
        powers = dt ** np.arange(c.shape[2])
        left = [c[k - 1] @ powers,
                c[k - 1][:, 1:] @ (np.arange(1, 6) * powers[:-1]),
                c[k - 1][:, 2:] @ (np.arange(2, 6) * np.arange(1, 5) * powers[:-2])]
        right = [c[k][:, 0], c[k][:, 1], 2 * c[k][:, 2]]
        for a, b in zip(left, right):
            np.testing.assert_allclose(a, b, atol=1e-12)
    # the default interior velocity is zero where the motion reverses (joint 1 at t = 2.5)
    assert tr.evaluate(2.5)[1][0] == pytest.approx(0.0, abs=1e-13)


def test_outside_the_planned_interval_the_trajectory_holds_at_rest() -> None:
    tr = irb.rest_to_rest(np.zeros(2), np.ones(2), 2.0, t0=1.0)
    q, qd, qdd, qddd = tr.evaluate(np.array([0.0, 3.5]))
    np.testing.assert_allclose(q, [[0, 0], [1, 1]], atol=1e-15)
    for d in (qd, qdd, qddd):
        np.testing.assert_array_equal(d, 0.0)


def test_mapping_to_abb_angles_is_pointwise() -> None:
    paper, abb = irb.paper_trajectory("paper"), irb.paper_trajectory("abb")
    t = np.linspace(0, 5, 11)
    np.testing.assert_allclose(abb(t), irb.paper_to_abb(paper(t)), atol=1e-14)
    with pytest.raises(ValueError, match="affine"):
        paper.mapped(lambda q: np.sin(q))


@pytest.mark.parametrize("call, match", [
    (lambda: irb.quintic(np.zeros(3), np.zeros(2), 1.0), "q1"),
    (lambda: irb.quintic(np.zeros(3), np.zeros(3), 0.0), "duration"),
    (lambda: irb.quintic(np.zeros(3), np.zeros(3), np.nan), "duration"),
    (lambda: irb.quintic(np.array([0, np.nan]), np.zeros(2), 1.0), "q0"),
    (lambda: irb.quintic(np.zeros(2), np.zeros(2), 1.0, qd0=[1, 2, 3]), "qd0"),
    (lambda: irb.via_points([0, 0, 1], np.zeros((3, 2))), "increasing"),
    (lambda: irb.via_points([0, 1], np.zeros((3, 2))), "positions"),
    (lambda: irb.Trajectory([0, 1], np.zeros((2, 2, 3))), "coefficients"),
    (lambda: irb.paper_trajectory("dh"), "convention"),
    (lambda: irb.paper_trajectory().evaluate(np.nan), "NaN"),
])
def test_bad_trajectory_inputs_are_refused_by_name(call: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()


def test_non_numeric_duration_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="duration"):
        irb.quintic(np.zeros(2), np.ones(2), "long")


def test_via_points_from_samples_with_velocities_and_accelerations() -> None:
    # A sampled reference (e.g. from inverse kinematics) becomes C2 quintic pieces.
    t = np.linspace(0.0, 2.0, 41)
    q, qd, qdd = np.sin(t)[:, None] * [1, 2], np.cos(t)[:, None] * [1, 2], \
        -np.sin(t)[:, None] * [1, 2]
    tr = irb.via_points(t, q, qd, qdd)
    got = tr.evaluate(t)
    for g, e in zip(got[:3], (q, qd, qdd)):
        np.testing.assert_allclose(g, e, atol=1e-12)
    left = tr.evaluate(t[1:-1] - 1e-9)  # the previous segment's end meets the point too
    np.testing.assert_allclose(left[1], qd[1:-1], atol=1e-7)
    np.testing.assert_allclose(left[2], qdd[1:-1], atol=1e-6)
    mid = 0.5 * (t[:-1] + t[1:])  # and in between it interpolates the sine to ~h^6
    np.testing.assert_allclose(tr(mid), np.sin(mid)[:, None] * [1, 2], atol=1e-10)
