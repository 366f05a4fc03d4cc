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
from ...errors import ScenarioRefusedError
from ...kinematics.ik import IKError
from ...kinematics.joint_paths import JointTrajectory, joint_trajectory
from ...kinematics.paths import CartesianPath
from ..controllers import (
    DEFAULT_MAX_CONDITION,
    Controller,
    flat_feedback,
    gains_from_bandwidth,
    task_flat_feedback,
)
from ..result import SimResult
from ..task import TaskReference, tool_errors
from ..trajectory import via_points
from .base import Case, Scenario, default_robot
from .requirements import is_irb140

__all__ = ["TaskScenario", "task_line", "task_arc", "TOOL_DOWN", "task_scenario",
           "task_line_scenario", "task_arc_scenario", "nominal_posture", "workspace_path",
           "task_requirements"]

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
              start: ArrayLike | None = None, end: ArrayLike | None = None,
              turn: float = np.pi / 6,
              seed: ArrayLike | None = None) -> TaskScenario:
    """A straight line, the tool turning by ``turn`` rad about its axis (quintic).

    On the IRB 140 (default ``start``/``end``) the 0.52 m line from (0.5, −0.25, 0.45) to
    (0.6, 0.25, 0.35) m, tool down; on another arm a line through the tool position at a
    well-conditioned posture, its length a fifth of the arm's reach (:func:`workspace_path`).
    """
    robot = default_robot(robot)
    if start is None and end is None and not is_irb140(robot):
        path, q_seed = workspace_path(robot, "line", turn)
    else:
        start = IRB140_LINE[0] if start is None else start
        end = IRB140_LINE[1] if end is None else end
        path, q_seed = CartesianPath.line(_pose(start, 0.0), _pose(end, turn)), SEED
    ref = joint_trajectory(robot, path, duration, rate=rate, seed=q_seed if seed is None
                           else seed)
    return TaskScenario("task-line", path, duration, ref)


def task_arc(robot: RobotLike | None = None, duration: float = 4.0, rate: float = 1000.0,
             start: ArrayLike | None = None, via: ArrayLike | None = None,
             end: ArrayLike | None = None,
             turn: float = -np.pi / 4, seed: ArrayLike | None = None) -> TaskScenario:
    """A half circle through three points, the tool turning by ``turn`` rad about its
    axis (quintic).

    On the IRB 140 (default points) the horizontal half circle of radius 0.15 m through
    (0.5, −0.15, 0.4), (0.65, 0, 0.4), (0.5, 0.15, 0.4) m, tool down; on another arm a
    half circle about the tool position at a well-conditioned posture, in the tool's x-y
    plane, its radius a tenth of the arm's reach (:func:`workspace_path`)."""
    robot = default_robot(robot)
    if start is None and via is None and end is None and not is_irb140(robot):
        path, q_seed = workspace_path(robot, "arc", turn)
    else:
        pts = [d if p is None else p for p, d in zip((start, via, end), IRB140_ARC,
                                                       strict=True)]
        path, q_seed = CartesianPath.arc(_pose(pts[0], 0.0), pts[1], _pose(pts[2], turn)), SEED
    ref = joint_trajectory(robot, path, duration, rate=rate, seed=q_seed if seed is None
                           else seed)
    return TaskScenario("task-arc", path, duration, ref)


#: The IRB 140's line (start, end) and arc (start, via, end), m.
IRB140_LINE = ((0.5, -0.25, 0.45), (0.6, 0.25, 0.35))
IRB140_ARC = ((0.5, -0.15, 0.4), (0.65, 0.0, 0.4), (0.5, 0.15, 0.4))
#: Postures tried for the nominal one of another arm (deterministic).
CANDIDATES = 512


def nominal_posture(robot: RobotLike) -> tuple[np.ndarray, float]:
    """A well-conditioned posture of ``robot`` and its reach (m).

    The candidate (of CANDIDATES uniform in the middle 80 % of the joint ranges, fixed
    seed) whose Jacobian has the smallest condition number; the reach is the largest tool
    distance from the base among the candidates."""
    lim = np.clip(np.asarray(robot.joint_limits, dtype=float), -np.pi, np.pi)
    lo, hi = lim[:, 0] + 0.1 * (lim[:, 1] - lim[:, 0]), lim[:, 1] - 0.1 * (lim[:, 1] - lim[:, 0])
    q = np.random.default_rng(0).uniform(lo, hi, size=(CANDIDATES, robot.n))
    cond = np.linalg.cond(robot.jacobian(q))
    reach = float(np.max(np.linalg.norm(robot.fk(q)[:, :3, 3], axis=1)))
    return q[int(np.argmin(cond))], reach


