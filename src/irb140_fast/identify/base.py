"""Base parameters: the identifiable linear combinations of the standard parameters.

Gautier (1990)'s numerical method: stack the regressor at random states, W (K·n, 13n);
QR with column pivoting, W P = Q R, gives the rank b (relative tolerance on |R_kk|). The b
independent columns W₁ are those of the generated ``regressor_base`` kernel (chosen by the
compiler, ``codegen.base_columns``: greedily in theta's order) when the robot has one and
they span W (they do unless gravity was changed to another direction); otherwise the same
greedy choice made here. The other columns are W₂ = W₁ C (C by least squares, exact up to
rounding), so W π = W₁ (π₁ + C π₂) and β = B π with B[:, independent] = I and the rest C.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..codegen.base_columns import independent_columns
from .parameters import RegressorRobot, parameter_names, random_states, stacked_regressor

#: Coefficients of a regrouping relation smaller than this (relative to 1) are rounding noise.
CLEAN = 1e-10


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a robot.

    Attributes:
        robot: the robot they were computed for.
        count: b, the number of base parameters.
        matrix: B (b, 13n): β = B π.
        independent: (b,) indices of the standard parameters each β_k starts from.
        standard_names: the 13n standard parameter names (m_1, …, fc_n).
        singular_values: |R_kk| of the pivoted QR, decreasing, all 13n (rank evidence).
        kernel: whether ``regressor`` is the robot's generated ``regressor_base`` kernel
            (else the full regressor's columns ``independent``, selected in numpy).
    """

    robot: RegressorRobot
    count: int
    matrix: np.ndarray
    independent: np.ndarray
    standard_names: tuple
    singular_values: np.ndarray
    kernel: bool = False

    @property
    def names(self) -> list[str]:
        """Each β as its combination of standard parameters: "beta_3 = Izz_2 + 0.09*m_3"."""
        return [f"beta_{k + 1} = {_combination(row, self.standard_names)}"
                for k, row in enumerate(self.matrix)]

    def __call__(self, parameters: np.ndarray) -> np.ndarray:
        """β = B π for a (13n,) standard parameter vector: (b,)."""
        return self.matrix @ np.asarray(parameters, dtype=float)

    def regressor(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Base regressor (n, b), or (N, n, b) for (N, n) inputs: Y_b β = Y π.

        One call of the generated ``regressor_base`` kernel (``kernel``), else of the full
        ``regressor`` with the b independent columns selected in numpy."""
        if self.kernel:
            return np.asarray(self.robot.regressor_base(q, qd, qdd))  # type: ignore[attr-defined]
        return np.asarray(self.robot.regressor(q, qd, qdd))[..., self.independent]

    def stacked(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Base regressors of N states stacked: (N·n, b)."""
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        y = self.regressor(q, qd, qdd)
        return y.reshape(-1, y.shape[-1])

    def __repr__(self) -> str:
        return f"BaseParameters(count={self.count} of {self.matrix.shape[1]})"


def base_parameters(robot: RegressorRobot, samples: int = 200, seed: int = 0,
                    tol: float = 1e-9) -> BaseParameters:
    """Base parameters of ``robot`` from ``samples`` random states.

    Args:
        robot: anything with ``n``, ``regressor``, ``joint_limits``, ``velocity_limits``.
        samples: random states stacked (≥ 13 so the stack can have full column rank).
        seed: random generator seed (the result does not depend on it, only its pivots may).
        tol: rank tolerance relative to the largest |R_kk|.
    """
    if int(samples) != samples or samples < 13:
        raise ValueError(f"samples: expected an integer >= 13, got {samples!r}")
    if not 0 < tol < 1:
        raise ValueError(f"tol: expected a relative tolerance in (0, 1), got {tol!r}")
    w = stacked_regressor(robot, *random_states(robot, int(samples), np.random.default_rng(seed)))
    r = scipy.linalg.qr(w, mode="r", pivoting=True)[0]
    diag = np.abs(np.diag(r))
    b = int(np.sum(diag > tol * diag[0])) if diag[0] > 0 else 0
    if b == 0:
        raise ValueError("robot: its regressor is zero at every sampled state "
                         "(no parameter affects the torques)")
    independent, kernel = _independent(robot, w, b)
    # W = W₁ B exactly (up to rounding): least squares on the independent columns
    matrix = np.linalg.lstsq(w[:, independent], w, rcond=None)[0]
    matrix[np.abs(matrix) < CLEAN * max(1.0, np.abs(matrix).max())] = 0.0
    matrix[:, independent] = np.eye(b)
    full = np.zeros(w.shape[1])
    full[:diag.size] = diag
    return BaseParameters(robot, b, matrix, independent, tuple(parameter_names(robot.n)),
                          full, kernel)


def _independent(robot: RegressorRobot, w: np.ndarray, b: int) -> tuple[np.ndarray, bool]:
    """The b independent columns: the generated kernel's when they span ``w``, else the same
    greedy rule applied to ``w``; and whether they are the kernel's."""
    cols = getattr(robot, "base_columns", None)
    if cols is not None and hasattr(robot, "regressor_base"):
        cols = np.asarray(cols, dtype=int)
        if cols.size == b and np.linalg.matrix_rank(w[:, cols]) == b:
            return cols, True
    cols = independent_columns(w)
    if cols.size != b:
        raise ValueError(f"robot: the greedy column choice found {cols.size} independent "
                         f"regressor columns where the pivoted QR found rank {b} (a "
                         "regressor column near the rank tolerance); try another tol")
    return cols, False


def _combination(row: np.ndarray, names: tuple) -> str:
    terms = []
    for k in np.flatnonzero(row):
        c = row[k]
        mag = "" if abs(abs(c) - 1) < 1e-12 else f"{abs(c):.6g}*"
        terms.append((" - " if c < 0 else " + ") + mag + names[k])
    text = "".join(terms)
    return text[3:] if text.startswith(" + ") else "-" + text[3:]
