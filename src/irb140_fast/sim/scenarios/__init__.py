"""Scenarios of the study: the data model (``base``), the paper's joint-space scenarios
(``paper``), the task-space ones (``task``), and the registry by name (``registry``)."""

from .base import SIM_OPTIONS, Case, Scenario, ScenarioReport, default_robot, run_cases, select
from .registry import (
    PAPER_STUDY,
    SCENARIOS,
    build,
    requirements,
    run_scenario,
    scenario_report,
)

__all__ = ["SIM_OPTIONS", "Case", "Scenario", "ScenarioReport", "default_robot", "run_cases",
           "select", "PAPER_STUDY", "SCENARIOS", "build", "requirements", "run_scenario",
           "scenario_report"]
