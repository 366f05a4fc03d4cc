"""check_loops: the stability check of many runs in batched calls, bit for bit check_loop's.

The batch must not change any run's verdict: every value (floats compared by their exact
binary value, NaN included), the joint and the basis equal check_loop of that run alone,
for stable, sampled-unstable, step-unstable and overflowing loops, open-loop controllers
mixed in, on each integrator and control mode. Underneath: expm_batch gives each matrix
the result it gets alone (its own scaling and Taylor terms), CSim.loop_jacobians the C
calls rhs_jacobian / rhs / rhs_jacobian(held) give one by one. An independent oracle
(scipy's expm, numpy's eigvals per matrix) checks the zero-order-hold radius itself.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import irb140_fast as irb
from irb140_fast.kinematics import cartesian as cart
from irb140_fast.sim._cbind import CSim
from irb140_fast.sim.lqr import expm_batch
from irb140_fast.sim.stability import (
    CLOSED_LOOP,
    _distinct_expm,
    check_loop,
    check_loops,
    setup_loop,
)
from irb140_fast.sim.task import TaskReference

#: (integrator, control, integrator step h s, control period s)
CASES = [("rk4", "zoh", 2.5e-4, 1e-3), ("rk4", "continuous", 1e-3, 1e-3),
         ("euler", "continuous", 1e-3, 1e-3), ("sdirk3", "continuous", 1e-3, 1e-3),
         ("euler", "zoh", 1e-3, 1e-3), ("sdirk3", "zoh", 5e-4, 1e-3)]
Q_TASK = np.array([0.3, 0.2, -0.4, 0.5, 0.9, -0.3])
OVERFLOW = "the linearised loop overflows"


def _controllers(model: irb.Robot) -> list[irb.sim.Controller]:
    """Stable, unstable (sampled or per step) and overflowing loops, open-loop ones between."""
    rng = np.random.default_rng(3)
    sweep = [irb.sim.flat_feedback(k1=float(k1), k0=float(k1) ** 2 / 4)
             for k1 in np.exp(rng.uniform(np.log(100.0), np.log(800.0), 5))]
    return [
        *sweep[:2],
        irb.sim.zero_torque(),
        irb.sim.flat_feedback(k1=5000.0, k0=1e6),            # beyond every 1 ms step's bound
        irb.sim.flat_feedback(ki=3.0, model=model),          # integral action, mismatched
        irb.sim.gravity_compensation(),
        irb.sim.pd(),                                         # the paper's gains: stiff wrist
        irb.sim.pd(kp=np.array([40, 40, 40, 0.01, 0.01, 0.001]),
                   kd=np.array([400, 400, 40, 0.01, 0.001, 1e-4]), gravity=True),
        irb.sim.pd(kp=50.0, kd=2.0, ki=5.0, gravity=True, model=model),  # PID
        irb.sim.flat_feedforward(),
        irb.sim.lqr_feedback(np.r_[np.full(6, 1e4), np.full(6, 10.0)], 1.0),
        irb.sim.flat_feedback(k1=1e300, k0=1e300),           # finite A, overflowing maps
        irb.sim.pd(kp=1e308, kd=1e308),                       # A itself overflows
        *sweep[2:],
        irb.sim.flat_feedback(k1=np.array([300.0, 300, 300, 3000, 3000, 9000]), k0=2e4),
    ]


def _setup(robot: irb.Robot, ctrl: irb.sim.Controller, traj: irb.Trajectory, integrator: str,
           control: str, h: float, period: float) -> CSim:
    """The run's own C setup, as simulate builds it (saturated: setup_loop drops it)."""
    return CSim(robot, ctrl, traj, integrator=integrator, mode=control, dt=h,
                substeps=round(period / h), tau_limit=np.asarray(robot.effort_limits, dtype=float),
                noise_q=None, noise_qd=None, blowup=1e6)


def _bits(v: object) -> object:
    """A verdict's value as compared: a float by its exact binary value (NaN equal to NaN)."""
    return (float, v.hex()) if isinstance(v, float) else (type(v), v)


def _assert_identical(got: list[dict | None], ref: list[dict | None]) -> None:
    assert len(got) == len(ref)
    for i, (g, r) in enumerate(zip(got, ref)):
        if r is None:
            assert g is None, i
            continue
        assert g is not None and g.keys() == r.keys(), (i, g, r)
        for key in r:
            assert _bits(g[key]) == _bits(r[key]), (i, key, g[key], r[key])


@pytest.fixture(scope="module")
def mismatched(robot: irb.Robot) -> irb.Robot:
    return irb.sim.with_payload(irb.sim.scaled_inertia(robot, 1.15), 1.5, (0.0, 0.0, 0.05))


