"""``irb140-bench``: what the generated C buys, measured on this machine in one run.

Every path computes the same quantities on the same states: generated C in a C loop (the
extension's build, and standalone -O2/-O3 builds), the Robot API from Python (one state, and
per row of a batch), Pinocchio from Python and in C++, and the naive symbolic paths (expanded
closed forms by subs/evalf and lambdify, the recursive sympy model lambdified without CSE).
Whole scenarios: the paper's 5 s tracking run at 1 kHz with RK4. Figures are medians over
repeats after a warm-up, with the interquartile range; anything too slow to run in full is
timed on a prefix and marked extrapolated, with its basis. ``--quick`` (CI) runs in < 30 s.

    irb140-bench                       # full run (a few minutes), table on stdout, JSON in
                                       # ./benchmarks/results/ when run from a checkout
    irb140-bench --quick --json out.json
    irb140-bench --baseline pin-cpp    # ratios to Pinocchio C++ instead of the generated C
    irb140-bench --sweep [--runs N]    # the sweep benchmark instead (benchmarks/sweep.py)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from irb140_fast.codegen.spec import KERNELS

import irb140_fast as irb
from irb140_fast.kinematics.ik import ik_theta
from irb140_fast.robot import IRB140, Robot

from . import c_loop, casadi_peer, ik_rows, load, naive_stage, pinocchio, report, scenario
from . import sweep as sweep_bench
from .timing import Progress, Result, Skip, summarise, time_interleaved, time_once

KERNEL_NAMES = tuple(k.name for k in KERNELS)
STANDALONE_KERNELS = ("fk", "rnea", "mass_matrix", "forward_dynamics")  # a subset, for speed
LOAD_PROCESSES = 10  # fresh processes timed by stage_load (issue 10: median of 10)
RESULTS_DIR = Path("benchmarks") / "results"  # relative to the working directory (a checkout)


@dataclass(frozen=True)
class Config:
    quick: bool
    c_calls: int
    c_repeats: int
    py_calls: int
    py_repeats: int
    batch_rows: int
    batch_repeats: int
    loop_repeats: int
    naive: naive_stage.NaiveConfig

    @classmethod
    def make(cls, quick: bool) -> Config:
        if quick:
            return cls(True, 5000, 9, 1000, 7, 10_000, 5, 1,
                       naive_stage.NaiveConfig(True, 5, 2, 0, 0, 200))
        return cls(False, 20_000, 42, 5000, 21, 100_000, 11, 5,
                   naive_stage.NaiveConfig(False, 30, 3, 20, 1, 1000))


class Run:
    """Collects results, skips and checks while the stages run."""

    def __init__(self, robot: Robot, cfg: Config, progress: Progress) -> None:
        self.robot, self.cfg, self.progress = robot, cfg, progress
        self.results: list[Result] = []
        self.skips: list[Skip] = []
        self.checks: dict = {}
        self.extra: dict = {}
        self.states = c_loop.state_pool(robot, 256)
        self.scenario = scenario.tracking_for(robot)

    def add(self, item: Result | Skip | list) -> None:
        for x in item if isinstance(item, list) else [item]:
            if isinstance(x, Result):
                self.results.append(x)
            else:
                self.skips.append(x)


# Stages -------------------------------------------------------------------------------------


def prepare_codegen(run: Run, explicit: Path | None, work: Path) -> list[c_loop.Target]:
    """Time code generation and the C compile; standalone builds to time in the C loop."""
    run.progress.step("codegen: sympy → C for every kernel")
    robot = run.robot
    try:
        from irb140_fast.codegen.emit import write  # needs sympy (optional)
    except ImportError as exc:
        run.add(Skip("codegen", "sympy", "code generation", f"needs sympy: {exc}"))
        gen = c_loop.find_generated(robot, explicit)
    else:
        t0 = time.perf_counter()
        write(robot.chain, work / "gen", robot.prefix)
        run.add(summarise("codegen", "sympy", "python -m irb140_fast.codegen (all kernels)",
                          [time.perf_counter() - t0], 1, per="build"))
        gen = c_loop.find_generated(robot, explicit)
        if isinstance(gen, Skip):
            gen = work / "gen"  # the sources just generated
    if isinstance(gen, Skip):
        run.add(gen)
        return []
    run.extra["generated_dir"] = str(gen)
    run.extra["ops"] = json.loads((gen / "manifest.json").read_text())["kernels"]
    targets = []
    for opt in ("-O2", "-O3"):
        run.progress.step(f"C compile of the generated C, gcc {opt}")
        try:
            h, seconds = c_loop.standalone(gen, robot.prefix, opt, work)
        except c_loop.CompileError as exc:
            run.add(Skip("compile", f"gcc{opt}", "C compile", str(exc)))
            continue
        run.add(summarise("compile", f"gcc{opt}", f"gcc {opt} -c of the generated C",
                          [seconds], 1, per="build"))
        addr = int(h.ffi.cast("uintptr_t", getattr(h.lib, f"{robot.prefix}_model")()))
        targets.append(c_loop.Target(f"c{opt}", f"generated C, C loop (standalone gcc {opt})", h,
                                 addr, STANDALONE_KERNELS))
    return targets


def prepare_pinocchio(run: Run, work: Path
                      ) -> tuple[tuple | None, pinocchio.CppLoop | None]:
    """(Pinocchio loaded in Python or None, CppLoop or None); compiles the C++ loop once."""
    run.progress.step("Pinocchio: model, C++ loop (compiled once, then cached)")
    loaded = pinocchio.load(run.robot)
    if isinstance(loaded, Skip):
        for path in ("pin-python", "pin-cpp"):
            run.add(Skip("*", path, loaded.label, loaded.reason))
        return None, None
    run.checks["pinocchio_agreement"] = pinocchio.agreement(run.robot, loaded,
                                                                  run.states)
    built = pinocchio.cpp_binary(allow_compile=not run.cfg.quick)
    if isinstance(built, Skip):
        run.add(built)
        return loaded, None
    binary, compile_s = built
    if compile_s is not None:
        run.add(summarise("compile", "pin-cpp", "g++ -O3 of the Pinocchio C++ loop "
                          "(pinocchio.cpp)", [compile_s], 1, per="build"))
    scn = run.scenario
    return loaded, pinocchio.CppLoop(binary, loaded, run.robot, run.states, scn.q0,
                                           scn.dq, work)


def _casadi_targets(run: Run, work: Path) -> list[c_loop.Target]:
    """The CasADi peer (adam-robotics' C) as a target of the same interleaved loop, or []
    with its Skip recorded (not installed, not a URDF, does not compile)."""
    built = casadi_peer.build(run.robot, work)
    if isinstance(built, Skip):
        run.add(built)
        return []
    loop, fns = built
    run.checks["casadi_agreement"] = casadi_peer.agreement(run.robot, fns, run.states[:32])
    return [c_loop.Target("casadi", casadi_peer.LABEL, loop, 0, tuple(casadi_peer.KERNELS))]


def stage_c(run: Run, harness: c_loop.Harness | None, standalone: list[c_loop.Target],
            cpp: pinocchio.CppLoop | None, work: Path) -> None:
    run.progress.step("C loops: generated kernels (extension, standalone) and Pinocchio C++")
    if harness is None:
        return
    cfg = c_loop.CLoopConfig(run.cfg.c_calls, run.cfg.c_repeats)
    label = f"generated C, C loop (extension: gcc {c_loop.EXTENSION_FLAGS})"
    targets = [c_loop.Target("c", label, harness, run.robot.model_table, (*KERNEL_NAMES, "terms")),
               *standalone, *_casadi_targets(run, work)]
    chunks = 1 if run.cfg.quick else 7  # the C++ process alternates with our loops
    per_chunk = -(-cfg.repeats // chunks)

    def pinocchio_chunk(c: int) -> None:
        if cpp is not None:  # tracking runs only once, in the last chunk
            cpp.run(cfg.calls, per_chunk, run.scenario.steps if c == chunks - 1 else 0)

    run.add(c_loop.time_targets(targets, run.states, cfg, chunks, pinocchio_chunk))
    if cpp is not None:
        run.add(cpp.results())
        if cpp.runs:
            run.add(summarise("tracking", "pin-cpp", "C++ RK4 loop over Pinocchio",
                              [s for s, _ in cpp.runs], run.scenario.steps, per="run"))
            run.extra.setdefault("tracking_final_state", {})["pin-cpp"] = cpp.runs[-1][1]
    _c_ik(run, harness, cfg)
    _c_batch(run, harness, cfg)


def _c_batch(run: Run, harness: c_loop.Harness, cfg: c_loop.CLoopConfig) -> None:
    """Per row of the batch entry points (lane vectors across states), C loop, on the rows
    the Python batch rows use (so the two are comparable)."""
    robot, n = run.robot, run.robot.n
    reps = -(-run.cfg.batch_rows // len(run.states))
    big = np.tile(run.states, (reps, 1))[: run.cfg.batch_rows]
    cols = [np.ascontiguousarray(big[:, k * n:(k + 1) * n]) for k in range(3)]
    theta = np.ascontiguousarray(robot.theta)  # the dynamics read all of it, not the tool slot
    calls = max(1, cfg.calls // run.cfg.batch_rows)
    for k in KERNELS:
        addr = c_loop.batch_symbol(robot, k.name)
        ins = cols[:len(k.inputs)]
        size = k.outputs[0].length(n, robot.kernel_sizes)
        harness.batch_ns(addr, theta, ins, size, 1)
        ns = [harness.batch_ns(addr, theta, ins, size, calls) for _ in range(cfg.repeats)]
        run.add(summarise(k.name, "c-batch", f"generated C, C loop over <kernel>_batch "
                          f"({run.cfg.batch_rows} rows, per row)", [x * 1e-9 for x in ns],
                          calls * run.cfg.batch_rows, per="row"))


def _c_ik(run: Run, harness: c_loop.Harness, cfg: c_loop.CLoopConfig) -> None:
    ik = c_loop.ik_symbol(run.robot)
    if isinstance(ik, Skip):
        run.add(ik)
        return
    addr, nptr = ik
    poses = np.ascontiguousarray(run.robot.fk(run.states[:, :run.robot.n]).reshape(-1, 16))
    theta = ik_theta(run.robot)
    harness.ik_ns(addr, nptr, theta, poses, max(1, cfg.calls // 10))
    ns = [harness.ik_ns(addr, nptr, theta, poses, cfg.calls) for _ in range(cfg.repeats)]
    run.add(summarise("ik", "c", f"generated C, C loop ({nptr} output buffers)",
                      [x * 1e-9 for x in ns], cfg.calls))


def _python_ops(robot: Robot) -> dict:
    """op → ``f(q, qd, x)`` calling the Robot method of each spec kernel on one state.

    ``x`` is the third input of the kernels that take three (qdd or tau); the spec's first
    method name is the documented one (``rnea`` → ``robot.inverse_dynamics``).
    """
    ops = {k.name: _method_call(getattr(robot, k.methods[0]), len(k.inputs)) for k in KERNELS}
    ops["terms"] = lambda q, qd, x: (robot.mass_matrix(q), robot.nle(q, qd), robot.gravity(q))
    return ops


def _method_call(method: Callable, arity: int) -> Callable:
    # one lambda per arity, so the timed call passes exactly what a user would
    if arity == 1:
        return lambda q, qd, x: method(q)
    if arity == 2:
        return lambda q, qd, x: method(q, qd)
    if arity == 3:
        return lambda q, qd, x: method(q, qd, x)
    raise ValueError(f"kernel with {arity} inputs: the benchmark passes at most (q, qd, x)")


def stage_python(run: Run, loaded: tuple | None) -> None:
    run.progress.step("from Python: Robot API and Pinocchio, one state; batches")
    robot, cfg, n = run.robot, run.cfg, run.robot.n
    rows = [(s[:n].copy(), s[n:2 * n].copy(), s[2 * n:].copy()) for s in run.states]
    count = len(rows)
    fns: dict[tuple[str, str], Callable[[int], object]] = {}
    for op, fn in _python_ops(robot).items():
        def call(i: int, fn: Callable = fn) -> object:
            return fn(*rows[i % count])
        fns[(op, "python")] = call
    if loaded is not None:
        for op, pin_call in pinocchio.python_calls(robot, loaded, run.states).items():
            fns[(op, "pin-python")] = pin_call
    labels = {"python": "Robot API from Python, one state (float64 arrays)",
              "pin-python": pinocchio.python_label(loaded) if loaded else ""}
    for (op, path), xs in time_interleaved(fns, cfg.py_calls, cfg.py_repeats).items():
        run.add(summarise(op, path, labels[path], xs, cfg.py_calls))
    reps = -(-cfg.batch_rows // count)
    big = np.tile(run.states, (reps, 1))[: cfg.batch_rows]
    Q, QD, X = (np.ascontiguousarray(big[:, k * n:(k + 1) * n]) for k in range(3))
    for op, fn in _python_ops(robot).items():
        if op == "terms":
            continue
        samples = time_once(lambda fn=fn: fn(Q, QD, X), cfg.batch_repeats)  # type: ignore[misc]
        run.add(summarise(op, "python-batch", f"Robot API, batch of {cfg.batch_rows} "
                          "(per row, one C call)", [s / cfg.batch_rows for s in samples],
                          cfg.batch_rows, per="row"))
    _python_ik(run)


def _python_ik(run: Run) -> None:
    robot, cfg = run.robot, run.cfg
    if not hasattr(robot, "ik"):
        run.add(Skip("ik", "python", "Robot API", "robot.ik is not in this build"))
        return
    poses = robot.fk(run.states[:, :robot.n])  # reachable and within limits by construction
    try:
        robot.ik(poses[0])
        robot.ik(poses[0], all=True)
    except Exception as exc:  # noqa: BLE001 - report why, never fail the run
        run.add(Skip("ik", "python", "Robot API", f"robot.ik(T) failed: {exc}"))
        return
    count = len(poses)
    fns: dict[str, Callable[[int], object]] = {
           "python": lambda i: robot.ik(poses[i % count]),
           "python-all": lambda i: robot.ik(poses[i % count], all=True)}
    labels = {"python": "robot.ik(T), nearest solution, one pose",
              "python-all": "robot.ik(T, all=True), every solution, one pose"}
    calls = max(1, cfg.py_calls // 10)  # a pose costs microseconds to milliseconds here
    for path, xs in time_interleaved(fns, calls, cfg.py_repeats).items():
        run.add(summarise("ik", path, labels[path], xs, calls))
    samples = time_once(lambda: robot.ik(poses), cfg.batch_repeats)
    run.add(summarise("ik", "python-batch", f"robot.ik(T), nearest, batch of {count} (per "
                      "pose)", [s / count for s in samples], count, per="row"))
    samples = time_once(lambda: robot.ik(poses, all=True), cfg.batch_repeats)
    run.add(summarise("ik", "python-batch-all", f"robot.ik(T, all=True), every solution and "
                      f"turn, batch of {count} (per pose)", [s / count for s in samples], count,
                      per="row"))


def stage_ik(run: Run, harness: c_loop.Harness | None) -> None:
    """Issue 14's IK rows on other robots: the UR5 closed form, the Panda's numerical IK,
    Robotics Toolbox on the same poses (benchmarks/ik_rows.py)."""
    run.progress.step("IK: UR5 closed form, Panda numerical, Robotics Toolbox")
    try:
        run.add(ik_rows.rows(harness, run.cfg.quick, compile_robots=not run.cfg.quick))
    except Exception as exc:  # noqa: BLE001 - report why, never fail the run
        run.add(Skip("ik-*", "*", "IK rows of other robots",
                     f"failed: {type(exc).__name__}: {exc}"))


def stage_scenario(run: Run, harness: c_loop.Harness | None, loaded: tuple | None) -> None:
    scn, robot = run.scenario, run.robot
    run.progress.step("tracking: C loop (harness), simulate")
    reps = max(3, run.cfg.loop_repeats * 2)
    if harness is not None:
        args = (robot.model_table, scn.q0, scn.dq, scn.duration, scn.steps, scenario.K1,
                scenario.K0)
        harness.tracking(*args)
        out = [harness.tracking(*args) for _ in range(reps)]
        run.add(summarise("tracking", "c", "C loop over the generated kernels (bench "
                          "harness, the work simulate does)", [s for s, _ in out], scn.steps,
                          per="run"))
        run.extra.setdefault("tracking_final_state", {})["c"] = out[-1][1]
    entry = scenario.simulate_entry(irb, robot, scn)
    label = "irb.simulate (whole loop in C)"
    if isinstance(entry, str):
        run.add(Skip("tracking", "simulate", label, entry))
    else:
        try:
            samples = time_once(entry, reps)
        except Exception as exc:  # noqa: BLE001 - an API mismatch is reported, not fatal
            run.add(Skip("tracking", "simulate", label,
                         f"call failed: {type(exc).__name__}: {exc}"))
        else:
            run.add(summarise("tracking", "simulate", label, samples, scn.steps, per="run"))
            run.extra.setdefault("tracking_final_state", {})["simulate"] = entry.final  # type: ignore[attr-defined]
    _python_loops(run, loaded)


#: What every Python loop of the tracking run shares (the rows' note).
PRECOMPUTED = ("reference (q*, q̇*, q̈*) precomputed before the clock, the same for every "
               "Python loop; the flat law in numpy each period")


def _python_loops(run: Run, loaded: tuple | None) -> None:
    """The Python loops of the tracking run, interleaved repeat by repeat (one load for
    all): Stepper, the controller alone, RK4 over the Robot API and over Pinocchio; then
    ``checks["stepper_vs_pin_python"]``, the ratios of medians in this run."""
    scn, robot = run.scenario, run.robot
    run.progress.step("tracking: Python loops (Stepper, controller alone, Robot API, "
                      "Pinocchio), the parts of a Stepper period")
    timed: dict[str, tuple[str, Callable[[], float]]] = {}
    stepper = scenario.stepper_entry(irb, robot, scn)
    if isinstance(stepper, str):
        run.add(Skip("tracking", "stepper", "irb.Stepper from a Python loop", stepper))
    else:
        timed["stepper"] = ("irb.Stepper from a Python loop (controller in Python, plant in "
                            "C: 1 rnea + 1 st.step per period)", _clocked(stepper))
    timed["controller"] = ("Python controller alone (the Stepper loop's law, no dynamics): "
                           "the floor under the Stepper row",
                           _clocked(scenario.controller_entry(scn)))
    loops: dict[str, tuple[str, Callable[..., Any], Callable[..., Any]]] = {
        "python": ("Python RK4 loop over the Robot API", robot.inverse_dynamics,
                   robot.forward_dynamics)}
    if loaded is not None:
        pin, model, data = loaded
        loops["pin-python"] = (f"Python RK4 loop over Pinocchio {pin.__version__}",
                               lambda q, v, a: pin.rnea(model, data, q, v, a),
                               lambda q, v, t: pin.aba(model, data, q, v, t))
    finals = run.extra.setdefault("tracking_final_state", {})
    for path, (label, rnea, fd) in loops.items():
        timed[path] = (label, partial(_loop_seconds, scn, rnea, fd, finals, path))
    samples: dict[str, list[float]] = {k: [] for k in timed}
    for _, call in timed.values():  # warm-up
        call()
    for _ in range(run.cfg.loop_repeats):  # interleaved, as the kernels are
        for path, (_, call) in timed.items():
            samples[path].append(call())
    for path, (label, _) in timed.items():
        run.add(summarise("tracking", path, label, samples[path], scn.steps, per="run",
                          note=PRECOMPUTED))
    if not isinstance(stepper, str):
        finals["stepper"] = stepper.final  # type: ignore[attr-defined]
    _period_parts(run)
    if "stepper" in samples and "pin-python" in samples:
        med = {k: statistics.median(v) for k, v in samples.items()}
        run.checks["stepper_vs_pin_python"] = {
            "stepper": med["stepper"] / med["pin-python"],
            "controller_alone": med["controller"] / med["pin-python"]}


#: The parts of one Stepper period (benchmarks/scenario.py period_parts), as rows.
PERIOD_PARTS = {
    "reference": "reference evaluated in Python, scn.reference(t) (what precomputing saves)",
    "precomputed": "precomputed reference: one list item per period",
    "law": "numpy control law rdd − K1 (v − rd) − K0 (q − r)",
    "rnea": "robot.inverse_dynamics(q, qd, a)",
    "step": "st.step(tau): one RK4 period in C (4 forward dynamics)",
    "accessors": "st.q, st.qd (views of the C state)",
    "loop": "the empty for loop (included in each part above)",
}


def _period_parts(run: Run) -> None:
    parts = scenario.period_parts(irb, run.robot, run.scenario)
    if isinstance(parts, str):
        run.add(Skip("stepper-period", "*", "parts of a Stepper period", parts))
        return
    samples: dict[str, list[float]] = {k: [] for k in parts}
    for _ in range(max(5, run.cfg.loop_repeats * 3)):  # interleaved
        for k, fn in parts.items():
            samples[k].append(fn())
    for k, xs in samples.items():
        run.add(summarise("stepper-period", k, PERIOD_PARTS[k], xs, 1, note="CPU time "
                          "(process time) per call"))


def _clocked(fn: Callable[[], object]) -> Callable[[], float]:
    def call() -> float:
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0
    return call


def _loop_seconds(scn: scenario.Tracking, rnea: Callable[..., Any], fd: Callable[..., Any],
                  finals: dict, path: str) -> float:
    seconds, finals[path] = scenario.python_loop(scn, rnea, fd)
    return seconds


def stage_load(run: Run) -> None:
    run.progress.step(f"load: the cached robot in {LOAD_PROCESSES} fresh processes")
    rep = load.measure(run.robot, LOAD_PROCESSES)
    run.add(rep.results)
    run.checks.update(rep.checks)


def stage_naive(run: Run) -> None:
    rep = naive_stage.run(run.robot, run.scenario, run.cfg.naive, run.progress)
    run.add(rep.results)
    run.add(rep.skips)
    run.checks.update(rep.checks)
    run.extra["naive"] = rep.info


def _final_state_checks(run: Run) -> None:
    finals = run.extra.get("tracking_final_state", {})
    if "c" in finals:
        ref = np.asarray(finals["c"])
        run.checks["tracking_final_state_max_abs_diff_vs_c"] = {
            k: float(np.max(np.abs(np.asarray(v) - ref))) for k, v in finals.items() if k != "c"}
        target = run.scenario.q0 + run.scenario.dq
        run.checks["tracking_final_error_rad"] = float(np.max(np.abs(ref[:run.robot.n]
                                                                     - target)))


# CLI ----------------------------------------------------------------------------------------


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="irb140-bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="CI mode: fewer repeats, naive paths on subsets (< 30 s)")
    ap.add_argument("--json", type=Path, metavar="FILE",
                    help="write every figure as JSON (default: ./benchmarks/results/"
                         "bench-<UTC time>.json when run from a checkout)")
    ap.add_argument("--baseline", default="c,pin-cpp",
                    help="comma-separated paths to give ratios to (default: c,pin-cpp); "
                         "e.g. c, pin-cpp, pin-python, python")
    ap.add_argument("--generated", type=Path, metavar="DIR",
                    help="generated C of the robot (default: ./generated/irb140 if present)")
    ap.add_argument("--skip", default="", help="comma-separated stages to leave out: "
                    "codegen,pinocchio,c,python,ik,scenario,load,naive")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    ap.add_argument("--robot", type=Path, metavar="FILE",
                    help="the robot under test: a URDF (.urdf) or a DH table (TOML); "
                         "default the IRB 140. Rows that do not apply to it (IK without a "
                         "closed form, Pinocchio on a DH table) are skipped with the reason")
    ap.add_argument("--tool", metavar="LINK", help="URDF only: the tool link")
    ap.add_argument("--locked", metavar="JOINT=VALUE", nargs="+", action="extend",
                    help="URDF only: joints to lock (rad or m)")
    return ap.parse_args(argv)


def load_robot(args: argparse.Namespace) -> Robot:
    """The robot under test: ``--robot FILE`` (with --tool, --locked) or the IRB 140."""
    if args.robot is None:
        if args.tool is not None or args.locked:
            raise SystemExit("irb140-bench: error: --tool and --locked need --robot FILE")
        return IRB140()
    if not args.robot.is_file():
        raise SystemExit(f"irb140-bench: error: --robot {args.robot}: no such file")
    if args.robot.suffix.lower() not in (".urdf", ".xml"):
        if args.tool is not None or args.locked:
            raise SystemExit(f"irb140-bench: error: --tool and --locked apply to a URDF; "
                             f"--robot {args.robot} is read as a DH table")
        return Robot.from_dh(args.robot)
    locked = {}
    for item in args.locked or []:
        name, sep, value = item.partition("=")
        try:
            locked[name] = float(value) if sep and name else float("nan")
        except ValueError:
            locked[name] = float("nan")
        if locked[name] != locked[name]:
            raise SystemExit(f"irb140-bench: error: --locked {item}: expected JOINT=VALUE")
    return Robot.from_urdf(args.robot, tool=args.tool, locked=locked or None)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--sweep" in argv:  # the sweep benchmark, with its own options (benchmarks/sweep.py)
        return sweep_bench.main([a for a in argv if a != "--sweep"])
    args = parse(argv)
    started = time.perf_counter()
    cfg = Config.make(args.quick)
    skip = {s for s in args.skip.split(",") if s}
    baselines = [b for b in args.baseline.split(",") if b]
    stages = {"codegen": 3, "pinocchio": 1, "c": 1, "python": 1, "ik": 1, "scenario": 2,
              "load": 1,
              "naive": 5 if cfg.quick else 9}
    progress = Progress(sum(v for k, v in stages.items() if k not in skip),
                        enabled=not args.no_progress)
    try:
        robot = load_robot(args)
    except (ValueError, OSError) as exc:  # a description error names its file and element
        raise SystemExit(f"irb140-bench: error: {exc}") from None
    run = Run(robot, cfg, progress)
    run.extra["robot"] = {"name": robot.name, "n": robot.n, "source": robot.chain.source,
                          "tool": robot.chain.tool_name,
                          "locked": [[j, float(v)] for j, v in robot.chain.locked]}
    run.extra["load_average_at_start"] = [round(x, 2) for x in os.getloadavg()]
    try:
        harness = c_loop.Harness.build()
    except (c_loop.CompileError, OSError) as exc:  # no C compiler: every C-loop row is a Skip
        harness = None
        run.add(Skip("*", "c", "C-loop harness", f"cannot compile bench_harness.c: {exc}"))
    work = c_loop.scratch_dir()
    try:
        standalone = prepare_codegen(run, args.generated, work) if "codegen" not in skip else []
        loaded, cpp = (prepare_pinocchio(run, work) if "pinocchio" not in skip
                       else (None, None))
        if "c" not in skip:
            stage_c(run, harness, standalone, cpp, work)
        if "python" not in skip:
            stage_python(run, loaded)
        if "ik" not in skip:
            stage_ik(run, harness)
        if "scenario" not in skip:
            stage_scenario(run, harness, loaded)
        if "load" not in skip:
            stage_load(run)
        if "naive" not in skip:
            stage_naive(run)
    finally:
        c_loop.remove(work)
        progress.close()
    if "ops" not in run.extra:  # the codegen stage was skipped: the checkout's manifest
        manifest_ops(run, args.generated)
    _final_state_checks(run)
    total = time.perf_counter() - started
    machine = report.machine_info({
        "c_compiler": c_loop.compiler_version("gcc"),
        "cxx_compiler": c_loop.compiler_version("g++"),
        "extension_cflags": c_loop.EXTENSION_FLAGS,
        "harness_cflags": " ".join(c_loop.HARNESS_FLAGS),
        "pinocchio_cxxflags": " ".join(pinocchio.CPP_FLAGS)})
    _print(run, baselines, machine, total, args.quick)
    out = args.json or default_json_path(args.quick)
    if out is not None:
        extra = {"quick": args.quick, "baselines": baselines, "checks": run.checks,
                 "total_seconds": total, "published_ops": report.PUBLISHED_OPS,
                 "config": {k: v for k, v in vars(cfg).items() if k != "naive"},
                 **run.extra}
        doc = report.document(run.results, run.skips, baselines, machine, extra)
        report.write_json(doc, out)
        if args.json is None:
            sys.stdout.write(f"results written to {out}\n")
    return 0


def default_json_path(quick: bool) -> Path | None:
    """``./benchmarks/results/bench-<UTC time>[-quick].json`` in a checkout, else None."""
    if not RESULTS_DIR.is_dir():  # an installed package has no results directory to write to
        return None
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    return RESULTS_DIR / f"bench-{stamp}{'-quick' if quick else ''}.json"


def manifest_ops(run: Run, explicit: Path | None) -> None:
    """The operation counts of the generated C's manifest (``--generated DIR`` or
    ./generated/<prefix>, when its chain hash is the robot's) into ``run.extra``."""
    gen = c_loop.find_generated(run.robot, explicit)
    if isinstance(gen, Skip):
        run.extra["ops_missing"] = gen.reason
        return
    run.extra["generated_dir"] = str(gen)
    run.extra["ops"] = json.loads((gen / "manifest.json").read_text())["kernels"]


def _print(run: Run, baselines: list[str], machine: dict, total: float, quick: bool) -> None:
    out = sys.stdout
    mode = "quick (CI)" if quick else "full"
    out.write(f"irb140-bench ({mode}) {report.now_utc()} on robot {run.robot.name!r} "
              f"(n = {run.robot.n}): {machine['cpu']}, "
              f"{machine['logical_cpus']} logical CPUs; {machine['c_compiler']}\n")
    out.write("versions: " + ", ".join(f"{k} {v}" for k, v in machine["versions"].items()
                                       if v) + "\n\n")
    out.write(report.table(run.results, run.skips, baselines) + "\n\n")
    paths = {r.path for r in run.results}
    for b in baselines:
        if b not in paths:
            out.write(f"note: baseline {b!r} matched no measured path (paths: "
                      f"{', '.join(sorted(paths))})\n")
    src = run.extra.get("generated_dir", "")
    missing = run.extra.get("ops_missing", "no generated C found")
    out.write(report.ops_table(run.extra.get("ops", {}),
                               f"manifest of {src}" if src else missing)
              + "\n\n")
    if run.checks:
        out.write("sanity checks: " + "; ".join(f"{k} = {_short(v)}"
                                                for k, v in run.checks.items()) + "\n")
    out.write(f"load average (1, 5, 15 min) at start {run.extra['load_average_at_start']}, "
              f"at end {machine['load_average_1_5_15min_at_end']} on {machine['logical_cpus']} "
              f"CPUs\ntotal wall time {total:.1f} s\n")


def _short(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.2g}"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_short(x)}" for k, x in v.items()) + "}"
    return str(v)


if __name__ == "__main__":
    raise SystemExit(main())
