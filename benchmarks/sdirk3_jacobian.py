"""SDIRK3 with the analytic closed-loop Newton matrix against finite differences (issue 12).

The study's SDIRK3 runs (PD/PID on the IRB 140 at 1 ms), each run with jacobian="analytic"
and jacobian="fd" interleaved, ``--repeat`` times; prints CPU and wall time per run (best
of the repeats), the ratio, the Jacobian and Newton counts, and the largest difference of q
between the two runs. Usage: python benchmarks/sdirk3_jacobian.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import irb140_fast as irb
from irb140_fast.sim.scenarios.paper import setpoint_pd_vs_flat, tracking_pid_vs_flat


def _timed(case, jacobian: str) -> tuple[float, float, irb.SimResult]:
    c0, w0 = time.process_time(), time.perf_counter()
    res = case.run(jacobian=jacobian)
    return time.process_time() - c0, time.perf_counter() - w0, res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = irb.IRB140()
    cases = [(sc.name, c) for sc in (setpoint_pd_vs_flat(robot), tracking_pid_vs_flat(robot))
             for c in sc.cases if c.defaults.get("integrator") == "sdirk3"]
    print("| scenario | case | status | CPU fd s | CPU analytic s | ratio | wall fd s "
          "| wall analytic s | Jacobians | Newton its | max |Δq| rad |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for scen, case in cases:
        cpu_best = {"fd": np.inf, "analytic": np.inf}
        wall_best = dict(cpu_best)
        runs: dict[str, irb.SimResult] = {}
        for _ in range(args.repeat):
            for jac in ("fd", "analytic"):
                cpu, wall, runs[jac] = _timed(case, jac)
                cpu_best[jac] = min(cpu_best[jac], cpu)
                wall_best[jac] = min(wall_best[jac], wall)
        fd, an = runs["fd"], runs["analytic"]
        best = {k: (cpu_best[k], wall_best[k]) for k in cpu_best}
        dq = float(np.max(np.abs(fd.q - an.q))) if fd.q.shape == an.q.shape else float("nan")
        print(f"| {scen} | {case.label} | {an.status} (fd: {fd.status}) | {best['fd'][0]:.3f} "
              f"| {best['analytic'][0]:.3f} | {best['analytic'][0] / best['fd'][0]:.2f} "
              f"| {best['fd'][1]:.3f} | {best['analytic'][1]:.3f} "
              f"| {an.notes['jacobians']} | {an.notes['newton_iterations']} | {dq:.1e} |")


if __name__ == "__main__":
    main()
