"""Reference trajectories in the flat output (the joint angles): piecewise polynomials.

A segment is the polynomial of least degree meeting position, velocity, acceleration, …
conditions at both of its ends; its coefficients come from Newton's divided differences on
repeated nodes (Hermite interpolation), as in the paper (Section 4.1). Evaluation, with
derivatives up to jerk, happens in C (``irbf_traj_eval``), the same code the simulator runs
inside its loop.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from math import factorial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._arrays import as_scalar, nonfinite_message, real_array
from .._cconst import MAX_DOF as MAX_JOINTS
from .._cconst import TRAJ_MAX_COEF as MAX_COEFFICIENTS
from ..conventions import paper_to_abb

#: The paper's reference (Section 4.1), in the paper's joint angles: rest at zero to rest here.
PAPER_GOAL = np.array([-np.pi / 2, 0.0, np.pi / 2, -np.pi, np.pi / 3, np.pi])
PAPER_START = np.zeros(6)
#: The paper's rest posture (Section 5.1), in its joint angles.
PAPER_REST = np.array([0.0, 0.0, np.pi / 2, 0.0, -np.pi / 2, 0.0])
PAPER_DURATION = 5.0


class Trajectory:
    """Joint trajectory, piecewise polynomial in time.

    Args:
        breaks: (S + 1,) strictly increasing times, s.
        coefficients: (S, n, c) per segment and joint, ascending powers of the local time
            ``t - breaks[k]``, rad/s^p.

    Outside [breaks[0], breaks[-1]] the trajectory holds its end position at rest.
    """

    def __init__(self, breaks: Sequence[float] | np.ndarray,
                 coefficients: Sequence | np.ndarray) -> None:
        b = real_array(breaks, "breaks", "(S+1,) times (s)")
        c = real_array(coefficients, "coefficients", "(S, n, c) polynomial coefficients")
        if b.ndim != 1 or b.size < 2:
            raise ValueError(f"breaks: expected shape (S+1,) with S >= 1, got {b.shape}")
        if c.ndim != 3 or c.shape[0] != b.size - 1:
            raise ValueError(f"coefficients: expected shape ({b.size - 1}, n, c), got {c.shape}")
        if not 1 <= c.shape[2] <= MAX_COEFFICIENTS:
            raise ValueError(f"coefficients: 1 to {MAX_COEFFICIENTS} per segment, got {c.shape[2]}")
        if not 1 <= c.shape[1] <= MAX_JOINTS:
            raise ValueError(f"coefficients: 1 to {MAX_JOINTS} joints, got {c.shape[1]}")
        for name, a in (("breaks", b), ("coefficients", c)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: contains NaN or inf")
        if np.any(np.diff(b) <= 0):
            raise ValueError(f"breaks: must be strictly increasing, got {b.tolist()}")
        self.breaks = b
        self.coefficients = c
        self.breaks.setflags(write=False)
        self.coefficients.setflags(write=False)
        self._structs: dict[int, tuple] = {}

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.coefficients.shape[1]

    @property
    def t_start(self) -> float:
        return float(self.breaks[0])

    @property
    def t_end(self) -> float:
        return float(self.breaks[-1])

    @property
    def duration(self) -> float:
        """Planned time, s."""
        return self.t_end - self.t_start

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, ...]:
        """Position, velocity, acceleration and jerk at t: four (n,) or (N, n) arrays."""
        ffi, lib = _default_lib()
        ts = np.ascontiguousarray(np.atleast_1d(real_array(t, "t", "a time (s) or (N,) times")))
        if ts.ndim != 1:
            raise ValueError(f"t: expected a scalar or shape (N,), got {np.shape(t)}")
        msg = nonfinite_message("t", ts, ())
        if msg:
            raise ValueError(msg)
        outs = [np.empty((ts.size, self.n)) for _ in range(4)]
        buf = ffi.from_buffer
        status = lib.irbf_traj_eval_batch(self.c_struct(ffi), ts.size, buf("double[]", ts),
                                          *[buf("double[]", o) for o in outs])
        if status:  # pragma: no cover - inputs are validated above
            raise RuntimeError(f"irbf_traj_eval_batch failed at row {status - 1}")
        if np.ndim(t) == 0:
            return tuple(o[0] for o in outs)
        return tuple(outs)

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Position at t: (n,) or (N, n), rad."""
        return self.evaluate(t)[0]

    def c_struct(self, ffi: Any) -> Any:
        """An ``irbf_traj*`` for the cffi module ``ffi`` (kept alive by this object)."""
        key = id(ffi)
        if key not in self._structs:
            s = ffi.new("irbf_traj*")
            keep = (ffi.from_buffer("double[]", self.breaks),
                    ffi.from_buffer("double[]", self.coefficients))
            s.n, s.segments, s.ncoef = self.n, self.breaks.size - 1, self.coefficients.shape[2]
            s.breaks, s.coef = keep
            self._structs[key] = (ffi, s, keep)
        return self._structs[key][1]

    def mapped(self, fn: Callable[[np.ndarray], np.ndarray]) -> Trajectory:
        """The trajectory through an affine joint map ``fn`` (e.g. ``irb.paper_to_abb``).

        Constant terms go through ``fn``; higher coefficients through its linear part.
        """
        zero = np.asarray(fn(np.zeros(self.n)), dtype=float)
        c = self.coefficients
        probe = np.random.default_rng(0).normal(size=(2, self.n))
        lin = [np.asarray(fn(p), dtype=float) - zero for p in probe]
        both = np.asarray(fn(probe[0] + probe[1]), dtype=float) - zero
        if zero.shape != (self.n,) or not np.allclose(both, lin[0] + lin[1], atol=1e-12):
            raise ValueError("fn: expected an affine map of (n,) joint vectors")
        out = np.empty_like(c)
        out[:, :, 0] = np.asarray(fn(c[:, :, 0]), dtype=float)
        for p in range(1, c.shape[2]):
            out[:, :, p] = np.asarray(fn(c[:, :, p]), dtype=float) - zero
        return Trajectory(self.breaks, out)

    def __repr__(self) -> str:
        return (f"Trajectory(n={self.n}, segments={self.breaks.size - 1}, "
                f"t=[{self.t_start:g}, {self.t_end:g}] s, degree={self.coefficients.shape[2] - 1})")