def workspace_path(robot: RobotLike, kind: str, turn: float) -> tuple[CartesianPath, np.ndarray]:
    """A line or a half circle about the tool at ``nominal_posture``, and that posture
    (the seed of the IK along it). Line: along the tool's y axis, length reach/5; arc: in
    the tool's x-y plane, radius reach/10. The tool keeps its orientation, turning by
    ``turn`` rad about its z axis on the way."""
    q, reach = nominal_posture(robot)
    T = robot.fk(q)
    R, p = T[:3, :3], T[:3, 3]
    end = T.copy()
    c, s = np.cos(turn), np.sin(turn)
    end[:3, :3] = R @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    u, v = R[:, 0], R[:, 1]
    start = T.copy()
    if kind == "line":
        half = 0.1 * reach
        start[:3, 3], end[:3, 3] = p - half * v, p + half * v
        return CartesianPath.line(start, end), q
    r = 0.1 * reach
    start[:3, 3], end[:3, 3] = p - r * u, p + r * u
    return CartesianPath.arc(start, p + r * v, end), q


# The scenarios -------------------------------------------------------------------------------

#: Joint offset of the off-path starts, rad (a few mm and mrad at the tool).
START_OFFSET = np.array([0.005, -0.004, 0.003, 0.004, -0.003, 0.005])
ZOH = {"control": "zoh", "control_rate": 1000.0}
_PAPER_FIGURE = {"line": "Fig. 14", "arc": "Fig. 15"}


def task_requirements(robot: RobotLike) -> list[str]:
    """What the task scenarios need from ``robot`` before a path is sought: six joints."""
    if robot.n != 6:
        return [f"6 joints: the task-space controller needs a square Jacobian (6 joints), "
                f"robot {robot.name!r} has {robot.n}"]
    return []


def _task_path(kind: str, robot: RobotLike, rate: float, duration: float | None) -> TaskScenario:
    """The path and its joint reference, or ScenarioRefusedError saying what is missing."""
    name = f"task-{kind}"
    unmet = task_requirements(robot)
    if unmet:
        raise ScenarioRefusedError(name, robot.name, unmet)
    builder = task_line if kind == "line" else task_arc
    try:
        sc = builder(robot, rate=rate, **({} if duration is None else {"duration": duration}))
    except (IKError, ValueError) as exc:
        raise ScenarioRefusedError(name, robot.name,
                                   [f"a reachable Cartesian path: {exc}"]) from None
    cond = float(np.max(np.linalg.cond(robot.jacobian(sc.reference.q[::10]), p=1)))
    if not cond < DEFAULT_MAX_CONDITION:
        raise ScenarioRefusedError(name, robot.name, [
            f"a well-conditioned Cartesian path: the Jacobian's condition number reaches "
            f"{cond:.3g} on it (the task-space controller stops above "
            f"{DEFAULT_MAX_CONDITION:g})"])
    return sc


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
    sc = _task_path(kind, robot, rate, duration)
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
    if not is_irb140(robot):
        ends = sc.reference.path.poses[[0, -1], :3, 3]
        size = float(np.linalg.norm(ends[1] - ends[0]))
        what = (f"a {size:.2g} m straight line" if kind == "line" else
                f"a half circle of radius {size / 2:.2g} m") + (
            " about the tool at a well-conditioned posture (a path derived from the arm's "
            "workspace), the tool turning about its axis")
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
                    kind="task", data={"task": task})


def task_line_scenario(robot: RobotLike | None = None, **options: Any) -> Scenario:
    """Section 4.2, Fig. 14: the tool along a straight line ."""
    return task_scenario("line", robot, **options)


def task_arc_scenario(robot: RobotLike | None = None, **options: Any) -> Scenario:
    """Section 4.2, Fig. 15: the tool along a circular arc ."""
    return task_scenario("arc", robot, **options)
