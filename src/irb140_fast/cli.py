"""The ``irb140-fast`` command: run one scenario, or the paper's whole study.

    irb140-fast simulate --scenario tracking-pid-vs-flat --controller flat --json out.json
    irb140-fast paper --out paper-study
    irb140-fast list
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .sweep import cli as sweep_cli


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="irb140-fast", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="run one case of a named scenario")
    s.add_argument("--scenario", required=True, help="scenario name (see `irb140-fast list`)")
    s.add_argument("--controller", help="controller name (default: the scenario's first case)")
    s.add_argument("--case", help="case label, as listed by `irb140-fast list`")
    s.add_argument("--duration", type=float, help="simulated time, s")
    s.add_argument("--dt", type=float, help="integrator step, s")
    s.add_argument("--control", choices=["continuous", "zoh"])
    s.add_argument("--control-rate", type=float, help="control/sample rate, Hz")
    s.add_argument("--integrator", help="rk4, euler, or a scipy method (dop853, radau, ...)")
    s.add_argument("--json", type=Path, help="write the run's summary as JSON here")
    s.add_argument("--plot", type=Path, help="write the run's figure (PNG) here")
    a = sub.add_parser("paper", help="the paper's whole study: figures, summary.md/.json")
    a.add_argument("--out", type=Path, default=Path("paper-study"), help="output directory")
    a.add_argument("--dpi", type=int, default=80, help="figure resolution")
    a.add_argument("--quiet", action="store_true", help="no progress bar")
    a.add_argument("--all", action="store_true",
                   help="every registered scenario, also those that compile a model variant")
    sub.add_parser("list", help="list scenarios and their cases")
    sweep_cli.add_parser(sub)
    return p


def _simulate(args: argparse.Namespace) -> int:
    from .sim.scenarios import ScenarioReport, build, select
    from .sim.study import scenario_table

    options = {k: v for k, v in {"duration": args.duration, "dt": args.dt,
                                 "control": args.control, "control_rate": args.control_rate,
                                 "integrator": args.integrator}.items() if v is not None}
    scenario, sim_opts = build(args.scenario, **options)
    case = select(scenario, args.controller, args.case)[0]
    result = case.run(**sim_opts)
    result.scenario, result.case = scenario.name, case.label
    report = ScenarioReport(scenario, [(case, result)])
    print(scenario_table(report))
    print(result.message)
    if args.json:
        args.json.write_text(json.dumps(result.summary(), indent=1))
    if args.plot:
        for path in report.plot(args.plot):
            print(f"figure: {path}")
    return 0 if result.ok else 2


def _paper(args: argparse.Namespace) -> int:
    from .sim.scenarios import SCENARIOS
    from .sim.study import run_study

    start = time.perf_counter()
    names = list(SCENARIOS) if args.all else None
    summary = run_study(args.out, names=names, progress=not args.quiet, dpi=args.dpi)
    runs = [r for s in summary["scenarios"] for r in s["runs"]]
    print(f"{len(runs)} runs, {summary['simulation_time_s']:.2f} s simulating, "
          f"{time.perf_counter() - start:.2f} s in all; see {args.out / 'summary.md'}")
    for r in runs:
        if r["status"] != "ok":
            print(f"  {r['scenario']} / {r['case']}: {r['message']}")
    return 0


def _list() -> int:
    from .sim.scenarios import PAPER_STUDY, SCENARIOS

    for name, builder in SCENARIOS.items():
        if name not in PAPER_STUDY:
            print(f"{name}  (compiles a model variant on first use; see `paper --all`)")
            continue
        sc = builder()
        print(f"{name}  ({sc.figure}) {sc.title}")
        for c in sc.cases:
            print(f"    --controller {c.controller.name:<22} --case {c.label!r}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "simulate":
            return _simulate(args)
        if args.command == "paper":
            return _paper(args)
        if args.command == "sweep":
            return sweep_cli.main(args)
        return _list()
    except (ValueError, TypeError) as exc:
        print(f"irb140-fast: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
