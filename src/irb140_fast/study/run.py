"""The whole paper study: every scenario, its tables and figures, summary.md and summary.json."""

from __future__ import annotations

import json
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .._typing import RobotLike, TextSink
from ..errors import ScenarioRefusedError
from ..robot import IRB140
from ..sim.controllers import PAPER_K0, PAPER_K1, error_poles
from ..sim.scenarios import PAPER_STUDY, ScenarioReport, build, run_cases
from ..sim.scenarios.requirements import is_irb140
from . import render
from .animation import animate_report
from .forked import Forked, json_default
from .identification import write_report
from .plots import warm_up

if TYPE_CHECKING:
    from ..identify.loop import LoopResult
    from ..robot import Robot

#: Scenarios whose first valid run is also drawn as a GIF of the arm.
ANIMATED = ("tracking-pid-vs-flat", "task-line", "task-arc")


class _Progress:
    """A one-line progress bar on stderr."""

    def __init__(self, total: int, stream: TextSink | None = None, width: int = 30) -> None:
        self.total, self.done, self.width = total, 0, width
        self.stream = stream or sys.stderr

    def __call__(self, label: str) -> None:
        self.done += 1
        filled = int(self.width * self.done / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        self.stream.write(f"\r[{bar}] {self.done}/{self.total} {label[:50]:<50}")
        self.stream.flush()
        if self.done == self.total:
            self.stream.write("\n")


def study_notes(robot: RobotLike) -> dict:
    """Facts the study states, computed (not transcribed): gain poles, wrist stiffness."""
    poles = error_poles(PAPER_K0, PAPER_K1)
    m66 = float(np.min(np.diag(robot.mass_matrix(np.zeros(robot.n)))))
    fast = PAPER_K1 / m66
    return {
        "paper_gains": {"k1": PAPER_K1, "k0": PAPER_K0},
        "flat_error_poles_per_s": [float(p.real) for p in poles],
        "slow_time_constant_s": float(-1.0 / poles[-1].real),
        "smallest_joint_inertia_kgm2": m66,
        "pd_fast_pole_estimate_per_s": -fast,
        "rk4_stable_step_bound_s": 2.785 / fast,
    }


def run_study(out: str | Path, robot: RobotLike | None = None, names: list[str] | None = None,
              progress: bool = True, dpi: int = 80,
              stream: TextSink | None = None, identification: bool = False,
              robustness: bool = False) -> dict:
    """Run every scenario, write figures, summary.md and summary.json into ``out``; with
    ``identification`` also the identification loop into ``out/identification``; with
    ``robustness``, also the payload / mass-error sweep (``study.robustness``: 1,000 runs,
    needs pandas) after the scenarios."""
    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if robot is None:
        robot = IRB140()
    ident_job = None
    if identification:
        # The identification loop and its figures need nothing of the rest: a child runs
        # them from here on, forked before any thread of this process exists and after
        # matplotlib's import, which it shares instead of paying again.
        warm_up()
        ident_job = Forked(_identification_job(out, cast("Robot", robot), dpi))
    try:
        reports, refused, figures, extra = _scenarios(
            out, robot, list(PAPER_STUDY) if names is None else names, progress, dpi, stream,
            robustness, warm=ident_job is None)
        ident = ident_job.result() if ident_job is not None else None
    except BaseException:
        if ident_job is not None:  # no child left behind, writing on
            ident_job.discard()
        raise
    sim_time = sum(r.wall_time_s for rep in reports for _, r in rep.runs)
    notes = study_notes(robot)
    summary = {
        "robot": robot.name,
        "notes": notes,
        "scenarios": [{"scenario": rep.scenario.name, "title": rep.scenario.title,
                       "paper_figure": rep.scenario.figure,
                       "figures": figures[rep.scenario.name],
                       "runs": [res.summary() for _, res in rep.runs]} for rep in reports],
        "refused": refused,
        "simulation_time_s": sim_time,
    }
    if extra is not None:
        summary["robustness"] = {k: v for k, v in extra.items() if k != "markdown"}
    ident_md = ""
    if ident is not None:
        summary["identification"] = ident
        ident_md = _identification_markdown(ident)
    summary["wall_time_s"] = time.perf_counter() - start  # everything but writing the summary
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=json_default))
    text = _markdown(summary, reports, figures, notes, robot)
    text = text if extra is None else text + "\n" + extra["markdown"]
    (out / "summary.md").write_text(text + ident_md)
    return summary


