"""``irb140-fast sweep CONFIG.toml --out DIR [--workers N | --scheduler ADDRESS |
--local-cluster N] [--resume]``: a sweep from a TOML file (schema in the README, "Sweeps").

Writes DIR/runs.parquet, DIR/summary.md and the figures; checkpoints per chunk under
DIR/chunks so ``--resume`` runs only what is missing. pandas, pyarrow (and dask for a
cluster) are imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from .spec import Sweep

if TYPE_CHECKING:
    from .executors import Where


class Closable(Protocol):
    def close(self) -> object: ...


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``sweep`` subcommand on the ``irb140-fast`` parser."""
    s = sub.add_parser("sweep", help="many runs of one scenario case with varied parameters "
                                     "(threads, processes or a Dask cluster)")
    s.add_argument("config", type=Path, help="sweep configuration (TOML)")
    s.add_argument("--out", type=Path, required=True, help="output and checkpoint directory")
    where = s.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="threads on this machine (default: cores)")
    where.add_argument("--processes", type=int, metavar="N",
                       help="N processes on this machine instead of threads")
    where.add_argument("--scheduler", help="address of a running dask.distributed scheduler")
    where.add_argument("--local-cluster", type=int, metavar="N",
                       help="start a local Dask cluster of N worker processes")
    s.add_argument("--resume", action="store_true", help="run only runs not checkpointed yet")
    s.add_argument("--dpi", type=int, default=80, help="figure resolution")
    s.add_argument("--no-figures", action="store_true", help="skip the figures (matplotlib)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    return s


class _Bar:
    """One line on stderr: runs done / total, rate, time left."""

    def __init__(self, enabled: bool) -> None:
        self.enabled, self.start = enabled, time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        width = 30
        fill = int(width * done / max(total, 1))
        rate = done / elapsed if elapsed > 0 else 0.0
        left = (total - done) / rate if rate > 0 else float("nan")
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{total} runs "
                         f"{rate:6.1f}/s, {left:5.0f} s left ")
        sys.stderr.flush()
        if done >= total:
            sys.stderr.write("\n")


def _executor(args: argparse.Namespace) -> tuple[Where, Closable | None]:
    """(executor, resource to close) from the command-line choice."""
    if args.scheduler or args.local_cluster:
        from distributed import Client, LocalCluster

        if args.scheduler:
            client = Client(args.scheduler)
            return client, client
        if args.local_cluster < 1:
            raise ValueError(f"--local-cluster: expected N >= 1 workers, got {args.local_cluster}")
        cluster = LocalCluster(n_workers=args.local_cluster, threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
        return client, _Closing(client, cluster)
    if args.processes is not None:
        return "processes", None
    return "threads", None


class _Closing:
    """Closes a client, then its cluster."""

    def __init__(self, *things: Closable) -> None:
        self.things = things

    def close(self) -> None:
        for thing in self.things:
            thing.close()


def main(args: argparse.Namespace) -> int:
    """Run the ``sweep`` subcommand; 0 once every run has a row (whatever its status)."""
    try:
        from .driver import run
        from .figures import write_figures
        from .summary import write_summary
    except ImportError as exc:
        raise ValueError(f"sweep: needs the `sweep` extra (pip install 'irb140-fast[sweep]'): "
                         f"{exc}") from None

    sweep = Sweep.from_toml(args.config)
    workers = args.workers if args.workers is not None else args.processes
    executor, closing = _executor(args)
    start = time.perf_counter()
    try:
        table = run(sweep, executor=executor, workers=workers, out=args.out,
                    resume=args.resume, progress=_Bar(not args.quiet))
    finally:
        if closing is not None:
            closing.close()
    paths = [args.out / "runs.parquet", write_summary(table, sweep, args.out)]
    if not args.no_figures:
        paths += write_figures(table, sweep, args.out, dpi=args.dpi)
    counts = table["status"].value_counts().to_dict()
    print(f"{len(table)} runs in {time.perf_counter() - start:.2f} s "
          f"({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))}); "
          + ", ".join(str(p) for p in paths))
    return 0
