"""Cartesian path → joint trajectory (t, q, q̇, q̈), analytically (no integration).

q comes from the closed-form IK, each sample seeded by the previous one (branch
continuity), or for a robot without one from the numerical IK seeded the same way (one
branch, reported as 0); q̇ = J⁻¹ ẋ and q̈ = J⁻¹ (ẍ − J̇ q̇). Twists are (linear; angular)
in base axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from . import ik
from .paths import CartesianPath, PathSamples, sample_path

if TYPE_CHECKING:
    from .._typing import RobotLike

__all__ = ["JointTrajectory", "joint_trajectory"]


@dataclass(frozen=True)
class JointTrajectory:
    """Joint reference on a time grid: t (N,) s; q, qd, qdd (N, n) rad, rad/s, rad/s²;
    branch (N,) the IK branch of each sample; path: the Cartesian samples it follows."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    branch: np.ndarray
    path: PathSamples


def joint_trajectory(robot: RobotLike, path: CartesianPath | PathSamples, duration: float = 0.0,
                     rate: float | None = 1000.0, t: ArrayLike | None = None,
                     seed: ArrayLike | None = None,
                     min_sigma: float = 1e-3) -> JointTrajectory:
    """The joint reference that moves the tool along ``path`` (analytic, no integration).

    Args:
        robot: a robot (closed-form IK where it has one, else the numerical IK).
        path: a path (time-scaled here by a quintic over ``duration`` s, sampled at ``rate``
            Hz or on ``t``), or samples from :func:`sample_path`.
        seed: (n,) joint positions the first sample is nearest to (its branch and turns are
            kept along the path); default 0.
        min_sigma: smallest singular value of J accepted (a singularity closer than this
            makes q̇ = J⁻¹ ẋ meaningless).

    Raises:
        IKError: a sample has no valid IK solution.
        ValueError: the path passes a singularity, or the IK branch or a joint jumps
            (the path leaves the seed's branch, e.g. at a joint limit).
    """
    ps = path if isinstance(path, PathSamples) else sample_path(path, duration, rate, t)
    if ik.has_closed_form(robot):
        q, branch = ik.track(robot, ps.poses, seed)
    else:
        q, branch = _numerical_track(robot, ps.poses, seed)
    J = robot.jacobian(q)
    sigma = np.linalg.svd(J, compute_uv=False)[:, -1]
    near = np.flatnonzero(sigma < min_sigma)
    if near.size:
        k = int(near[0])
        raise ValueError(f"path: passes a singularity at t = {ps.t[k]:.6g} s (smallest "
                         f"singular value of J {sigma[k]:.3g} < min_sigma = {min_sigma:g}); "
                         f"q = {np.round(q[k], 6).tolist()}")
    qd = np.linalg.solve(J, ps.twist[:, :, None])[:, :, 0]
    qdd = np.linalg.solve(J, (ps.accel - robot.jdot_qdot(q, qd))[:, :, None])[:, :, 0]
    _check_continuity(ps.t, q, qd, qdd, branch)
    return JointTrajectory(ps.t, q, qd, qdd, branch, ps)


def _numerical_track(robot: RobotLike, poses: np.ndarray,
                     seed: object) -> tuple[np.ndarray, np.ndarray]:
    """Numerical IK along ``poses`` (N, 4, 4), each sample seeded by the previous one; a
    solution outside the joint limits is an IKError naming the sample."""
    q = np.empty((len(poses), robot.n))
    prev = np.zeros(robot.n) if seed is None else np.asarray(seed, dtype=float)
    lim = np.asarray(robot.joint_limits, dtype=float)
    for k, T in enumerate(poses):
        prev = q[k] = ik.numerical_ik(robot, T, seed=prev)
        bad = np.flatnonzero((prev < lim[:, 0]) | (prev > lim[:, 1]))
        if bad.size:
            j = int(bad[0])
            raise ik.IKError(f"path: sample {k} needs joint {robot.joint_names[j]} at "
                             f"{prev[j]:.4g} rad, outside its range [{lim[j, 0]:.4g}, "
                             f"{lim[j, 1]:.4g}] (numerical IK from the previous sample)")
    return q, np.zeros(len(poses), dtype=int)


def _check_continuity(t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                      branch: np.ndarray) -> None:
    """Every step must agree with the Taylor bound |Δq − q̇ Δt| ≤ max|q̈| Δt² (+1e-9)."""
    if len(t) < 2:
        return
    jump = np.flatnonzero(branch[1:] != branch[:-1])
    if jump.size:
        k = int(jump[0]) + 1
        raise ValueError(f"path: the IK branch changes from {branch[k - 1]} to {branch[k]} at "
                         f"t = {t[k]:.6g} s (a joint limit or singularity on the way)")
    dt = np.diff(t)[:, None]
    amax = np.maximum(np.abs(qdd[1:]), np.abs(qdd[:-1]))
    step = q[1:] - q[:-1]
    err = np.abs(step - qd[:-1] * dt) - (amax * dt ** 2 + 1e-6 * np.abs(step) + 1e-9)
    bad = np.argwhere(err > 0)
    if bad.size:
        k, j = int(bad[0, 0]) + 1, int(bad[0, 1])
        raise ValueError(f"path: joint {j + 1} jumps by {q[k, j] - q[k - 1, j]:.6g} rad at "
                         f"t = {t[k]:.6g} s (more than its velocity allows: a discontinuous "
                         "branch or turn)")