@pytest.mark.parametrize(("integrator", "control", "h", "period"), CASES)
def test_check_loops_is_check_loop_of_each_run(robot: irb.Robot, mismatched: irb.Robot,
                                               paper: irb.Trajectory, integrator: str,
                                               control: str, h: float, period: float) -> None:
    ctrls = _controllers(mismatched)
    loops = [setup_loop(_setup(robot, c, paper, integrator, control, h, period)) for c in ctrls]
    ref = [check_loop(robot, c, paper, integrator, control, h, period, loop=lp)
           for c, lp in zip(ctrls, loops)]
    got = check_loops(robot, ctrls, paper, integrator, control, h, period, loops=loops)
    _assert_identical(got, ref)
    # every branch is exercised: open loop, stable, unstable with its joint, overflowing
    kinds = [None if r is None else "overflow" if r["basis"].startswith(OVERFLOW)
             else "stable" if r["stable"] else "unstable" for r in ref]
    stiff_safe = integrator == "sdirk3" and control == "continuous"  # L-stable: none unstable
    assert {"overflow", "stable"} | (set() if stiff_safe else {"unstable"}) <= set(kinds)
    assert kinds.count(None) == 3
    assert all(r["joint"] is not None for r, k in zip(ref, kinds) if k == "unstable")
    assert all(r["joint"] is None for r, k in zip(ref, kinds) if k == "stable")
    # a different batch (reversed, a subset) changes no run's verdict
    back = check_loops(robot, ctrls[::-1], paper, integrator, control, h, period,
                       loops=loops[::-1])
    _assert_identical(back[::-1], ref)
    _assert_identical(check_loops(robot, ctrls[3:5], paper, integrator, control, h, period,
                                  loops=loops[3:5]), ref[3:5])


@pytest.mark.parametrize("jacobian", ["analytic", "fd"])
def test_check_loops_builds_the_closed_loops_itself(robot: irb.Robot, mismatched: irb.Robot,
                                                    paper: irb.Trajectory,
                                                    jacobian: str) -> None:
    ctrls = [c for c in _controllers(mismatched) if c.kind != "lqr"][:10]
    for integrator, control, h, period in (CASES[0], CASES[2]):
        ref = [check_loop(robot, c, paper, integrator, control, h, period, samples=2,
                          jacobian=jacobian) for c in ctrls]
        got = check_loops(robot, ctrls, paper, integrator, control, h, period, samples=2,
                          jacobian=jacobian)
        _assert_identical(got, ref)
        assert any(r is not None and not r["stable"] for r in ref)


def test_task_space_and_joint_space_runs_in_one_batch(robot: irb.Robot) -> None:
    # the task-space loop is linearised at the start only, the joint-space ones at 3 samples
    task = TaskReference(cart.CartesianPath.line(robot.fk(Q_TASK), robot.fk(Q_TASK) @ np.array(
        [[1, 0, 0, 0.05], [0, 1, 0, 0.02], [0, 0, 1, 0.03], [0, 0, 0, 1.0]])), 1.0)
    traj = irb.hold(Q_TASK, 1.0)
    ctrls = [irb.sim.task_flat_feedback(task, kp=1e4, kd=200.0), irb.sim.flat_feedback(),
             irb.sim.task_flat_feedback(task, kp=1e8, kd=2e4), irb.sim.zero_torque()]
    for integrator, control, h, period in CASES[:2]:
        loops = [setup_loop(_setup(robot, c, traj, integrator, control, h, period))
                 for c in ctrls]
        ref = [check_loop(robot, c, traj, integrator, control, h, period, loop=lp)
               for c, lp in zip(ctrls, loops)]
        _assert_identical(check_loops(robot, ctrls, traj, integrator, control, h, period,
                                      loops=loops), ref)
        assert ref[0] is not None and ref[0]["stable"]
        assert ref[2] is not None and not ref[2]["stable"]


def test_check_loops_of_nothing_and_of_open_loops_only(robot: irb.Robot,
                                                       paper: irb.Trajectory) -> None:
    assert check_loops(robot, [], paper, "rk4", "zoh", 1e-3, 1e-3) == []
    assert check_loops(robot, [irb.sim.zero_torque(), irb.sim.flat_feedforward()], paper,
                       "rk4", "zoh", 1e-3, 1e-3) == [None, None]


def test_check_loops_refuses_loops_not_one_per_controller(robot: irb.Robot,
                                                          paper: irb.Trajectory) -> None:
    ctrls = [irb.sim.flat_feedback(), irb.sim.pd()]
    loop = setup_loop(_setup(robot, ctrls[0], paper, "rk4", "zoh", 1e-3, 1e-3))
    with pytest.raises(ValueError, match=r"loops: expected one per controller \(2\), got 1"):
        check_loops(robot, ctrls, paper, "rk4", "zoh", 1e-3, 1e-3, loops=[loop])


