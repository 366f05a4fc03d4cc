"""What a scenario needs from a robot, and where it puts an arm other than the IRB 140.

The paper's postures (rest, the trajectory's start and goal) are the IRB 140's. On the IRB
140 they are used exactly (through ``paper_to_abb``); on another arm each joint goes to the
same *fraction of its joint range* as on the IRB 140 (joints beyond the sixth: mid-range), or
to positions given explicitly. A scenario then checks that every case starts inside the
joint limits and that its reference stays inside them (:func:`limit_problems`); a builder
that cannot set a case up raises :class:`irb140_fast.errors.ScenarioRefusedError` naming every
unmet requirement.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..._typing import RobotLike
from ...conventions import paper_to_abb
from ...robot import IRB140
from ..trajectory import Trajectory

__all__ = ["is_irb140", "posture", "explicit_posture", "limit_problems"]

#: Joints of the IRB 140 the paper's postures are given for.
PAPER_JOINTS = 6
#: Where a joint beyond the paper's six goes: the middle of its range.
EXTRA_JOINT_FRACTION = 0.5


def is_irb140(robot: RobotLike) -> bool:
    """True for the IRB 140 model (the paper's robot, in ABB joint angles)."""
    return robot.n == PAPER_JOINTS and robot.name.startswith("abb_irb140")


def _fractions(q_paper: np.ndarray) -> np.ndarray:
    """The paper posture ``q_paper`` (6,) as fractions of the IRB 140's joint ranges."""
    lim = IRB140().joint_limits
    return (paper_to_abb(q_paper) - lim[:, 0]) / (lim[:, 1] - lim[:, 0])


def posture(robot: RobotLike, q_paper: np.ndarray, what: str, unmet: list[str]) -> np.ndarray:
    """The paper posture ``q_paper`` (paper angles, (6,)) on ``robot``, rad (n,).

    Exactly ``paper_to_abb(q_paper)`` on the IRB 140; else each joint at the IRB 140's
    fraction of its range (extra joints mid-range). A robot without finite joint ranges
    adds a message to ``unmet`` (and gets zeros)."""
    if is_irb140(robot):
        return paper_to_abb(q_paper)
    lim = np.asarray(robot.joint_limits, dtype=float)
    open_ = [name for name, (lo, hi) in zip(robot.joint_names, lim, strict=True)
             if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo)]
    if open_:
        msg = (f"finite joint ranges: joints {', '.join(open_)} have none, and the paper's "
               f"{what} is placed at fractions of the ranges (give it explicitly in rad)")
        if msg not in unmet:
            unmet.append(msg)
        return np.zeros(robot.n)
    f = np.full(robot.n, EXTRA_JOINT_FRACTION)
    k = min(robot.n, PAPER_JOINTS)
    f[:k] = _fractions(q_paper)[:k]
    return lim[:, 0] + f * (lim[:, 1] - lim[:, 0])


def explicit_posture(robot: RobotLike, q: ArrayLike, what: str, unmet: list[str]) -> np.ndarray:
    """A posture the user gave (rad, (n,)); a wrong size or a non-finite value is unmet."""
    a = np.asarray(q, dtype=float)
    if a.shape != (robot.n,) or not np.all(np.isfinite(a)):
        unmet.append(f"{what}: expected {robot.n} finite joint positions (rad) for robot "
                     f"{robot.name!r}, got shape {a.shape}")
        return np.zeros(robot.n)
    return a


def _outside(robot: RobotLike, q: np.ndarray) -> tuple[int, float, float, float] | None:
    lim = np.asarray(robot.joint_limits, dtype=float)
    tol = 1e-9 * np.maximum(1.0, np.abs(lim))
    bad = np.flatnonzero((q < lim[:, 0] - tol[:, 0]) | (q > lim[:, 1] + tol[:, 1]))
    if not bad.size:
        return None
    j = int(bad[0])
    return j, float(q[j]), float(lim[j, 0]), float(lim[j, 1])


def limit_problems(robot: RobotLike, label: str, trajectory: Trajectory,
                   q0: np.ndarray | None, samples: int = 201) -> list[str]:
    """Unmet requirements of one case: it starts inside the joint limits (at ``q0``, else
    the reference's start) and its reference stays inside them (``samples`` times)."""
    problems = []
    if trajectory.n != robot.n:
        return [f"case {label!r}: its reference has {trajectory.n} joints, the robot "
                f"{robot.n}"]
    start = trajectory(trajectory.t_start) if q0 is None else np.asarray(q0, dtype=float)
    out = _outside(robot, start)
    if out is not None:
        j, q, lo, hi = out
        problems.append(f"case {label!r}: a start inside the joint limits (joint "
                        f"{robot.joint_names[j]} starts at {q:.4g} rad, its range is "
                        f"[{lo:.4g}, {hi:.4g}])")
    t = np.linspace(trajectory.t_start, trajectory.t_end, samples)
    qs = np.asarray(trajectory(t), dtype=float)
    lim = np.asarray(robot.joint_limits, dtype=float)
    tol = 1e-9 * np.maximum(1.0, np.abs(lim))
    rows = np.flatnonzero(np.any((qs < lim[:, 0] - tol[:, 0]) | (qs > lim[:, 1] + tol[:, 1]),
                                 axis=1))
    if rows.size:
        k = int(rows[0])
        out = _outside(robot, qs[k])
        assert out is not None  # row k is outside by construction
        j, qj, lo, hi = out
        problems.append(f"case {label!r}: a reference inside the joint limits (joint "
                        f"{robot.joint_names[j]} reaches {qj:.4g} rad at t = {t[k]:.3g} s, "
                        f"its range is [{lo:.4g}, {hi:.4g}])")
    return problems
