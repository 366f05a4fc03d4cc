"""The subcommands: ``simulate`` (one case), ``paper`` (the study), ``list``.

Each checks everything it can before it runs (output paths, values against each other) and
creates nothing when it refuses.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ..sim.scenarios import PAPER_STUDY, SCENARIOS, build, run_cases
from ..study import render
from ..study.animation import animate_result
from ..study.run import run_study
from . import choice, outputs, robots, terminal
from .codes import OK, RUN_FAILED, USAGE, CommandError

if TYPE_CHECKING:
    from .._typing import RobotLike
    from ..sim.result import SimResult

#: simulate's flags that are ``simulate`` options, by their option names.
SIM_FLAGS = ("duration", "dt", "control", "control_rate", "integrator", "max_steps")


def simulate(args: argparse.Namespace) -> int:
    """Run one case; exit 0 if it ran to the end, 3 if it diverged or was unstable."""
    json_path = None if args.json is None else outputs.writable_file("--json", args.json)
    plot_path = None
    if args.plot is not None:
        plot_path = outputs.writable_file("--plot", args.plot, suffix=".png")
        outputs.need("matplotlib", "--plot")
    gif_path = None
    if args.animate is not None:
        gif_path = outputs.writable_file("--animate", args.animate, suffix=".gif")
        outputs.need("matplotlib", "--animate")
        outputs.need("PIL", "--animate")
    outputs.dpi(args.dpi)
    outputs.distinct({"--json": json_path, "--plot": plot_path, "--animate": gif_path})
    options = {k: getattr(args, k) for k in SIM_FLAGS if getattr(args, k) is not None}
    robot = robots.load(args)
    scenario, sim_opts = build(args.scenario, robot, **options)
    setup = {k: v for k, v in sim_opts.items() if k in choice.SETUP}
    case = choice.choose(scenario, args.controller, args.case, setup)
    choice.check_times(case, sim_opts)
    report = run_cases(scenario, [case], sim_opts)
    result = report.runs[0][1]
    summary = result.summary()
    terminal.out(terminal.run_block(summary, terminal.width()))
    if json_path is not None:
        json_path.write_text(json.dumps(summary, indent=1))
        terminal.out(f"summary: {json_path}")
    if plot_path is not None:
        for path in render.plot(report, str(plot_path), dpi=args.dpi):
            terminal.out(f"figure: {path}")
    if gif_path is not None:
        _animate(case.robot, result, gif_path, args.dpi)
    return OK if result.ok else RUN_FAILED


def _animate(robot: RobotLike, result: SimResult, path: str | Path, dpi: int) -> None:
    """The run's GIF; a run without valid numbers has nothing to draw, and says so."""
    if not result.ok:
        print(f"irb140-fast: --animate {path}: not written, the run gave no valid numbers",
              file=sys.stderr)
        return
    terminal.out(f"animation: {animate_result(robot, result, path, dpi=dpi)}")


def paper(args: argparse.Namespace) -> int:
    """Run the study into ``--out``; exit 0 once it is written (failures by design are
    part of the study and are listed, not an error)."""
    if args.all and args.scenario:
        raise CommandError("--all and --scenario: give one of them", USAGE)
    names = args.scenario or (list(SCENARIOS) if args.all else list(PAPER_STUDY))
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        raise CommandError(f"--scenario {unknown[0]}: no such scenario; expected one of "
                           f"{', '.join(SCENARIOS)}")
    outputs.dpi(args.dpi)
    out = outputs.writable_dir("--out", args.out)
    outputs.need("matplotlib", "paper")
    robot = robots.load(args)
    if args.all:
        outputs.need("pandas", "paper --all (its robustness sweep)", extra="sweep")
    start = time.perf_counter()
    summary = run_study(out, robot=robot, names=names, progress=not args.quiet, dpi=args.dpi,
                        stream=terminal.ProgressStream(sys.stderr), identification=args.all,
                        robustness=args.all)
    runs = [r for s in summary["scenarios"] for r in s["runs"]]
    columns = terminal.width()
    terminal.out(f"{len(runs)} runs, {summary['simulation_time_s']:.2f} s simulating, "
                 f"{time.perf_counter() - start:.2f} s in all; see {out / 'summary.md'}")
    if "robustness" in summary:
        rb = summary["robustness"]
        terminal.out(f"robustness study: {rb['runs']} runs in {rb['sweep_wall_time_s']:.2f} s "
                     f"on threads ({rb['statuses']}); see {out / 'summary.md'}")
    failed = [r for r in runs if r["status"] != "ok"]
    if failed:
        terminal.out(f"{len(failed)} of the runs gave no numbers (the study expects some "
                     "to fail; see summary.md):")
    for r in failed:
        terminal.out(terminal.wrapped("-", f"{r['scenario']} / {r['case']}: {r['message']}",
                                      columns, field=2))
    refused = summary["refused"]
    if refused:
        terminal.out(f"{len(refused)} scenarios refused robot {summary['robot']!r} (listed in "
                     "summary.md):")
    for r in refused:
        terminal.out(terminal.wrapped("-", f"{r['scenario']}: {'; '.join(r['requirements'])}",
                                      columns, field=2))
    return OK


def listing(args: argparse.Namespace) -> int:
    """Every scenario with its controllers and their cases, as flags to copy."""
    for name in SCENARIOS:
        note = "" if name in PAPER_STUDY else "  [not in the default study: `paper --all`]"
        if not terminal.out(f"{name}{note}"):
            return OK  # the reader left: do not build (or compile) the rest
        scenario, _ = build(name)
        terminal.out(f"  {scenario.figure}: {scenario.title}")
        by_controller: dict[str, list[str]] = {}
        for case in scenario.cases:
            by_controller.setdefault(case.controller.name, []).append(case.label)
        for controller, labels in by_controller.items():
            terminal.out(f"    --controller {controller}")
            for label in labels:
                terminal.out(f"        --case {shlex.quote(label)}")
    return OK
