"""Controllers of the paper's study, run in C (``irbf_control`` in csrc/controllers.c).

With e = q − q*, ė = q̇ − q̇* and z = ∫e dt:

- ``zero_torque``: τ = 0 (open loop).
- ``gravity_compensation``: τ = G(q), measured q (the plant then moves as without gravity).
- ``flat_feedforward``: τ* = M(q*) q̈* + C(q*, q̇*) q̇* [+ G(q*)], from the reference alone.
- ``flat_feedback`` (exact linearisation): τ = M(q) v + C(q, q̇) q̇ [+ G(q)] with
  v = q̈* − k1 ė − k0 e [− ki z]; on the exact model ë + k1 ė + k0 e = 0.
- ``pd``: τ = −k0 e − k1 ė [− ki z] [+ G(q)], the paper's comparison, same gains.
- ``lqr_feedback`` (module ``lqr``): τ = τ*(t) − K_k (q − q*, q̇ − q̇*), time-varying LQR
  gains from a backward Riccati pass on the model linearised along the reference.
- ``task_flat_feedback`` (6 joints): the same τ = M(q) v + C(q, q̇) q̇ [+ G(q)] with v closing
  the loop on the tool's Cartesian error through J⁻¹ (``sim.task_control``): on the exact model the
  tool error obeys ë + k1 ė + k0 e [+ ki z] = 0 in base axes (m; rad).

The paper's gains are k1 = 400, k0 = 40 (Section 4). As error dynamics s² + 400 s + 40 they
put the poles at about −0.1 and −400 rad/s: the slow one has a 10 s time constant, longer
than the 5 s trajectory. ``gains_from_poles`` and ``gains_from_bandwidth`` give other choices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from .._cconst import CONTROLLER_KINDS as KINDS
from .._typing import RobotLike
from .task import TaskReference

PAPER_K0 = 40.0   # 1/s² for the flat controller; N·m/rad for PD
PAPER_K1 = 400.0  # 1/s; N·m·s/rad for PD
PAPER_KI = 20.0   # integral gain of the study's PID (the paper gives none), N·m/(rad·s)

#: cond_1(J) above which the task-space controller reports a singular Jacobian.
DEFAULT_MAX_CONDITION = 1e8


@dataclass(frozen=True)
class Controller:
    """A controller specification; the simulator evaluates it in C.

    Attributes:
        kind: "zero", "gravity", "feedforward", "flat", "pd", "task" or "lqr".
        gravity: include the model's G(q) term (feedforward, flat, pd, task).
        k0, k1, ki: per-joint gains (scalar or (n,)); for "task" per task axis (x, y, z
            linear, then angular); units in the module docstring.
        model: the controller's Robot (its model of the plant); None means the plant itself.
        name: label used in tables and JSON.
        task: "task" only: the tool reference, a :class:`irb140_fast.sim.task.TaskReference`,
            or None: the Cartesian path given to ``simulate`` instead of a trajectory.
        max_condition: "task" only: a Jacobian whose 1-norm condition number exceeds this
            counts as singular (the run stops with status "singular").
        weights: "lqr" only: the cost weights (Q (2n, 2n), R (n, n)) of ``sim.lqr``; the
            gains are computed along the reference when the run is set up.
    """

    kind: str
    gravity: bool = True
    k0: float | np.ndarray = 0.0
    k1: float | np.ndarray = 0.0
    ki: float | np.ndarray = 0.0
    model: RobotLike | None = field(default=None, compare=False)
    name: str = ""
    task: TaskReference | None = field(default=None, compare=False)
    max_condition: float = DEFAULT_MAX_CONDITION
    weights: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind: expected one of {sorted(KINDS)}, got {self.kind!r}")
        if self.kind == "task":
            if self.task is not None and not isinstance(self.task, TaskReference):
                raise TypeError(f"task: expected a TaskReference (the tool path) or None "
                                f"(the path given to simulate), got {type(self.task).__name__}")
            if not (np.isfinite(self.max_condition) and self.max_condition > 1):
                raise ValueError(f"max_condition: expected a finite number > 1, got "
                                 f"{self.max_condition!r}")
        if self.kind == "lqr" and self.weights is None:
            raise ValueError("weights: an 'lqr' controller needs its (Q, R); use "
                             "irb.sim.lqr_feedback(Q, R)")
        if not self.name:
            object.__setattr__(self, "name", self.kind)

    def gains(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(k0, k1, ki) as (n,) float arrays; ValueError on a wrong size or NaN."""
        out = []
        for label in ("k0", "k1", "ki"):
            value = getattr(self, label)
            if type(value) is float and math.isfinite(value):  # the usual case, quickly
                out.append(np.full(n, value))
                continue
            g = np.asarray(value, dtype=float)
            g = np.full(n, float(g)) if g.ndim == 0 else np.ascontiguousarray(g)
            if g.shape != (n,):
                raise ValueError(f"{label}: expected a scalar or shape ({n},), got {g.shape}")
            if not np.all(np.isfinite(g)):
                raise ValueError(f"{label}: contains NaN or inf: {g.tolist()}")
            out.append(g)
        return cast("tuple[np.ndarray, np.ndarray, np.ndarray]", tuple(out))


def zero_torque() -> Controller:
    """τ = 0."""
    return Controller("zero", gravity=False, name="zero-torque")


def gravity_compensation(model: RobotLike | None = None) -> Controller:
    """τ = G(q) at the measured q."""
    return Controller("gravity", model=model, name="gravity-comp")