def test_zoh_radius_against_scipy_expm(robot: irb.Robot, mismatched: irb.Robot,
                                       paper: irb.Trajectory) -> None:
    # Independent of the module's maps: the exact sampled-data map from scipy's expm of the
    # plant with the held torque, (q, q̇, u) augmented, and numpy's eigvals matrix by matrix.
    n, period = robot.n, 1e-3
    ctrls = [c for c in _controllers(mismatched)
             if c.kind in CLOSED_LOOP and c.kind != "lqr" and np.max(c.k1) < 1e6]
    setups = [_setup(robot, c, paper, "rk4", "zoh", period, period) for c in ctrls]
    got = check_loops(robot, ctrls, paper, "rk4", "zoh", period, period,
                      loops=[setup_loop(s) for s in setups])
    times = np.linspace(paper.t_start, paper.t_end, 3)
    for csim, verdict in zip(setups, got):
        assert verdict is not None
        radii = []
        for t in times:
            q, qd = (v[0] for v in paper.evaluate(np.array([t]))[:2])
            x = np.concatenate([q, qd, np.zeros(n)])
            a = csim.rhs_jacobian(t, x)
            held = csim.rhs_jacobian(t, x, csim.rhs(t, x)[1])
            aug = np.zeros((3 * n, 3 * n))
            aug[:2 * n, :2 * n], aug[n:2 * n, 2 * n:] = held[:2 * n, :2 * n], np.eye(n)
            flow = expm(period * aug)
            s = np.zeros((3 * n, 3 * n))
            s[:2 * n, :2 * n] = flow[:2 * n, :2 * n]
            s[:2 * n] += flow[:2 * n, 2 * n:] @ (a - held)[n:2 * n]
            s[2 * n:] = np.eye(3 * n)[2 * n:] + period * a[2 * n:]
            radii.append(np.max(np.abs(np.linalg.eigvals(s))))
        # the chosen sample's radius is one of the three, to round-off
        assert min(abs(r - verdict["spectral_radius"]) for r in radii) \
            <= 1e-9 * verdict["spectral_radius"], (radii, verdict)


def test_expm_batch_gives_each_matrix_its_result_alone() -> None:
    # 1-norms from 1e-5 (a few Taylor terms, no squaring) to 50 (squared back 8 times): the
    # batch mixes matrices needing different numbers of terms and squarings.
    rng = np.random.default_rng(5)
    a = rng.normal(size=(40, 12, 12)) * rng.uniform(0.0, 1.0, size=(40, 12, 12)) ** 3
    a *= (10.0 ** rng.uniform(-5, np.log10(50.0), 40)
          / np.abs(a).sum(axis=1).max(axis=1))[:, None, None]
    both = expm_batch(a)
    for i in range(len(a)):
        assert np.array_equal(both[i], expm_batch(a[i:i + 1])[0]), i
        assert np.array_equal(expm_batch(a[[i, (i + 7) % 40, (i + 13) % 40]])[0], both[i]), i
        np.testing.assert_allclose(both[i], expm(a[i]), rtol=1e-12, atol=1e-13)


def test_loop_jacobians_are_the_one_by_one_calls(robot: irb.Robot, paper: irb.Trajectory) -> None:
    csim = _setup(robot, irb.sim.pd(ki=2.0, gravity=True), paper, "rk4", "zoh", 1e-3, 1e-3)
    csim.sim.tau_limit = csim.ffi.NULL
    times = np.array([0.3, 1.7, 4.2])
    rng = np.random.default_rng(9)
    states = np.concatenate([paper(times), rng.normal(scale=0.2, size=(3, 12))], axis=1)
    a, held, done = csim.loop_jacobians(times, states)
    assert done == 3
    for t, x, ai, hi in zip(times, states, a, held):
        assert np.array_equal(ai, csim.rhs_jacobian(t, x))
        assert np.array_equal(hi, csim.rhs_jacobian(t, x, csim.rhs(t, x)[1]))
        assert not np.array_equal(ai, hi)
    states[1, 2] = np.nan  # the loop cannot be evaluated there: the samples stop
    with pytest.raises(ArithmeticError):
        csim.rhs_jacobian(times[1], states[1])
    a2, _, done = csim.loop_jacobians(times, states)
    assert done == 1 and np.array_equal(a2[0], a[0])
    with pytest.raises(ValueError, match=r"states: expected \(3, 18\)"):
        csim.loop_jacobians(times, states[:, :12])


def test_shared_exponentials_only_of_bit_equal_matrices() -> None:
    # The zero-order-hold exponentials are taken once per distinct matrix: found by a
    # fingerprint, then compared bit for bit, so a shared fingerprint (here built on
    # purpose: 2·1 + 1·2 = 0·1 + 2·2 for the first and last weights 1 and 2) and a
    # signed zero keep matrices apart.
    base, twin = np.zeros((4, 4)), np.zeros((4, 4))  # (sums of zeros: exact fingerprints)
    base[0, 0], base[-1, -1], twin[-1, -1] = 2e-3, 1e-3, 2e-3
    signed = np.random.default_rng(2).normal(scale=0.1, size=(4, 4))
    signed[1, 2] = 0.0
    negative = signed.copy()
    negative[1, 2] = -0.0
    for batch in (np.stack([base, twin, base]), np.stack([signed, negative, signed, signed]),
                  np.stack([base, base, base]), base[None], np.empty((0, 4, 4))):
        got = _distinct_expm(batch)
        assert got.shape == batch.shape
        for g, x in zip(got, batch):
            assert np.array_equal(g.view(np.int64), expm_batch(x[None])[0].view(np.int64))
