"""Sweep benchmark: thousands of the paper's 5 s tracking runs (flat, 1 kHz ZOH, RK4).

    python -m irb140_fast.benchmarks.sweep [--runs 10000] [--subset 2000] [--json FILE]
    irb140-bench --sweep [same options]

About 2 minutes on 2 free cores with the defaults. Prints one table of the issue's five
figures against their targets, with the CPU time per run (wall time is what a user waits,
CPU time what other processes on a shared machine disturb least):

1. ``--runs`` runs on 2 threads: wall time (target ≤ 40 s for 10,000 runs);
2. the speed-up from 1 to 2 threads on ``--subset`` runs (target ≥ 1.8×), the two sweeps
   interleaved in ``--rounds`` rounds so a change of load hits both; the figure is the
   median of the per-round ratios (the summed ratio beside it);
3. a 2-worker Dask ``LocalCluster`` (processes) against 2 threads on ``--subset`` runs
   (target ≤ 1.2×; cluster start-up timed apart);
4. the sweep's overhead beyond the simulations (target ≤ 10 %): CPU per run of a 1-thread
   sweep against ``irb.sim.simulate_many`` on the same set-ups and values with the sweep's
   options (``record=False``): the same simulations as the sweep runs them, in lockstep
   groups; interleaved in rounds with a plain loop of ``irb.simulate`` (one run at a time,
   for scale);
5. memory: the resident set after ``--subset`` and after ``--runs`` runs without traces
   (flat in the number of runs: only the rows are kept).
The load average is recorded with every stage and printed with the table.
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

import numpy as np

import irb140_fast as irb
from irb140_fast import sweep as sw
from irb140_fast.sweep.executors import Where

CASE = "flat, 1 kHz zero-order hold"
TARGETS = {"wall_10k_s": 40.0, "speedup": 1.8, "cluster_ratio": 1.2, "overhead": 0.10}


def make_sweep(runs: int, first: int = 0) -> sw.Sweep:
    """Gains and initial offsets vary (no plant change: nothing compiles). ``first``: a
    different seed, so interleaved rounds do not repeat the same runs."""
    return sw.Sweep(scenario="tracking-pid-vs-flat", case=CASE, runs=runs, seed=first,
                    vary={"k1": sw.log_uniform(100.0, 800.0),
                          "q0_offset": sw.normal(0.0, 1e-3)})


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


def load() -> float:
    """The 1-minute load average."""
    return round(os.getloadavg()[0], 2)


def timed_sweep(sweep: sw.Sweep, executor: Where = "threads",
                workers: int | None = None) -> dict[str, Any]:
    """Wall and CPU time (this process, every thread) of one sweep."""
    load0 = load()
    cpu, start = time.process_time(), time.perf_counter()
    table = sw.run(sweep, executor=executor, workers=workers)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return {"wall_s": wall, "cpu_s": cpu, "runs": len(table),
            "statuses": table["status"].value_counts().to_dict(), "load": [load0, load()]}


def plain_calls(runs: int, seed: int = 0, record: bool = False) -> list[dict[str, Any]]:
    """The runs of ``make_sweep(runs, seed)`` by hand: ``irb.simulate`` keyword arguments,
    with the scenario case's options (``record``: keep the arrays, irb.simulate's default)."""
    robot, traj = irb.IRB140(), irb.paper_trajectory()
    plan = sw.Plan(make_sweep(runs, seed))
    base = irb.sim.flat_feedback()
    q_start = traj(traj.t_start)
    calls = []
    for i in range(runs):
        v = plan.run_values(i)
        k1, offset = v["k1"], v["q0_offset"]
        assert isinstance(k1, float) and isinstance(offset, float)
        calls.append(dict(robot=robot, trajectory=traj,
                          controller=dataclasses.replace(base, k1=k1), control="zoh",
                          control_rate=1000.0, q0=q_start + offset, record=record))
    return calls


def plain_loop(runs: int, seed: int = 0, record: bool = False,
               many: bool = False) -> dict[str, Any]:
    """``plain_calls`` (drawn before timing, as a user would) run by ``irb.simulate`` in a
    Python loop, or (``many``) by one ``irb.sim.simulate_many``."""
    calls = plain_calls(runs, seed, record)
    load0 = load()
    cpu, start = time.process_time(), time.perf_counter()
    if many:
        irb.sim.simulate_many(calls)
    else:
        for c in calls:
            irb.simulate(**c)
    return {"wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu,
            "runs": runs, "load": [load0, load()]}


def interleaved(rounds: int, runs: int,
                stages: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each stage (name → function of (runs, seed) giving a timed_sweep-like dict) run
    ``rounds`` times in turn on ``runs // rounds`` runs; wall, CPU and runs summed."""
    per = max(1, runs // rounds)
    out: dict[str, dict[str, Any]] = {k: {"wall_s": 0.0, "cpu_s": 0.0, "runs": 0, "load": [],
                                          "rounds_wall_s": [], "rounds_cpu_s": []}
                                      for k in stages}
    for r in range(rounds):
        for name, fn in stages.items():
            res = fn(per, r + 1)
            acc = out[name]
            acc["wall_s"] += res["wall_s"]
            acc["cpu_s"] += res["cpu_s"]
            acc["runs"] += res["runs"]
            acc["load"] += res["load"]
            acc["rounds_wall_s"].append(res["wall_s"])
            acc["rounds_cpu_s"].append(res["cpu_s"])
    return out


def round_ratio(r: dict[str, Any], num: str, den: str, what: str = "cpu_s") -> float:
    """Median over the interleaved rounds of stage ``num``'s time over stage ``den``'s in the
    same round: a burst of load on this shared machine spoils one round, not the figure."""
    a, b = r[num][f"rounds_{what}"], r[den][f"rounds_{what}"]
    return float(np.median([x / y for x, y in zip(a, b)]))


def local_cluster(subset: int) -> dict[str, Any]:
    """2 worker processes, 1 thread each, against which ``subset`` runs are timed."""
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
        out = timed_sweep(make_sweep(subset, 100), executor=client)
        after = client.run(time.process_time)
    out["workers_cpu_s"] = sum(after[w] - before[w] for w in after)
    out["startup_s"] = startup
    return out


def measure(runs: int, subset: int, rounds: int, cluster: bool,
            progress: bool) -> dict[str, Any]:
    """Every stage; each stage's figures go to stderr as it ends (with ``progress``), so a
    stopped run still reports them."""
    def say(message: str) -> None:
        if progress:
            print(message, file=sys.stderr, flush=True)

    def stage(key: str, result: dict[str, Any]) -> dict[str, Any]:
        result["rss_mb_after"] = rss_mb()
        out[key] = result
        say(json.dumps({key: result}, default=float))
        return result

    out: dict[str, Any] = {"runs": runs, "subset": subset, "rounds": rounds,
                           "cores": os.cpu_count(),
                           "case": f"tracking-pid-vs-flat / {CASE} (5 s, RK4, 1 ms)",
                           "load_at_start": load()}
    sw.run(make_sweep(8), workers=1)  # imports (pandas, scipy) outside the timings
    plain_loop(4)
    out["rss_mb_before"] = rss_mb()
    say(f"1/5 sweep, 2 threads, {subset} runs (memory reference)")
    stage("memory_subset", timed_sweep(make_sweep(subset, 200), workers=2))
    say(f"2/5 sweep, 2 threads, {runs} runs")
    stage("threads_2_all", timed_sweep(make_sweep(runs), workers=2))
    say(f"3/5 speed-up: 1 and 2 threads interleaved, {subset} runs each")
    for k, v in interleaved(rounds, subset, {
            "threads_1": lambda r, s: timed_sweep(make_sweep(r, 1000 + s), workers=1),
            "threads_2": lambda r, s: timed_sweep(make_sweep(r, 1000 + s), workers=2)}).items():
        stage(k, v)
    say(f"4/5 overhead: 1-thread sweep, simulate_many and plain loops interleaved, {subset} "
        "runs each")
    for k, v in interleaved(rounds, subset, {
            "sweep_1": lambda r, s: timed_sweep(make_sweep(r, 2000 + s), workers=1),
            "plain_many": lambda r, s: plain_loop(r, 2000 + s, many=True),
            "plain_loop": lambda r, s: plain_loop(r, 2000 + s),
            "plain_loop_recorded": lambda r, s: plain_loop(r, 2000 + s, record=True)}).items():
        stage(k, v)
    if cluster:
        say(f"5/5 2-worker LocalCluster, {subset} runs")
        stage("local_cluster", local_cluster(subset))
    out["load_at_end"] = load()
    return figures(out)


def figures(r: dict[str, Any]) -> dict[str, Any]:
    """The five figures (ratios of stages measured back to back) into ``r``."""
    def per_run(key: str, what: str = "cpu_s") -> float:
        return r[key][what] / r[key]["runs"]

    r["cpu_ms_per_run"] = {k: 1e3 * per_run(k) for k in
                           ("threads_2_all", "threads_1", "sweep_1", "plain_many",
                            "plain_loop", "plain_loop_recorded")}
    r["wall_all_s"] = r["threads_2_all"]["wall_s"]
    r["speedup_1_to_2"] = round_ratio(r, "threads_1", "threads_2", "wall_s")
    r["overhead_cpu"] = round_ratio(r, "sweep_1", "plain_many") - 1.0
    r["overhead_wall"] = round_ratio(r, "sweep_1", "plain_many", "wall_s") - 1.0
    r["sweep_over_simulate_loop"] = round_ratio(r, "sweep_1", "plain_loop")
    r["speedup_1_to_2_summed"] = per_run("threads_1", "wall_s") / per_run("threads_2", "wall_s")
    r["overhead_cpu_summed"] = per_run("sweep_1") / per_run("plain_many") - 1.0
    lc = r.get("local_cluster", {})
    if "wall_s" in lc:
        r["cluster_over_threads"] = lc["wall_s"] / r["threads_2"]["wall_s"] \
            * r["threads_2"]["runs"] / lc["runs"]
    r["rss_growth_mb"] = r["threads_2_all"]["rss_mb_after"] - r["memory_subset"]["rss_mb_after"]
    return r


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def report(r: dict[str, Any]) -> str:
    """The table: figure, measured, target, verdict; then CPU per run and the loads."""
    n, sub = r["runs"], r["subset"]
    cpu = r["cpu_ms_per_run"]
    rows = [(f"{n} runs, 2 threads (wall)", f"{r['wall_all_s']:.1f} s "
             f"({n / r['wall_all_s']:.0f} runs/s)",
             f"<= {TARGETS['wall_10k_s'] * n / 10_000:.0f} s",
             _verdict(r["wall_all_s"] <= TARGETS["wall_10k_s"] * n / 10_000)),
            (f"speed-up 1 -> 2 threads ({sub} runs)", f"{r['speedup_1_to_2']:.2f}x "
             f"(median of {r['rounds']} rounds; summed {r['speedup_1_to_2_summed']:.2f}x)",
             f">= {TARGETS['speedup']}x", _verdict(r["speedup_1_to_2"] >= TARGETS["speedup"]))]
    if "cluster_over_threads" in r:
        lc = r["local_cluster"]
        rows.append((f"LocalCluster(2) / 2 threads ({sub} runs)",
                     f"{r['cluster_over_threads']:.2f}x (start-up {lc['startup_s']:.1f} s apart)",
                     f"<= {TARGETS['cluster_ratio']}x",
                     _verdict(r["cluster_over_threads"] <= TARGETS["cluster_ratio"])))
    else:
        rows.append(("LocalCluster(2) / 2 threads", r.get("local_cluster", {}).get(
            "skipped", "not run (--no-cluster)"), f"<= {TARGETS['cluster_ratio']}x", "-"))
    rows += [("sweep overhead beyond simulate_many", f"{r['overhead_cpu']:+.1%} CPU, "
              f"{r['overhead_wall']:+.1%} wall (median; summed {r['overhead_cpu_summed']:+.1%})",
              f"<= {TARGETS['overhead']:.0%}",
              _verdict(r["overhead_cpu"] <= TARGETS["overhead"])),
             (f"memory after {sub} -> {n} runs", f"{r['memory_subset']['rss_mb_after']:.0f} -> "
              f"{r['threads_2_all']['rss_mb_after']:.0f} MB ({r['rss_growth_mb']:+.0f} MB)",
              "flat", "-")]
    w = [max(len(row[i]) for row in rows + [("figure", "measured", "target", "")])
         for i in range(4)]
    line = "| " + " | ".join(f"{{:<{x}}}" for x in w) + " |"
    out = [f"Sweep benchmark: {r['case']}; {r['cores']} cores; load average {r['load_at_start']}"
           f" at the start, {r['load_at_end']} at the end",
           line.format("figure", "measured", "target", "verdict"),
           "|" + "|".join("-" * (x + 2) for x in w) + "|"]
    out += [line.format(*row) for row in rows]
    out.append("CPU per run (ms): " + ", ".join([
        f"sweep 2 threads {cpu['threads_2_all']:.2f}", f"sweep 1 thread {cpu['sweep_1']:.2f}",
        f"simulate_many {cpu['plain_many']:.2f}",
        f"irb.simulate loop {cpu['plain_loop']:.2f} (record=False, as the sweep) / "
        f"{cpu['plain_loop_recorded']:.2f} (recorded)"]))
    out.append(f"1-thread sweep / irb.simulate loop (CPU per run): "
               f"{r['sweep_over_simulate_loop']:.2f}x")
    loads = {k: r[k]["load"] for k in ("threads_2_all", "threads_1", "sweep_1") if k in r}
    out.append(f"load averages per stage: {json.dumps(loads)}")
    out.append(f"statuses of the {n} runs: {r['threads_2_all']['statuses']}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="irb140-bench --sweep", description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000, help="runs of the whole sweep")
    ap.add_argument("--subset", type=int, default=2000,
                    help="runs of the speed-up, cluster and overhead comparisons")
    ap.add_argument("--rounds", type=int, default=8,
                    help="interleaved rounds of the speed-up and overhead comparisons")
    ap.add_argument("--no-cluster", action="store_true", help="skip the LocalCluster stage")
    ap.add_argument("--json", type=Path, help="write the figures here as JSON")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if args.runs < 1 or args.subset < 1 or args.rounds < 1:
        ap.error("--runs, --subset and --rounds: expected integers >= 1")
    result = measure(args.runs, args.subset, args.rounds, not args.no_cluster,
                     not args.no_progress)
    print(report(result))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1, default=_json))
    return 0


def _json(x: object) -> object:
    return x.item() if isinstance(x, np.generic) else str(x)


if __name__ == "__main__":
    sys.exit(main())
