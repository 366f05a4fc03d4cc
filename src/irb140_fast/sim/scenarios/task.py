"""The task-space scenarios ``task-line`` and ``task-arc`` (the paper's Figs. 14–15).

The tool follows a Cartesian path (:mod:`irb140_fast.task_scenarios`: a straight line, a
half circle; SLERP orientation; quintic timing) under two controllers with the same error
dynamics s² + k1 s + k0:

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

from functools import partial

import numpy as np

from .controllers import Controller, flat_feedback, gains_from_bandwidth, task_flat_feedback
from .result import SimResult
from .scenarios import Case, Scenario, _default_robot
from .task import TaskReference, tool_errors
from .trajectory import via_points

#: Joint offset of the off-path starts, rad (a few mm and mrad at the tool).
START_OFFSET = np.array([0.005, -0.004, 0.003, 0.004, -0.003, 0.005])
ZOH = {"control": "zoh", "control_rate": 1000.0}
_PAPER_FIGURE = {"line": "Fig. 14", "arc": "Fig. 15"}


def _record_tool_errors(robot: object, task: TaskReference, result: SimResult) -> None:
    """The tool errors of a valid run, into ``result.notes["tool"]`` (mm, mrad)."""
    ok = result.ok and result.t.size > 0
    result.notes["tool"] = tool_errors(robot, task, result.t, result.q).summary() if ok \
        else None


def task_scenario(kind: str, robot: object = None, duration: float | None = None,
                  rate: float = 1000.0, bandwidth: float = 20.0,
                  start_offset: object = START_OFFSET) -> Scenario:
    """The ``task-line`` (kind "line") or ``task-arc`` ("arc") scenario.

    Args:
        robot: the plant and the controllers' model (default the IRB 140).
        duration: path time, s (default the path's own: 3 s line, 4 s arc).
        rate: sample rate of the IK-converted joint reference, Hz.
        bandwidth: ω of the critically damped error dynamics of both controllers, rad/s
            (k0 = ω², k1 = 2ω).
        start_offset: (6,) joint offset of the off-path starts, rad.
    """
    from ..task_scenarios import task_arc, task_line

    if kind not in _PAPER_FIGURE:
        raise ValueError(f"kind: expected 'line' or 'arc', got {kind!r}")
    robot = _default_robot(robot)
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

    def case(label: str, ctrl: Controller, **defaults: object) -> Case:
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

    from .task_plots import plot_task, task_table

    title = "Task space: tracking " + ("a straight line" if kind == "line" else "an arc")
    return Scenario(sc.name, title, _PAPER_FIGURE[kind], description, cases, make_case,
                    plot=partial(plot_task, task=task), table=task_table)
