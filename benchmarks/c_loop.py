"""Kernels timed in a C loop: ``harness/bench_harness.c`` against a robot's ``irbf_model`` table.

The harness is compiled at run time (gcc, cached by source and compiler) into a shared
library loaded with cffi's ABI mode. It reaches the kernels through the ``irbf_model`` table
of the Python extension itself, so the code timed is the code users call. When the generated
C sources are at hand (``generated/<robot>/`` in a checkout, or ``--generated DIR``) they are
also compiled standalone at -O2 and -O3, which gives the C compile time as well.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import cffi
import numpy as np
from irb140_fast.codegen.ik_class import ik_class_reason
from irb140_fast.codegen.spec import IK_BY_NAME, KERNELS

from irb140_fast._cache import cache_root
from irb140_fast._cffi_build import CFLAGS, CSRC
from irb140_fast.robot import Robot

from .timing import Result, Skip, summarise

HARNESS_DIR = Path(__file__).resolve().parent / "harness"
HARNESS = HARNESS_DIR / "bench_harness.c"

_CDEF = """
double irbf_bench_kernel(const void* model, int k, const double* states, long count,
                         long calls, double* checksum);
double irbf_bench_ik(const void* fn, int nptr, const double* theta, const double* poses,
                     long count, long calls, double* checksum);
double irbf_bench_tracking(const void* model, const double* q0, const double* dq,
                           double duration, long steps, double k1, double k0, double* state);
double irbf_bench_ikn(const void* fn, const void* model, int n, const double* theta,
                      const double* lower, const double* upper, const double* poses,
                      const double* seeds, long count, double* ns, int* status,
                      double* checksum);
double irbf_bench_batch(const void* fn, int nin, const double* theta, const double* in0,
                        const double* in1, const double* in2, double* out, long rows,
                        long reps, double* checksum);
int irbf_bench_kernel_count(void);
const char* irbf_bench_kernel_name(int k);
"""


class CompileError(RuntimeError):
    """A benchmark source did not compile; the message holds the compiler's output."""


def kernel_ids(ffi: cffi.FFI, lib: Any) -> dict[str, int]:
    """Kernel name → id of the compiled harness (its own enum), checked against the spec.

    The C loop must time every kernel of :data:`irb140_fast.codegen.spec.KERNELS`, plus
    ``terms`` (M, C·qd + G and G at one state, what a naive path evaluates).
    """
    ids = {ffi.string(lib.irbf_bench_kernel_name(k)).decode(): k
           for k in range(lib.irbf_bench_kernel_count())}
    missing = [name for name in (*(k.name for k in KERNELS), "terms") if name not in ids]
    if missing:
        raise CompileError(f"bench_harness.c has no case for kernel(s) {', '.join(missing)} "
                           f"of codegen/spec.py (it has: {', '.join(ids)}); add them to its "
                           "enum, NAMES and switch")
    return ids


def compiler_version(cc: str = "gcc") -> str:
    """First line of ``cc --version``, or ``""`` when there is no such compiler."""
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return ""
    return out.stdout.splitlines()[0] if out.stdout else ""


def run_compiler(args: list[str]) -> float:
    """Run a compiler command; seconds it took. Raises :class:`CompileError` on failure."""
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(args, capture_output=True, text=True)
    except OSError as exc:  # no such compiler
        raise CompileError(f"{args[0]}: {exc}") from None
    if proc.returncode != 0:
        raise CompileError(f"{' '.join(args[:3])} ...: {proc.stderr.strip()[-2000:]}")
    return time.perf_counter() - t0


def bench_dir() -> Path:
    """Cache directory of compiled benchmark binaries."""
    return cache_root() / "bench"


def cached_path(name: str, key_parts: list[str]) -> Path:
    """``bench_dir()/name-<hash of key_parts>``: where a compiled benchmark binary lives."""
    key = hashlib.sha256("\n".join(key_parts).encode()).hexdigest()[:16]
    return bench_dir() / f"{name}-{key}"


def build_cached(path: Path, build: Callable[[Path], None]) -> Path:
    """Build ``path`` with ``build(tmp)`` unless it exists (atomic rename into place)."""
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        build(tmp)
        os.replace(tmp, path)  # concurrent runs never see half a binary
    return path


HARNESS_FLAGS = ["-O3", "-std=c99", "-fPIC", "-shared", "-Wall", "-Wextra"]