def _default_lib() -> tuple[Any, Any]:
    """Every robot extension carries csrc/; the prebuilt IRB 140's serves standalone calls."""
    module = importlib.import_module("irb140_fast._irb140")
    return module.ffi, module.lib


# Construction ---------------------------------------------------------------------------------


def hermite_coefficients(duration: float | np.ndarray, start: np.ndarray,
                         end: np.ndarray) -> np.ndarray:
    """Monomial coefficients of the Hermite interpolant on [0, duration].

    Args:
        duration: segment length T > 0, s; a scalar, or (n,) one per column.
        start: (m0, n) position, velocity, acceleration, … at local time 0 (rows by order).
        end: (m1, n) the same at local time T.

    Returns:
        (n, m0 + m1) ascending powers of local time: the unique polynomial of degree
        m0 + m1 - 1 meeting every condition (Newton's divided differences on repeated nodes).
    """
    start, end = np.atleast_2d(start).astype(float), np.atleast_2d(end).astype(float)
    m0, m = len(start), len(start) + len(end)
    length = np.broadcast_to(np.asarray(duration, dtype=float), start.shape[1:])
    nodes = [0.0] * m0 + [length] * (m - m0)  # z_0 .. z_m-1: the ends, repeated

    def equal_nodes(i: int, k: int) -> np.ndarray:
        """f[z_i, ..., z_i+k] over k+1 equal nodes: f^(k)(z_i) / k!."""
        return (start if i < m0 else end)[k] / factorial(k)

    table = [equal_nodes(i, 0) for i in range(m)]  # column 0: f[z_i]
    newton = [table[0]]
    for k in range(1, m):
        col = []
        for i in range(m - k):
            if (i < m0) == (i + k < m0):  # both ends of the run at the same node
                col.append(equal_nodes(i, k))
            else:
                col.append((table[i + 1] - table[i]) / length)
        table = col
        newton.append(table[0])
    # Newton form sum_k a_k prod_{i<k} (s - z_i) -> ascending monomials, by Horner.
    coef = np.zeros((m, start.shape[1]))
    for k in range(m - 1, -1, -1):
        shifted = np.zeros_like(coef)
        shifted[1:] = coef[:-1]
        coef = shifted - nodes[k] * coef
        coef[0] += newton[k]
    return coef.T.copy()


def _conditions(n: int, names: tuple[str, ...], *rows: ArrayLike) -> np.ndarray:
    """Stack boundary conditions, each a scalar (all joints) or an (n,) vector."""
    out = []
    for name, r in zip(names, rows):
        a = np.full(n, as_scalar(r, name)) if np.ndim(r) == 0 else _joint_vector(r, name)
        if a.shape != (n,):
            raise ValueError(f"{name}: expected a scalar or shape ({n},), got {a.shape}")
        out.append(a)
    return np.array(out)


def _check_duration(duration: float, name: str = "duration") -> float:
    return as_scalar(duration, name, " (s)", positive=True)


def _breaks(t0: float, duration: float) -> list[float]:
    """[t0, t0 + duration], refused when duration vanishes at t0's magnitude."""
    start = as_scalar(t0, "t0", " (s)")
    if not start + duration > start:
        raise ValueError(f"duration: {duration!r} s is lost in rounding at t0 = {start!r} s")
    return [start, start + duration]


