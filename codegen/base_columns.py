"""Which regressor columns form the base parameters: a numerical rank decision (numpy only).

Shared by the compiler (``regressor_base``, which generates those columns) and the run-time
identification (``irb140_fast.identify.base``), so both name the same base set. Columns are
taken greedily in theta's order: column k is kept when it is not (to ``tol``, relative to
its own norm) a combination of the columns kept before it. The result is deterministic
(no pivoting ties), and because a later link's parameters regroup into an earlier link's
(Khalil's rules: m_j, mz_j, Iyy_j into link j−1), the kept columns are the classical
regrouped set: each β_k is an earlier-link parameter plus later ones.
"""

from __future__ import annotations

import numpy as np

#: A column whose norm is below this fraction of the largest is structurally zero.
ZERO = 1e-9
#: A column is independent when its residual after projection exceeds this fraction of its
#: norm (structural dependencies leave ~1e-13; geometric ones are >= 1e-4 for sane robots).
INDEPENDENT = 1e-8


def independent_columns(w: np.ndarray, zero: float = ZERO,
                        tol: float = INDEPENDENT) -> np.ndarray:
    """Indices (increasing) of the greedy independent column set of ``w`` (rows, cols)."""
    w = np.asarray(w, dtype=float)
    norms = np.linalg.norm(w, axis=0)
    top = norms.max() if norms.size else 0.0
    basis = np.zeros((w.shape[0], 0))
    kept = []
    for k in range(w.shape[1]):
        if not norms[k] > zero * top:
            continue
        v = w[:, k].copy()
        for _ in range(2):  # Gram-Schmidt twice: orthogonal to rounding
            v -= basis @ (basis.T @ v)
        r = float(np.linalg.norm(v))
        if r > tol * norms[k]:
            kept.append(k)
            basis = np.column_stack([basis, v / r])
    return np.asarray(kept, dtype=int)
