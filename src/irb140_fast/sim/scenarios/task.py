"""The task-space scenarios ``task-line`` and ``task-arc`` (the paper's Figs. 14–15).

The paper (section 5.3, Figs. 14–15) tracks "a simple straight line and then an arc" without
giving their coordinates; :func:`task_line` and :func:`task_arc` choose them inside the IRB
140's workspace, with the tool pointing down (as for welding) and turning about its axis on
the way, far from every singularity and joint limit. Each returns the Cartesian path and its
joint reference (t, q, q̇, q̈), sampled at ``rate`` Hz.

The tool follows the path (SLERP orientation; quintic timing) under two controllers with the
same error dynamics s² + k1 s + k0:

- joint-space flat feedback on the joint reference converted from the path (closed-form IK
  with branch continuity, q̇ = J⁻¹ ẋ, q̈ = J⁻¹ (ẍ − J̇ q̇), sampled at ``rate`` Hz and
  joined by quintic via points): the paper's set-up (its Fig. 6);
- task-space flat feedback: v = J⁻¹ (ẍ* − k1 ė − k0 e − J̇ q̇) on the tool error itself, the
  exact path evaluated in C at every integrator stage.

Each runs with continuous control and with a 1 kHz zero-order hold, and once from a start off
the path. Figures are the tool's position and orientation errors, in mm and mrad, computed
afterwards by forward kinematics against the path sampled in Python.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..._typing import RobotLike
from ...kinematics.joint_paths import JointTrajectory, joint_trajectory
from ...kinematics.paths import CartesianPath
from ...study.task_plots import plot_task, task_table
from ..controllers import Controller, flat_feedback, gains_from_bandwidth, task_flat_feedback
from ..result import SimResult
from ..task import TaskReference, tool_errors
from ..trajectory import via_points
from .base import Case, Scenario, default_robot

__all__ = ["TaskScenario", "task_line", "task_arc", "TOOL_DOWN", "task_scenario",
           "task_line_scenario", "task_arc_scenario"]

# The paths ---------------------------------------------------------------------------------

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


def _pose(p: ArrayLike, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = TOOL_DOWN @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T[:3, 3] = p
    return T


def task_line(robot: RobotLike | None = None, duration: float = 3.0, rate: float = 1000.0,
              start: ArrayLike = (0.5, -0.25, 0.45), end: ArrayLike = (0.6, 0.25, 0.35),
              turn: float = np.pi / 6, seed: ArrayLike | None = None) -> TaskScenario:
    """A 0.52 m straight line, the tool turning by ``turn`` rad about its axis (quintic)."""
    robot = default_robot(robot)
    path = CartesianPath.line(_pose(start, 0.0), _pose(end, turn))
    ref = joint_trajectory(robot, path, duration, rate=rate, seed=SEED if seed is None else seed)
    return TaskScenario("task-line", path, duration, ref)


def task_arc(robot: RobotLike | None = None, duration: float = 4.0, rate: float = 1000.0,
             start: ArrayLike = (0.5, -0.15, 0.4), via: ArrayLike = (0.65, 0.0, 0.4),
             end: ArrayLike = (0.5, 0.15, 0.4), turn: float = -np.pi / 4,
             seed: ArrayLike | None = None) -> TaskScenario:
    """A horizontal half circle of radius 0.15 m through three points, the tool turning by
    ``turn`` rad about its axis (quintic)."""
    robot = default_robot(robot)
    path = CartesianPath.arc(_pose(start, 0.0), via, _pose(end, turn))
    ref = joint_trajectory(robot, path, duration, rate=rate, seed=SEED if seed is None else seed)
    return TaskScenario("task-arc", path, duration, ref)


# The scenarios -------------------------------------------------------------------------------

#: Joint offset of the off-path starts, rad (a few mm and mrad at the tool).
START_OFFSET = np.array([0.005, -0.004, 0.003, 0.004, -0.003, 0.005])
ZOH = {"control": "zoh", "control_rate": 1000.0}
_PAPER_FIGURE = {"line": "Fig. 14", "arc": "Fig. 15"}


def _record_tool_errors(robot: RobotLike, task: TaskReference, result: SimResult) -> None:
    """The tool errors of a valid run, into ``result.notes["tool"]`` (mm, mrad)."""
    ok = result.ok and result.t.size > 0
    result.notes["tool"] = tool_errors(robot, task, result.t, result.q).summary() if ok \
        else None


def task_scenario(kind: str, robot: RobotLike | None = None, duration: float | None = None,
                  rate: float = 1000.0, bandwidth: float = 20.0,
                  start_offset: ArrayLike = START_OFFSET) -> Scenario:
    """The ``task-line`` (kind "line") or ``task-arc`` ("arc") scenario.

    Args:
        robot: the plant and the controllers' model (default the IRB 140).
        duration: path time, s (default the path's own: 3 s line, 4 s arc).
        rate: sample rate of the IK-converted joint reference, Hz.
        bandwidth: ω of the critically damped error dynamics of both controllers, rad/s
            (k0 = ω², k1 = 2ω).
        start_offset: (6,) joint offset of the off-path starts, rad.
    """
    if kind not in _PAPER_FIGURE:
        raise ValueError(f"kind: expected 'line' or 'arc', got {kind!r}")
    robot = default_robot(robot)
    builder = task_line if kind == "line" else task_arc
    sc = builder(robot, rate=rate, **({} if duration is None else {"duration": duration}))
    ref = sc.reference
    traj = via_points(ref.t, ref.q, ref.qd, ref.qdd)
    task = TaskReference(sc.path, sc.duration)
    k0, k1 = gains_from_bandwidth(bandwidth)
    joint = flat_feedback(k0, k1, name="flat")
    tool = task_flat_feedback(task, k0, k1)
    offset = np.asarray(start_offset, dtype=float)
    if offset.shape != (robot.n,) or not np.all(np.isfinite(offset)):
        raise ValueError(f"start_offset: expected a finite ({robot.n},) joint offset (rad), "
                         f"got {np.shape(start_offset)}")
    q0 = ref.q[0] + offset
    e0 = tool_errors(robot, task, np.zeros(1), q0[None]).summary()
    off = (f"start {e0['max_position_error_mm']:.2g} mm / "
           f"{e0['max_orientation_error_mrad']:.2g} mrad off")
    finish = partial(_record_tool_errors, robot, task)

    def case(label: str, ctrl: Controller, **defaults: Any) -> Case:
        return Case(label, ctrl, traj, robot, dict(defaults), finish=finish)

    cases = [
        case("joint-space flat (IK reference), continuous", joint),
        case("joint-space flat (IK reference), 1 kHz ZOH", joint, **ZOH),
        case("task-space flat, continuous", tool),
        case("task-space flat, 1 kHz ZOH", tool, **ZOH),
        case(f"joint-space flat, {off}", joint, q0=q0),
        case(f"task-space flat, {off}", tool, q0=q0),
    ]
    what = ("a 0.52 m straight line, the tool turning 30° about its axis" if kind == "line"
            else "a horizontal half circle of radius 0.15 m, the tool turning 45° about its axis")
    description = (
        f"The tool follows {what}, in {sc.duration:g} s (quintic timing, SLERP orientation). "
        "Joint-space flat control tracks the joint reference converted from the path (closed-"
        "form IK, q̇ = J⁻¹ ẋ, q̈ = J⁻¹ (ẍ − J̇ q̇), sampled at "
        f"{rate:g} Hz): the paper's set-up. Task-space flat control closes the loop on the "
        "tool error through J⁻¹, the path evaluated in C at every integrator stage. Both have "
        f"the error dynamics s² + {k1:g} s + {k0:g} (critically damped at {bandwidth:g} rad/s), "
        "in joint or in tool coordinates. Errors are the tool's, by forward kinematics "
        "against the path: position in mm, orientation (angle of R* Rᵀ) in mrad.")

    def make_case(ctrl: Controller) -> Case:
        return case(ctrl.name, ctrl)

    title = "Task space: tracking " + ("a straight line" if kind == "line" else "an arc")
    return Scenario(sc.name, title, _PAPER_FIGURE[kind], description, cases, make_case,
                    plot=partial(plot_task, task=task), table=task_table)


def task_line_scenario(robot: RobotLike | None = None, **options: Any) -> Scenario:
    """Section 4.2, Fig. 14: the tool along a straight line ."""
    return task_scenario("line", robot, **options)


def task_arc_scenario(robot: RobotLike | None = None, **options: Any) -> Scenario:
    """Section 4.2, Fig. 15: the tool along a circular arc ."""
    return task_scenario("arc", robot, **options)