def _joint_vector(x: ArrayLike, name: str) -> np.ndarray:
    a = real_array(x, name, "a joint vector of numbers")
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name}: expected a joint vector of shape (n,), got shape {a.shape}")
    msg = nonfinite_message(name, a, a.shape)
    if msg:
        raise ValueError(msg)
    return a


def quintic(q0: np.ndarray, q1: np.ndarray, duration: float, qd0: ArrayLike = 0.0,
            qd1: ArrayLike = 0.0, qdd0: ArrayLike = 0.0, qdd1: ArrayLike = 0.0,
            t0: float = 0.0) -> Trajectory:
    """One 5th-degree segment from (q0, qd0, qdd0) at t0 to (q1, qd1, qdd1) at t0 + duration.

    Positions (n,) rad; velocities rad/s and accelerations rad/s² as (n,) or scalars.
    """
    q0, q1 = _joint_vector(q0, "q0"), _joint_vector(q1, "q1")
    if q0.shape != q1.shape:
        raise ValueError(f"q1: expected shape {q0.shape} like q0, got {q1.shape}")
    d = _check_duration(duration)
    n = q0.size
    start = _conditions(n, ("q0", "qd0", "qdd0"), q0, qd0, qdd0)
    end = _conditions(n, ("q1", "qd1", "qdd1"), q1, qd1, qdd1)
    c = hermite_coefficients(d, start, end)
    return Trajectory(_breaks(t0, d), c[None])


def rest_to_rest(q0: np.ndarray, q1: np.ndarray, duration: float, t0: float = 0.0) -> Trajectory:
    """Quintic from rest at q0 to rest at q1 (zero velocity and acceleration at both ends)."""
    return quintic(q0, q1, duration, t0=t0)


def hold(q: np.ndarray, duration: float, t0: float = 0.0) -> Trajectory:
    """A constant reference (a set point) q (n,) over [t0, t0 + duration]."""
    q = _joint_vector(q, "q")
    return Trajectory(_breaks(t0, _check_duration(duration)), q[None, :, None])


def via_points(times: Sequence[float] | np.ndarray, positions: np.ndarray,
               velocities: np.ndarray | None = None,
               accelerations: np.ndarray | None = None) -> Trajectory:
    """Quintic segments through via points, continuous in position, velocity, acceleration.

    Args:
        times: (K,) strictly increasing, K >= 2, s.
        positions: (K, n) rad.
        velocities: (K, n) rad/s at the points; default: rest at both ends and, inside, the
            mean of the adjacent slopes (zero where the motion reverses).
        accelerations: (K, n) rad/s²; default zero.
    """
    t = real_array(times, "times", "(K,) times (s)")
    p = real_array(positions, "positions", "(K, n) joint positions")
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"times: expected shape (K,) with K >= 2, got {t.shape}")
    if p.ndim != 2 or p.shape[0] != t.size or p.shape[1] == 0:
        raise ValueError(f"positions: expected shape ({t.size}, n), got {p.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
        raise ValueError("times/positions: contain NaN or inf")
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"times: must be strictly increasing, got {t.tolist()}")
    v = _default_velocities(t, p) if velocities is None else _points(velocities, p.shape,
                                                                      "velocities")
    a = np.zeros_like(p) if accelerations is None else _points(accelerations, p.shape,
                                                               "accelerations")
    segments, n = t.size - 1, p.shape[1]
    # every (segment, joint) pair is one column of a single divided-difference table
    start = np.stack([x[:-1].ravel() for x in (p, v, a)])
    end = np.stack([x[1:].ravel() for x in (p, v, a)])
    coef = hermite_coefficients(np.repeat(np.diff(t), n), start, end)
    return Trajectory(t, coef.reshape(segments, n, 6))


def _points(x: np.ndarray, shape: tuple, name: str) -> np.ndarray:
    a = real_array(x, name, f"shape {shape}")
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or inf")
    return a


def _default_velocities(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    slopes = np.diff(p, axis=0) / np.diff(t)[:, None]
    v = np.zeros_like(p)
    inner = 0.5 * (slopes[:-1] + slopes[1:])
    same_sign = np.sign(slopes[:-1]) == np.sign(slopes[1:])
    v[1:-1] = np.where(same_sign, inner, 0.0)
    return v


def paper_trajectory(convention: str = "abb") -> Trajectory:
    """The paper's reference: rest at (0, …, 0) to rest at (−π/2, 0, π/2, −π, π/3, π) in 5 s.

    Planned in the paper's joint angles; ``convention="abb"`` maps it to the IRB 140 model's
    (ABB) angles through ``irb.paper_to_abb``; ``"paper"`` keeps the paper's angles.
    """
    traj = rest_to_rest(PAPER_START, PAPER_GOAL, PAPER_DURATION)
    if convention == "paper":
        return traj
    if convention == "abb":
        return traj.mapped(paper_to_abb)
    raise ValueError(f"convention: expected 'abb' or 'paper', got {convention!r}")
