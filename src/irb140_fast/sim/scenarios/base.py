"""The scenario data model: a :class:`Scenario` is a named list of :class:`Case` runs (a
controller on a trajectory with simulation defaults); running them gives a
:class:`ScenarioReport`. A scenario is data: its ``kind`` tells the study
(:mod:`irb140_fast.study.render`) which table and figures draw it; nothing here draws.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..._typing import RobotLike
from ...errors import ScenarioRefusedError
from ...robot import IRB140
from ..controllers import Controller, by_name
from ..result import SimResult
from ..simulate import simulate
from ..trajectory import Trajectory
from .requirements import limit_problems

#: Keyword options that go to ``simulate`` (the rest configure the scenario).
SIM_OPTIONS = {"duration", "dt", "control", "control_rate", "integrator", "saturate", "noise_q",
               "noise_qd", "seed", "blowup", "max_steps", "rtol", "atol", "q0", "qd0",
               "newton_tol"}


@dataclass
class Case:
    """One run of a scenario: a controller on a trajectory with simulation defaults."""

    label: str
    controller: Controller
    trajectory: Trajectory
    robot: RobotLike
    defaults: dict = field(default_factory=dict)
    note: str = ""
    finish: Callable[[SimResult], None] | None = None  # adds figures to the result's notes

    def run(self, **overrides: Any) -> SimResult:
        options = {**self.defaults, **overrides}
        result = simulate(self.robot, self.trajectory, self.controller, **options)
        if self.finish is not None:
            self.finish(result)
        return result


@dataclass
class Scenario:
    """A named study: its cases, what it reproduces, and what the study needs to draw it
    (``kind`` picks the table and figures; ``data`` holds what they need beyond the runs)."""

    name: str
    title: str
    figure: str
    description: str
    cases: list[Case]
    make_case: Callable[[Controller], Case]
    plots: tuple[str, ...] = ("angles",)
    display: Callable[[np.ndarray], np.ndarray] | None = None
    kind: str = "joint"  # "joint" (per-joint table, joint figures) or "task" (tool errors)
    data: dict[str, Any] = field(default_factory=dict)  # e.g. "task": the TaskReference
    unmet: list[str] = field(default_factory=list)  # found while building (postures, paths)

    def requirements(self, robot: RobotLike | None = None) -> list[str]:
        """The requirements this scenario's cases do not meet on ``robot`` (default: each
        case's own plant), as messages; empty when every case can run.

        Every case must start inside the joint limits and its reference stay inside them;
        the builder adds what it found while placing the postures or the path."""
        problems = list(self.unmet)
        for c in self.cases:
            plant = c.robot if robot is None else robot
            problems += limit_problems(plant, c.label, c.trajectory, c.defaults.get("q0"))
        return problems

    def check(self) -> Scenario:
        """This scenario, or ScenarioRefusedError naming every unmet requirement."""
        unmet = self.requirements()
        if unmet:
            raise ScenarioRefusedError(self.name, self.cases[0].robot.name if self.cases else "?",
                                  unmet)
        return self


def default_robot(robot: RobotLike | None) -> RobotLike:
    """``robot``, or the IRB 140 when it is None."""
    return IRB140() if robot is None else robot


# Running -------------------------------------------------------------------------------------


def select(scenario: Scenario, controller: Controller | str | None = None,
           case: str | None = None) -> list[Case]:
    """Cases whose label is ``case`` or whose controller is named ``controller``; a named
    controller the scenario has no case for runs on the scenario's default set-up."""
    cases = scenario.cases
    if case is not None:
        cases = [c for c in cases if c.label == case]
        if not cases:
            labels = [c.label for c in scenario.cases]
            raise ValueError(f"case: expected one of {labels}, got {case!r}")
    if controller is None:
        return cases
    name = controller.name if isinstance(controller, Controller) else controller
    matching = [c for c in cases if c.controller.name == name]
    if matching and not isinstance(controller, Controller):
        return matching
    ctrl = controller if isinstance(controller, Controller) else by_name(controller)
    return [scenario.make_case(ctrl)]


def tag(result: SimResult, scenario: Scenario, case: Case) -> SimResult:
    result.scenario, result.case = scenario.name, case.label
    if case.note:
        result.notes["case"] = case.note
    return result


@dataclass
class ScenarioReport:
    """Every run of one scenario (its table and figures: :mod:`irb140_fast.study.render`)."""

    scenario: Scenario
    runs: list[tuple[Case, SimResult]]


def run_cases(scenario: Scenario, cases: list[Case], sim_opts: dict | None = None,
              progress: Callable[[str], None] | None = None) -> ScenarioReport:
    """Run ``cases`` of an already built ``scenario`` with the ``simulate`` options."""
    runs = []
    for c in cases:
        runs.append((c, tag(c.run(**(sim_opts or {})), scenario, c)))
        if progress:
            progress(c.label)
    return ScenarioReport(scenario, runs)
