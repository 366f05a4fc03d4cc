"""The paper's scenarios (Section 5, Figs. 7–13 and the payload mismatch), each a builder
``builder(robot, **options) -> Scenario`` registered in :mod:`.registry`.

Angles: scenarios are planned in the paper's joint angles and run in the model's (ABB's),
through ``irb.paper_to_abb``; figures show the paper's angles again. On another arm the
postures go to the same fractions of its joint ranges (:mod:`.requirements`), or to the
``rest``/``start``/``goal`` given (rad); a case that would start or move outside the joint
limits refuses the scenario (``Scenario.requirements``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..._typing import RobotLike
from ...conventions import abb_to_paper, paper_to_abb
from ..controllers import (
    PAPER_K0,
    PAPER_K1,
    PAPER_KI,
    Controller,
    flat_feedback,
    flat_feedforward,
    gains_from_bandwidth,
    gravity_compensation,
    pd,
    zero_torque,
)
from ..trajectory import (
    PAPER_DURATION,
    PAPER_GOAL,
    PAPER_REST,
    PAPER_START,
    Trajectory,
    hold,
    paper_trajectory,
    rest_to_rest,
)
from ..variants import with_payload
from .base import Case, Scenario, default_robot
from .requirements import explicit_posture, is_irb140, posture

#: Where explicit steps cannot resolve PD: the L-stable implicit SDIRK3 in C, same 1 ms step
#: (tests cross-check it against scipy's Radau and BDF).
STIFF = {"integrator": "sdirk3", "dt": 1e-3}


def _paper_display(robot: RobotLike) -> Callable | None:
    return abb_to_paper if is_irb140(robot) else None


def _posture(robot: RobotLike, q_paper: np.ndarray, given: ArrayLike | None, what: str,
             unmet: list[str]) -> np.ndarray:
    """``given`` (rad, (n,)) if the user gave it, else the paper's posture placed on
    ``robot`` (exact on the IRB 140; fractions of the joint ranges elsewhere)."""
    if given is not None:
        return explicit_posture(robot, given, what, unmet)
    return posture(robot, q_paper, what, unmet)


def _rest(robot: RobotLike, duration: float, rest: ArrayLike | None,
          unmet: list[str]) -> Trajectory:
    return hold(_posture(robot, PAPER_REST, rest, "rest posture", unmet), duration)


def _case_factory(robot: RobotLike, traj: Trajectory, **defaults: Any) -> Callable:
    def make(ctrl: Controller) -> Case:
        return Case(ctrl.name, ctrl, traj, robot, dict(defaults))
    return make


# Builders ------------------------------------------------------------------------------------


def open_loop_zero_torque(robot: RobotLike | None = None, duration: float = 5.0,
                          rest: ArrayLike | None = None,
                          start: ArrayLike | None = None) -> Scenario:
    """Fig. 8: no torque at all; the arm falls from the rest posture under gravity.

    ``rest``, ``start``: the two initial postures (rad, (n,)); default the paper's, placed
    on ``robot`` (see :mod:`.requirements`)."""
    robot = default_robot(robot)
    unmet: list[str] = []
    at_rest = _rest(robot, duration, rest, unmet)
    at_start = hold(_posture(robot, PAPER_START, start, "trajectory start", unmet), duration)
    cases = [Case("zero torque, from rest posture", zero_torque(), at_rest, robot),
             Case("zero torque, from the trajectory start", zero_torque(), at_start, robot)]
    return Scenario("open-loop-zero-torque", "Open loop without gravity compensation", "Fig. 8",
                    "τ = 0 with gravity: the arm leaves the rest posture at once and moves "
                    "chaotically, through the joint limits (reported, not enforced).",
                    cases, _case_factory(robot, at_rest), display=_paper_display(robot),
                    unmet=unmet)


def open_loop_gravity_comp(robot: RobotLike | None = None, duration: float = 5.0,
                           perturbation: float = 1e-3, velocity: float = 0.05,
                           rest: ArrayLike | None = None) -> Scenario:
    """Fig. 7: gravity-compensating torque only; equilibrium, but not a stable one."""
    robot = default_robot(robot)
    unmet: list[str] = []
    at_rest = _rest(robot, duration, rest, unmet)
    q_rest = at_rest(0.0)
    cases = [
        Case(f"τ = G(q_rest) held, start {perturbation:g} rad off",
             Controller("feedforward", name="gravity-feedforward"), at_rest, robot,
             {"q0": q_rest + perturbation}),
        Case(f"τ = G(q) measured, start at {velocity:g} rad/s", gravity_compensation(), at_rest,
             robot, {"qd0": np.full(robot.n, velocity)}),
    ]
    return Scenario("open-loop-gravity-comp", "Open loop with gravity compensation", "Fig. 7",
                    "The constant torque G(q_rest) holds the rest posture only exactly; a small "
                    "offset grows. Feedback gravity compensation G(q) cancels gravity, so the "
                    "arm coasts with its initial velocity (free, coupled motion).",
                    cases, _case_factory(robot, at_rest), plots=("errors",),
                    display=_paper_display(robot), unmet=unmet)


def flat_feedforward_scenario(robot: RobotLike | None = None, offset: float = 0.02,
                              start: ArrayLike | None = None,
                              goal: ArrayLike | None = None) -> Scenario:
    """Figs. 9–10: the flat open-loop control τ*(t) along the paper's trajectory (from
    ``start`` to ``goal``, rad (n,), default the paper's placed on ``robot``)."""
    robot = default_robot(robot)
    unmet: list[str] = []
    traj = _paper_reference(robot, start, goal, unmet)
    q_start = traj(traj.t_start)
    cases = [
        Case("feedforward + G, matching IC", flat_feedforward(), traj, robot),
        Case(f"feedforward + G, IC off by {offset:g} rad", flat_feedforward(), traj, robot,
             {"q0": q_start + offset}),
        Case("feedforward without G, matching IC", flat_feedforward(gravity=False), traj, robot),
        Case(f"feedforward without G, IC off by {offset:g} rad", flat_feedforward(gravity=False),
             traj, robot, {"q0": q_start + offset}),
    ]
    return Scenario("flat-feedforward", "Open loop using flatness", "Figs. 9–10",
                    "τ* = M(q*) q̈* + C(q*, q̇*) q̇* + G(q*) reproduces the trajectory when "
                    "the robot starts on it (Fig. 9a) and drifts when it does not (Fig. 9b); "
                    "without G the arm falls (Fig. 10).",
                    cases, _case_factory(robot, traj), display=_paper_display(robot),
                    unmet=unmet)


