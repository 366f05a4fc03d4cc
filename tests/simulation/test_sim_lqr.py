"""Time-varying LQR along the flat reference (irb.sim.lqr_feedback).

Oracles: scipy's solve_discrete_are (the Riccati pass converges to it on a time-invariant
model), scipy's expm (the ZOH discretisation), the control law recomputed in numpy from the
gain table (the C controller), central differences of the loop (its Jacobian), and the
tracking of the paper's trajectory on the exact model at 1 kHz ZOH.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm, solve_discrete_are

import irb140_fast as irb
from irb140_fast.sim.closed_loop import ClosedLoop
from irb140_fast.sim.lqr import (
    discretize,
    expm_batch,
    gain_table,
    riccati_backward,
    weight_matrices,
)
from irb140_fast.study import render

Q_DIAG = np.r_[np.full(6, 1e8), np.full(6, 1e4)]
ZOH = {"control": "zoh", "control_rate": 1000.0}


def test_riccati_pass_converges_to_the_discrete_are(robot: irb.Robot) -> None:
    q = np.array([0.2, 0.4, -0.3, 0.5, 0.8, -0.2])
    A, B = robot.linearize(q, np.zeros(6), robot.gravity(q))
    Ad, Bd = discretize(A, B, 1e-3)
    Q, R = np.diag(Q_DIAG), np.diag([1.0, 1.0, 2.0, 5.0, 5.0, 10.0])
    steps = 4000
    K, P = riccati_backward(np.repeat(Ad[None], steps, 0), np.repeat(Bd[None], steps, 0), Q, R,
                            Q)
    P_are = solve_discrete_are(Ad, Bd, Q, R)
    K_are = np.linalg.solve(R + Bd.T @ P_are @ Bd, Bd.T @ P_are @ Ad)
    np.testing.assert_allclose(P[0], P_are, rtol=1e-8, atol=1e-8 * np.abs(P_are).max())
    np.testing.assert_allclose(K[0], K_are, rtol=1e-7, atol=1e-8 * np.abs(K_are).max())
    assert np.abs(K[-1] - K_are).max() > 1e-3 * np.abs(K_are).max()  # the horizon matters
    # started from the ARE solution, every step stays there
    K2, P2 = riccati_backward(Ad[None].repeat(3, 0), Bd[None].repeat(3, 0), Q, R, P_are)
    np.testing.assert_allclose(K2, np.broadcast_to(K_are, K2.shape), rtol=1e-8,
                               atol=1e-9 * np.abs(K_are).max())


def test_zoh_discretisation_is_the_matrix_exponential(robot: irb.Robot,
                                                      paper: irb.Trajectory) -> None:
    t = np.array([0.0, 1.7, 3.1])
    q, qd, qdd = paper.evaluate(t)[:3]
    A, B = robot.linearize(q, qd, robot.inverse_dynamics(q, qd, qdd))
    Ad, Bd = discretize(A, B, 1e-3)
    for k in range(3):
        aug = np.zeros((18, 18))
        aug[:12, :12], aug[:12, 12:] = A[k], B[k]
        ref = expm(1e-3 * aug)
        np.testing.assert_allclose(Ad[k], ref[:12, :12], rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(Bd[k], ref[:12, 12:], rtol=1e-11,
                                   atol=1e-13 * np.abs(ref[:12, 12:]).max())
    rng = np.random.default_rng(1)
    a = rng.normal(size=(4, 9, 9)) * 3.0
    np.testing.assert_allclose(expm_batch(a), np.array([expm(x) for x in a]), rtol=1e-11,
                               atol=1e-12 * np.abs(expm(a[0])).max())


def test_the_c_controller_applies_the_gain_table(robot: irb.Robot,
                                                 paper: irb.Trajectory) -> None:
    ctrl = irb.sim.lqr_feedback(Q_DIAG, 1.0)
    t0, K = gain_table(robot, paper, *weight_matrices(ctrl, 6), 1e-3)
    assert t0 == paper.t_start and K.shape == (5001, 6, 12)
    loop = ClosedLoop(robot, ctrl, paper, control_period=1e-3)
    rng = np.random.default_rng(5)
    for t in (-0.5, 0.0, 0.0015, 2.3456, 4.9999, 5.0, 7.0):
        qr, qdr, qddr = paper.evaluate(t)[:3]
        x = np.concatenate([qr + rng.normal(scale=0.01, size=6),
                            qdr + rng.normal(scale=0.1, size=6), np.zeros(6)])
        k = int(np.clip(np.floor(t / 1e-3 + 1e-6), 0, K.shape[0] - 1))
        expected = robot.inverse_dynamics(qr, qdr, qddr) - K[k] @ (x[:12] - np.r_[qr, qdr])
        _, tau = loop.rhs(t, x)
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-10)
        a = loop.jacobian(t, x)
        h = 1e-6
        cols = [(loop.rhs(t, x + h * e)[0] - loop.rhs(t, x - h * e)[0]) / (2 * h)
                for e in np.eye(18)]
        ref = np.array(cols).T
        scale = np.abs(ref).max(axis=1, keepdims=True)
        assert (np.abs(a - ref) / scale).max() < 1e-6


def test_lqr_tracks_the_paper_trajectory_on_the_exact_model(robot: irb.Robot,
                                                            paper: irb.Trajectory) -> None:
    ctrl = irb.sim.lqr_feedback(Q_DIAG, 1.0)
    res = irb.simulate(robot, paper, ctrl, **ZOH)
    assert res.ok and res.loop is not None and res.loop["stable"]
    assert res.loop["spectral_radius"] <= 1.0 + 1e-9  # 1: the error integral LQR ignores
    assert res.max_abs_error_rad_per_joint.max() < 1e-5
    # off the reference at the start: the error decays (no steady-state offset at rest)
    off = irb.simulate(robot, paper, ctrl, q0=paper(0.0) + 0.01, **ZOH)
    assert off.ok and np.abs(off.q[-1] - off.q_ref[-1]).max() < 1e-5


def test_lqr_bad_weights_are_refused(robot: irb.Robot, paper: irb.Trajectory) -> None:
    with pytest.raises(ValueError, match="Q: expected a symmetric"):
        irb.simulate(robot, paper, irb.sim.lqr_feedback(np.ones(5), 1.0), **ZOH)
    with pytest.raises(ValueError, match="R: expected a symmetric positive definite"):
        irb.simulate(robot, paper, irb.sim.lqr_feedback(Q_DIAG, -1.0), **ZOH)
    with pytest.raises(ValueError, match="finite"):
        irb.sim.lqr_feedback(Q_DIAG * np.nan, 1.0)
    with pytest.raises(ValueError, match="weights"):
        irb.sim.Controller("lqr")


def test_lqr_vs_flat_study_at_1khz_zoh(robot: irb.Robot) -> None:
    from irb140_fast.sim.scenarios.base import run_cases
    from irb140_fast.sim.scenarios.lqr import tracking_lqr_vs_flat

    sc = tracking_lqr_vs_flat(robot)
    report = run_cases(sc, sc.cases)
    worst = {case.label: float(res.max_abs_error_rad_per_joint.max())
             for case, res in report.runs}
    assert all(res.ok for _, res in report.runs), [r.message for _, r in report.runs]
    assert all(res.control == "zoh" and res.sample_period_s == 1e-3 for _, res in report.runs)
    # the LQR weights are tighter than the paper's flat gains: smaller error on the exact
    # model and, by more, with the unmodelled payload (flat's slow pole lets it drift)
    exact = worst["LQR, exact model"]
    assert exact < 1e-5 and exact < worst["flat, exact model"]
    assert worst["LQR, unmodelled 2 kg payload"] < 0.1 * worst["flat, unmodelled 2 kg payload"]
    # and it pays for them with noise: its error grows with the noise, flat's barely moves
    noisy = worst["LQR, noise σ = 0.0001 rad"]
    assert worst["LQR, exact model"] < noisy < 1e-3
    assert "| LQR, exact model | lqr |" in render.table(report)
