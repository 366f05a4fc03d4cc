"""``irb.cartesian``: the Cartesian toolbox in one namespace (a facade; no code of its own).

Paths and their time scaling (:mod:`.paths`), path → joint trajectory (:mod:`.joint_paths`),
SO(3) helpers (:mod:`.so3`) and differential kinematics (:mod:`.differential`). The
task-space control law lives with the simulator: :mod:`irb140_fast.sim.task_control`.
"""

from .differential import dls_velocity, manipulability, min_singular_value, resolved_rate_step
from .joint_paths import JointTrajectory, joint_trajectory
from .paths import (
    Arc,
    CartesianPath,
    Line,
    PathSamples,
    PositionCurve,
    Slerp,
    arc_through,
    quintic_time_scaling,
    sample_path,
)
from .so3 import exp_so3, log_so3, pose_error, skew

__all__ = ["Line", "Arc", "arc_through", "Slerp", "CartesianPath", "PositionCurve",
           "quintic_time_scaling", "PathSamples", "JointTrajectory", "sample_path",
           "joint_trajectory", "pose_error", "log_so3", "exp_so3", "skew", "manipulability",
           "min_singular_value", "dls_velocity", "resolved_rate_step"]
