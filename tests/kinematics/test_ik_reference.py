"""Each pose's solution count and statuses against a brute-force numerical reference.

The reference knows nothing of the closed form: Levenberg–Marquardt (scipy) on the residual
(p - p*, R - R*) from 100 random seeds over the whole torus, converged solutions reduced
mod 2π and deduplicated; a solution is "within limits" if some whole turn of each joint lies
inside that joint's range.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

import irb140_fast as irb
from irb140_fast import ik as ikm

SEEDS = 100


def wrap(x: np.ndarray) -> np.ndarray:
    return np.remainder(x + np.pi, 2 * np.pi) - np.pi


def brute_force(robot: irb.Robot, T: np.ndarray, rng: np.random.Generator
                ) -> tuple[list[np.ndarray], float]:
    """Distinct solutions mod 2π (residual < 1e-10) and the smallest residual found."""
    def residual(q: np.ndarray) -> np.ndarray:
        F = robot.fk(q)
        return np.concatenate([F[:3, 3] - T[:3, 3], (F[:3, :3] - T[:3, :3]).ravel()])

    found: list[np.ndarray] = []
    best = np.inf
    for seed in rng.uniform(-np.pi, np.pi, size=(SEEDS, robot.n)):
        sol = least_squares(residual, seed, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
        err = float(np.abs(sol.fun).max())
        best = min(best, err)
        if err < 1e-10:
            x = wrap(sol.x)
            if all(np.abs(wrap(x - y)).max() > 1e-6 for y in found):
                found.append(x)
    return found, best


def within_limits(robot: irb.Robot, q: np.ndarray) -> bool:
    lim = robot.joint_limits
    turns = q[:, None] + 2 * np.pi * np.arange(-3, 4)[None, :]
    inside = (turns >= lim[:, :1] - 1e-9) & (turns <= lim[:, 1:] + 1e-9)
    return bool(inside.any(axis=1).all())


def check_against_reference(robot: irb.Robot, T: np.ndarray, rng: np.random.Generator) -> int:
    """Assert the closed form and the reference agree; return the solution count."""
    ref, _ = brute_force(robot, T, rng)
    sols, status = ikm.solutions(robot, T)
    solved = [k for k in range(8) if status[k] & 3 != ikm.UNREACHABLE]
    # Duplicates (singular poses) are one solution for the reference too.
    distinct: list[int] = []
    for k in solved:
        if all(np.abs(wrap(sols[k] - sols[m])).max() > 1e-6 for m in distinct):
            distinct.append(k)
    assert len(distinct) == len(ref)
    for k in distinct:
        match = [r for r in ref if np.abs(wrap(sols[k] - r)).max() < 1e-6]
        assert len(match) == 1, f"branch {k} not in the reference"
        expected = ikm.VALID if within_limits(robot, match[0]) else ikm.JOINT_LIMITS
        assert status[k] & 3 == expected, f"branch {k}: status {status[k]}, expected {expected}"
    return len(ref)


def test_irb140_counts_and_statuses_match_brute_force() -> None:
    robot = irb.IRB140()
    rng = np.random.default_rng(2024)
    qs = list(rng.uniform(-np.pi, np.pi, size=(8, 6)))
    # Arm stretched far forward: the back shoulder cannot reach (4 solutions).
    qs.append(np.array([0.3, 1.2, -np.pi / 2 + 0.05, 0.4, 0.6, 0.1]))
    qs.append(np.array([-2.0, 1.4, -1.4, -0.3, 1.1, 2.0]))
    counts = {check_against_reference(robot, robot.fk(q), rng) for q in qs}
    assert 8 in counts and 4 in counts


def test_unreachable_pose_has_no_reference_solution_either() -> None:
    robot = irb.IRB140()
    rng = np.random.default_rng(5)
    T = robot.fk(np.array([0.3, 0.4, -np.pi / 2, 0.3, 0.7, 0.2]))
    T[:3, 3] *= 1.3
    ref, best = brute_force(robot, T, rng)
    assert not ref and best > 1e-3
    _, status = ikm.solutions(robot, T)
    assert np.all(status == ikm.UNREACHABLE)
    with pytest.raises(ikm.IKError, match="out of reach"):
        robot.ik(T)