class Harness:
    """The compiled harness (optionally with a standalone build of a robot's C linked in)."""

    def __init__(self, so: Path, extra_cdef: str = "") -> None:
        self.ffi = cffi.FFI()
        self.ffi.cdef(_CDEF + extra_cdef)
        self.lib = self.ffi.dlopen(str(so))
        self.so = so
        self.kernel_ids = kernel_ids(self.ffi, self.lib)

    @classmethod
    def build(cls) -> Harness:
        src = HARNESS.read_text()
        header = (CSRC / "irbf_model.h").read_text()

        def compile_to(out: Path) -> None:
            run_compiler(["gcc", *HARNESS_FLAGS, f"-I{CSRC}", str(HARNESS), "-o", str(out)])

        key = [src, header, compiler_version(), *HARNESS_FLAGS]
        so = build_cached(cached_path("harness", key), compile_to)
        return cls(so)

    def kernel_ns(self, model_addr: int, kernel: str, states: np.ndarray, calls: int) -> float:
        """ns per call of one kernel over ``calls`` calls cycling through ``states``."""
        chk = self.ffi.new("double*")
        ns = self.lib.irbf_bench_kernel(self.ffi.cast("void*", model_addr),
                                        self.kernel_ids[kernel],
                                        self.ffi.from_buffer("double[]", states),
                                        states.shape[0], calls, chk)
        if not ns > 0:
            raise RuntimeError(f"C loop of {kernel}: a kernel call failed")
        return ns

    def batch_ns(self, fn_addr: int, theta: np.ndarray, inputs: list[np.ndarray],
                 out_size: int, reps: int) -> float:
        """ns per row of ``reps`` calls of a batch entry point on the same rows; ``inputs``:
        the 1-3 state inputs, each (rows, size) contiguous; out_size: one row's output."""
        rows = inputs[0].shape[0]
        out = np.empty(rows * out_size)
        ptr = [self.ffi.from_buffer("double[]", x) for x in inputs]
        ptr += [self.ffi.NULL] * (3 - len(ptr))
        chk = self.ffi.new("double*")
        ns = self.lib.irbf_bench_batch(self.ffi.cast("void*", fn_addr), len(inputs),
                                       self.ffi.from_buffer("double[]", theta), *ptr,
                                       self.ffi.from_buffer("double[]", out), rows, reps, chk)
        if not ns > 0:
            raise RuntimeError("C loop of a batch kernel: a row failed")
        return ns

    def ik_ns(self, fn_addr: int, nptr: int, theta: np.ndarray, poses: np.ndarray,
              calls: int) -> float:
        """ns per IK call; theta: the run-time model vector (its tool is read)."""
        chk = self.ffi.new("double*")
        ns = self.lib.irbf_bench_ik(self.ffi.cast("void*", fn_addr), nptr,
                                    self.ffi.from_buffer("double[]", theta),
                                    self.ffi.from_buffer("double[]", poses), poses.shape[0],
                                    calls, chk)
        if not ns > 0:
            raise RuntimeError("C loop of ik failed")
        return ns

    def tracking(self, model_addr: int, q0: np.ndarray, dq: np.ndarray, duration: float,
                 steps: int, k1: float, k0: float) -> tuple[float, np.ndarray]:
        """(seconds of one whole run, final (q, qd) concatenated)."""
        state = np.empty(2 * len(q0))
        ns = self.lib.irbf_bench_tracking(
            self.ffi.cast("void*", model_addr), self.ffi.from_buffer("double[]", q0),
            self.ffi.from_buffer("double[]", dq), duration, steps, k1, k0,
            self.ffi.from_buffer("double[]", state))
        if not ns > 0:
            raise RuntimeError("C tracking loop: a kernel call failed")
        return ns * 1e-9, state


def state_pool(robot: Robot, count: int, seed: int = 1) -> np.ndarray:
    """``count`` varied states (q, qd, tau) as rows of 3n doubles (tau = rnea of them)."""
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(count, rng)
    qd = rng.uniform(-1.0, 1.0, (count, robot.n))
    qdd = rng.uniform(-1.0, 1.0, (count, robot.n))
    tau = robot.inverse_dynamics(q, qd, qdd)
    return np.ascontiguousarray(np.hstack([q, qd, tau]))


@dataclass
class CLoopConfig:
    calls: int
    repeats: int


class KernelTimer(Protocol):
    """Anything that times a kernel by name in a C loop (:class:`Harness`, a peer's loop)."""

    def kernel_ns(self, model_addr: int, kernel: str, states: np.ndarray,
                  calls: int) -> float: ...


@dataclass
class Target:
    """Kernels to time through one model table: path name, label, harness, table address."""

    path: str
    label: str
    harness: KernelTimer
    model_addr: int
    kernels: tuple[str, ...]


