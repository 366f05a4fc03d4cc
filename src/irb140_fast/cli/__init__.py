"""The ``irb140-fast`` command: run one scenario, or the paper's whole study.

    irb140-fast simulate --scenario tracking-pid-vs-flat --controller flat --json out.json
    irb140-fast paper --out paper-study
    irb140-fast list

``app`` parses the command line and runs the subcommands; ``outputs`` checks output paths
before anything runs; ``choice`` picks the case a command line describes and checks its
values against each other; ``terminal`` draws for a terminal or for a log; ``codes`` holds
the exit codes.
"""

from .app import main

__all__ = ["main"]
