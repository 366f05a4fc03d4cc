"""Where chunks run: "threads" (the C simulator releases the GIL), "processes", or a
``dask.distributed.Client``. Each yields (chunk, result) pairs as chunks complete, so the
driver checkpoints and reports progress while the rest still run.

Dask: one task per chunk, keyed by the sweep's token and the chunk's first run, so a worker
that dies mid-chunk has its chunks rescheduled by the scheduler and every chunk's result is
collected once (``as_completed``).
"""

from __future__ import annotations

import multiprocessing
import os
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from typing import Any, Protocol, TypeGuard

import numpy as np

from .runner import run_chunk
from .spec import Sweep

Chunk = tuple[np.ndarray, Mapping[str, np.ndarray]]  # (run indices, their varied values)


class DaskClient(Protocol):
    """The part of ``dask.distributed.Client`` a sweep uses (dask is optional: no import)."""

    def submit(self, func: Callable[..., Any], *args: Any, **kwargs: Any) -> Any: ...
    def scheduler_info(self, *args: Any, **kwargs: Any) -> dict[str, Any]: ...
    def cancel(self, futures: list[Any]) -> object: ...


#: Where a sweep runs: "threads", "processes" or a Dask client.
Where = str | DaskClient


def worker_count(executor: Where, workers: int | None) -> int:
    """How many chunks run at once: ``workers`` or the cores (threads, processes), or the
    cluster's total threads (Dask)."""
    if _is_client(executor):
        try:
            info = executor.scheduler_info(n_workers=-1)  # (newer versions list 5 by default)
        except TypeError:
            info = executor.scheduler_info()
        return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: expected an integer >= 1 or None (every core), got "
                         f"{workers!r}")
    return workers


def _is_client(executor: object) -> TypeGuard[DaskClient]:
    return type(executor).__name__ == "Client" and hasattr(executor, "submit") \
        and hasattr(executor, "scheduler_info")


def check_executor(executor: object) -> None:
    """Refuse an unknown executor before anything runs."""
    if executor in ("threads", "processes") or _is_client(executor):
        return
    raise ValueError(f"executor: expected 'threads', 'processes' or a dask.distributed "
                     f"Client, got {executor!r}")


def execute(sweep: Sweep, chunks: Sequence[Chunk], executor: Where,
            workers: int | None) -> Iterator[tuple[Chunk, dict]]:
    """Run every chunk; yield (chunk, run_chunk's result) in completion order."""
    check_executor(executor)
    if not chunks:
        return
    if _is_client(executor):
        yield from _dask(sweep, chunks, executor)
        return
    count = min(worker_count(executor, workers), len(chunks))
    if executor == "threads":
        pool: Executor = ThreadPoolExecutor(count, thread_name_prefix="irb-sweep")
    else:  # spawn: no fork of a process whose threads may hold locks
        pool = ProcessPoolExecutor(count, mp_context=multiprocessing.get_context("spawn"))
    with pool:
        futures = {pool.submit(run_chunk, sweep, idx, vals): (idx, vals)
                   for idx, vals in chunks}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            for fut in futures:
                fut.cancel()


def _dask(sweep: Sweep, chunks: Sequence[Chunk],
          client: DaskClient) -> Iterator[tuple[Chunk, dict]]:
    from distributed import as_completed as dask_completed

    # The sweep travels with each task (a few kB): no scattered data a dead worker could take
    # with it. A fresh nonce per call: a later sweep never meets a forgotten key.
    prefix = f"irb-sweep-{sweep.token}-{uuid.uuid4().hex[:8]}"
    futures = {}
    for idx, vals in chunks:
        key = f"{prefix}-{int(idx[0])}-{len(idx)}"
        futures[client.submit(run_chunk, sweep, idx, vals, key=key, pure=False)] = (idx, vals)
    try:
        for fut, result in dask_completed(list(futures), with_results=True):
            yield futures[fut], result
    finally:
        client.cancel(list(futures))
