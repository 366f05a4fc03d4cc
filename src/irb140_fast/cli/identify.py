"""``irb140-fast identify``: the identification loop on simulated data, written to --out."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..robot import IRB140, Robot
from ..study.identification import write_report
from . import outputs, terminal
from .codes import OK, RUN_FAILED, CommandError

DESCRIPTION = ("Design an excitation, run it on a simulated 'true' robot (payload, ±10 % "
               "link parameters, friction) measured at 1 kHz with noise on q and τ, identify "
               "a physically consistent model, validate it on a second trajectory, and track "
               "the paper's trajectory with flat control on the nominal, identified and true "
               "models. Writes figures, summary.md and summary.json into --out.")


def add_parser(sub: argparse._SubParsersAction, epilog: str) -> None:
    """Register the subcommand on the ``irb140-fast`` subparsers."""
    p = sub.add_parser("identify", help="the identification loop on simulated data",
                       description=DESCRIPTION, epilog=epilog,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="identification", metavar="DIR",
                   help="output directory; its parent must exist (default identification)")
    p.add_argument("--robot", metavar="FILE", help="a URDF (.urdf) or DH table (.toml); "
                   "default the packaged IRB 140")
    p.add_argument("--seed", type=int, default=0, help="seed of the true robot, excitation "
                   "and noise (default 0)")
    p.add_argument("--dpi", type=int, default=80, help="figure resolution (default 80)")


def identify(args: argparse.Namespace) -> int:
    """Run the loop into ``--out``."""
    outputs.dpi(args.dpi)
    out = outputs.writable_dir("--out", args.out)
    outputs.need("scipy", "identify")
    outputs.need("matplotlib", "identify")
    robot = _robot(args.robot)
    # here, not at the top: identify imports scipy.signal (~0.5 s every command would pay)
    from ..identify.loop import LoopConfig, run_loop

    start = time.perf_counter()
    try:
        result = run_loop(robot, LoopConfig(seed=args.seed))
    except RuntimeError as exc:  # an experiment's simulation diverged
        raise CommandError(str(exc), RUN_FAILED) from None
    data = write_report(out, result, dpi=args.dpi)
    rms = ", ".join(f"{v:.3g}" for v in data["validation_rms_vs_measured_nm"])
    terminal.out(f"{data['base_parameter_count']} base parameters; validation torque RMS "
                 f"(identified − measured) {rms} N·m")
    for name, t in data["tracking"].items():
        terminal.out(f"paper trajectory, {name} model: RMS error {t['rms_error_rad']:.3g} rad")
    terminal.out(f"{time.perf_counter() - start:.2f} s; see {out / 'summary.md'}")
    return OK


def _robot(path: str | None) -> Robot:
    if path is None:
        return IRB140()
    file = Path(path)
    if not file.is_file():
        raise CommandError(f"--robot {path}: no such file")
    if file.suffix.lower() == ".urdf":
        return Robot.from_urdf(file)
    if file.suffix.lower() == ".toml":
        return Robot.from_dh(file)
    raise CommandError(f"--robot {path}: expected a .urdf or a DH .toml file")
