"""Kinematics on top of the generated kernels: SO(3) helpers (``so3``), Cartesian paths and
time scaling (``paths``), path → joint trajectory (``joint_paths``), differential kinematics
(``differential``: manipulability, DLS, resolved rate) and the closed-form IK (``ik``).
``cartesian`` gathers the first four under the public name ``irb.cartesian``."""

from . import cartesian, differential, ik, joint_paths, paths, so3

__all__ = ["cartesian", "differential", "ik", "joint_paths", "paths", "so3"]
