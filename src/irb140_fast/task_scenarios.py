"""The task-space scenarios: a straight line and a circular arc for the tool of the IRB 140.

The paper (section 5.3, Figs. 14–15) tracks "a simple straight line and then an arc" without
giving their coordinates; these are chosen inside the IRB 140's workspace, with the tool
pointing down (as for welding) and turning about its axis on the way, far from every
singularity and joint limit. Each builder returns the Cartesian path and its joint
reference (t, q, q̇, q̈) for the flat controller, sampled at ``rate`` Hz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cartesian import CartesianPath, JointTrajectory, joint_trajectory
from .robot import IRB140, Robot

__all__ = ["TaskScenario", "task_line", "task_arc", "TOOL_DOWN"]

TOOL_DOWN = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
"""Tool z axis pointing down, tool x backwards (the IRB 140's flange with q5 = π/2)."""

SEED = np.array([0.0, 0.4, -0.1, 0.0, 1.27, 0.0])
"""Joint positions near which both paths start (elbow up, wrist not flipped), rad."""


@dataclass(frozen=True)
class TaskScenario:
    """A Cartesian path and the joint reference that follows it."""

    name: str
    path: CartesianPath
    duration: float
    reference: JointTrajectory


def _pose(p: object, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = TOOL_DOWN @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T[:3, 3] = p
    return T


def task_line(robot: Robot | None = None, duration: float = 3.0, rate: float = 1000.0,
              start: object = (0.5, -0.25, 0.45), end: object = (0.6, 0.25, 0.35),
              turn: float = np.pi / 6, seed: object = None) -> TaskScenario:
    """A 0.52 m straight line, the tool turning by ``turn`` rad about its axis (quintic)."""
    robot = robot or IRB140()
    path = CartesianPath.line(_pose(start, 0.0), _pose(end, turn))
    ref = joint_trajectory(robot, path, duration, rate=rate, seed=SEED if seed is None else seed)
    return TaskScenario("task-line", path, duration, ref)


def task_arc(robot: Robot | None = None, duration: float = 4.0, rate: float = 1000.0,
             start: object = (0.5, -0.15, 0.4), via: object = (0.65, 0.0, 0.4),
             end: object = (0.5, 0.15, 0.4), turn: float = -np.pi / 4,
             seed: object = None) -> TaskScenario:
    """A horizontal half circle of radius 0.15 m through three points, the tool turning by
    ``turn`` rad about its axis (quintic)."""
    robot = robot or IRB140()
    path = CartesianPath.arc(_pose(start, 0.0), via, _pose(end, turn))
    ref = joint_trajectory(robot, path, duration, rate=rate, seed=SEED if seed is None else seed)
    return TaskScenario("task-arc", path, duration, ref)
