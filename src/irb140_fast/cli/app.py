"""The command line of ``irb140-fast``: flags, and the one place errors become exit codes."""

from __future__ import annotations

import argparse
import re
import sys

from .. import __version__
from ..sweep import cli as sweep_cli
from . import codes, commands, generate, identify, robots, terminal
from .codes import CommandError

#: Library parameter names that errors quote and that a flag of the same name sets.
PARAMETERS = ("scenario", "controller", "case", "duration", "dt", "control", "control_rate",
              "integrator", "max_steps")

EXAMPLES = """examples:
  irb140-fast list
  irb140-fast simulate --scenario tracking-pid-vs-flat --controller flat --json run.json
  irb140-fast simulate --scenario setpoint-pd-vs-flat --case 'PD + G, paper gains, RK4 1 ms'
  irb140-fast simulate --scenario task-arc --controller task-flat --animate arm.gif
  irb140-fast paper --out paper-study
  irb140-fast simulate --robot ur5.urdf --tool tool0 --scenario task-line
  irb140-fast paper --robot panda.urdf --tool panda_hand --out panda-study
  irb140-fast generate robot.urdf --tool tool0 --out robot_c
  irb140-fast identify --out identification
  irb140-fast sweep sweep.toml --out sweep-out --workers 2
"""


def parser() -> argparse.ArgumentParser:
    """The ``irb140-fast`` parser and its subcommands."""
    raw = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(
        prog="irb140-fast", formatter_class=raw,
        description="Flatness-based control of the ABB IRB 140 (or your arm: --robot "
                    "FILE): run one scenario of the paper's study, or the whole study. A "
                    "scenario that cannot run on the arm is refused, naming what it needs.",
        epilog=EXAMPLES + "\n" + codes.HELP)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True,
                           metavar="{simulate,paper,identify,sweep,list,generate}")
    s = sub.add_parser("simulate", help="run one case of a named scenario", epilog=codes.HELP,
                       formatter_class=raw,
                       description="Run one case of a scenario and print its summary. "
                       "--case runs a case exactly as `irb140-fast list` shows it; "
                       "--controller picks that controller's first case whose set-up "
                       "matches --control/--control-rate/--integrator/--dt, else runs it on "
                       "the scenario's default set-up.")
    s.add_argument("--scenario", required=True, help="scenario name (see `irb140-fast list`)")
    s.add_argument("--controller", help="controller name (default: the scenario's first)")
    s.add_argument("--case", help="case label, as listed by `irb140-fast list`")
    s.add_argument("--duration", type=float, help="simulated time, s (default: the "
                   "trajectory's)")
    s.add_argument("--dt", type=float, help="integrator step, s (default 0.001)")
    s.add_argument("--control", choices=["continuous", "zoh"],
                   help="continuous control or a zero-order hold at --control-rate")
    s.add_argument("--control-rate", type=float, help="control/sample rate, Hz")
    s.add_argument("--integrator", help="rk4, euler, sdirk3, or a scipy method (dop853, "
                   "radau, bdf, ...)")
    s.add_argument("--max-steps", type=int, help="refuse runs needing more integrator "
                   "steps (scipy methods: right-hand-side evaluations) than this")
    robots.add_flags(s)
    s.add_argument("--json", metavar="FILE", help="write the run's summary as JSON here")
    s.add_argument("--plot", metavar="FILE.png", help="write the run's figure here (more "
                   "figures of the scenario go next to it as FILE-<kind>.png)")
    s.add_argument("--animate", metavar="FILE.gif", help="write a GIF of the arm moving "
                   "through the run here (links, reference tool path, tool frame)")
    s.add_argument("--dpi", type=int, default=80, help="figure resolution (default 80)")
    a = sub.add_parser("paper", help="the paper's whole study: figures, summary.md/.json",
                       epilog=codes.HELP, formatter_class=raw,
                       description="Run every scenario of the study and write its figures, "
                       "summary.md and summary.json into --out. Runs that fail by design "
                       "(PD at 1 ms with RK4) are reported, not an error: the exit code is 0 "
                       "once the study is written.")
    a.add_argument("--out", default="paper-study", metavar="DIR",
                   help="output directory; its parent must exist (default paper-study)")
    a.add_argument("--scenario", action="append", metavar="NAME",
                   help="run only this scenario (repeatable; default: the paper's study)")
    a.add_argument("--all", action="store_true",
                   help="every registered scenario, also those that compile a model variant, "
                   "the identification loop (`identify`) into DIR/identification, and the "
                   "robustness sweep (1,000 runs: flat vs PID + G over payload 0-6 kg and "
                   "+-10 %% mass errors; needs the sweep extra)")
    robots.add_flags(a)
    a.add_argument("--dpi", type=int, default=80, help="figure resolution (default 80)")
    a.add_argument("--quiet", action="store_true", help="no progress on stderr")
    identify.add_parser(sub, codes.HELP)
    sub.add_parser("list", help="list scenarios, their controllers and cases",
                   epilog=codes.HELP, formatter_class=raw)
    generate.add_parser(sub, codes.HELP)
    sweep_cli.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run ``irb140-fast`` with ``argv`` (default sys.argv[1:]); returns the exit code."""
    terminal.reset()
    try:
        return _run(argv)
    except BrokenPipeError:  # the reader left (``| head``): not an error of ours
        terminal.silence_stdout()
        return codes.OK
    except KeyboardInterrupt:
        print("irb140-fast: interrupted", file=sys.stderr)
        return codes.INTERRUPTED


def _run(argv: list[str] | None) -> int:
    args = parser().parse_args(argv)  # usage errors exit 2, --help and --version 0
    run = {"simulate": commands.simulate, "paper": commands.paper, "list": commands.listing,
           "generate": generate.generate, "identify": identify.identify,
           "sweep": sweep_cli.main}
    try:
        return run[args.command](args)
    except CommandError as exc:
        return _error(exc.message, exc.code)
    except BrokenPipeError:
        raise
    except (ValueError, TypeError, ImportError, OSError) as exc:
        return _error(_with_flags(str(exc), args), codes.BAD_INPUT)


def _error(message: str, code: int) -> int:
    print(f"irb140-fast: error: {message}", file=sys.stderr)
    return code


def _with_flags(message: str, args: argparse.Namespace) -> str:
    """The library's messages name parameters (max_steps); say which flags set them."""
    flags = [f"--{name.replace('_', '-')}" for name in PARAMETERS
             if name in vars(args) and re.search(_quoted(name), message)]
    return f"{message} (flags: {', '.join(flags)})" if flags else message


def _quoted(name: str) -> str:
    """A pattern for ``name`` used as a parameter: identifiers (dt, max_steps) anywhere,
    words that are also prose ("integrator steps") only as ``name=``, ``name:`` or in
    ``a/b``."""
    if "_" in name or name == "dt":
        return rf"\b{name}\b"
    return rf"\b{name}(?=[=:/])|(?<=/){name}\b"
