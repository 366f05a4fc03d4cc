"""Sweep benchmark: thousands of the paper's 5 s tracking runs (flat, 1 kHz ZOH, RK4).

    python -m irb140_fast.benchmarks.sweep [--runs 10000] [--subset 2000] [--json FILE]
    irb140-bench --sweep

Measures, on this machine, wall time AND CPU time (the machine may be shared: CPU time is
what other processes disturb least, wall time what a user waits):
- ``--runs`` runs on 1 worker thread and on 2: wall, CPU, runs/s, the speed-up;
- the overhead beyond the simulations: a plain loop of ``irb.simulate`` on ``--subset`` of
  the same set-ups (same values, same order) against the 1-thread sweep, per run;
- a 2-worker Dask ``LocalCluster`` (processes) against 2 threads on ``--subset`` runs
  (cluster start-up timed apart; CPU time summed over the worker processes);
- memory: the resident set after sweeps of ``--subset`` and ``--runs`` runs without traces
  (flat in the number of runs: only the rows are kept).
The load average is recorded with every stage.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import irb140_fast as irb
from irb140_fast import sweep as sw
from irb140_fast.sweep.executors import Where

CASE = "flat, 1 kHz zero-order hold"


def make_sweep(runs: int) -> sw.Sweep:
    """Gains and initial offsets vary (no plant change: nothing compiles)."""
    return sw.Sweep(scenario="tracking-pid-vs-flat", case=CASE, runs=runs, seed=0,
                   vary={"k1": sw.log_uniform(100.0, 800.0), "q0_offset": sw.normal(0.0, 1e-3)})


def rss_mb() -> float:
    """Current resident set size, MB (Linux /proc; else the peak from getrusage)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def timed_sweep(sweep: sw.Sweep, executor: Where = "threads",
                workers: int | None = None) -> dict[str, Any]:
    """Wall and CPU time (this process, every thread) of one sweep, with the table."""
    load0 = load()
    cpu, start = time.process_time(), time.perf_counter()
    table = sw.run(sweep, executor=executor, workers=workers)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return {"wall_s": wall, "cpu_s": cpu, "runs": len(table), "runs_per_s": len(table) / wall,
            "statuses": table["status"].value_counts().to_dict(),
            "simulation_s": float(table["wall_time_s"].sum()), "load": [load0, load()]}


def plain_loop(runs: int) -> dict[str, Any]:
    """The same runs as ``make_sweep(runs)`` by hand: irb.simulate in a Python loop."""
    robot, traj = irb.IRB140(), irb.paper_trajectory()
    plan = sw.Plan(make_sweep(runs))
    values = [plan.run_values(i) for i in range(runs)]  # drawn before timing, as a user would
    base = irb.sim.flat_feedback()
    q_start = traj(traj.t_start)
    load0 = load()
    cpu, start = time.process_time(), time.perf_counter()
    for v in values:
        k1, offset = v["k1"], v["q0_offset"]
        assert isinstance(k1, float) and isinstance(offset, float)
        irb.simulate(robot, traj, dataclasses.replace(base, k1=k1), control="zoh",
                     control_rate=1000.0, q0=q_start + offset)
    return {"wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu,
            "runs": runs, "load": [load0, load()]}


