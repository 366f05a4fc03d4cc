"""The IK rows of ``irb140-bench`` beyond the robot under test's own (issue 14): the UR5
closed form (all 8 branches in a C loop and from Python, every solution with ``all=True``),
the Panda's numerical IK from random and near seeds (median per pose in C, per pose of one
Python batch call) and Robotics Toolbox's ``ik_LM`` (C++) and ``ikine_LM`` (Python) on the
same poses and seeds, when ``roboticstoolbox-python`` is installed (``pip install
irb140-fast[bench]``); otherwise those rows are skipped with the reason.

The UR5 and the Panda come from ``example-robot-data`` (the test extra): without it their
rows are skipped too. Poses are FK of random configurations inside the limits.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np

from irb140_fast.kinematics import ik as ikm
from irb140_fast.robot import Robot

from . import c_loop
from .ik_numerical import c_loop as ikn_c_loop
from .ik_numerical import panda, poses_and_seeds
from .timing import Result, Skip, summarise, time_once

UR5 = "robots/ur_description/urdf/ur5_robot.urdf"
RTB_TOL = 1e-18  # RTB's tol bounds E = ½ eᵀe: |e| ≲ 1.4e-9, our 1e-9 m / 1e-9 rad criterion
Row = Result | Skip


def _erd_file(want: str) -> Path | None:
    try:
        files = metadata.files("example-robot-data") or []
    except metadata.PackageNotFoundError:
        return None
    return next((Path(str(f.locate())) for f in files if str(f).endswith(want)), None)


def rows(harness: c_loop.Harness | None, quick: bool, compile_robots: bool = True
         ) -> list[Row]:
    """Every row of this module (Skips where a robot or a package is missing, or every row a
    Skip without ``compile_robots``: the UR5 and the Panda are compiled on first use, a
    minute or more on a cold cache, too long for ``--quick``'s 30 s)."""
    if not compile_robots:
        why = ("full run only: compiles the UR5 and the Panda (irb140-bench without --quick, "
               "or python -m irb140_fast.benchmarks.ik_numerical)")
        return [Skip(op, "*", "IK rows of other robots", why)
                for op in ("ik-ur5", "ikn-panda-random", "ikn-panda-near")]
    return [*ur5_rows(harness, quick), *panda_rows(harness, quick)]


def ur5_rows(harness: c_loop.Harness | None, quick: bool) -> list[Row]:
    path = _erd_file(UR5)
    if path is None:
        why = "needs example-robot-data (the test extra) for the UR5 URDF"
        return [Skip("ik-ur5", p, "UR5 closed form", why)
                for p in ("c", "python-batch", "python-batch-all")]
    robot = Robot.from_urdf(path, tool="tool0")
    count = 256 if quick else 2048
    T = np.ascontiguousarray(robot.fk(robot.random_configuration(count,
                                                                 np.random.default_rng(5))))
    repeats = 5 if quick else 11
    out: list[Row] = []
    sym = c_loop.ik_symbol(robot)
    if harness is None or isinstance(sym, Skip):
        out.append(sym if isinstance(sym, Skip) else
                   Skip("ik-ur5", "c", "UR5 closed form, C loop", "no C-loop harness"))
    else:
        addr, nptr = sym
        theta = ikm.ik_theta(robot)
        calls = 2000 if quick else 20_000
        harness.ik_ns(addr, nptr, theta, T, calls // 10)
        ns = [harness.ik_ns(addr, nptr, theta, T, calls) for _ in range(repeats)]
        out.append(summarise("ik-ur5", "c", "UR5 <p>_ik: all 8 branches of one pose, C loop",
                             [x * 1e-9 for x in ns], calls))
    ikm.solutions(robot, T)
    xs = time_once(lambda: ikm.solutions(robot, T), repeats)
    out.append(summarise("ik-ur5", "python-batch", f"UR5 ik.solutions(robot, T): all 8 "
                         f"branches, batch of {count} (per pose)", [s / count for s in xs],
                         count, per="row"))
    _, counts = robot.ik(T, all=True)
    xs = time_once(lambda: robot.ik(T, all=True), repeats)
    out.append(summarise("ik-ur5", "python-batch-all", f"UR5 robot.ik(T, all=True): every "
                         f"solution and turn (mean {counts.mean():.0f} a pose), batch of "
                         f"{count} (per pose)", [s / count for s in xs], count, per="row"))
    return out


def panda_rows(harness: c_loop.Harness | None, quick: bool) -> list[Row]:
    ops = ("ikn-panda-random", "ikn-panda-near")
    if _erd_file("robots/panda_description/urdf/panda.urdf") is None:
        why = "needs example-robot-data (the test extra) for the Panda URDF"
        return [Skip(op, "*", "Panda numerical IK", why) for op in ops]
    with tempfile.TemporaryDirectory() as tmp:
        robot = panda(Path(tmp))
    count = 500 if quick else 10_000
    data = poses_and_seeds(robot, count)
    out: list[Row] = []
    rtb = _rtb_panda(robot)
    for op, kind in zip(ops, ("random", "near"), strict=True):
        seeds = data[kind]
        label = f"Panda numerical IK from {kind} seeds"
        if harness is None:
            out.append(Skip(op, "c", label, "no C-loop harness"))
        else:
            per = ikn_c_loop(robot, harness, data["T"], seeds, samples=True)
            out.append(summarise(op, "c", f"{label}: irbf_ikn_solve per pose in C, median "
                                 f"over {count} poses ({per['success']:.2%} solved to 1e-9)",
                                 per["seconds"], 1))
        reps = 3 if quick else 5
        def batch(s: np.ndarray = seeds) -> ikm.IKResult:
            return robot.ik_info(data["T"], seed=s, method="numerical")

        res = batch()
        xs = time_once(batch, reps)
        out.append(summarise(op, "python-batch", f"{label}: robot.ik_info(T, seed, "
                             f"method='numerical'), batch of {count} (per pose; "
                             f"{res.ok.mean():.2%} solved)", [s / count for s in xs], count,
                             per="row"))
        out.extend(_rtb_rows(rtb, op, label, data["T"], seeds, quick))
    return out


def _rtb_panda(robot: Robot) -> tuple | str:
    """(roboticstoolbox, its Panda, SE3) if installed and its FK matches ours, else why not."""
    try:
        import roboticstoolbox as rtb  # optional: the bench extra
        from spatialmath import SE3
    except ImportError as exc:
        return f"roboticstoolbox-python not installed (pip install irb140-fast[bench]): {exc}"
    model = rtb.models.Panda()
    q = robot.random_configuration(20, np.random.default_rng(3))
    diff = max(float(np.abs(np.asarray(model.fkine(x, end="panda_hand").A) - robot.fk(x)).max())
               for x in q)
    if diff > 1e-9:
        return (f"roboticstoolbox {rtb.__version__} Panda FK differs from ours by {diff:.2g} "
                "(not the same poses)")
    return rtb, model, SE3


def _rtb_rows(rtb: tuple | str, op: str, label: str, T: np.ndarray, seeds: np.ndarray,
              quick: bool) -> list[Row]:
    paths = {"rtb-ik_LM": "Robotics Toolbox ik_LM (C++), one call per pose",
             "rtb-ikine_LM": "Robotics Toolbox ikine_LM (Python), one call per pose"}
    if isinstance(rtb, str):
        return [Skip(op, p, f"{label}: {text}", rtb) for p, text in paths.items()]
    mod, model, SE3 = rtb
    counts = {"rtb-ik_LM": 50 if quick else 500, "rtb-ikine_LM": 5 if quick else 50}
    calls: dict[str, Callable[[int], bool]] = {
        "rtb-ik_LM": lambda i: bool(model.ik_LM(T[i], q0=seeds[i], end="panda_hand",
                                                tol=RTB_TOL, joint_limits=True).success),
        "rtb-ikine_LM": lambda i: bool(model.ikine_LM(SE3(T[i], check=False), q0=seeds[i],
                                                      end="panda_hand", tol=RTB_TOL,
                                                      joint_limits=True).success)}
    out: list[Row] = []
    for path, fn in calls.items():
        n = min(counts[path], len(T))
        fn(0)
        times, ok = [], 0
        for i in range(n):
            t0 = time.perf_counter()
            ok += fn(i)
            times.append(time.perf_counter() - t0)
        out.append(summarise(op, path, f"{label}: {paths[path]}, roboticstoolbox "
                             f"{mod.__version__}, tol {RTB_TOL:g} on ½|e|², median over the "
                             f"first {n} poses ({ok / n:.0%} solved)", times, 1))
    return out
