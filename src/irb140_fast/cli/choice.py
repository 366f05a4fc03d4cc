"""Which case a ``simulate`` command line describes, and whether its values fit together.

A case's label describes its set-up ("flat, 1 kHz zero-order hold", "PD + G, RK4 1 ms"), so
``--case`` runs it exactly as listed: a flag that changes its set-up is refused rather than
leaving a label that no longer says what ran. ``--controller`` (or the scenario's first
controller) picks the first of that controller's cases whose set-up matches the flags, else
runs the controller on the scenario's default set-up under its own name.
"""

from __future__ import annotations

import inspect
import math
import shlex

from ..sim import by_name, simulate
from ..sim.scenarios import Case, Scenario
from .codes import USAGE, CommandError

#: ``simulate`` options that make a case's set-up, with their flags.
SETUP = {"control": "--control", "control_rate": "--control-rate",
         "integrator": "--integrator", "dt": "--dt"}


def choose(scenario: Scenario, controller: str | None, label: str | None,
           setup: dict) -> Case:
    """The Case to run: by ``label`` (checked against ``controller`` and ``setup``), else
    by controller name and ``setup`` (a dict of SETUP keys the user gave)."""
    if label is not None:
        case = _by_label(scenario, label)
        if controller is not None and controller != case.controller.name:
            raise CommandError(
                f"--case {shlex.quote(label)} runs controller {case.controller.name!r}, not "
                f"--controller {controller!r}; give one of them (see `irb140-fast list`)",
                USAGE)
        clashes = _clashes(case, setup)
        if clashes:
            raise CommandError(
                f"--case {shlex.quote(label)} runs with {' and '.join(clashes)}; its label would "
                f"not describe the run. Drop --case to run --controller "
                f"{case.controller.name} with your settings", USAGE)
        return case
    name = controller if controller is not None else scenario.cases[0].controller.name
    mine = [c for c in scenario.cases if c.controller.name == name]
    for case in mine:
        if not _clashes(case, setup):
            return case
    # The case's own Controller object keeps what a name cannot (a nominal model, gains).
    return scenario.make_case(mine[0].controller if mine else by_name(name))


def check_times(case: Case, options: dict) -> None:
    """One integrator step and one sample period fit in the run (else the simulator would
    silently run one step past the requested duration)."""
    own = case_setup(case)
    given = {k: options[k] for k in SETUP if k in options}
    setup = {**own, **given}
    duration = options.get("duration", case.defaults.get("duration"))
    run = (f"--duration {duration:g} s" if "duration" in options
           else f"the {case.trajectory.duration:g} s trajectory")
    duration = case.trajectory.duration if duration is None else duration
    dt, rate = setup["dt"], setup["control_rate"]
    steps = [("--dt" if "dt" in given else "the step dt", dt)]
    if rate is not None and _positive(rate):
        steps.append(("1/--control-rate" if "control_rate" in given else
                      "the sample period", 1.0 / rate))
    for what, value in steps:
        if _positive(value) and _positive(duration) and value > duration * (1 + 1e-12):
            raise CommandError(f"{what} = {value:g} s is longer than the run ({run}); give a "
                               "shorter --dt (or a higher --control-rate) or a longer "
                               "--duration")


def case_setup(case: Case) -> dict:
    """The case's control, control_rate, integrator and dt (``simulate``'s defaults where
    the case sets none)."""
    params = inspect.signature(simulate).parameters
    setup = {k: params[k].default for k in SETUP}
    setup.update({k: v for k, v in case.defaults.items() if k in SETUP})
    return setup


def _by_label(scenario: Scenario, label: str) -> Case:
    for case in scenario.cases:
        if case.label == label:
            return case
    labels = ", ".join(shlex.quote(c.label) for c in scenario.cases)
    raise CommandError(f"--case {shlex.quote(label)}: scenario {scenario.name!r} has no such "
                       f"case; expected one of {labels}")


def _clashes(case: Case, setup: dict) -> list[str]:
    """The set-up values the case's differ from, as "--control zoh, not continuous"."""
    own = case_setup(case)
    if own["control_rate"] is None and _positive(own["dt"]):
        own["control_rate"] = 1.0 / own["dt"]  # simulate's default: one sample per step
    return [f"{SETUP[key]} {_text(own[key])}, not {_text(value)}" for key, value in setup.items()
            if not _same(value, own[key])]


def _text(x: object) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _same(a: object, b: object) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=1e-9)
    return a == b


def _positive(x: object) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0