def local_cluster(subset: int) -> dict[str, Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        return {"skipped": f"needs dask.distributed: {exc}"}
    start = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.wait_for_workers(2)
        startup = time.perf_counter() - start
        sw.run(make_sweep(8), executor=client)  # workers import and build once
        before = client.run(time.process_time)
        out = timed_sweep(make_sweep(subset), executor=client)
        after = client.run(time.process_time)
    out["workers_cpu_s"] = sum(after[w] - before[w] for w in after)
    out["startup_s"] = startup
    return out


def measure(runs: int, subset: int, progress: bool) -> dict[str, Any]:
    """Every stage, the 1- and 2-thread sweeps of ``runs`` first; each stage's figures go
    to stderr as it ends (with ``progress``), so a stopped run still reports them."""
    def say(message: str) -> None:
        if progress:
            print(message, file=sys.stderr, flush=True)

    def stage(key: str, result: dict[str, Any]) -> dict[str, Any]:
        result["rss_mb_after"] = rss_mb()  # flat in the number of runs: rows only kept
        out[key] = result
        say(json.dumps({key: result}, default=float))
        return result

    out: dict[str, Any] = {"runs": runs, "subset": subset, "cores": os.cpu_count(),
                           "case": f"tracking-pid-vs-flat / {CASE} (5 s, RK4, 1 ms)",
                           "load_at_start": load()}
    sw.run(make_sweep(8), workers=1)  # imports (pandas, scipy) outside the timings
    out["rss_mb_before"] = rss_mb()
    say(f"sweep, 1 thread, {runs} runs")
    one = stage("threads_1", timed_sweep(make_sweep(runs), workers=1))
    say(f"sweep, 2 threads, {runs} runs")
    two = stage("threads_2", timed_sweep(make_sweep(runs), workers=2))
    out["speedup_1_to_2"] = one["wall_s"] / two["wall_s"]
    say(f"plain loop of irb.simulate, {subset} runs")
    loop = stage("plain_loop", plain_loop(subset))
    say(f"sweep, 2 threads, {subset} runs")
    sub = stage("subset_2_threads", timed_sweep(make_sweep(subset), workers=2))
    # per run: what the sweep adds to each simulation (chunking, rows, the table)
    out["overhead_beyond_simulations_cpu"] = ((one["cpu_s"] / one["runs"])
                                              / (loop["cpu_s"] / loop["runs"]) - 1.0)
    out["overhead_beyond_simulations_wall"] = ((one["wall_s"] / one["runs"])
                                               / (loop["wall_s"] / loop["runs"]) - 1.0)
    say(f"sweep, 2-worker LocalCluster, {subset} runs")
    lc = stage("local_cluster", local_cluster(subset))
    if "wall_s" in lc:
        out["cluster_over_threads"] = lc["wall_s"] / sub["wall_s"]
    out["load_average_at_end"] = load()
    return out


def _stage(name: str, r: dict[str, Any]) -> str:
    return (f"  {name}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU "
            f"({r['runs']} runs, {r['runs'] / r['wall_s']:.0f} runs/s; load {r['load'][0]} → "
            f"{r['load'][1]})")


def report(r: dict[str, Any]) -> str:
    lc = r["local_cluster"]
    lines = [f"Sweep benchmark: {r['case']}, {r['cores']} cores, load average at the start "
             f"{r['load_at_start']}",
             _stage("1 thread", r["threads_1"]), _stage("2 threads", r["threads_2"]),
             f"  speed-up 1 → 2 threads: {r['speedup_1_to_2']:.2f}x (wall); statuses "
             f"{r['threads_2']['statuses']}",
             _stage("plain loop of irb.simulate", r["plain_loop"]),
             f"  overhead beyond the simulations (1-thread sweep vs the plain loop, per run): "
             f"{r['overhead_beyond_simulations_cpu']:+.1%} CPU, "
             f"{r['overhead_beyond_simulations_wall']:+.1%} wall",
             _stage("2 threads (cluster comparison)", r["subset_2_threads"])]
    if "wall_s" in lc:
        lines += [_stage("2-worker LocalCluster", lc)
                  + f", {lc['workers_cpu_s']:.1f} s CPU in the workers",
                  f"  LocalCluster / 2 threads: {r['cluster_over_threads']:.2f}x wall "
                  f"(start-up {lc['startup_s']:.1f} s apart)"]
    else:
        lines.append(f"  LocalCluster: {lc['skipped']}")
    mem = ", ".join([f"before {r['rss_mb_before']:.0f} MB"] + [
        f"after {k} {r[k]['rss_mb_after']:.0f} MB" for k in
        ("threads_1", "threads_2", "plain_loop", "subset_2_threads")])
    lines += [f"  resident memory: {mem}", f"  load average at the end: {r['load_average_at_end']}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="irb140-bench --sweep", description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000, help="runs of the whole sweep")
    ap.add_argument("--subset", type=int, default=2000,
                    help="runs of the speed-up, cluster and overhead comparisons")
    ap.add_argument("--json", type=Path, help="write the figures here as JSON")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if args.runs < 1 or args.subset < 1:
        ap.error("--runs and --subset: expected integers >= 1")
    result = measure(args.runs, args.subset, not args.no_progress)
    print(report(result))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