def setpoint_pd_vs_flat(robot: RobotLike | None = None, step: float = 0.2, duration: float = 5.0,
                        bandwidth: float = 20.0, rest: ArrayLike | None = None) -> Scenario:
    """Fig. 11: regulation to a set point, PD against flat control, the paper's gains:
    from ``rest`` (rad (n,), default the paper's placed on ``robot``) to rest + ``step``."""
    robot = default_robot(robot)
    unmet: list[str] = []
    start = _posture(robot, PAPER_REST, rest, "rest posture", unmet)
    exact = is_irb140(robot) and rest is None  # the paper's step is in its own angles
    target = hold(paper_to_abb(PAPER_REST + step) if exact else start + step, duration)
    k0c, k1c = gains_from_bandwidth(bandwidth)
    cases = [
        Case("flat, paper gains", flat_feedback(), target, robot, {"q0": start}),
        Case(f"flat, critically damped ω = {bandwidth:g} rad/s",
             flat_feedback(k0c, k1c, name="flat-critical"), target, robot, {"q0": start}),
        Case("PD + G, paper gains, RK4 1 ms", pd(gravity=True), target, robot, {"q0": start}),
        Case("PD + G, paper gains, SDIRK3 1 ms", pd(gravity=True), target, robot,
             {"q0": start, **STIFF}),
        Case("PD, paper gains, SDIRK3 1 ms", pd(), target, robot, {"q0": start, **STIFF}),
    ]
    return Scenario("setpoint-pd-vs-flat", "Set-point regulation: PD versus flat control",
                    "Fig. 11",
                    f"From rest to rest + {step:g} rad on every joint. With k1 = {PAPER_K1:g}, "
                    f"k0 = {PAPER_K0:g} the flat error poles are −0.1 and −400 rad/s: it "
                    "settles with a 10 s time constant. PD with the same gains has a pole near "
                    "−k1/M ≈ −4e7 1/s on the wrist: explicit RK4 at 1 ms cannot resolve it "
                    "(reported as unstable/diverged); the L-stable implicit SDIRK3 at the "
                    "same step can.",
                    cases, _case_factory(robot, target, q0=start),
                    display=_paper_display(robot), unmet=unmet)