def _scenarios(out: Path, robot: RobotLike, names: list[str], progress: bool, dpi: int,
               stream: TextSink | None, robustness: bool, warm: bool
               ) -> tuple[list[ScenarioReport], list[dict], dict[str, list], dict | None]:
    """(reports, refused scenarios, figure names per scenario, the robustness entry or
    None) of run_study: every scenario run and drawn, then the sweep; ``warm``: import
    matplotlib in a thread beside the simulations (else it is imported already)."""
    warming = None
    if warm:
        warming = threading.Thread(target=warm_up, daemon=True)  # beside the C simulations
        warming.start()
    built, refused = [], []
    for name in names:  # each once: task references take IK
        try:
            built.append(build(name, robot)[0])
        except ScenarioRefusedError as exc:  # listed in the summary, not a crash
            refused.append({"scenario": name, "requirements": exc.unmet})
    bar: Callable | None = _Progress(sum(len(sc.cases) for sc in built), stream) \
        if progress else None
    reports = [run_cases(scenario, scenario.cases, progress=bar) for scenario in built]
    if warming is not None:
        warming.join()
    figures = _draw_all({rep.scenario.name: rep for rep in reports}, out, dpi)
    tracked = any(rep.scenario.name == "tracking-pid-vs-flat" for rep in reports)
    # After the drawing, not beside it: measured, the sweep's two threads beside a drawing
    # child took more CPU in all and the study longer than the two in turn.
    extra = (_robustness(out, robot, dpi, stream if progress else None)
             if robustness and tracked else None)  # its scenario refused: not run either
    return reports, refused, figures, extra


def _identification_markdown(ident: dict) -> str:
    rows = [f"| {name} | {t['rms_error_rad']:.3g} | {t['max_abs_error_rad']:.3g} |"
            for name, t in ident["tracking"].items()]
    rms = ", ".join(f"{v:.3g}" for v in ident["validation_rms_vs_measured_nm"])
    return "\n".join([
        "", "## identification: the model from measured motion",
        "", f"{ident['base_parameter_count']} base parameters identified from simulated "
        f"1 kHz data of a true robot unlike the nominal; validation torque RMS (identified − "
        f"measured, σ_τ = {ident['config']['sigma_tau']:g} N·m): {rms} N·m. Flat control "
        "of the paper's trajectory on the true plant, per controller model:", "",
        "| model | RMS error (rad) | max error (rad) |", "|---|---|---|", *rows, "",
        *[f"![{f}](identification/{f})" for f in ident["figures"]],
        "", "Details: [identification/summary.md](identification/summary.md)", ""])


def _robustness(out: Path, robot: RobotLike, dpi: int,
                stream: TextSink | None) -> dict[str, Any]:
    """The robustness sweep (pandas imported here: ``paper`` alone does not need it). Runs
    after the drawing fork, so no thread of it is alive when the study forks."""
    from .robustness import RUNS, run_robustness

    if stream is not None:
        stream.write(f"robustness study: {RUNS} runs (payload, mass errors) on threads\n")
        stream.flush()
    return run_robustness(out, robot=robot, dpi=dpi)


def run_loop(robot: Robot) -> LoopResult:
    """``identify.loop.run_loop``, imported when run: identify imports scipy.signal (~0.5 s),
    which the default study does not need and ``--all`` imports in the child that runs it."""
    from ..identify.loop import run_loop as loop

    return loop(robot)


def _identification_job(out: Path, robot: Robot, dpi: int) -> Callable[[], dict]:
    def job() -> dict:
        return write_report(out / "identification", run_loop(robot), dpi=dpi)
    return job


