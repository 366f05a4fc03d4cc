"""The base regressor Y_b (n x b): the b regressor columns that are linearly independent.

Every other column of Y is a fixed (geometry-only) combination of these, so with
β = B π (``irb140_fast.identify.base_parameters``) Y_b β = Y π for every π, and the flat
controller's torque, an RNEA, is Y_b(q, qd, v) β. The columns are chosen here, at compile
time, by :func:`.base_columns.independent_columns` on the regressor evaluated numerically
(its own straight-line program, run by numpy) at random states with the description's
gravity; the kernel computes those columns only (the rest is dead code). The chosen indices
are exported with the kernel (``<prefix>_base_columns``, ``<PREFIX>_NBASE``), so the run time
builds B for exactly this set.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from irb140_fast.model import Chain
from irb140_fast.parameters import theta_from_chain

from .base_columns import independent_columns
from .kinematics import local_transforms
from .program import Program, live_assignments
from .regressor import regressor
from .symbols import Symbols

#: Random states stacked for the rank decision, and their seed (deterministic output).
SAMPLES = 40
SEED = 20240611


def regressor_base(p: Program, chain: Chain, s: Symbols) -> list[list[sp.Expr]]:
    """The kernel's one output: Y_b row-major (n·b entries), the regressor's columns
    :func:`base_columns`."""
    Y = regressor(p, chain, s, local_transforms(p, chain, s.q), s.qd, s.qdd)
    cols = base_columns(chain)
    return [[row[k] for row in Y for k in cols]]


def base_columns(chain: Chain) -> tuple[int, ...]:
    """The regressor columns (indices into theta[:13n]) of the base parameters of ``chain``
    with its description's gravity."""
    key = chain.content_hash()
    if key not in _CACHE:
        _CACHE[key] = _columns(chain)
    return _CACHE[key]


def sizes(chain: Chain) -> dict[str, int]:
    """Robot-dependent kernel dimensions (see ``spec``): ``{"n_base": b}``."""
    return {"n_base": len(base_columns(chain))}


_CACHE: dict[str, tuple[int, ...]] = {}  # chain content hash -> columns (one per run)


def _columns(chain: Chain) -> tuple[int, ...]:
    n = chain.n
    prog, s = Program(), Symbols.make(n)
    Y = regressor(prog, chain, s, local_transforms(prog, chain, s.q), s.qd, s.qdd)
    flat = [sp.sympify(e) for row in Y for e in row]
    rng = np.random.default_rng(SEED)
    q = rng.uniform(-np.pi, np.pi, (n, SAMPLES))
    qd = rng.uniform(-1.0, 1.0, (n, SAMPLES))
    qdd = rng.uniform(-1.0, 1.0, (n, SAMPLES))
    values = _numeric(prog, flat)(q, qd, qdd, theta_from_chain(chain))
    w = np.array([np.broadcast_to(np.asarray(v, dtype=float), (SAMPLES,)) for v in values])
    # (n·13n, N) -> rows state by state and joint by joint, columns the 13n parameters
    w = w.reshape(n, 13 * n, SAMPLES).transpose(2, 0, 1).reshape(SAMPLES * n, 13 * n)
    return tuple(int(k) for k in independent_columns(w))


def _numeric(prog: Program, outputs: list) -> Callable[..., list]:
    """The program as a numpy function f(q, qd, qdd, theta) → list of the outputs, with q,
    qd, qdd of shape (n, N): each symbol ``q[i]`` indexes a row, so it runs N states at once."""
    pr = NumPyPrinter()
    lines = ["def f(q, qd, qdd, theta):"]
    lines += [f"    {sym.name} = {pr.doprint(e)}" for sym, e in live_assignments(prog, outputs)]
    lines.append("    return [" + ", ".join(pr.doprint(o) for o in outputs) + "]")
    scope: dict = {"numpy": np}
    exec("\n".join(lines), scope)  # noqa: S102 (our own printed program, no user text)
    return scope["f"]
