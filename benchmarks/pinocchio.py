"""Pinocchio on the same URDF: from Python per call, and in a C++ loop when it compiles here.

The C++ loop (``harness/bench_pinocchio.cpp``) needs Pinocchio's headers and library, which the
``pin`` wheel carries under its ``cmeel.prefix``, and Eigen's headers (Debian's
``libeigen3-dev``). The model is the one ``pinocchio.buildModelFromUrdf`` builds in Python,
written to a text file, so both loops time the very same model.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from irb140_fast.robot import DEFAULT_URDF, Robot

from .c_loop import (
    HARNESS_DIR,
    CompileError,
    build_cached,
    cached_path,
    compiler_version,
    run_compiler,
)
from .timing import Result, Skip, summarise

CPP_SOURCE = HARNESS_DIR / "bench_pinocchio.cpp"
CPP_FLAGS = ["-O3", "-std=c++17", "-DNDEBUG", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
             "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
             "-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]


def urdf_path(robot: Robot) -> Path:
    src = Path(robot.chain.source) if robot.chain.source else DEFAULT_URDF
    return src if src.suffix == ".urdf" and src.is_file() else DEFAULT_URDF


def load(robot: Robot) -> tuple[object, object, object] | Skip:
    """(pinocchio module, model, data) on the robot's URDF, or a Skip."""
    try:
        import pinocchio as pin
    except ImportError:
        return Skip("*", "pin-python", "Pinocchio", "pinocchio is not installed (pip install pin)")
    path = urdf_path(robot)
    if Path(robot.chain.source or "").suffix != ".urdf":
        return Skip("*", "pin-python", "Pinocchio", "the robot is not from a URDF")
    model = pin.buildModelFromUrdf(str(path))
    locked = [(name, value) for name, value in robot.chain.locked
              if model.existJointName(name)]
    if locked:  # the joints our loader locked (a gripper's fingers): the same reduced model
        q_ref = pin.neutral(model)
        ids = [model.getJointId(name) for name, _ in locked]
        for (_, value), i in zip(locked, ids, strict=True):
            q_ref[model.joints[i].idx_q] = value
        model = pin.buildReducedModel(model, ids, q_ref)
    if model.nq != robot.n or model.nv != robot.n:
        return Skip("*", "pin-python", "Pinocchio",
                    f"Pinocchio's model has nq={model.nq}, nv={model.nv}; robot n={robot.n}")
    return pin, model, model.createData()


def python_ops(pin: ModuleType, model: Any, data: Any, tool: str) -> dict[str, Callable]:
    """One Pinocchio call per operation, taking (q, qd, x) of one state."""
    fid = model.getFrameId(tool)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def fk(q, qd, x):
        pin.forwardKinematics(model, data, q)
        return pin.updateFramePlacement(model, data, fid)

    def terms(q, qd, x):
        return (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, qd),
                pin.computeGeneralizedGravity(model, data, q))

    return {
        "fk": fk,
        "jacobian": lambda q, qd, x: pin.computeFrameJacobian(model, data, q, fid, frame),
        "rnea": lambda q, qd, x: pin.rnea(model, data, q, qd, x),
        "mass_matrix": lambda q, qd, x: pin.crba(model, data, q),
        "coriolis": lambda q, qd, x: pin.computeCoriolisMatrix(model, data, q, qd),
        "gravity": lambda q, qd, x: pin.computeGeneralizedGravity(model, data, q),
        "nle": lambda q, qd, x: pin.nonLinearEffects(model, data, q, qd),
        "forward_dynamics": lambda q, qd, x: pin.aba(model, data, q, qd, x),
        "terms": terms,
    }


def python_calls(robot: Robot, loaded: tuple, states: np.ndarray
                 ) -> dict[str, Callable[[int], object]]:
    """op → ``f(i)`` calling Pinocchio on state ``i`` (cycling), for the timing loops."""
    pin, model, data = loaded
    n = robot.n
    rows = [(s[:n].copy(), s[n:2 * n].copy(), s[2 * n:].copy()) for s in states]
    count = len(rows)
    out: dict[str, Callable[[int], object]] = {}
    for op, fn in python_ops(pin, model, data, robot.chain.tool_name).items():
        def call(i: int, fn: Callable = fn) -> object:
            return fn(*rows[i % count])
        out[op] = call
    return out


def python_label(loaded: tuple) -> str:
    return f"Pinocchio {loaded[0].__version__} from Python, one state"


def agreement(robot: Robot, loaded: tuple, states: np.ndarray) -> dict:
    """Max relative difference of rnea and aba, ours versus Pinocchio, over the states."""
    pin, model, data = loaded
    n = robot.n
    q, qd, x = states[:, :n], states[:, n:2 * n], states[:, 2 * n:]
    ours_id, ours_fd = robot.inverse_dynamics(q, qd, x), robot.forward_dynamics(q, qd, x)
    pin_id = np.array([pin.rnea(model, data, *r) for r in zip(q, qd, x, strict=False)])
    pin_fd = np.array([pin.aba(model, data, *r) for r in zip(q, qd, x, strict=False)])
    rel = lambda a, b: float(np.max(np.abs(a - b)) / np.max(np.abs(b)))  # noqa: E731
    return {"rnea_rel_diff": rel(ours_id, pin_id), "aba_rel_diff": rel(ours_fd, pin_fd),
            "states": int(states.shape[0])}


# C++ ----------------------------------------------------------------------------------------


