"""The paper's tracking run as a benchmark: 5 s at 1 kHz, flat feedback, RK4.

Reference: the paper's rest-to-rest move from 0 to (−π/2, 0, π/2, −π, π/3, π) (paper angles,
converted to ABB angles) along the quintic 10τ³ − 15τ⁴ + 6τ⁵, τ = t/5 s. Each 1 ms step
computes the flat feedback torque once (``rnea(q, qd, q̈* − K1 ė − K0 e)``, the paper's gains
K1 = 400, K0 = 40) and holds it over an RK4 step (four forward dynamics). The same loop is
run in C (``harness/bench_harness.c``), through the Robot API, through Pinocchio, in Pinocchio C++,
and through each naive path; the simulator's own entry points are used when they exist.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from irb140_fast._typing import RobotLike
from irb140_fast.conventions import paper_to_abb
from irb140_fast.sim.scenarios.requirements import is_irb140, posture

PAPER_TARGET = np.array([-np.pi / 2, 0.0, np.pi / 2, -np.pi, np.pi / 3, np.pi])
K1, K0 = 400.0, 40.0


@dataclass(frozen=True)
class Tracking:
    """The scenario: start q0 (at rest), displacement dq, duration (s), steps."""

    q0: np.ndarray
    dq: np.ndarray
    duration: float = 5.0
    steps: int = 5000

    @property
    def dt(self) -> float:
        return self.duration / self.steps

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q*, q̇*, q̈* at time t (s): (n,) each."""
        T = self.duration
        u = t / T
        s = u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u)
        ds = 30.0 * u * u * (1.0 - 2.0 * u + u * u) / T
        dds = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u * u) / (T * T)
        return self.q0 + self.dq * s, self.dq * ds, self.dq * dds

    def references(self, start: int = 0, steps: int | None = None
                   ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(q*, q̇*, q̈*) at each step ``start``, ``start`` + 1, … (``steps`` of them, default
        to the end): the reference precomputed before a timed loop, the same way for every
        loop that reads it (the Pinocchio loop, the Stepper loop, the controller alone)."""
        stop = self.steps if steps is None else start + steps
        return [self.reference(k * self.dt) for k in range(start, stop)]


def paper_tracking(n: int = 6) -> Tracking:
    """The paper's move in ABB joint angles (the IRB 140's convention)."""
    q0 = paper_to_abb(np.zeros(n))
    return Tracking(q0, paper_to_abb(PAPER_TARGET) - q0)


def tracking_for(robot: RobotLike) -> Tracking:
    """The paper's move on ``robot``: exactly :func:`paper_tracking` on the IRB 140, else
    between the paper's start and goal placed at the same fractions of its joint ranges
    (as the scenarios place them, ``irb140_fast.sim.scenarios.requirements``)."""
    if is_irb140(robot):
        return paper_tracking(robot.n)
    unmet: list[str] = []
    q0 = posture(robot, np.zeros(6), "trajectory start", unmet)
    q1 = posture(robot, PAPER_TARGET, "trajectory goal", unmet)
    if unmet:
        raise ValueError(f"robot {robot.name!r}: {'; '.join(unmet)}")
    return Tracking(q0, q1 - q0)


Dynamics = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def python_loop(scn: Tracking, rnea: Dynamics, fd: Dynamics, steps: int | None = None,
                start: int = 0) -> tuple[float, np.ndarray]:
    """Run ``steps`` steps (default all) in a Python loop: (seconds, final q ‖ qd). The
    reference is precomputed (:meth:`Tracking.references`) before the clock starts.

    ``start`` > 0 begins at that step on the reference state there (a window for timing a
    slow path mid-run, where no joint sits at an angle whose sine or cosine is exactly 0).
    """
    steps = scn.steps if steps is None else steps
    if start:
        q, v, _ = (x.copy() for x in scn.reference(start * scn.dt))
    else:
        q, v = scn.q0.copy(), np.zeros_like(scn.q0)
    dt = scn.dt
    half = 0.5 * dt
    refs = scn.references(start, steps)  # before the clock, as every loop here
    t0 = time.perf_counter()
    for r, rd, rdd in refs:
        tau = rnea(q, v, rdd - K1 * (v - rd) - K0 * (q - r))
        a1 = fd(q, v, tau)
        q2, v2 = q + half * v, v + half * a1
        a2 = fd(q2, v2, tau)
        q3, v3 = q + half * v2, v + half * a2
        a3 = fd(q3, v3, tau)
        q4, v4 = q + dt * v3, v + dt * a3
        a4 = fd(q4, v4, tau)
        q = q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return time.perf_counter() - t0, np.concatenate([q, v])


def terms_dynamics(evaluate: Callable[[np.ndarray, np.ndarray], dict]
                   ) -> tuple[Dynamics, Dynamics]:
    """rnea and fd from an evaluator of M, C·qd and G (the naive paths' interface)."""
    def rnea(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        t = evaluate(q, qd)
        return t["M"] @ qdd + t["cqd"] + t["G"]

    def fd(q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        t = evaluate(q, qd)
        return np.linalg.solve(t["M"], tau - t["cqd"] - t["G"])

    return rnea, fd


def simulate_entry(irb: ModuleType, robot: RobotLike, scn: Tracking) -> Callable[[], object] | str:
    """A zero-argument call of ``irb.simulate`` on this scenario, or why there is none.

    Same work as the loops here: flat feedback with the paper's gains held at 1 kHz, RK4 at
    1 ms, no torque saturation (the simulator also records every step's state).
    """
    if not (hasattr(irb, "simulate") and hasattr(irb, "rest_to_rest")):
        return "irb.simulate is not in this build (simulator not merged yet)"
    traj = irb.rest_to_rest(scn.q0, scn.q0 + scn.dq, scn.duration)  # the paper's on the IRB 140

    def run() -> object:
        res = irb.simulate(robot, traj, "flat", duration=scn.duration, dt=scn.dt,
                           integrator="rk4", control="zoh", control_rate=1.0 / scn.dt,
                           saturate=False)
        if getattr(res, "status", "ok") != "ok":
            raise RuntimeError(f"simulate status {res.status!r}")
        # for the cross-check
        run.final = np.concatenate([res.q[-1], res.qd[-1]])  # type: ignore[attr-defined]
        return res

    return run


def stepper_entry(irb: ModuleType, robot: RobotLike, scn: Tracking) -> Callable[[], object] | str:
    """A Python loop over ``irb.Stepper`` doing this scenario's work, or why there is none.

    The same controller as :func:`python_loop` (the flat law on the precomputed reference,
    one ``robot.inverse_dynamics``), the plant in C: one ``st.step`` per period (RK4 at 1 ms,
    four forward dynamics). ``st.q``/``st.qd`` are live views of the C state.
    """
    if not hasattr(irb, "Stepper"):
        return "irb.Stepper is not in this build (simulator not merged yet)"
    refs = scn.references()  # before the clock, as python_loop's

    def run() -> object:
        st = irb.Stepper(robot, dt=scn.dt, integrator="rk4", q0=scn.q0, saturate=False)
        step, rnea = st.step, robot.inverse_dynamics
        q, v = st.q, st.qd  # views that st.step updates in place
        for r, rd, rdd in refs:
            step(rnea(q, v, rdd - K1 * (v - rd) - K0 * (q - r)))
        # for the cross-check
        run.final = np.concatenate([st.q, st.qd])  # type: ignore[attr-defined]
        return st

    return run


def controller_entry(scn: Tracking) -> Callable[[], object]:
    """The Stepper loop's Python controller alone: the same law on the same precomputed
    reference and a fixed state, no dynamics. Its time is the floor the controller's own
    Python cost puts under any loop that runs it (the Stepper's included)."""
    refs = scn.references()
    q, v = scn.q0.copy(), np.zeros_like(scn.q0)

    def run() -> object:
        a = q
        for r, rd, rdd in refs:
            a = rdd - K1 * (v - rd) - K0 * (q - r)
        return a

    return run


def period_parts(irb: ModuleType, robot: RobotLike, scn: Tracking, calls: int = 2000
                 ) -> dict[str, Callable[[], float]] | str:
    """Where one period of :func:`stepper_entry`'s loop goes: for each part a zero-argument
    call giving CPU seconds per call over ``calls`` calls (process time: less sensitive to
    other processes than the wall clock), or why there is none.

    Parts: the reference evaluated in Python (``scn.reference``, what the precomputed list
    saves), the precomputed reference (a list item), the numpy control law,
    ``robot.inverse_dynamics``, ``st.step`` (one RK4 period in C) and the ``st.q``/``st.qd``
    accessors. The steps hold the arm at rest at a mid-run posture (the same work per step
    as anywhere on the run: the same operations, only the values differ).
    """
    if not hasattr(irb, "Stepper"):
        return "irb.Stepper is not in this build"
    st = irb.Stepper(robot, dt=scn.dt, integrator="rk4", q0=scn.q0, saturate=False)
    refs = scn.references(0, calls)
    q, v = (x.copy() for x in scn.reference(0.5 * scn.duration)[:2])
    r, rd, rdd = refs[calls // 2]
    rest = np.zeros_like(q)
    hold = robot.inverse_dynamics(q, rest, rest)  # holds the arm at rest: it cannot drift away
    rnea, step, dt = robot.inverse_dynamics, st.step, scn.dt
    a = rdd - K1 * (v - rd) - K0 * (q - r)

    def reference() -> None:
        for k in range(calls):
            scn.reference(k * dt)

    def precomputed() -> None:
        for _r, _rd, _rdd in refs:
            pass

    def law() -> None:
        for _ in range(calls):
            rdd - K1 * (v - rd) - K0 * (q - r)

    def inverse_dynamics() -> None:
        for _ in range(calls):
            rnea(q, v, a)

    def period() -> None:
        st.reset(q, rest)
        for _ in range(calls):
            step(hold)

    def accessors() -> None:
        for _ in range(calls):
            _q, _qd = st.q, st.qd

    def empty() -> None:
        for _ in range(calls):
            pass

    def per_call(fn: Callable[[], None]) -> Callable[[], float]:
        def timed() -> float:
            t0 = time.process_time()
            fn()
            return (time.process_time() - t0) / calls
        return timed

    return {"reference": per_call(reference), "precomputed": per_call(precomputed),
            "law": per_call(law), "rnea": per_call(inverse_dynamics),
            "step": per_call(period), "accessors": per_call(accessors),
            "loop": per_call(empty)}
