"""Flatness-based control and fast simulation (the reference paper's study).

Trajectories are planned in the flat output (the joint angles) and evaluated in C; the
controllers, the integrators and the whole loop run in C (csrc/, sim.h). See ``simulate``,
``run_scenario``, ``Stepper`` and the ``irb140-fast`` command.
"""

from .closed_loop import ClosedLoop
from .controllers import (
    PAPER_K0,
    PAPER_K1,
    Controller,
    by_name,
    error_poles,
    flat_feedback,
    flat_feedforward,
    gains_from_bandwidth,
    gains_from_poles,
    gravity_compensation,
    pd,
    task_flat_feedback,
    zero_torque,
)
from .lqr import lqr_feedback
from .result import SimResult
from .simulate import simulate, simulate_many
from .task import TaskReference, tool_errors
from .task_control import task_acceleration, task_space_acceleration
from .trajectory import (
    Trajectory,
    hermite_coefficients,
    hold,
    paper_trajectory,
    quintic,
    rest_to_rest,
    via_points,
)
from .variants import scaled_inertia, with_payload

__all__ = [
    "Controller", "PAPER_K0", "PAPER_K1", "SimResult", "Trajectory", "by_name", "error_poles",
    "flat_feedback", "flat_feedforward", "gains_from_bandwidth", "gains_from_poles",
    "gravity_compensation", "hermite_coefficients", "hold", "paper_trajectory", "pd",
    "quintic", "rest_to_rest", "scaled_inertia", "simulate", "simulate_many", "via_points",
    "with_payload",
    "zero_torque", "TaskReference", "task_flat_feedback", "tool_errors",
    "task_acceleration", "task_space_acceleration", "lqr_feedback", "ClosedLoop",
]
