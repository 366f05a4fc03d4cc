"""``Forked``: a job of the study run in a forked child while this process does other work.

The machine has two cores and the study is a chain of single-threaded parts (the
identification loop, drawing with matplotlib, the sweep's Python side): a forked child runs
one of them beside the others and hands back its (JSON) result through a pipe. Fork only
where no other thread of this process runs (a thread holding a lock at the fork would leave
it held in the child); where fork is missing, or the child fails, the job runs here when its
result is asked for, so the outcome is the same either way.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from typing import Any

import numpy as np


def json_default(x: object) -> Any:
    """numpy scalars and arrays as JSON numbers and lists."""
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


class Forked:
    """``job()`` started in a forked child now; ``result()`` waits for it (its JSON
    round trip: tuples come back as lists, numpy values as numbers)."""

    def __init__(self, job: Callable[[], Any]) -> None:
        self.job = job
        self.pid: int | None = None
        self.read_fd = -1
        if not hasattr(os, "fork"):
            return
        read_fd, write_fd = os.pipe()
        pid = os.fork()
        if pid == 0:  # child: run, write the result, never return into the caller
            code = 1
            try:
                os.close(read_fd)
                with os.fdopen(write_fd, "w") as pipe:
                    json.dump(job(), pipe, default=json_default)
                code = 0
            finally:
                os._exit(code)
        os.close(write_fd)
        self.pid, self.read_fd = pid, read_fd

    def discard(self) -> None:
        """Wait for the child, dropping its result (this process is failing)."""
        if self.pid is not None:
            os.close(self.read_fd)
            os.waitpid(self.pid, 0)
            self.pid = None

    def result(self) -> Any:
        """The job's result: the child's, or the job run here if there was no child or it
        failed (an exception of the job then surfaces here)."""
        if self.pid is None:
            return self.job()
        try:
            with os.fdopen(self.read_fd) as pipe:
                text = pipe.read()
        finally:
            _, status = os.waitpid(self.pid, 0)
            self.pid = None
        return self.job() if status != 0 or not text else json.loads(text)