def time_targets(targets: list[Target], states: np.ndarray, cfg: CLoopConfig,
                 chunks: int = 1, between: Callable[[int], None] | None = None
                 ) -> list[Result]:
    """Median ns per call of every target's kernels, repeats interleaved round-robin.

    Repeats are split into ``chunks``; ``between(chunk)`` runs after each (the Pinocchio C++
    loop is timed there, so both see the same machine load).
    """
    samples: dict[tuple[str, str], list[float]] = {}
    for t in targets:  # warm-up
        for k in t.kernels:
            t.harness.kernel_ns(t.model_addr, k, states, max(1, cfg.calls // 10))
    per_chunk = -(-cfg.repeats // chunks)
    for c in range(chunks):
        for _ in range(per_chunk):
            for t in targets:
                for k in t.kernels:
                    ns = t.harness.kernel_ns(t.model_addr, k, states, cfg.calls)
                    samples.setdefault((t.path, k), []).append(ns * 1e-9)
        if between is not None:
            between(c)
    labels = {t.path: t.label for t in targets}
    return [summarise(k, path, labels[path], xs, cfg.calls) for (path, k), xs in samples.items()]


def ik_symbol(robot: Robot) -> tuple[int, int] | Skip:
    """(address, number of pointer arguments after theta and the pose) of ``<prefix>_ik``,
    or a Skip."""
    ffi, lib, prefix = robot.c_library
    spec = IK_BY_NAME["ik"]
    name = spec.symbol(prefix)
    nptr = len(spec.args) - 1  # after theta and the pose: seed, q, status (the spec)
    label = "generated C, C loop"
    if not hasattr(lib, name):
        why = ik_class_reason(robot.chain)
        return Skip("ik", "c", label, f"robot {robot.name!r} has no closed-form IK: {why}"
                    if why else f"{name} is not in this build")
    fn = getattr(lib, name)
    t = ffi.typeof(fn)
    args = list(t.args)
    if (len(args) != nptr + 2 or any(a.cname != "double *" for a in args[:2])
            or any(a.kind != "pointer" for a in args[2:]) or t.result.kind != "primitive"):
        return Skip("ik", "c", label, f"{name} has signature {t.cname}; the spec says "
                    f"{spec.declaration(prefix)}")
    addr = int(ffi.cast("uintptr_t", ffi.addressof(lib, name)))
    return addr, nptr


def batch_symbol(robot: Robot, kernel: str) -> int:
    """Address of ``<prefix>_<kernel>_batch`` in the robot's extension."""
    ffi, lib, prefix = robot.c_library
    return int(ffi.cast("uintptr_t", ffi.addressof(lib, f"{prefix}_{kernel}_batch")))


# Standalone builds of the generated C -------------------------------------------------------


def find_generated(robot: Robot, explicit: Path | None) -> Path | Skip:
    """The directory of the robot's generated C whose chain hash matches the robot."""
    candidates = [explicit] if explicit else [Path.cwd() / "generated" / robot.prefix]
    for d in candidates:
        manifest = d / "manifest.json"
        if manifest.is_file():
            info = json.loads(manifest.read_text())
            if info.get("chain_sha256") == robot.chain.content_hash():
                return d
            return Skip("compile", "gcc", "C compile time",
                        f"{d} was generated from another description (hash differs)")
    where = explicit or "./generated/" + robot.prefix
    return Skip("compile", "gcc", "C compile time",
                f"generated C sources not found at {where} (run from a checkout, or pass "
                "--generated DIR)")


def standalone(gen: Path, prefix: str, opt: str, work: Path) -> tuple[Harness, float]:
    """Compile the generated C at ``opt`` (timed), link it with the harness; (harness, s)."""
    flags = [opt, "-std=c99", "-fno-math-errno", "-fno-semantic-interposition", "-fPIC",
             "-Wall", "-Wextra"]
    objs, seconds = [], 0.0
    for src in sorted(gen.glob("*.c")):
        obj = work / f"{src.stem}{opt}.o"
        seconds += run_compiler(["gcc", *flags, "-c", f"-I{CSRC}", f"-I{gen}", str(src),
                                 "-o", str(obj)])
        objs.append(str(obj))
    so = work / f"standalone{opt}.so"
    run_compiler(["gcc", *flags, "-shared", f"-I{CSRC}", str(HARNESS), *objs, "-lm",
                  "-o", str(so)])
    cdef = f"const void* {prefix}_model(void);\n"
    return Harness(so, cdef), seconds


def scratch_dir() -> Path:
    return Path(tempfile.mkdtemp(prefix="irb140-bench-"))


def remove(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)


EXTENSION_FLAGS = " ".join(CFLAGS)