def tracking_pid_vs_flat(robot: RobotLike | None = None, noise: float = 1e-4,
                         start: ArrayLike | None = None,
                         goal: ArrayLike | None = None, stiff_step: float = 1e-3) -> Scenario:
    """Figs. 12–13: tracking the paper's trajectory, PID against flat feedback.

    ``stiff_step`` (s): the SDIRK3 step (and sample period) of the continuous PID/PD + G
    cases, in their labels; the paper's study keeps 1 ms, the robustness sweep of
    ``paper --all`` takes a longer step (``study.robustness``: its max |e| checked against
    the 1 ms runs)."""
    robot = default_robot(robot)
    unmet: list[str] = []
    traj = _paper_reference(robot, start, goal, unmet)
    zoh = {"control": "zoh", "control_rate": 1000.0}
    stiff = {**STIFF, "dt": stiff_step}
    implicit = f"SDIRK3 {stiff_step * 1e3:g} ms"
    cases = [
        Case("flat, continuous control", flat_feedback(), traj, robot),
        Case("flat, 1 kHz zero-order hold", flat_feedback(), traj, robot, zoh),
        Case(f"flat, 1 kHz ZOH, noise σ = {noise:g} rad", flat_feedback(), traj, robot,
             {**zoh, "noise_q": noise, "seed": 1}),
        Case("flat without G (gravity as disturbance)", flat_feedback(gravity=False), traj,
             robot),
        Case(f"PID + G, paper gains, {implicit}", pd(ki=PAPER_KI, gravity=True), traj, robot,
             stiff),
        Case(f"PD + G, paper gains, {implicit}", pd(gravity=True), traj, robot, stiff),
        Case("PID + G, paper gains, 1 kHz ZOH", pd(ki=PAPER_KI, gravity=True), traj, robot, zoh),
    ]
    return Scenario("tracking-pid-vs-flat", "Trajectory tracking: PID versus flat control",
                    "Figs. 12–13",
                    "The flat controller on the exact model cancels the dynamics: the error is "
                    "integration round-off. PID with gravity compensation (paper gains) lags "
                    "on the heavy joints; at 1 kHz its sampled loop is unstable on the wrist.",
                    cases, _case_factory(robot, traj), plots=("errors",),
                    display=_paper_display(robot), unmet=unmet)


def tracking_model_mismatch(robot: RobotLike | None = None, payload_kg: float = 1.0,
                            start: ArrayLike | None = None,
                            goal: ArrayLike | None = None) -> Scenario:
    """Tracking with an unmodelled payload: the plant carries it, the controllers do not.

    The plant is the same compiled robot with the payload in its model vector
    (``with_payload``): nothing is compiled.
    """
    nominal = default_robot(robot)
    unmet: list[str] = []
    traj = _paper_reference(nominal, start, goal, unmet)
    plant = with_payload(nominal, payload_kg)
    zoh = {"control": "zoh", "control_rate": 1000.0}
    cases = [
        Case("flat (nominal model), continuous", flat_feedback(model=nominal), traj, plant),
        Case("flat (nominal model), 1 kHz ZOH", flat_feedback(model=nominal), traj, plant, zoh),
        Case("feedforward (nominal model)", flat_feedforward(model=nominal), traj, plant),
        Case("PID + G (nominal model), SDIRK3 1 ms", pd(ki=PAPER_KI, gravity=True, model=nominal),
             traj, plant, STIFF),
    ]
    return Scenario("tracking-model-mismatch", f"Tracking with an unmodelled {payload_kg:g} kg "
                    "payload", "Section 5.2",
                    "The plant carries a point mass at the flange that the controllers' model "
                    "lacks: the flat feedback keeps the error bounded, the feedforward drifts.",
                    cases, _case_factory(plant, traj), plots=("errors",),
                    display=_paper_display(nominal), unmet=unmet)


def _paper_reference(robot: RobotLike, start: ArrayLike | None, goal: ArrayLike | None,
                     unmet: list[str]) -> Trajectory:
    """The paper's trajectory: exactly on the IRB 140 (unless start/goal are given), else
    rest to rest in 5 s between the paper's start and goal placed on ``robot``."""
    if is_irb140(robot) and start is None and goal is None:
        return paper_trajectory("abb")
    q0 = _posture(robot, PAPER_START, start, "trajectory start", unmet)
    q1 = _posture(robot, PAPER_GOAL, goal, "trajectory goal", unmet)
    return rest_to_rest(q0, q1, PAPER_DURATION)
