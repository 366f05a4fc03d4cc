"""``all=True`` on arms whose joints turn many times, against a brute-force enumeration.

The IRB 140 chain with wide limits: 4-5 whole-turn positions on axis 4 and 6-7 on axis 6
(the C's counting sort with more than two turns a joint), and 13-14 positions on axes 1, 4
and 6 (about 20,000 solutions a pose: more than the C sorts on its stack, its in-place
fallback). The oracle lists each distinct valid branch of ``ik.solutions`` with every
position x + 2πk inside the limits, in generation order (branch, then turns of joint 1
slowest), and sorts them by numpy's sum of squared differences to the seed, stably.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from support.ik_robots import irb140_chain

import irb140_fast as irb
from irb140_fast import ik as ikm

TWO_PI = 2 * math.pi
SEEDS = [np.array([0.3, -0.2, 0.4, 2.0, 0.5, -3.0]), np.array([-1.0, 0.1, -0.3, -7.5, 0.2, 9.0])]


def _widened(name: str, half_widths: dict[int, float]) -> irb.Chain:
    c = irb140_chain()
    js = list(c.joints)
    for j, h in half_widths.items():
        js[j] = dataclasses.replace(js[j], lower=-h, upper=h)
    return dataclasses.replace(c, name=name, joints=tuple(js))


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> dict[str, irb.Robot]:
    """Both robots compiled into a fresh cache, from a directory outside the venv (see
    test_ik_robots.built)."""
    cache, cwd = tmp_path_factory.mktemp("cache"), tmp_path_factory.mktemp("cwd")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("IRB140_FAST_CACHE", str(cache))
        mp.chdir(cwd)
        return {"some": irb.Robot.from_chain(_widened("irb140_turns",
                                                       {3: 4.5 * math.pi, 5: 6.5 * math.pi})),
                "many": irb.Robot.from_chain(_widened("irb140_many_turns",
                                                       dict.fromkeys((0, 3, 5), 13.5 * math.pi)))}


def brute_force(robot: irb.Robot, T: np.ndarray, seed: np.ndarray) -> np.ndarray:
    sols, status = ikm.solutions(robot, T, seed)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    kept: list[np.ndarray] = []
    rows: list[tuple] = []
    for s in sols[(status & 3) == ikm.VALID]:
        if any(np.all(np.abs(np.remainder(s - k + np.pi, TWO_PI) - np.pi) < 1e-9) for k in kept):
            continue
        kept.append(s)
        turns = [[x for x in s[j] + TWO_PI * np.arange(-16.0, 17.0)
                  if lo[j] - 1e-12 <= x <= hi[j] + 1e-12] for j in range(6)]
        rows.extend(itertools.product(*turns))
    q = np.array(rows)
    return q[np.argsort(((q - seed) ** 2).sum(axis=1), kind="stable")]


def _poses(robot: irb.Robot, count: int) -> tuple[np.ndarray, np.ndarray]:
    q = np.random.default_rng(11).uniform(-1.2, 1.2, size=(count, 6))
    return q, robot.fk(q)


@pytest.mark.parametrize("seed", SEEDS)
def test_several_turns_a_joint_match_the_brute_force_order(robots: dict, seed: np.ndarray
                                                           ) -> None:
    robot = robots["some"]
    q, T = _poses(robot, 40)
    padded, counts = robot.ik(T, seed=seed, all=True)
    for k in range(len(T)):
        expected = brute_force(robot, T[k], seed)
        assert counts[k] == len(expected) and len(expected) >= 4 * 6
        assert np.array_equal(padded[k, :counts[k]], expected)  # same order, bit for bit
        assert np.isnan(padded[k, counts[k]:]).all()
        assert np.array_equal(padded[k, 0], robot.ik(T[k], seed=seed))
    assert np.abs(robot.fk(padded[0, :counts[0]]) - T[0]).max() < 1e-10


def test_more_solutions_than_the_stack_sort_takes(robots: dict) -> None:
    robot = robots["many"]
    q, T = _poses(robot, 2)
    seed = SEEDS[1]
    padded, counts = robot.ik(T, seed=seed, all=True)
    for k in range(len(T)):
        got = padded[k, :counts[k]]
        expected = brute_force(robot, T[k], seed)
        assert counts[k] == len(expected) and len(expected) > 4096
        # The fallback sums the keys in another order: the same set, sorted within 1e-12.
        assert np.array_equal(np.unique(got, axis=0), np.unique(expected, axis=0))
        d = ((got - seed) ** 2).sum(axis=1)
        assert np.all(np.diff(d) >= -1e-12)
        assert np.array_equal(got, robot.ik(T[k], seed=seed, all=True))
    assert np.abs(robot.fk(padded[1, :counts[1]]) - T[1]).max() < 1e-10