def cmeel_prefix() -> Path | None:
    """``<site-packages>/cmeel.prefix`` of the installed pin wheel."""
    try:
        import pinocchio
    except ImportError:
        return None
    for parent in Path(pinocchio.__file__).resolve().parents:
        if parent.name == "cmeel.prefix":
            return parent
    for p in map(Path, sys.path):
        if (p / "cmeel.prefix").is_dir():
            return p / "cmeel.prefix"
    return None


def eigen_include(prefix: Path) -> Path | None:
    for d in (prefix / "include" / "eigen3", Path("/usr/include/eigen3"),
              Path("/usr/local/include/eigen3")):
        if (d / "Eigen" / "Core").is_file():
            return d
    return None


def cpp_binary(allow_compile: bool) -> tuple[Path, float | None] | Skip:
    """(binary, seconds it took to compile now, or None if cached), or a Skip."""
    label = "Pinocchio C++ loop"
    prefix = cmeel_prefix()
    if prefix is None:
        return Skip("*", "pin-cpp", label, "pinocchio (pin wheel) is not installed")
    if not (prefix / "include" / "pinocchio").is_dir():
        return Skip("*", "pin-cpp", label, f"no Pinocchio headers under {prefix}")
    eigen = eigen_include(prefix)
    if eigen is None:
        return Skip("*", "pin-cpp", label,
                    "Eigen headers not found (apt-get install libeigen3-dev)")
    gxx = compiler_version("g++")
    if not gxx:
        return Skip("*", "pin-cpp", label, "no g++ on PATH")
    import pinocchio

    lib = prefix / "lib"
    args = [*CPP_FLAGS, f"-I{prefix / 'include'}", f"-I{eigen}", str(CPP_SOURCE),
            f"-L{lib}", f"-Wl,-rpath,{lib}", "-lpinocchio_default"]
    # keyed by content and toolchain, not by where this package is installed
    key = [CPP_SOURCE.read_text(), pinocchio.__version__, gxx, str(eigen), str(prefix),
           *CPP_FLAGS]
    cached = cached_path("pinocchio", key)
    if cached.exists():
        return cached, None
    if not allow_compile:
        return Skip("*", "pin-cpp", label, "not compiled yet and --quick does not compile it "
                    "(about 2 min); run irb140-bench once without --quick")
    took: list[float] = []

    def build(out: Path) -> None:
        took.append(run_compiler(["g++", *args, "-o", str(out)]))

    try:
        path = build_cached(cached, build)
    except CompileError as exc:
        return Skip("*", "pin-cpp", label, f"does not compile here: {exc}")
    return path, (took[0] if took else None)


def write_model(loaded: tuple, tool: str, path: Path) -> None:
    """The Pinocchio model in bench_pinocchio.cpp's text format."""
    pin, model, _ = loaded
    types = {f"JointModel{t}": t for t in ("RX", "RY", "RZ", "PX", "PY", "PZ")}
    lines = [str(model.nv)]
    for i in range(1, model.njoints):
        kind = model.joints[i].shortname()
        if kind not in types:
            raise ValueError(f"joint {model.names[i]}: type {kind} not supported by the C++ loop")
        m, inertia = model.jointPlacements[i], model.inertias[i]
        nums = [*m.rotation.ravel(), *m.translation, inertia.mass, *inertia.lever,
                *inertia.inertia.ravel()]
        lines.append(f"{types[kind]} {model.parents[i]} " + " ".join(map(repr, map(float, nums))))
    f = model.frames[model.getFrameId(tool)]
    nums = [*f.placement.rotation.ravel(), *f.placement.translation]
    lines.append(f"tool {f.parentJoint} " + " ".join(map(repr, map(float, nums))))
    lines.append("gravity " + " ".join(map(repr, map(float, model.gravity.linear))))
    path.write_text("\n".join(lines) + "\n")


class CppLoop:
    """The compiled C++ loop, run in chunks; collects samples across runs."""

    def __init__(self, binary: Path, loaded: tuple, robot: Robot, states: np.ndarray,
                 q0: np.ndarray, dq: np.ndarray, work: Path) -> None:
        self.binary = binary
        self.files = (work / "model.txt", work / "states.txt", work / "scen.txt")
        write_model(loaded, robot.chain.tool_name, self.files[0])
        np.savetxt(self.files[1], states, fmt="%.17g")
        np.savetxt(self.files[2], np.concatenate([q0, dq, np.zeros_like(q0)])[None, :],
                   fmt="%.17g")
        self.samples: dict[str, list[float]] = {}
        self.runs: list[tuple[float, np.ndarray]] = []
        self.calls = 0

    def run(self, calls: int, repeats: int, steps: int) -> None:
        """One process: ``repeats`` timings of each op, and tracking runs when steps > 0."""
        args = [str(self.binary), *map(str, self.files), str(calls), str(repeats), str(steps)]
        proc = subprocess.run(args, capture_output=True, text=True,
                              env={**os.environ, "OMP_NUM_THREADS": "1"})
        if proc.returncode != 0:
            raise RuntimeError(f"Pinocchio C++ loop failed: {proc.stderr.strip()[-1000:]}")
        self.calls = calls
        for line in proc.stdout.splitlines():
            parts = line.split()
            if parts[0] == "op":
                self.samples.setdefault(parts[1], []).append(float(parts[2]) * 1e-9)
            elif parts[0] == "run":
                self.runs.append((float(parts[2]) * 1e-9,
                                  np.array([float(x) for x in parts[3:]])))

    def results(self) -> list[Result]:
        import pinocchio

        label = f"Pinocchio {pinocchio.__version__} C++ loop (g++ {' '.join(CPP_FLAGS[:2])})"
        return [summarise(op, "pin-cpp", label, xs, self.calls)
                for op, xs in self.samples.items()]
