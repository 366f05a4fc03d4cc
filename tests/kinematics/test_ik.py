"""Closed-form IK of the IRB 140: round trips, branches, turns, singular and limit poses.

Oracles: forward kinematics (FK(IK(T)) = T), the configuration that generated each pose,
and joint-limit / turn bookkeeping recomputed here from the URDF limits.
"""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.kinematics import ik as ikm
from irb140_fast.kinematics.differential import min_singular_value

TWO_PI = 2 * np.pi


def wrap(x: np.ndarray) -> np.ndarray:
    return np.remainder(x + np.pi, TWO_PI) - np.pi


def uniform_in_limits(robot: irb.Robot, count: int, rng: np.random.Generator) -> np.ndarray:
    """Joint positions over the full ranges (beyond ±π for axes 4 and 6)."""
    lim = robot.joint_limits
    return rng.uniform(lim[:, 0], lim[:, 1], size=(count, robot.n))


def test_round_trip_100k_poses(robot: irb.Robot) -> None:
    rng = np.random.default_rng(20240601)
    q = uniform_in_limits(robot, 100_000, rng)
    T = robot.fk(q)
    sols, status = ikm.solutions(robot, T)
    assert sols.shape == (100_000, 8, 6) and status.shape == (100_000, 8)
    kind = status & 3
    assert np.all(np.isin(kind, [ikm.VALID, ikm.UNREACHABLE, ikm.JOINT_LIMITS]))
    assert np.all(np.isnan(sols[kind == ikm.UNREACHABLE]))
    solved = kind != ikm.UNREACHABLE
    err = np.abs(robot.fk(sols[solved]) - np.repeat(T[:, None], 8, axis=1)[solved])
    assert err.max() < 1e-10
    # The generating q is among the solutions (mod 2π) away from singularities.
    regular = min_singular_value(robot, q) > 1e-3
    assert regular.mean() > 0.95
    gap = np.nan_to_num(np.abs(wrap(sols - q[:, None, :])).max(axis=2), nan=np.inf)
    assert np.all(gap.min(axis=1)[regular] < 1e-8)
    # Valid solutions lie inside the limits.
    lim = robot.joint_limits
    v = sols[kind == ikm.VALID]
    assert np.all((v >= lim[:, 0]) & (v <= lim[:, 1]))


def test_nearest_returns_the_generating_q_with_its_turns(robot: irb.Robot) -> None:
    rng = np.random.default_rng(7)
    q = uniform_in_limits(robot, 5000, rng)
    q = q[min_singular_value(robot, q) > 1e-3]
    got = robot.ik(robot.fk(q), seed=q)
    assert got.shape == q.shape
    assert np.abs(got - q).max() < 1e-8  # axes 4 and 6 beyond ±π keep the seed's turn


def test_single_pose_and_batch_agree(robot: irb.Robot) -> None:
    rng = np.random.default_rng(8)
    q = uniform_in_limits(robot, 20, rng)
    T = robot.fk(q)
    seed = np.zeros(6)
    batch = robot.ik(T, seed=seed)  # an (n,) seed is used for every row
    for k in range(20):
        assert np.array_equal(robot.ik(T[k], seed=seed), batch[k])
    with_seed = robot.ik(T, seed=q)
    assert with_seed.shape == (20, 6)


def expected_turns(x: float, lo: float, hi: float) -> list[float]:
    return [x + TWO_PI * k for k in range(-4, 5) if lo - 1e-12 <= x + TWO_PI * k <= hi + 1e-12]


def test_all_lists_every_valid_solution_and_turn(robot: irb.Robot) -> None:
    q = np.array([0.4, 0.3, -0.5, 0.5, 0.9, 0.5])
    T = robot.fk(q)
    sols, status = ikm.solutions(robot, T)
    lim = robot.joint_limits
    expected = 0
    for s in sols[(status & 3) == ikm.VALID]:
        counts = [len(expected_turns(s[j], *lim[j])) for j in range(6)]
        expected += int(np.prod(counts))
    every = robot.ik(T, all=True)
    assert every.shape == (expected, 6) and expected > 8  # q6 = 0.5 has three turns
    assert np.abs(robot.fk(every) - T).max() < 1e-10
    assert np.all((every >= lim[:, 0]) & (every <= lim[:, 1]))
    assert len({tuple(np.round(s, 9)) for s in every}) == expected  # no duplicates
    # Sorted by distance to the seed; the nearest is what ik() returns.
    d = ((robot.ik(T, seed=q, all=True) - q) ** 2).sum(axis=1)
    assert np.all(np.diff(d) >= 0) and d[0] < 1e-16
    assert np.array_equal(robot.ik(T, seed=q, all=True)[0], robot.ik(T, seed=q))
    # A batch: padded (N, k_max, n) plus counts, each row as the single-pose answer.
    T2 = robot.fk(np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6]))
    q_all, counts = robot.ik(np.stack([T, T2]), all=True)
    assert counts.tolist() == [len(every), len(robot.ik(T2, all=True))]
    assert q_all.shape == (2, counts.max(), 6)
    for k, Tk in enumerate((T, T2)):
        assert np.array_equal(q_all[k, :counts[k]], robot.ik(Tk, all=True))
        assert np.isnan(q_all[k, counts[k]:]).all()


