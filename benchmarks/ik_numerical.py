"""Numerical IK timing: the C solver per pose in a C loop (median, from random and near
seeds) and from Python in one batch call, on any robot (the Panda by default).

    python -m irb140_fast.benchmarks.ik_numerical [--urdf PATH --tool LINK] [--poses N]

Poses are FK of random configurations inside the limits; near seeds are the generating
configuration plus N(0, 0.05 rad) per joint, clipped to the limits. ``--save DIR`` writes
the poses and seeds (``.npy``) so that another tool can be timed on the same poses.
"""

from __future__ import annotations

import argparse
import json
import re
import tempfile
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from irb140_fast.robot import Robot

from .c_loop import Harness


def panda(tmp: Path) -> Robot:
    """The Panda of example-robot-data, fingers locked (a URDF copy written into tmp)."""
    want = "robots/panda_description/urdf/panda.urdf"
    src = next(Path(f.locate()) for f in metadata.files("example-robot-data") or []
               if str(f).endswith(want))
    text = re.sub(r'(<joint name="panda_finger_joint\d" type=")prismatic(")', r"\1fixed\2",
                  src.read_text())  # fingers locked: the 7-DOF arm, the hand a rigid tool
    path = tmp / "panda_locked.urdf"
    path.write_text(text)
    return Robot.from_urdf(path, tool="panda_hand")


def poses_and_seeds(robot: Robot, count: int, seed: int = 1) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(count, rng)
    lim = robot.joint_limits
    return {"q": q, "T": robot.fk(q), "random": robot.random_configuration(count, rng),
            "near": np.clip(q + rng.normal(0.0, 0.05, q.shape), lim[:, 0], lim[:, 1])}


def c_loop(robot: Robot, h: Harness, T: np.ndarray, seeds: np.ndarray,
           samples: bool = False) -> dict[str, Any]:
    """Per-pose times of irbf_ikn_solve in C (µs): median, mean, p90, p99; success rate;
    with ``samples`` also ``seconds``, every pose's time (s)."""
    ffi, lib, prefix = robot.c_library
    fn = h.ffi.cast("void*", int(ffi.cast("uintptr_t", ffi.addressof(lib, "irbf_ikn_solve"))))
    model = h.ffi.cast("void*", robot.model_table)
    theta = np.ascontiguousarray(robot.theta)
    lim = np.ascontiguousarray(robot.joint_limits.T)
    ns = np.empty(len(T))
    status = np.empty(len(T), dtype=np.intc)
    chk = h.ffi.new("double*")
    d = h.ffi.from_buffer
    total = h.lib.irbf_bench_ikn(fn, model, robot.n, d("double[]", theta),
                                 d("double[]", lim[0].copy()), d("double[]", lim[1].copy()),
                                 d("double[]", T), d("double[]", seeds), len(T),
                                 d("double[]", ns), d("int[]", status), chk)
    if total < 0:
        raise RuntimeError("numerical IK C loop: a call refused its inputs")
    out: dict[str, Any] = {
        "median_us": float(np.median(ns)) / 1e3, "mean_us": float(ns.mean()) / 1e3,
        "p90_us": float(np.percentile(ns, 90)) / 1e3,
        "p99_us": float(np.percentile(ns, 99)) / 1e3, "success": float(np.mean(status == 0))}
    if samples:  # a call faster than the clock's resolution counts as 1 ns
        out["seconds"] = [max(float(x), 1.0) * 1e-9 for x in ns]
    return out


def python_batch(robot: Robot, T: np.ndarray, seeds: np.ndarray) -> dict[str, float]:
    t0 = time.perf_counter()
    res = robot.ik_info(T, seed=seeds, method="numerical")
    dt = time.perf_counter() - t0
    return {"per_pose_us": dt / len(T) * 1e6, "success": float(res.ok.mean()),
            "median_iterations": float(np.median(res.iterations)),
            "within_10_iterations": float(np.mean(res.ok & (res.iterations <= 10)))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--urdf", type=Path, help="robot URDF (default: the locked Panda)")
    ap.add_argument("--tool", default="tool0")
    ap.add_argument("--poses", type=int, default=10000)
    ap.add_argument("--save", type=Path, help="directory for poses/seeds .npy")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        robot = Robot.from_urdf(a.urdf, tool=a.tool) if a.urdf else panda(Path(tmp))
    data = poses_and_seeds(robot, a.poses)
    if a.save:
        a.save.mkdir(parents=True, exist_ok=True)
        for k, v in data.items():
            np.save(a.save / f"{k}.npy", v)
    h = Harness.build()
    out = {"robot": robot.name, "n": robot.n, "poses": a.poses}
    for kind in ("random", "near"):
        out[f"c_{kind}_seed"] = c_loop(robot, h, data["T"], data[kind])
        out[f"python_{kind}_seed"] = python_batch(robot, data["T"], data[kind])
    print(json.dumps(out, indent=2))
    if a.json:
        a.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
