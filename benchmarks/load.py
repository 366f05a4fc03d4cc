"""A cached robot's load in a fresh process: what a script pays before its first call.

Each sample is a new ``python`` process that imports the package, then times only
``Robot.from_urdf(...)`` (or ``from_dh``) inside itself: wall (``time.perf_counter``) and
CPU (``time.process_time``) of that one call, and whether ``sympy`` ended up in
``sys.modules`` (a cached load must not import it). The robot is loaded from its description
file, so the load goes through the user-robot cache (the prebuilt ``IRB140()`` does not); a
warm-up process first fills the cache if needed, which is not timed.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from irb140_fast.robot import Robot

from .timing import Result, Skip, summarise

# Runs in the child: argv[1] is the JSON spec; prints one JSON line.
CHILD = """\
import json, sys, time
import irb140_fast as irb
spec = json.loads(sys.argv[1])
t0, c0 = time.perf_counter(), time.process_time()
if spec["kind"] == "urdf":
    irb.Robot.from_urdf(spec["path"], tool=spec["tool"], locked=spec["locked"] or None)
else:
    irb.Robot.from_dh(spec["path"])
t1, c1 = time.perf_counter(), time.process_time()
print(json.dumps({"wall": t1 - t0, "cpu": c1 - c0, "sympy": "sympy" in sys.modules}))
"""
URDF_SUFFIXES = (".urdf", ".xml")  # as irb140-bench --robot reads a file
TIMEOUT_S = 600.0  # the warm-up may compile the robot (seconds; minutes on a loaded machine)


@dataclass
class LoadReport:
    results: list[Result | Skip]
    checks: dict


def spec_for(robot: Robot) -> dict | Skip:
    """How a fresh process loads ``robot`` from its description file (or why it cannot)."""
    src = Path(robot.chain.source) if robot.chain.source else None
    if src is None or not src.is_file():
        return Skip("load", "fresh-process", "cached robot's load",
                    f"robot {robot.name!r} has no description file to load from "
                    f"(source {robot.chain.source!r})")
    if src.suffix.lower() in URDF_SUFFIXES:
        return {"kind": "urdf", "path": str(src), "tool": robot.chain.tool_name,
                "locked": {j: float(v) for j, v in robot.chain.locked}}
    return {"kind": "dh", "path": str(src)}


def _one(spec: dict) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(spec)], capture_output=True,
                          text=True, timeout=TIMEOUT_S)
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-1:] or ["no stderr"]
        raise RuntimeError(f"exit code {proc.returncode}: {tail[0]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def measure(robot: Robot, processes: int) -> LoadReport:
    """Median wall and CPU time of the cached load over ``processes`` fresh processes."""
    spec = spec_for(robot)
    if isinstance(spec, Skip):
        return LoadReport([spec], {})
    call = (f"Robot.from_urdf({Path(spec['path']).name}, tool={spec['tool']!r})"
            if spec["kind"] == "urdf" else f"Robot.from_dh({Path(spec['path']).name})")
    try:
        _one(spec)  # warm-up: compiles into the cache on first use
        samples = [_one(spec) for _ in range(processes)]
    except (RuntimeError, subprocess.TimeoutExpired, ValueError) as exc:
        return LoadReport([Skip("load", "fresh-process", call, f"child process failed: {exc}")],
                          {})
    with_sympy = sum(bool(s["sympy"]) for s in samples)
    results: list[Result | Skip] = [
        summarise("load", "fresh-process", f"{call} in a fresh process, cached: wall",
                  [s["wall"] for s in samples], 1, per="call"),
        summarise("load", "fresh-process-cpu", f"{call} in a fresh process, cached: CPU",
                  [s["cpu"] for s in samples], 1, per="call")]
    checks = {"cached_load_processes_with_sympy_imported": f"{with_sympy}/{processes}"}
    return LoadReport(results, checks)