def test_wrist_singularity_keeps_the_seed_q4(robot: irb.Robot) -> None:
    q = np.array([0.3, 0.2, -0.4, 0.7, 0.0, -0.2])  # q5 = 0
    T = robot.fk(q)
    seed = np.array([0.0, 0.0, 0.0, -1.1, 0.0, 0.0])
    sols, status = ikm.solutions(robot, T, seed)
    singular = (status & ikm.WRIST_SINGULAR) != 0
    assert singular.any()
    assert np.allclose(sols[singular][:, 3], -1.1)  # the seed's q4
    got = robot.ik(T, seed=seed)
    assert got[3] == pytest.approx(-1.1, abs=1e-12)
    assert got[4] == pytest.approx(0.0, abs=1e-9)
    assert abs(wrap(got[3] + got[5] - q[3] - q[5])) < 1e-9  # only q4 + q6 is fixed
    assert np.abs(robot.fk(got) - T).max() < 1e-10
    # Without a seed q4 = 0; both wrist branches are the same solution, listed once.
    assert robot.ik(T)[3] == pytest.approx(0.0, abs=1e-12)
    every = robot.ik(T, seed=seed, all=True)
    assert np.abs(robot.fk(every) - T).max() < 1e-10


def test_wrist_centre_on_axis_1_keeps_the_seed_q1(robot: irb.Robot) -> None:
    from scipy.optimize import brentq

    def radial(q2: float) -> float:  # signed x of the wrist centre (joint-5 origin)
        return robot.fk_all(np.array([0.0, q2, -1.2, 0.3, 0.8, 0.1]))[4, 0, 3]

    q2 = brentq(radial, -1.5, 0.0, xtol=1e-15)
    q = np.array([0.0, q2, -1.2, 0.3, 0.8, 0.1])
    W = robot.fk_all(q)[4, :3, 3]
    assert np.hypot(W[0], W[1]) < 1e-12
    T = robot.fk(q)
    seed = np.array([0.9, 0.0, 0.0, 0.0, 0.0, 0.0])
    sols, status = ikm.solutions(robot, T, seed)
    assert np.all((status[(status & 3) != ikm.UNREACHABLE] & ikm.ARM_SINGULAR) != 0)
    solved = (status & 3) != ikm.UNREACHABLE
    q1 = sols[solved][:, 0]  # the seed's q1, or (back shoulder) a half turn from it
    assert np.all(np.minimum(np.abs(wrap(q1 - 0.9)), np.abs(wrap(q1 - 0.9 - np.pi))) < 1e-12)
    assert np.abs(robot.fk(sols[solved]) - T).max() < 1e-10
    got = robot.ik(T, seed=seed)
    assert got[0] == pytest.approx(0.9, abs=1e-12)


@pytest.mark.parametrize("joint", range(6))
@pytest.mark.parametrize("side", [0, 1])
def test_at_limit_poses_are_valid(robot: irb.Robot, joint: int, side: int) -> None:
    q = np.array([0.2, 0.3, -0.6, 0.4, 0.9, -0.3])
    q[joint] = robot.joint_limits[joint, side]
    got = robot.ik(robot.fk(q), seed=q)
    assert np.abs(got - q).max() < 1e-9
    lim = robot.joint_limits
    assert np.all((got >= lim[:, 0]) & (got <= lim[:, 1]))


