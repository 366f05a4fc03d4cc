"""CasADi-generated C on the same URDF, timed in the same C loop as ours (the ``casadi`` rows).

The peer is adam-robotics (``adam.casadi``): it reads the URDF, runs its CRBA and RNEA on
CasADi SX symbols, and CasADi's ``CodeGenerator`` writes C for
    τ = M(q) q̈ + h(q, q̇),   M(q),   q̈ = M(q)⁻¹ (τ − h(q, q̇))   (``cs.solve``, symbolic),
with the base fixed (adam's floating-base model at identity pose and zero base velocity, of
which the joint block is the fixed-base dynamics). The C is compiled with the extension's own
flags and linked with ``harness/bench_casadi.c``, whose loop is ``irbf_bench_kernel``'s, and
its calls are interleaved round-robin with ours (:func:`c_loop.time_targets`).

Considered: casadi-kin-dyn (CasADi SX from Pinocchio's C++ templates) gives the same kind of
code but is tied to a Pinocchio build and its last release is from 2023; adam-robotics is
pure Python over casadi, released in 2025, and reads the URDF itself — the ``bench`` extra.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cffi
import numpy as np

from irb140_fast._cffi_build import CFLAGS
from irb140_fast.robot import Robot

from .c_loop import HARNESS_DIR, CompileError, run_compiler
from .pinocchio import urdf_path
from .timing import Skip

SOURCE = HARNESS_DIR / "bench_casadi.c"
LABEL = "CasADi-generated C (adam-robotics), C loop (gcc -O3, extension flags)"
#: Our kernel names → the CasADi function ids of bench_casadi.c.
KERNELS = {"rnea": 0, "mass_matrix": 1, "forward_dynamics": 2}
_CDEF = """double irbf_casadi_bench(int k, int n, const double* states, long count, long calls,
                         double* checksum);"""


def functions(robot: Robot) -> dict[str, Any] | Skip:
    """CasADi Functions {our kernel name: Function} of the robot's URDF, or a Skip."""
    try:
        import casadi as cs
        from adam.casadi import KinDynComputations
    except ImportError:
        return Skip("*", "casadi", LABEL, "not installed (pip install 'irb140-fast[bench]': "
                    "adam-robotics[casadi])")
    if Path(robot.chain.source or "").suffix != ".urdf" or robot.chain.locked:
        return Skip("*", "casadi", LABEL, "the robot is not an unreduced URDF chain")
    names = [j.name for j in robot.chain.joints]
    g = np.array([*robot.chain.gravity, 0.0, 0.0, 0.0])
    kd = KinDynComputations(str(urdf_path(robot)), names, gravity=g)
    n = kd.NDoF
    if n != robot.n:
        return Skip("*", "casadi", LABEL, f"adam's model has {n} joints; the robot {robot.n}")
    q, qd, x = cs.SX.sym("q", n), cs.SX.sym("qd", n), cs.SX.sym("x", n)
    H, vb = cs.SX.eye(4), cs.SX.zeros(6)
    M = kd.mass_matrix(H, q)[6:, 6:]
    h = kd.bias_force(H, q, vb, qd)[6:]
    return {"rnea": cs.Function("irbf_cs_rnea", [q, qd, x], [cs.mtimes(M, x) + h]),
            "mass_matrix": cs.Function("irbf_cs_mass_matrix", [q], [M]),
            "forward_dynamics": cs.Function("irbf_cs_forward_dynamics", [q, qd, x],
                                            [cs.solve(M, x - h)])}


def agreement(robot: Robot, fns: dict[str, Any], states: np.ndarray) -> dict:
    """Max relative difference, CasADi's Functions against our kernels, over the states."""
    n = robot.n
    rel = lambda a, b: float(np.max(np.abs(a - b)) / np.max(np.abs(b)))  # noqa: E731
    q, qd, x = states[:, :n], states[:, n:2 * n], states[:, 2 * n:]
    ours = {"rnea": robot.inverse_dynamics(q, qd, x), "mass_matrix": robot.mass_matrix(q),
            "forward_dynamics": robot.forward_dynamics(q, qd, x)}
    out = {}
    for name, f in fns.items():
        args = (q,) if name == "mass_matrix" else (q, qd, x)
        theirs = np.array([np.array(f(*row)) for row in zip(*args, strict=True)])
        out[f"{name}_rel_diff"] = rel(theirs.reshape(ours[name].shape), ours[name])
    return out


class CasadiLoop:
    """The compiled CasADi C plus its loop; ``kernel_ns`` as :class:`c_loop.Harness`'s."""

    def __init__(self, fns: dict[str, Any], n: int, work: Path) -> None:
        import casadi as cs

        gen = cs.CodeGenerator("irbf_casadi.c", {"with_header": True})
        for f in fns.values():
            gen.add(f)
        gen.generate(str(work) + "/")
        so = work / "bench_casadi.so"
        run_compiler(["gcc", *CFLAGS, "-fPIC", "-shared", f"-I{work}", str(SOURCE),
                      str(work / "irbf_casadi.c"), "-lm", "-o", str(so)])
        self.ffi = cffi.FFI()
        self.ffi.cdef(_CDEF)
        self.lib = self.ffi.dlopen(str(so))
        self.n = n

    def kernel_ns(self, model_addr: int, kernel: str, states: np.ndarray, calls: int) -> float:
        """ns per call of CasADi's ``kernel`` over ``calls`` calls cycling through states."""
        del model_addr  # the functions are linked in, not reached through a model table
        chk = self.ffi.new("double*")
        ns = self.lib.irbf_casadi_bench(KERNELS[kernel], self.n,
                                        self.ffi.from_buffer("double[]", states),
                                        states.shape[0], calls, chk)
        if not ns > 0:
            raise RuntimeError(f"C loop of CasADi's {kernel}: a call failed")
        return float(ns)


def build(robot: Robot, work: Path) -> tuple[CasadiLoop, dict[str, Any]] | Skip:
    """(the compiled loop, the Functions), or a Skip saying why not."""
    fns = functions(robot)
    if isinstance(fns, Skip):
        return fns
    try:
        return CasadiLoop(fns, robot.n, work), fns
    except CompileError as exc:
        return Skip("*", "casadi", LABEL, f"CasADi's C does not compile here: {exc}")