def flat_feedforward(gravity: bool = True, model: RobotLike | None = None) -> Controller:
    """Open-loop flat control τ* = M(q*) q̈* + C(q*, q̇*) q̇* [+ G(q*)]."""
    return Controller("feedforward", gravity=gravity, model=model,
                      name="flat-feedforward" + ("" if gravity else "-no-gravity"))


def flat_feedback(k0: float | np.ndarray = PAPER_K0, k1: float | np.ndarray = PAPER_K1,
                  ki: float | np.ndarray = 0.0, gravity: bool = True,
                  model: RobotLike | None = None, name: str = "") -> Controller:
    """Flat (exact-linearisation) feedback; gains of ë + k1 ė + k0 e (+ ki ∫e) = 0."""
    default = "flat" + ("" if gravity else "-no-gravity")
    return Controller("flat", gravity=gravity, k0=k0, k1=k1, ki=ki, model=model,
                      name=name or default)


def pd(kp: float | np.ndarray = PAPER_K0, kd: float | np.ndarray = PAPER_K1,
       ki: float | np.ndarray = 0.0, gravity: bool = False, model: RobotLike | None = None,
       name: str = "") -> Controller:
    """PD (ki = 0) or PID, optionally with gravity compensation G(q); N·m/rad, N·m·s/rad."""
    default = ("pid" if np.any(np.asarray(ki) != 0) else "pd") + ("-gravity" if gravity else "")
    return Controller("pd", gravity=gravity, k0=kp, k1=kd, ki=ki, model=model,
                      name=name or default)


def task_flat_feedback(task: TaskReference | None = None, kp: float | np.ndarray = 400.0,
                       kd: float | np.ndarray = 40.0, ki: float | np.ndarray = 0.0,
                       gravity: bool = True, model: RobotLike | None = None,
                       max_condition: float = DEFAULT_MAX_CONDITION,
                       name: str = "") -> Controller:
    """Task-space flat feedback: v = J⁻¹ (ẍ* − kd ė − kp e [− ki ∫e] − J̇ q̇), τ = M v + C q̇ + G.

    ``task`` is the tool reference (:class:`irb140_fast.sim.task.TaskReference`), or None
    when the path is given to ``simulate(robot, path, controller)`` itself; gains of
    ë + kd ė + kp e (+ ki ∫e) = 0 per task axis (1/s², 1/s, 1/s³); the default 400, 40 is
    critically damped at 20 rad/s. Needs a 6-joint robot (square Jacobian).
    """
    default = "task-flat" + ("" if gravity else "-no-gravity")
    return Controller("task", gravity=gravity, k0=kp, k1=kd, ki=ki, model=model,
                      name=name or default, task=task, max_condition=float(max_condition))


def gains_from_poles(poles: tuple[complex, complex] | np.ndarray) -> tuple[float, float]:
    """(k0, k1) whose error dynamics s² + k1 s + k0 have the given two poles (rad/s).

    Poles must have negative real parts and be real or a conjugate pair.
    """
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size != 2:
        raise ValueError(f"poles: expected two poles, got {p.size}")
    if np.any(p.real >= 0):
        raise ValueError(f"poles: expected negative real parts (stable), got {p.tolist()}")
    k1, k0 = -(p[0] + p[1]), p[0] * p[1]
    if abs(k1.imag) > 1e-12 * max(1.0, abs(k1)) or abs(k0.imag) > 1e-12 * max(1.0, abs(k0)):
        raise ValueError(f"poles: expected real poles or a conjugate pair, got {p.tolist()}")
    return float(k0.real), float(k1.real)


def gains_from_bandwidth(omega: float, zeta: float = 1.0) -> tuple[float, float]:
    """(k0, k1) = (ω², 2ζω): natural frequency ω rad/s, damping ζ (1: critically damped)."""
    if not (np.isfinite(omega) and omega > 0):
        raise ValueError(f"omega: expected a finite frequency > 0 rad/s, got {omega!r}")
    if not (np.isfinite(zeta) and zeta > 0):
        raise ValueError(f"zeta: expected a finite damping ratio > 0, got {zeta!r}")
    return float(omega ** 2), float(2.0 * zeta * omega)


def error_poles(k0: float, k1: float) -> np.ndarray:
    """The two roots of s² + k1 s + k0 (rad/s), sorted by real part, slowest last."""
    r = np.roots([1.0, k1, k0])
    return r[np.argsort(r.real)]


def by_name(name: str, **gains: float) -> Controller:
    """A controller from its label: zero, gravity, feedforward[-no-gravity], flat[-no-gravity],
    pd, pd-gravity, pid (PD + gravity + integral). Gains: k0, k1, ki (flat) or kp, kd, ki."""
    flat_g: dict[str, Any] = {k: gains[k] for k in ("k0", "k1", "ki") if k in gains}
    pd_g: dict[str, Any] = {k: gains[k] for k in ("kp", "kd", "ki") if k in gains}
    table = {
        "zero": zero_torque, "zero-torque": zero_torque,
        "gravity": gravity_compensation, "gravity-comp": gravity_compensation,
        "feedforward": flat_feedforward, "flat-feedforward": flat_feedforward,
        "feedforward-no-gravity": lambda: flat_feedforward(gravity=False),
        "flat-feedforward-no-gravity": lambda: flat_feedforward(gravity=False),
        "flat": lambda: flat_feedback(**flat_g),
        "flat-no-gravity": lambda: flat_feedback(gravity=False, **flat_g),
        "pd": lambda: pd(**pd_g),
        "pd-gravity": lambda: pd(gravity=True, **pd_g),
        "pid": lambda: pd(gravity=True, **{"ki": PAPER_KI, **pd_g}),
    }
    if name not in table:
        raise ValueError(f"controller: expected one of {sorted(table)}, got {name!r}")
    return table[name]()
