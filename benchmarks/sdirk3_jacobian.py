"""SDIRK3's Newton solves on the study's runs: analytic closed-loop Jacobian against finite
differences, and this build's Newton policy against another build's (issue 12).

The study's SDIRK3 runs (PD/PID on the IRB 140 at 1 ms), each run with jacobian="analytic"
and jacobian="fd" interleaved, ``--repeat`` times; prints CPU and wall time per run (best
of the repeats), the ratio, the Jacobian and Newton counts (per 1 ms step), and the largest
difference of q between the two runs. With ``--baseline PYTHON`` (the interpreter of
another build, e.g. main's venv before the policy change) every repeat also runs the
analytic case in that interpreter, interleaved with this one, and a second table compares
the two builds: CPU per run, speed-up, counts, and max |Δq| between them.
Usage: python benchmarks/sdirk3_jacobian.py [--repeat 3] [--baseline /work/main/.venv/bin/python]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

import irb140_fast as irb
from irb140_fast.sim.scenarios import Case
from irb140_fast.sim.scenarios.paper import setpoint_pd_vs_flat, tracking_pid_vs_flat


def _cases() -> list[tuple[str, Case]]:
    robot = irb.IRB140()
    return [(sc.name, c) for sc in (setpoint_pd_vs_flat(robot), tracking_pid_vs_flat(robot))
            for c in sc.cases if c.defaults.get("integrator") == "sdirk3"]


def _timed(case: Case, jacobian: str) -> tuple[float, float, irb.SimResult]:
    c0, w0 = time.process_time(), time.perf_counter()
    res = case.run(jacobian=jacobian)
    return time.process_time() - c0, time.perf_counter() - w0, res


def _child(index: int) -> None:
    """One analytic run of case ``index`` in this interpreter, as JSON on stdout."""
    _, case = _cases()[index]
    cpu, wall, res = _timed(case, "analytic")
    print(json.dumps({"cpu": cpu, "wall": wall, "status": res.status, "q": res.q.tolist(),
                      "jacobians": res.notes["jacobians"],
                      "newton_iterations": res.notes["newton_iterations"]}))


def _baseline(python: str, index: int) -> dict:
    out = subprocess.run([python, __file__, "--child", str(index)], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _per_step(res_steps: int, count: int) -> str:
    return f"{count} ({count / res_steps:.3g}/step)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", help="python of another build to compare the policy with")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        _child(args.child)
        return
    rows, base_rows = [], []
    for index, (scen, case) in enumerate(_cases()):
        cpu_best = {"fd": np.inf, "analytic": np.inf, "baseline": np.inf}
        wall_best = dict(cpu_best)
        runs: dict[str, irb.SimResult] = {}
        base: dict = {}
        for _ in range(args.repeat):
            if args.baseline:
                base = _baseline(args.baseline, index)
                cpu_best["baseline"] = min(cpu_best["baseline"], base["cpu"])
                wall_best["baseline"] = min(wall_best["baseline"], base["wall"])
            for jac in ("fd", "analytic"):
                cpu, wall, runs[jac] = _timed(case, jac)
                cpu_best[jac] = min(cpu_best[jac], cpu)
                wall_best[jac] = min(wall_best[jac], wall)
        fd, an = runs["fd"], runs["analytic"]
        steps = len(an.t) - 1
        dq = float(np.max(np.abs(fd.q - an.q))) if fd.q.shape == an.q.shape else float("nan")
        rows.append(f"| {scen} | {case.label} | {an.status} (fd: {fd.status}) "
                    f"| {cpu_best['fd']:.3f} | {cpu_best['analytic']:.3f} "
                    f"| {cpu_best['analytic'] / cpu_best['fd']:.2f} | {wall_best['fd']:.3f} "
                    f"| {wall_best['analytic']:.3f} "
                    f"| {_per_step(steps, an.notes['jacobians'])} "
                    f"| {_per_step(steps, an.notes['newton_iterations'])} | {dq:.1e} |")
        if base:
            bq = np.asarray(base["q"])
            dqb = float(np.max(np.abs(bq - an.q))) if bq.shape == an.q.shape else float("nan")
            base_rows.append(
                f"| {scen} | {case.label} | {an.status} (baseline: {base['status']}) "
                f"| {cpu_best['baseline']:.4f} | {cpu_best['analytic']:.4f} "
                f"| {cpu_best['baseline'] / cpu_best['analytic']:.2f}× "
                f"| {_per_step(steps, base['jacobians'])} "
                f"| {_per_step(steps, an.notes['jacobians'])} "
                f"| {_per_step(steps, base['newton_iterations'])} "
                f"| {_per_step(steps, an.notes['newton_iterations'])} | {dqb:.1e} |")
    print("| scenario | case | status | CPU fd s | CPU analytic s | ratio | wall fd s "
          "| wall analytic s | Jacobians | Newton its | max |Δq| rad |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    if base_rows:
        print(f"\nanalytic Jacobian, this build against {args.baseline} (interleaved):\n")
        print("| scenario | case | status | CPU baseline s | CPU this s | speed-up "
              "| Jacobians baseline | Jacobians this | Newton its baseline | Newton its this "
              "| max |Δq| rad |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        print("\n".join(base_rows))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