def _draw_all(reports: dict[str, ScenarioReport], out: Path, dpi: int) -> dict[str, list]:
    """Draw every scenario's figures and the ANIMATED scenarios' GIFs, half of the jobs in
    a forked child where fork exists.

    Drawing is ~80 % of the default study's wall time and the machine has two cores;
    matplotlib is imported before the fork and no other thread runs then, so the child is
    safe. The GIFs (the longest jobs) come first so that each process gets a share of them.
    """
    jobs = [(n, "gif") for n in reports if n in ANIMATED] + [(n, "png") for n in reports]

    def draw(share: list[tuple[str, str]]) -> list[list]:
        return [[n, kind, _draw(reports[n], kind, out / n, dpi)] for n, kind in share]

    mine, theirs = jobs[0::2], jobs[1::2]
    if len(jobs) < 2:
        return _by_scenario(reports, draw(jobs))
    child = Forked(lambda: draw(theirs))  # without fork: drawn here by child.result()
    try:
        done = draw(mine)
    except BaseException:
        child.discard()
        raise
    return _by_scenario(reports, done + child.result())


def _draw(report: ScenarioReport, kind: str, stem: Path, dpi: int) -> list[str]:
    """The file names of one job: a scenario's figures (png) or its animation (gif)."""
    if kind == "gif":
        gif = animate_report(report, stem.with_suffix(".gif"), dpi=dpi)
        return [] if gif is None else [gif.name]
    return [p.name for p in render.plot(report, stem.with_suffix(".png"), dpi=dpi)]


def _by_scenario(reports: dict, done: list[list]) -> dict[str, list]:
    """Each scenario's files, figures first, in the study's order."""
    files = {(n, kind): names for n, kind, names in done}
    return {n: files[(n, "png")] + files.get((n, "gif"), []) for n in reports}


def _markdown(summary: dict, reports: list[ScenarioReport], figures: dict, notes: dict,
              robot: RobotLike) -> str:
    p = notes["flat_error_poles_per_s"]
    lines = [
        f"# Flat control of the {summary['robot']}: the paper's study",
        "",
        f"Generated by `irb140-fast paper`: {sum(len(r.runs) for r in reports)} runs, "
        f"{summary['simulation_time_s']:.2f} s simulating, {summary['wall_time_s']:.2f} s "
        "wall time in all (figures included).",
        "",
        "## Notes",
        "",
        f"- The paper's gains k1 = {PAPER_K1:g}, k0 = {PAPER_K0:g} give the flat error "
        f"dynamics s² + {PAPER_K1:g} s + {PAPER_K0:g}: poles at {p[0]:.4g} and {p[1]:.4g} "
        f"rad/s. The slow one has a {notes['slow_time_constant_s']:.3g} s time constant, "
        "longer than the 5 s trajectory: initial errors decay slowly.",
        f"- PD with the same gains: k1 = {PAPER_K1:g} N·m·s/rad on the lightest joint "
        f"(inertia {notes['smallest_joint_inertia_kgm2']:.3g} kg·m²) is a pole near "
        f"{notes['pd_fast_pole_estimate_per_s']:.3g} 1/s. Explicit RK4 needs dt < "
        f"{notes['rk4_stable_step_bound_s']:.2g} s; at 1 ms the run is reported unstable or "
        "diverged, never with numbers. The numerically sound setting used for the PD/PID "
        "comparison is continuous control integrated at the same 1 ms step by an L-stable "
        "implicit method in C (3-stage SDIRK, order 3; the tests check it against scipy's "
        "Radau and BDF on the generated C). A digital PD sampled at 1 kHz is "
        "unstable as a sampled-data loop: that is physics of this model, not numerics.",
    ]
    if is_irb140(robot):
        lines += ["- Joint angles in the figures are the paper's (through `irb.abb_to_paper`); "
                  "the simulation runs in the model's (ABB) angles.", ""]
    else:
        lines += [f"- The paper's postures are the IRB 140's: on {summary['robot']} each joint "
                  "is placed at the same fraction of its joint range (joints beyond the "
                  "sixth mid-range); the task paths are derived from its workspace around "
                  "a well-conditioned posture.", ""]
    if summary["refused"]:
        lines += [f"## Refused on {summary['robot']}", "",
                  "These scenarios cannot run on this robot; each unmet requirement:", ""]
        lines += [f"- **{r['scenario']}**: {'; '.join(r['requirements'])}"
                  for r in summary["refused"]] + [""]
    for rep in reports:
        sc = rep.scenario
        lines += [f"## {sc.name}: {sc.title} ({sc.figure})", "", sc.description, "",
                  render.table(rep), ""]
        lines += [f"![{sc.name}]({f})" for f in figures[sc.name]] + [""]
    return "\n".join(lines)
