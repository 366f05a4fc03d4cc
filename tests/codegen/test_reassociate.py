"""codegen/reassociate.py: the same values, the same operations, a shorter longest chain.

Each program is evaluated twice in floating point with Python's math module (through sympy's
lambdify, an independent printer), as built and as regrouped, on random states and the
default model vector; the operation counts come from the C printer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from irb140_fast.codegen.c_printer import CPrinter
from irb140_fast.codegen.kernels import KERNELS
from irb140_fast.codegen.lanes import gather_trig
from irb140_fast.codegen.program import Program, live_assignments
from irb140_fast.codegen.reassociate import critical_path, reassociate
from irb140_fast.codegen.symbols import Symbols

from irb140_fast.description import load_urdf
from irb140_fast.parameters import theta_from_chain
from irb140_fast.robot import DEFAULT_URDF

CHAIN = load_urdf(DEFAULT_URDF)
THETA = theta_from_chain(CHAIN)


def _program(name: str) -> tuple[list, list]:
    k = next(k for k in KERNELS if k.name == name)
    p = Program()
    outs = k.build(p, CHAIN, Symbols.make(CHAIN.n))
    flat = [sp.sympify(e) for o in outs for e in o]
    _, live, flat = gather_trig(live_assignments(p, flat), flat)
    return live, flat


def _inputs(rng: np.random.Generator) -> dict[str, float]:
    """Every input symbol's value by name: theta, the state, the sines and cosines of q."""
    n = CHAIN.n
    q = rng.uniform(-3, 3, n)
    env = {f"theta[{i}]": float(x) for i, x in enumerate(THETA)}
    for name, v in (("q", q), ("qd", rng.uniform(-2, 2, n)), ("qdd", rng.uniform(-5, 5, n)),
                    ("tau", rng.uniform(-50, 50, n)), ("irbf_s", np.sin(q)),
                    ("irbf_c", np.cos(q))):
        env.update({f"{name}[{i}]": float(x) for i, x in enumerate(v)})
    return env


def _run(live: list, outputs: list, env: dict[str, float]) -> np.ndarray:
    values: dict[str, float] = dict(env)

    def ev(e: sp.Expr) -> float:
        syms = sorted(e.free_symbols, key=lambda s: s.name)
        f = sp.lambdify(syms, e, modules=[{"sign": lambda x: math.copysign(x != 0, x)}, "math"])
        return float(f(*(values[s.name] for s in syms)))

    for sym, e in live:
        values[sym.name] = ev(e)
    return np.array([ev(sp.sympify(o)) for o in outputs])


def _ops(live: list, outputs: list) -> int:
    pr = CPrinter()
    for _, e in live:
        pr(e)
    for e in outputs:
        pr(e)
    return sum(pr.ops.values())


@pytest.mark.parametrize("name", ["rnea", "mass_matrix", "forward_dynamics"])
def test_same_values_same_operations_shorter_chain(name: str) -> None:
    live, flat = _program(name)
    live2, flat2 = reassociate(live, flat)
    assert _ops(live2, flat2) <= _ops(live, flat)
    assert critical_path(live2, flat2) < 0.9 * critical_path(live, flat)
    rng = np.random.default_rng(11)
    for _ in range(3):
        env = _inputs(rng)
        a, b = _run(live, flat, env), _run(live2, flat2, env)
        assert np.allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max()), name


def test_a_sum_is_split_by_readiness() -> None:
    """A deep operand joins last: (b + c) + a, where C would compute (a + b) + c."""
    a, b, c, x = sp.symbols("a b c x", real=True)
    out = sp.Symbol("t1", real=True)
    live = [(a, x * x * x * x), (out, a + b + c)]
    live2, flat2 = reassociate(live, [out])
    assert critical_path(live2, flat2) == critical_path(live[:1], [a]) + 1
    assert critical_path(live, [out]) == critical_path(live[:1], [a]) + 2
