"""Measurement records and timing loops shared by the benchmark modules.

Every figure the benchmark prints is a :class:`Result`: the median and quartiles of per-call
times over repeats measured in this run, or an extrapolation that says from what. A path that
cannot run here is a :class:`Skip` with its reason, never a number.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import TypeVar

#: Key of a dict of timed functions (a label, or an (operation, path) pair).
K = TypeVar("K")


@dataclass
class Result:
    """One measured (or extrapolated) figure, in seconds per ``per``.

    Attributes:
        op: what is computed (``rnea``, ``terms``, ``tracking`` ...).
        path: how (``c``, ``python``, ``pin-cpp``, ``naive-subs`` ...).
        label: human-readable description of the path.
        median, q1, q3, min: seconds per unit over the repeats.
        repeats: number of timed repeats (after warm-up); units: calls per repeat.
        per: the unit: ``call``, ``row`` (of a batch), ``run`` (whole scenario), ``build``.
        extrapolated: True when the figure is scaled from a shorter measurement.
        basis: for an extrapolation, what was measured and how it was scaled.
        note: anything the reader must know to interpret the figure.
    """

    op: str
    path: str
    label: str
    median: float
    q1: float
    q3: float
    min: float
    repeats: int
    units: int
    per: str = "call"
    extrapolated: bool = False
    basis: str = ""
    note: str = ""

    @property
    def id(self) -> str:
        return f"{self.op}/{self.path}"

    def as_dict(self) -> dict:
        return {"id": self.id, **asdict(self)}


@dataclass
class Skip:
    """A path that was not measured, and why."""

    op: str
    path: str
    label: str
    reason: str

    @property
    def id(self) -> str:
        return f"{self.op}/{self.path}"

    def as_dict(self) -> dict:
        return {"id": self.id, **asdict(self)}


def summarise(op: str, path: str, label: str, samples: Sequence[float], units: int,
              per: str = "call", note: str = "") -> Result:
    """A :class:`Result` from per-unit samples (seconds), one per timed repeat."""
    xs = sorted(float(x) for x in samples)
    if not xs or not all(math.isfinite(x) and x > 0 for x in xs):
        raise ValueError(f"{op}/{path}: samples must be positive and finite, got {xs}")
    q1, _, q3 = statistics.quantiles(xs, n=4, method="inclusive") if len(xs) > 1 \
        else (xs[0], xs[0], xs[0])
    return Result(op, path, label, statistics.median(xs), q1, q3, xs[0], len(xs), units,
                  per, note=note)


def extrapolate(base: Result, factor: float, op: str, path: str, label: str, basis: str,
                per: str = "run") -> Result:
    """Scale a measured result by ``factor`` (for a run too long to time in full)."""
    return Result(op, path, label, base.median * factor, base.q1 * factor, base.q3 * factor,
                  base.min * factor, base.repeats, base.units, per, extrapolated=True,
                  basis=basis, note=base.note)


def time_calls(fn: Callable[[int], object], calls: int, repeats: int,
               warmup: int = 1) -> list[float]:
    """Seconds per call of ``fn(i)`` over ``calls`` calls, for each of ``repeats`` repeats.

    ``fn`` receives the call index so that it can cycle over varied inputs; the loop's own
    overhead (tens of ns in CPython) is included, as it is in any Python caller.
    """
    for _ in range(warmup):
        for i in range(max(1, calls // 10)):
            fn(i)
    out = []
    clock = time.perf_counter_ns
    for _ in range(repeats):
        t0 = clock()
        for i in range(calls):
            fn(i)
        out.append((clock() - t0) * 1e-9 / calls)
    return out


def time_interleaved(fns: dict[K, Callable[[int], object]], calls: int, repeats: int
                     ) -> dict[K, list[float]]:
    """Like :func:`time_calls` for several functions, repeats interleaved round-robin.

    On a shared machine the load changes over seconds; interleaving makes every function
    see the same conditions, so their ratios stay meaningful even when absolute times move.
    """
    for fn in fns.values():
        for i in range(max(1, calls // 10)):
            fn(i)
    out: dict[K, list[float]] = {k: [] for k in fns}
    clock = time.perf_counter_ns
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = clock()
            for i in range(calls):
                fn(i)
            out[name].append((clock() - t0) * 1e-9 / calls)
    return out


def time_once(fn: Callable[[], object], repeats: int, warmup: int = 1) -> list[float]:
    """Seconds of whole calls of ``fn()`` (for long operations), one sample per repeat."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn()
        out.append((time.perf_counter_ns() - t0) * 1e-9)
    return out


@dataclass
class Progress:
    """A one-line progress bar on stderr (plain lines when stderr is not a terminal)."""

    total: int
    enabled: bool = True
    done: int = 0
    started: float = field(default_factory=time.perf_counter)

    def step(self, what: str) -> None:
        """Announce the stage about to run (counts the previous one as done)."""
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.started
        width = 24
        filled = int(width * min(self.done, self.total) / max(1, self.total))
        bar = "#" * filled + "." * (width - filled)
        line = f"[{bar}] {self.done}/{self.total} {elapsed:6.1f} s  {what}"
        if sys.stderr.isatty():
            sys.stderr.write("\r" + line[:110].ljust(110))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()
        self.done += 1

    def close(self) -> None:
        if self.enabled:
            self.done = max(self.done, self.total)
            self.step("done")
            if sys.stderr.isatty():
                sys.stderr.write("\n")
            sys.stderr.flush()
