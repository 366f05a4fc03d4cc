"""The comparison rule every oracle test uses.

Relative error is norm-wise per state: ``max|a − b| <= rtol · max(1, max|b|)`` over the
elements of one state's output (a vector, matrix or pose), ``b`` the reference. Near-zero
outputs are thus compared absolutely at ``rtol``; large ones relatively.
"""

from __future__ import annotations

import numpy as np

DYNAMICS_RTOL = 1e-9
KINEMATICS_TOL = 1e-10


def worst_relative_error(actual: np.ndarray, expected: np.ndarray, batch: bool) -> float:
    """Largest per-state ``max|a − b| / max(1, max|b|)``; ``batch`` if axis 0 indexes states."""
    a, b = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    if not batch:
        a, b = a[None], b[None]
    axes = tuple(range(1, a.ndim))
    err = np.abs(a - b).max(axis=axes, initial=0.0)
    scale = np.maximum(1.0, np.abs(b).max(axis=axes, initial=0.0))
    return float((err / scale).max(initial=0.0))


def assert_close(actual: np.ndarray, expected: np.ndarray, rtol: float, batch: bool = False,
                 what: str = "") -> None:
    """Fail with the worst state's error when the norm-wise relative rule is broken."""
    worst = worst_relative_error(actual, expected, batch)
    assert worst <= rtol, f"{what}: worst relative error {worst:.3e} > {rtol:.0e}"
