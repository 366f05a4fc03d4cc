"""Sweep benchmark: thousands of the paper's 5 s tracking runs (flat, 1 kHz ZOH, RK4).

    python -m irb140_fast.benchmarks.sweep [--runs 10000] [--subset 2000] [--json FILE]
    irb140-bench --sweep

Measures, on this machine:
- the whole sweep (``--runs``) on threads with every core: wall time, runs/s;
- 1 versus 2 worker threads on ``--subset`` runs: the speed-up;
- a 2-worker Dask ``LocalCluster`` (processes) against 2 threads on the subset (cluster
  start-up timed apart);
- the overhead beyond the simulations: a 1-thread sweep of the subset against a plain loop
  of ``irb.simulate`` on the same set-ups (same values, same order);
- memory: the resident set after sweeps of ``--subset`` and ``--runs`` runs without traces
  (flat in the number of runs: only the rows are kept).
The load average is recorded with every figure: the machine is shared.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import irb140_fast as irb

CASE = "flat, 1 kHz zero-order hold"


def make_sweep(runs: int) -> object:
    """Gains and initial offsets vary (no plant change: nothing compiles)."""
    S = irb.sweep
    return S.Sweep(scenario="tracking-pid-vs-flat", case=CASE, runs=runs, seed=0,
                   vary={"k1": S.log_uniform(100.0, 800.0), "q0_offset": S.normal(0.0, 1e-3)})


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


def timed_sweep(sweep: object, **kw: object) -> tuple[float, object, float]:
    """(wall s, table, CPU s of this process: every thread, not other processes)."""
    cpu, start = time.process_time(), time.perf_counter()
    table = irb.sweep.run(sweep, **kw)
    return time.perf_counter() - start, table, time.process_time() - cpu


def plain_loop(runs: int) -> tuple[float, float]:
    """The same runs as ``make_sweep(runs)`` by hand: irb.simulate in a Python loop."""
    robot, traj = irb.IRB140(), irb.paper_trajectory()
    plan = irb.sweep.Plan(make_sweep(runs))
    values = [plan.run_values(i) for i in range(runs)]  # drawn before timing, as a user would
    base = irb.sim.flat_feedback()
    q_start = traj(traj.t_start)
    cpu, start = time.process_time(), time.perf_counter()
    for v in values:
        ctrl = dataclasses.replace(base, k1=v["k1"])
        irb.simulate(robot, traj, ctrl, control="zoh", control_rate=1000.0,
                     q0=q_start + v["q0_offset"])
    return time.perf_counter() - start, time.process_time() - cpu


def local_cluster(subset: int) -> dict:
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        return {"skipped": f"needs dask.distributed: {exc}"}
    start = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.wait_for_workers(2)
        startup = time.perf_counter() - start
        irb.sweep.run(make_sweep(8), executor=client)  # workers import and build once
        wall, table, _ = timed_sweep(make_sweep(subset), executor=client)
    return {"startup_s": startup, "wall_s": wall, "runs": len(table), "load": load()}


def measure(runs: int, subset: int, progress: bool) -> dict:
    say = (lambda m: print(m, file=sys.stderr, flush=True)) if progress else (lambda m: None)
    out: dict = {"runs": runs, "subset": subset, "cores": os.cpu_count(),
                 "case": f"tracking-pid-vs-flat / {CASE} (5 s, RK4, 1 ms)"}
    irb.sweep.run(make_sweep(8), workers=1)  # imports (pandas, scipy) outside the timings
    rss0 = rss_mb()
    say(f"plain loop of irb.simulate, {subset} runs")
    out["plain_loop_s"], loop_cpu = plain_loop(subset)
    say(f"sweep, 1 thread, {subset} runs")
    one, _, one_cpu = timed_sweep(make_sweep(subset), workers=1)
    rss_subset = rss_mb()
    say(f"sweep, 2 threads, {subset} runs")
    two, _, _ = timed_sweep(make_sweep(subset), workers=2)
    out["subset_1_thread_s"], out["subset_2_threads_s"] = one, two
    out["speedup_1_to_2"] = one / two
    out["overhead_beyond_simulations"] = one / out["plain_loop_s"] - 1.0
    # CPU time is what other processes on a shared machine disturb least
    out["plain_loop_cpu_s"], out["subset_1_thread_cpu_s"] = loop_cpu, one_cpu
    out["overhead_beyond_simulations_cpu"] = one_cpu / loop_cpu - 1.0
    say(f"sweep, threads on every core, {runs} runs")
    wall, table, _ = timed_sweep(make_sweep(runs))
    out["full_threads_s"], out["full_runs_per_s"] = wall, runs / wall
    out["full_statuses"] = table["status"].value_counts().to_dict()
    out["full_simulation_s"] = float(table["wall_time_s"].sum())
    out["rss_mb"] = {"before": rss0, f"after_{subset}": rss_subset,
                     f"after_{runs}": rss_mb()}  # before the cluster stage imports dask
    say(f"sweep, 2-worker LocalCluster, {subset} runs")
    out["local_cluster"] = local_cluster(subset)
    if "wall_s" in out["local_cluster"]:
        out["cluster_over_threads"] = out["local_cluster"]["wall_s"] / two
    out["load_average_at_end"] = load()
    return out


def report(r: dict) -> str:
    lc = r["local_cluster"]
    lines = [
        f"Sweep benchmark: {r['case']}, {r['cores']} cores",
        f"  {r['runs']} runs, threads on every core: {r['full_threads_s']:.1f} s "
        f"({r['full_runs_per_s']:.0f} runs/s; statuses {r['full_statuses']})",
        f"  {r['subset']} runs: 1 thread {r['subset_1_thread_s']:.1f} s, 2 threads "
        f"{r['subset_2_threads_s']:.1f} s: speed-up {r['speedup_1_to_2']:.2f}x",
        f"  overhead beyond the simulations (1-thread sweep vs a loop of irb.simulate, "
        f"{r['plain_loop_s']:.1f} s): {r['overhead_beyond_simulations']:+.1%} wall, "
        f"{r['overhead_beyond_simulations_cpu']:+.1%} CPU time",
    ]
    if "wall_s" in lc:
        lines.append(f"  2-worker LocalCluster: {lc['wall_s']:.1f} s "
                     f"({r['cluster_over_threads']:.2f}x 2 threads; start-up "
                     f"{lc['startup_s']:.1f} s apart)")
    else:
        lines.append(f"  LocalCluster: {lc['skipped']}")
    mem = ", ".join(f"{k} {v:.0f} MB" for k, v in r["rss_mb"].items())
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
