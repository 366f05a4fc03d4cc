"""Joint-angle conventions: the reference paper's Table 1 (modified DH) angles versus ABB's.

Derivation (checked numerically in ``tests/test_conventions.py`` against the forward
kinematics of ``data/irb140_paper_dh.toml`` and ``data/irb140.urdf``):

* Zero pose. ABB's zero has the upper arm vertical and the forearm horizontal; the flange
  centre is at (0.515, 0, 0.712) m. In Table 1, theta_2 = 0 puts the upper arm along the
  horizontal x_2 axis and theta_3 = 0 puts the forearm (d_4 along z_4) at right angles to
  it, so the same pose is q_paper = (0, pi/2, 0, 0, 0, 0).
* Directions. At that pose the paper's joint axes z_i, in base coordinates, are
  (+z, -y, -y, +x, -y, +x) and the URDF's are (+z, +y, +y, +x, +y, +x) (Rx(90 deg) in
  row 2 turns z_2 into -y). Joints 2, 3 and 5 therefore turn the opposite way.

Hence, with S = diag(1, -1, -1, 1, -1, 1),

    q_abb = S (q_paper - (0, pi/2, 0, 0, 0, 0)) = (q1, pi/2 - q2, -q3, q4, -q5, q6).

Velocities, accelerations and torques map by S alone (tau_abb = S tau_paper keeps the power
tau . qd unchanged). The flange positions then agree for every configuration; the paper's
frame 6 and the URDF's ``tool0`` share their origin and z axis (the flange normal) and
differ by a half turn about it: ``T_tool0 = T_paper6 @ PAPER_FLANGE_TO_TOOL0``, a constant
Rz(pi). (The URDF writes pi/2 as 1.57079632679 in tool0's rpy, so against that file the
constant holds to 5e-12 rather than to rounding.) Another valid choice, q6_abb = q6 + pi,
would make the two flange frames equal; we keep the offset-free wrist so that both zero
poses coincide.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._arrays import as_array, nonfinite_message

__all__ = ["paper_to_abb", "abb_to_paper", "PAPER_JOINT_SIGNS", "PAPER_ZERO_IN_PAPER",
           "PAPER_FLANGE_TO_TOOL0"]

PAPER_JOINT_SIGNS = np.array([1.0, -1.0, -1.0, 1.0, -1.0, 1.0])
"""S: q_abb - q_abb0 = S (q_paper - q_paper0), and tau_abb = S tau_paper."""

PAPER_ZERO_IN_PAPER = np.array([0.0, np.pi / 2, 0.0, 0.0, 0.0, 0.0])
"""ABB's zero pose in the paper's angles, rad."""

PAPER_FLANGE_TO_TOOL0 = np.diag([-1.0, -1.0, 1.0, 1.0])
"""(4, 4) transform from the paper's frame 6 to ABB's tool0: Rz(pi), no translation."""

for _constant in (PAPER_JOINT_SIGNS, PAPER_ZERO_IN_PAPER, PAPER_FLANGE_TO_TOOL0):
    _constant.flags.writeable = False


def _angles(q: ArrayLike, name: str) -> np.ndarray:
    a = as_array(q, name, (6,))
    msg = nonfinite_message(name, a, (6,))
    if msg:
        raise ValueError(msg)
    return a


def paper_to_abb(q_paper: np.ndarray) -> np.ndarray:
    """Paper (Table 1, modified DH) joint angles → ABB joint angles.

    Args:
        q_paper: (6,) or (N, 6) rad.

    Returns:
        q_abb = (q1, pi/2 - q2, -q3, q4, -q5, q6), same shape, rad.
    """
    return (_angles(q_paper, "q_paper") - PAPER_ZERO_IN_PAPER) * PAPER_JOINT_SIGNS


def abb_to_paper(q: np.ndarray) -> np.ndarray:
    """ABB joint angles → the paper's Table 1 angles (the inverse of :func:`paper_to_abb`).

    Args:
        q: (6,) or (N, 6) ABB joint angles, rad.

    Returns:
        q_paper = (q1, pi/2 - q2, -q3, q4, -q5, q6), same shape, rad.
    """
    return _angles(q, "q") * PAPER_JOINT_SIGNS + PAPER_ZERO_IN_PAPER
