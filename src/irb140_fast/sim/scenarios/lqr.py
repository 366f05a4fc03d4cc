"""LQR against flat feedback: tracking the paper's trajectory at 1 kHz zero-order hold.

Time-varying LQR along the flat reference (``irb.sim.lqr_feedback``: the model linearised at
the reference states with its analytic derivatives, a backward Riccati pass at the control
rate, the gains applied in C) against the paper's flat feedback (its gains), on the exact
model, with an unmodelled payload on the plant, and with measurement noise. Register it as
``"tracking-lqr-vs-flat"`` to run it from the command line; ``run_cases(scenario,
scenario.cases)`` runs it from Python.
"""

from __future__ import annotations

import numpy as np

from ..._typing import RobotLike
from ..controllers import Controller, flat_feedback
from ..lqr import lqr_feedback
from ..trajectory import (
    PAPER_DURATION,
    PAPER_GOAL,
    PAPER_START,
    Trajectory,
    paper_trajectory,
    rest_to_rest,
)
from ..variants import with_payload
from .base import Case, Scenario, default_robot
from .requirements import is_irb140, posture

#: LQR weights of the comparison: 1e8 / rad² on q − q*, 1e4 s²/rad² on q̇ − q̇*, 1 /(N·m)²
#: on the torque correction.
LQR_Q = np.r_[np.full(6, 1e8), np.full(6, 1e4)]
LQR_R = 1.0
ZOH = {"control": "zoh", "control_rate": 1000.0}


def _reference(robot: RobotLike, unmet: list[str]) -> Trajectory:
    if is_irb140(robot):
        return paper_trajectory("abb")
    q0 = posture(robot, PAPER_START, "trajectory start", unmet)
    q1 = posture(robot, PAPER_GOAL, "trajectory goal", unmet)
    return rest_to_rest(q0, q1, PAPER_DURATION)


def tracking_lqr_vs_flat(robot: RobotLike | None = None, payload_kg: float = 2.0,
                         noise: float = 1e-4) -> Scenario:
    """Flat feedback and time-varying LQR, both at 1 kHz ZOH: exact model, a ``payload_kg``
    point mass at the flange that the controllers' model lacks, noise σ = ``noise`` rad."""
    nominal = default_robot(robot)
    n = nominal.n
    unmet: list[str] = []
    traj = _reference(nominal, unmet)
    loaded = with_payload(nominal, payload_kg)
    q_w = np.r_[np.full(n, LQR_Q[0]), np.full(n, LQR_Q[-1])]

    def pair(plant: RobotLike, label: str, extra: dict) -> list[Case]:
        model = None if plant is nominal else nominal
        return [Case(f"flat, {label}", flat_feedback(model=model), traj, plant, {**ZOH, **extra}),
                Case(f"LQR, {label}", lqr_feedback(q_w, LQR_R, model=model), traj, plant,
                     {**ZOH, **extra})]

    cases = (pair(nominal, "exact model", {})
             + pair(loaded, f"unmodelled {payload_kg:g} kg payload", {})
             + pair(nominal, f"noise σ = {noise:g} rad", {"noise_q": noise, "seed": 1}))

    def make(ctrl: Controller) -> Case:
        return Case(ctrl.name, ctrl, traj, nominal, dict(ZOH))

    return Scenario("tracking-lqr-vs-flat", "Trajectory tracking: time-varying LQR versus flat "
                    "feedback", "issue 12",
                    "Both at 1 kHz ZOH. LQR minimises the sampled linearised error cost along "
                    "the reference (Q = diag(1e8, 1e4) on (e, ė), R = 1); the flat feedback "
                    "uses the paper's gains (poles −0.1 and −400 rad/s).",
                    cases, make, plots=("errors",), unmet=unmet)
