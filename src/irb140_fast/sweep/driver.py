"""``run``: check a sweep, cut it into chunks, run them on an executor, collect the table.

Every column but ``wall_time_s`` is a function of the sweep alone: the same whichever
executor, worker count or chunking produced it, and whether or not it was resumed.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from ..sim.simulate import LANE_RUNS
from .checkpoint import Checkpoint
from .distributions import Choice, Grid
from .executors import Where, check_executor, execute, worker_count
from .parameters import Setup, joint_of
from .plan import LazyValues, Plan
from .runner import COLUMNS, PER_JOINT, driving, run_chunk, setup_of
from .spec import Sweep

#: What a task should cost (s): Dask's guidance is 0.1–1 s against ~1 ms overhead per task.
TASK_SECONDS = 0.3
#: At least this many chunks per worker, so work balances and results stream.
CHUNKS_PER_WORKER = 4
#: Runs of the first chunk (unless the sweep sets chunk_size), which sizes the others: a
#: lockstep group's cost per run, not a lone run's (about 2.5x more).
PILOT_RUNS = LANE_RUNS
#: Fewest runs per chunk for balance's sake: two lane vectors of runs in lockstep.
MIN_CHUNK = 2 * LANE_RUNS


def check(sweep: Sweep) -> Setup:
    """Build the nominal set-up in this process (scenario, case, options, robot; once per
    set-up, as the threads that run it share it: ``runner.setup_of``) and check what needs
    it: per-joint parameters within the robot, ``case`` values among the labels."""
    if not isinstance(sweep, Sweep):
        raise TypeError(f"sweep: expected an irb.sweep.Sweep, got {type(sweep).__name__}")
    setup = setup_of(sweep)
    n = setup.robot.n
    for name in sweep.vary:
        joint = joint_of(name)
        if joint is not None and joint > n:
            raise ValueError(f"vary.{name}: the robot has {n} joints")
    cases = sweep.vary.get("case")
    if isinstance(cases, Grid | Choice):  # check(): "case" is a grid or choice of labels
        unknown = [v for v in cases.values if v not in setup.cases]
        if unknown:
            raise ValueError(f"vary.case: unknown case labels {unknown}; expected some of "
                             f"{list(setup.cases)}")
    return setup


def chunk_size(sweep: Sweep, seconds_per_run: float, runs: int, workers: int) -> int:
    """Runs per task: about TASK_SECONDS of simulation, but at least CHUNKS_PER_WORKER
    chunks per worker, unless that would cut chunks below MIN_CHUNK runs; a whole number
    of lane vectors (LANE_RUNS) unless the sweep sets chunk_size."""
    if sweep.chunk_size is not None:
        return sweep.chunk_size
    by_cost = max(1, round(TASK_SECONDS / max(seconds_per_run, 1e-6)))
    by_balance = max(MIN_CHUNK, math.ceil(runs / (workers * CHUNKS_PER_WORKER)))
    return max(LANE_RUNS, round(min(by_cost, by_balance) / LANE_RUNS) * LANE_RUNS)


def split(sweep: Sweep, todo: np.ndarray, size: int, workers: int = 1) -> list[np.ndarray]:
    """``todo`` cut into chunks of ``size`` runs: the sweep's chunk_size into equal parts,
    else whole lane vectors with the remainder (a part-filled vector: padded in lanes when
    half full, else its runs one by one in C) in the last chunk only. With several workers
    the chunks shrink near the end (about a 2·workers-th of the runs left, down to
    MIN_CHUNK), so the workers finish together rather than one waiting on another's last
    full chunk."""
    if not todo.size:
        return []
    if sweep.chunk_size is not None:
        return [idx for idx in np.array_split(todo, math.ceil(todo.size / size)) if idx.size]
    chunks, at = [], 0
    while at < todo.size:
        take = size
        if workers > 1:
            share = round((todo.size - at) / (2 * workers) / LANE_RUNS) * LANE_RUNS
            take = min(size, max(MIN_CHUNK, share))
        chunks.append(todo[at:at + take])
        at += take
    return chunks


def columns(sweep: Sweep, n: int) -> list[str]:
    per_joint = [f"{k}_j{j + 1}" for k in PER_JOINT for j in range(n)]
    own = [c for c in COLUMNS if c not in sweep.vary]  # "case", "controller" may be varied
    return ["run", *sweep.vary, *own, *per_joint, "message", "wall_time_s"]


def run(sweep: Sweep, executor: Where = "threads", workers: int | None = None,
        out: str | Path | None = None, resume: bool = False,
        progress: Callable[[int, int], None] | None = None) -> pd.DataFrame:
    """Run ``sweep``; one row per run, sorted by run index.

    Args:
        executor: "threads", "processes", or a ``dask.distributed.Client``.
        workers: threads or processes (default: every core); ignored for a Client.
        out: checkpoint directory (see ``checkpoint``); the table is also written to
            ``out/runs.parquet``.
        resume: run only the runs not yet checkpointed under ``out``.
        progress: called as progress(runs done, runs in all) after every chunk.

    Returns:
        A DataFrame (columns: ``columns(sweep, n)``); kept time series in
        ``table.attrs["traces"]`` {run index: {t, q, qd, tau, q_ref}}.

    BLAS runs on one thread meanwhile (``sim.blas_threads``): the sweep fills the cores.
    """
    check_executor(executor)
    count = worker_count(executor, workers)
    with driving():  # one BLAS thread: the runs fill the cores, BLAS threads would compete
        return _run(sweep, executor, workers, count, out, resume, progress)


def _run(sweep: Sweep, executor: Where, workers: int | None, count: int,
         out: str | Path | None, resume: bool,
         progress: Callable[[int, int], None] | None) -> pd.DataFrame:
    setup = check(sweep)
    if resume and out is None:
        raise ValueError("resume: needs out (the checkpoint directory)")
    ckpt = None if out is None else Checkpoint(out, sweep, resume=resume)
    plan = Plan(sweep)
    done = ckpt.done() if ckpt is not None else set()
    todo = np.array([i for i in range(sweep.runs) if i not in done], dtype=np.int64)
    results, rest, seconds_per_run = _pilot(sweep, plan, todo, executor, workers, count)
    size = chunk_size(sweep, seconds_per_run, max(1, rest.size), count)
    # On threads each worker draws its chunk's values itself (they are the same whoever
    # draws them): the driver does not draw them all before the first chunk starts.
    lazy = executor == "threads"
    chunks = [(idx, LazyValues(plan, idx) if lazy else plan.values(idx))
              for idx in split(sweep, rest, size, count)]
    order = columns(sweep, setup.robot.n)
    frames, traces, finished = [], {}, len(done)
    if progress:
        progress(finished, sweep.runs)
    for result in itertools.chain(results, (r for _, r in execute(sweep, chunks, executor,
                                                                   workers))):
        frame = pd.DataFrame({k: result["columns"][k] for k in order})  # (in order: no copy)
        if ckpt is not None:
            ckpt.write(frame, result["traces"])
        frames.append(frame)
        traces.update(result["traces"])
        finished += len(frame)
        if progress:
            progress(finished, sweep.runs)
    table = _table(frames, ckpt, order)
    if ckpt is not None:
        traces = {**ckpt.load_traces(sorted(done)), **traces}
        table.to_parquet(ckpt.out / "runs.parquet", index=False)
    table.attrs["traces"] = traces
    return table


def _pilot(sweep: Sweep, plan: Plan, todo: np.ndarray, executor: Where, workers: int | None,
           count: int) -> tuple[list[dict], np.ndarray, float]:
    """(results, runs left, seconds per run of one worker) of the first chunk, which sizes
    the others by its cost per run (a lockstep group's) and shows a failing set-up before
    the sweep's pool starts: run here; on threads, one chunk per worker side by side (the
    other cores would idle meanwhile)."""
    lead = sweep.chunk_size or PILOT_RUNS
    side = count if executor == "threads" and sweep.chunk_size is None else 1
    first, rest = todo[:lead * side], todo[lead * side:]
    start = time.perf_counter()
    if first.size <= lead:
        results = [run_chunk(sweep, first, plan.values(first))] if first.size else []
    else:
        parts = [(idx, plan.values(idx)) for idx in split(sweep, first, lead)]
        results = [r for _, r in execute(sweep, parts, executor, workers)]
    per_run = (time.perf_counter() - start) / max(1, first.size) * min(side, len(results))
    return results, rest, per_run


def _table(frames: list[pd.DataFrame], ckpt: Checkpoint | None, order: list[str]) -> pd.DataFrame:
    if ckpt is not None:  # every checkpointed chunk, the ones just run included
        table = ckpt.load()
    else:
        table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=order)
        table = table.sort_values("run", kind="stable").reset_index(drop=True)
    return table[order] if len(table) else table
