"""Joint-angle conventions: the reference paper's modified-DH angles versus ABB's.

Placeholder mapping, verified in tests against forward kinematics of both descriptions.
"""

from __future__ import annotations

import numpy as np

_SIGN = np.array([1.0, -1.0, -1.0, 1.0, -1.0, 1.0])
_OFFSET = np.array([0.0, np.pi / 2, 0.0, 0.0, 0.0, 0.0])


def paper_to_abb(q_paper: np.ndarray) -> np.ndarray:
    """Paper (Table 1, modified DH) joint angles → ABB angles: (6,) or (N, 6), rad."""
    return np.asarray(q_paper, dtype=float) * _SIGN + _OFFSET


def abb_to_paper(q: np.ndarray) -> np.ndarray:
    """ABB joint angles → the paper's Table 1 angles: (6,) or (N, 6), rad."""
    return (np.asarray(q, dtype=float) - _OFFSET) * _SIGN
