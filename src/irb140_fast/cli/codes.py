"""Exit codes of ``irb140-fast`` and the error that carries one."""

from __future__ import annotations

OK = 0
BAD_INPUT = 1  # a value, a file or a missing extra: fix the input
USAGE = 2  # unknown or missing flags, or flags that contradict each other (argparse's code)
RUN_FAILED = 3  # the simulation ran but diverged, was unstable or stopped early
INTERRUPTED = 130  # Ctrl-C, as a shell reports SIGINT

HELP = """exit codes:
  0  ok
  1  bad input or I/O: a value, an output path, a missing extra
  2  usage: unknown or missing flags, flags that contradict each other
  3  the run diverged or was unstable (or stopped: singular, not converged)"""


class CommandError(Exception):
    """One line for the user and the exit code that goes with it."""

    def __init__(self, message: str, code: int = BAD_INPUT) -> None:
        super().__init__(message)
        self.message, self.code = message, code
