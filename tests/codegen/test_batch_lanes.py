"""Batch kernels (lane vectors in LANE_KERNELS, per-row loops elsewhere) against single states.

Every kernel's ``<prefix>_<kernel>_batch`` must give, row by row, exactly (bit for bit: the
same operations run per lane) what ``<prefix>_<kernel>`` gives; for every remainder size
1..9 and a few more; and with a non-finite input or an overflowing output in the middle, the
same return value and the same rows written and untouched as a row-by-row loop that stops at
the first failure (the contract in the generated header).
"""

from __future__ import annotations

import numpy as np
import pytest
from irb140_fast.codegen.spec import KERNELS

import irb140_fast as irb

SIZES = [*range(1, 10), 15, 16, 17, 23, 64]
SENTINEL = 12345.0


@pytest.fixture(scope="module")
def robot() -> irb.Robot:
    return irb.IRB140()


def _inputs(robot: irb.Robot, spec, rows: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for a in spec.inputs:
        size = a.length(robot.n, robot.kernel_sizes)
        lo, hi = (-4.0, 4.0) if a.name == "q" else (-2.0, 2.0)
        out.append(np.ascontiguousarray(rng.uniform(lo, hi, (rows, size))))
    return out


def _theta(robot: irb.Robot) -> np.ndarray:
    ffi, lib, p = robot.c_library
    buf = ffi.buffer(getattr(lib, f"{p}_theta0"))
    return np.frombuffer(buf, dtype=np.float64).copy()


def _batch(robot, spec, theta, ins, rows) -> tuple[int, list[np.ndarray]]:
    ffi, lib, p = robot.c_library
    outs = [np.full((rows, a.length(robot.n, robot.kernel_sizes)), SENTINEL) for a in spec.outputs]
    ptr = [ffi.from_buffer("double[]", x) for x in [theta, *ins, *outs]]
    rc = getattr(lib, f"{p}_{spec.name}_batch")(rows, *ptr)
    return rc, outs


def _rows(robot, spec, theta, ins, rows) -> tuple[int, list[np.ndarray]]:
    """The contract, written out: single-state calls in order, stop at the first failure."""
    ffi, lib, p = robot.c_library
    outs = [np.full((rows, a.length(robot.n, robot.kernel_sizes)), SENTINEL) for a in spec.outputs]
    single = getattr(lib, f"{p}_{spec.name}")
    for i in range(rows):
        ptr = [ffi.from_buffer("double[]", x[i]) for x in [*ins, *outs]]
        if single(ffi.from_buffer("double[]", theta), *ptr) != 0:
            return i + 1, outs
    return 0, outs


def _same(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b))


@pytest.mark.parametrize("spec", KERNELS, ids=lambda k: k.name)
def test_batch_equals_single_rows_bit_for_bit(robot, spec) -> None:
    theta = _theta(robot)
    for rows in SIZES:
        ins = _inputs(robot, spec, rows, seed=rows)
        rc, got = _batch(robot, spec, theta, ins, rows)
        rc0, want = _rows(robot, spec, theta, ins, rows)
        assert rc == rc0 == 0, (spec.name, rows)
        assert _same(got, want), (spec.name, rows)


@pytest.mark.parametrize("spec", KERNELS, ids=lambda k: k.name)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_mid_batch(robot, spec, bad: float) -> None:
    theta = _theta(robot)
    rows = 21
    for row in (0, 5, 11, 15, 16, 20):  # first lane, inside groups, the remainder
        ins = _inputs(robot, spec, rows, seed=row)
        ins[-1][row, -1] = bad
        rc, got = _batch(robot, spec, theta, ins, rows)
        rc0, want = _rows(robot, spec, theta, ins, rows)
        assert rc == rc0 == row + 1, (spec.name, row, rc, rc0)
        assert _same(got, want), (spec.name, row)


@pytest.mark.parametrize("name", ["rnea", "nle", "forward_dynamics", "regressor"])
@pytest.mark.parametrize("rows, bad", [(19, 9), (21, 18)])  # a full group; the padded last
def test_overflowing_output_mid_batch(robot, name: str, rows: int, bad: int) -> None:
    """Finite inputs whose result is not finite (qd^2 overflows): the row is reported, its
    output written as the single-state call writes it, later rows untouched."""
    spec = next(k for k in KERNELS if k.name == name)
    theta = _theta(robot)
    ins = _inputs(robot, spec, rows, seed=7)
    qd = [a.name for a in spec.inputs].index("qd")
    ins[qd][bad, :] = 1e200
    rc, got = _batch(robot, spec, theta, ins, rows)
    rc0, want = _rows(robot, spec, theta, ins, rows)
    assert rc == rc0 == bad + 1
    assert _same(got, want)
    assert (got[0][bad + 1:] == SENTINEL).all()


def test_python_batch_calls_use_the_batch_kernel(robot) -> None:
    """The Python batch path (``_batch`` entry points) gives the single-state rows."""
    rng = np.random.default_rng(1)
    q, qd, qdd = (rng.uniform(-3, 3, (13, 6)) for _ in range(3))
    tau = robot.inverse_dynamics(q, qd, qdd)
    M = robot.mass_matrix(q)
    for i in range(13):
        assert np.array_equal(tau[i], robot.inverse_dynamics(q[i], qd[i], qdd[i]))
        assert np.array_equal(M[i], robot.mass_matrix(q[i]))