def test_just_outside_a_limit_is_joint_limits(robot: irb.Robot) -> None:
    q = np.array([0.2, 0.3, -0.6, 0.4, 0.9, -0.3])
    q[4] = robot.joint_limits[4, 1] + 1e-6  # q5 just above +115°
    sols, status = ikm.solutions(robot, robot.fk(q))
    gap = np.nan_to_num(np.abs(wrap(sols - q)).max(axis=1), nan=np.inf)
    k = int(np.argmin(gap))
    assert gap[k] < 1e-8 and (status[k] & 3) == ikm.JOINT_LIMITS


def test_all_solutions_outside_limits_is_a_clear_error(robot: irb.Robot) -> None:
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, size=(4000, 6))
    q[:, 4] = rng.uniform(2.1, 3.0, size=4000)  # beyond the q5 limit of 2.007
    T = robot.fk(q)
    _, status = ikm.solutions(robot, T)
    kinds = status & 3
    none_valid = np.all(kinds != ikm.VALID, axis=1) & np.any(kinds == ikm.JOINT_LIMITS, axis=1)
    k = int(np.flatnonzero(none_valid)[0])
    with pytest.raises(ikm.IKError, match="violates a joint limit"):
        robot.ik(T[k])
    with pytest.raises(ikm.IKError, match=r"batch row 1\) .*violates a joint limit"):
        robot.ik(np.stack([robot.fk(np.zeros(6)), T[k]]))


def test_out_of_reach_names_the_distance(robot: irb.Robot) -> None:
    # Forearm in line with the upper arm: the wrist centre at the arm's full extension.
    q = np.array([0.5, 0.4, -np.pi / 2, 0.3, 0.7, 0.2])
    frames = robot.fk_all(q)
    o2, W = frames[1, :3, 3], frames[4, :3, 3]  # joint-2 axis point, wrist centre
    d = (W - o2) / np.linalg.norm(W - o2)
    T = robot.fk(q)
    assert ikm.reach_excess(robot, T) == pytest.approx(0.0, abs=1e-12)
    for delta in (1e-4, 0.0123, 0.5):
        far = T.copy()
        far[:3, 3] += delta * d
        assert ikm.reach_excess(robot, far) == pytest.approx(delta, abs=1e-9)
        with pytest.raises(ikm.IKError, match=f"{delta * 1e3:.3f} mm"):
            robot.ik(far)
    # The wrist centre on the front shoulder's joint-2 axis: the back shoulder reaches it
    # (geometrically; here only outside the joint limits).
    near = T.copy()
    near[:3, 3] += o2 - W
    assert ikm.reach_excess(robot, near) == 0.0
    sols, status = ikm.solutions(robot, near)
    assert np.all((status[:4] & 3) == ikm.UNREACHABLE)
    assert np.all((status[4:] & 3) != ikm.UNREACHABLE)
    assert np.abs(robot.fk(sols[4:]) - near).max() < 1e-10


def test_bad_input_is_named(robot: irb.Robot) -> None:
    T = robot.fk(np.zeros(6))
    with pytest.raises(ValueError, match="T: expected shape"):
        robot.ik(np.eye(3))
    bad = T.copy()
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="T: contains NaN"):
        robot.ik(bad)
    skew = T.copy()
    skew[0, 0] = 1.5
    with pytest.raises(ValueError, match="rigid transform"):
        robot.ik(skew)
    with pytest.raises(ValueError, match=r"rigid transform .*\(batch row 1\)"):
        robot.ik(np.stack([T, skew]))
    with pytest.raises(ValueError, match="seed: expected shape"):
        robot.ik(T, seed=np.zeros(5))
    with pytest.raises(ValueError, match="seed: contains NaN"):
        robot.ik(T, seed=np.full(6, np.nan))
    with pytest.raises(ValueError, match=r"seed: expected shape \(6,\) or \(2, 6\)"):
        robot.ik(np.stack([T, T]), seed=np.zeros((3, 6)))
    with pytest.raises(TypeError, match="T: expected real numbers"):
        robot.ik(np.array([["a"] * 4] * 4))
    assert robot.ik(np.empty((0, 4, 4))).shape == (0, 6)


def test_track_keeps_turns_continuous(robot: irb.Robot) -> None:
    # q6 sweeps across ±π: the nearest turn, not the wrapped angle, follows it.
    q = np.tile([0.1, 0.2, -0.5, 0.3, 0.8, 0.0], (200, 1))
    q[:, 5] = np.linspace(1.5, 6.5, 200)
    got, branch = ikm.track(robot, robot.fk(q), seed=q[0])
    assert np.abs(got - q).max() < 1e-9
    assert np.all(branch == branch[0])
