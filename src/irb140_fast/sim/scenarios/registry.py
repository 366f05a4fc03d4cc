"""The scenarios by name: ``SCENARIOS`` maps a name to a builder
``builder(robot, **options) -> Scenario`` (adding a scenario is one entry).
``run_scenario(name, **options)`` runs one case and returns its SimResult;
``scenario_report(name, **options)`` runs them all (tables, figures).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from ..._arrays import as_scalar
from ..._typing import RobotLike
from ...errors import ScenarioRefusedError
from ..controllers import Controller
from ..result import SimResult
from ..simulate import check_robot
from .base import SIM_OPTIONS, Scenario, ScenarioReport, run_cases, select, tag
from .lqr import tracking_lqr_vs_flat
from .paper import (
    flat_feedforward_scenario,
    open_loop_gravity_comp,
    open_loop_zero_torque,
    setpoint_pd_vs_flat,
    tracking_model_mismatch,
    tracking_pid_vs_flat,
)
from .task import task_arc_scenario, task_line_scenario

__all__ = ["SCENARIOS", "PAPER_STUDY", "build", "requirements", "run_scenario",
           "scenario_report"]

SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "open-loop-zero-torque": open_loop_zero_torque,
    "open-loop-gravity-comp": open_loop_gravity_comp,
    "flat-feedforward": flat_feedforward_scenario,
    "setpoint-pd-vs-flat": setpoint_pd_vs_flat,
    "tracking-pid-vs-flat": tracking_pid_vs_flat,
    "tracking-model-mismatch": tracking_model_mismatch,
    "tracking-lqr-vs-flat": tracking_lqr_vs_flat,
    "task-line": task_line_scenario,
    "task-arc": task_arc_scenario,
}
#: The scenarios ``irb140-fast paper`` runs by default (no compilation needed).
PAPER_STUDY = ["open-loop-zero-torque", "open-loop-gravity-comp", "flat-feedforward",
               "setpoint-pd-vs-flat", "tracking-pid-vs-flat", "task-line", "task-arc"]



# Running -------------------------------------------------------------------------------------


def build(name: str, robot: RobotLike | None = None, **options: Any) -> tuple[Scenario, dict]:
    """The scenario ``name`` and the options left for ``simulate``."""
    if name not in SCENARIOS:
        raise ValueError(f"scenario: expected one of {sorted(SCENARIOS)}, got {name!r}")
    if robot is not None:
        check_robot(robot)
    sim_opts = {k: v for k, v in options.items() if k in SIM_OPTIONS}
    own = {k: v for k, v in options.items() if k not in SIM_OPTIONS}
    params = inspect.signature(SCENARIOS[name]).parameters
    for key, value in own.items():  # the builders' options are numbers (durations, sizes)
        if key in params and isinstance(params[key].default, (int, float)):
            own[key] = as_scalar(value, key)
    try:
        scenario = SCENARIOS[name](robot, **own)
    except TypeError as exc:
        raise TypeError(f"scenario {name!r}: {exc} (simulation options: "
                        f"{sorted(SIM_OPTIONS)})") from None
    return scenario.check(), sim_opts


def requirements(name: str, robot: RobotLike | None = None,
                 **options: object) -> list[str]:
    """The requirements scenario ``name`` does not meet on ``robot`` (default the IRB 140),
    as messages; empty when it can run (see ``Scenario.requirements``)."""
    try:
        build(name, robot, **options)
    except ScenarioRefusedError as exc:
        return exc.unmet
    return []


def run_scenario(name: str, controller: Controller | str | None = None,
                 case: str | None = None, robot: RobotLike | None = None,
                 **options: Any) -> SimResult:
    """Run one case of scenario ``name`` and return its SimResult.

    Args:
        name: a key of SCENARIOS.
        controller: pick the case with this controller (name or Controller); a controller
            the scenario has no case for runs on its default set-up. Default: the first case.
        case: pick the case by its label instead.
        robot: the plant (default the IRB 140).

    Raises:
        ScenarioRefusedError: the scenario cannot run on ``robot`` (a posture outside its joint
            limits, no reachable path, a joint count the controller cannot take); the
            message names each unmet requirement.
        options: ``simulate`` options (duration, dt, control, control_rate, integrator, …)
            override the case's; other keywords go to the scenario builder.
    """
    scenario, sim_opts = build(name, robot, **options)
    chosen = select(scenario, controller, case)[0]
    return tag(chosen.run(**sim_opts), scenario, chosen)


def scenario_report(name: str, controller: Controller | str | None = None,
                    case: str | None = None, robot: RobotLike | None = None,
                    progress: Callable[[str], None] | None = None,
                    **options: Any) -> ScenarioReport:
    """Run every (selected) case of scenario ``name``."""
    scenario, sim_opts = build(name, robot, **options)
    return run_cases(scenario, select(scenario, controller, case), sim_opts, progress)
