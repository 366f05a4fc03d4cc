"""The naive symbolic path: M(q), C(q, qd)·qd and G(q) fully expanded in sines and cosines.

This is the baseline the benchmarks compare the generated C against, and what the paper's
Maple produced: one closed-form polynomial per entry, in sin qᵢ, cos qᵢ (and qdᵢ for C·qd),
with numeric coefficients, evaluated by ``subs``/``evalf`` or by ``lambdify``. It is never
used to compute anything else in the package.

Building: the recursive programs of :mod:`irb140_fast.codegen` (crba, rnea) (CRBA for M, RNEA
without gravity for C·qd, RNEA at rest for G) are expanded assignment by assignment in a
sparse polynomial ring whose generators are sin, cos of each revolute joint (qᵢ itself for
prismatic joints) and the joint velocities. That yields ``sympy.expand`` of the inlined
expression (the tests compare them), but each temporary is expanded once: about 1 s for all of
M, C·qd and G on the IRB 140, where ``sympy.expand`` of the inlined C·qd[0] alone took 60 s.
Results are cached as term lists (JSON, gzip) under the user cache directory, keyed by the
chain hash, the sympy version and this module's format version.

A middle point, ``recursive_expressions``, inlines the same programs without expanding and
without common subexpressions (the plain recursive sympy model) for ``lambdify``.
"""

from __future__ import annotations

import gzip
import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp
from irb140_fast.codegen.crba import crba
from irb140_fast.codegen.kinematics import local_transforms
from irb140_fast.codegen.program import Program, live_assignments
from irb140_fast.codegen.rnea import rnea
from irb140_fast.codegen.symbols import Symbols, const
from sympy.polys.domains import RR
from sympy.polys.rings import ring

from irb140_fast._cache import cache_root
from irb140_fast.model import Chain
from irb140_fast.parameters import theta_from_chain

FORMAT_VERSION = 1
PARTS = ("G", "M", "cqd")  # build order: cheapest first, so a time budget keeps the most

# A term is (coefficient, exponents); exponents index the generators of NaiveModel.gens.
Term = tuple[float, tuple[int, ...]]


@dataclass
class NaiveModel:
    """Expanded closed forms of one chain (only the parts that were built).

    Attributes:
        n: degrees of freedom.
        gens: generator expressions (sin/cos of joint angles, prismatic q, then qd), 3n.
        q, qd: the joint symbols the expressions are written in (``q0``..., ``qd0``...).
        polys: part name → list of entries, each a list of terms. ``"M"`` holds the lower
            triangle row by row (entry (i, j), j ≤ i); ``"G"`` and ``"cqd"`` hold n entries.
        build_seconds: part → seconds its expansion took when it was built (not loaded).
        cached: True when loaded from the disk cache.
    """

    n: int
    gens: list
    q: list
    qd: list
    polys: dict = field(default_factory=dict)
    build_seconds: dict = field(default_factory=dict)
    cached: bool = False
    _exprs: dict = field(default_factory=dict, repr=False)

    def terms(self) -> dict:
        """Number of terms per part and in M[0,0] (the figure usually quoted)."""
        out = {k: sum(len(e) for e in v) for k, v in self.polys.items()}
        if "M" in self.polys:
            out["M[0,0]"] = len(self.polys["M"][0])
        return out

    def expressions(self, part: str) -> list:
        """sympy expressions of one part (entries as stored: M lower triangle row by row)."""
        if part not in self._exprs:
            self._exprs[part] = [_to_expr(t, self.gens) for t in self.polys[part]]
        return self._exprs[part]

    def mass_entry(self, i: int, j: int) -> sp.Expr:
        """The expanded expression of M[i, j]."""
        i, j = max(i, j), min(i, j)
        return self.expressions("M")[i * (i + 1) // 2 + j]


# Building -----------------------------------------------------------------------------------


def _folded_theta(chain: Chain) -> list:
    """The description's own theta as sympy constants: the naive closed forms are those of
    one fixed model (every physical number folded in, as textbook symbolic codegen does)."""
    return [const(x) for x in theta_from_chain(chain)]


def _symbols(chain: Chain) -> Symbols:
    """The programs' input symbols (named like C array entries: ``q[0]``), theta folded."""
    s = Symbols.make(chain.n)
    s.theta = _folded_theta(chain)
    return s


def _plain_symbols(chain: Chain) -> Symbols:
    """Symbols with identifier names (``q0``, ``qd0``) for the closed forms.

    ``lambdify`` would otherwise replace every ``q[0]`` by a dummy, rebuilding the whole
    expression (seconds for the expanded C·qd) before printing it.
    """
    def arr(name: str) -> list:
        return [sp.Symbol(f"{name}{i}", real=True) for i in range(chain.n)]
    return Symbols(arr("q"), arr("qd"), arr("qdd"), arr("tau"), _folded_theta(chain))


def generators(chain: Chain, s: Symbols) -> list:
    """sin, cos of each revolute joint's angle (q for prismatic, 1 unused), then qd: 3n."""
    sins, coss = [], []
    for j, qi in zip(chain.joints, s.q, strict=False):
        arg = qi + const(j.offset)
        if j.type == "revolute":
            sins.append(sp.sin(arg))
            coss.append(sp.cos(arg))
        else:
            sins.append(arg)
            coss.append(sp.Integer(1))  # placeholder generator, never used
    return sins + coss + list(s.qd)


def _programs(chain: Chain, s: Symbols, part: str) -> tuple[Program, list]:
    """A fresh program and its outputs for one part (each has its own temporaries)."""
    n = chain.n
    zero = [sp.Integer(0)] * n
    p = Program()
    loc = local_transforms(p, chain, s.q)
    if part == "M":
        M = crba(p, chain, s, loc)
        return p, [M[i][j] for i in range(n) for j in range(i + 1)]
    if part == "cqd":
        return p, rnea(p, chain, s, loc, s.qd, zero, gravity=False)
    if part == "G":
        return p, rnea(p, chain, s, loc, zero, zero)
    raise ValueError(f"part: expected one of {PARTS}, got {part!r}")


class _Expander:
    """Expand a program's assignments in a polynomial ring over the generators."""

    def __init__(self, chain: Chain, s: Symbols) -> None:
        gens = generators(chain, s)
        self.ring, *self.vars = ring([f"g{k}" for k in range(len(gens))], RR)
        self.atoms: dict = {}
        for g, v in zip(gens, self.vars, strict=False):
            if g != 1:
                self.atoms[g] = v

    def run(self, prog: Program, outputs: Sequence) -> list:
        env = dict(self.atoms)
        for sym, e in live_assignments(prog, outputs):
            env[sym] = self._conv(e, env)
        return [self._conv(sp.sympify(o), env) for o in outputs]

    def _conv(self, e: sp.Expr, env: dict) -> Any:  # a sympy ring element
        hit = env.get(e)
        if hit is not None:
            return hit
        if e.is_Number:
            return self.ring(float(e))
        if e.is_Add or e.is_Mul:
            parts = [self._conv(a, env) for a in e.args]
            acc = parts[0]
            for x in parts[1:]:
                acc = acc + x if e.is_Add else acc * x
            return acc
        if e.is_Pow and e.exp.is_Integer and e.exp > 0:
            return self._conv(e.base, env) ** int(e.exp)
        raise TypeError(f"naive expansion: unsupported expression {e!r} "
                        "(a term that is not a polynomial in sin, cos, q, qd)")


def build(chain: Chain, parts: Sequence[str] = PARTS, budget_s: float | None = None
          ) -> NaiveModel:
    """Expand the requested parts (in the order of :data:`PARTS`).

    With ``budget_s``, parts are skipped once that many seconds have gone by (a part in
    progress is finished, and the first part is always built); check ``model.polys``.
    """
    s, plain = _symbols(chain), _plain_symbols(chain)
    model = NaiveModel(chain.n, generators(chain, plain), list(plain.q), list(plain.qd))
    exp = _Expander(chain, s)
    start = time.perf_counter()
    for part in [p for p in PARTS if p in parts]:
        if model.polys and budget_s is not None and time.perf_counter() - start > budget_s:
            break
        t0 = time.perf_counter()
        prog, outs = _programs(chain, s, part)
        polys = exp.run(prog, outs)
        model.polys[part] = [_terms(p) for p in polys]
        model.build_seconds[part] = time.perf_counter() - t0
    return model


def _terms(poly: Any) -> list[Term]:  # a sympy PolyElement
    """Terms sorted by monomial, for deterministic output; exact zeros dropped."""
    out = [(float(c), tuple(int(x) for x in m)) for m, c in poly.terms() if float(c) != 0.0]
    return sorted(out, key=lambda t: t[1], reverse=True)


def _to_expr(terms: list[Term], gens: list) -> sp.Expr:
    factors = []
    for c, mon in terms:
        f = [sp.Float(c)] + [gens[k] ** e for k, e in enumerate(mon) if e]
        factors.append(sp.Mul(*f))
    return sp.Add(*factors)


# Disk cache ---------------------------------------------------------------------------------


def cache_dir() -> Path:
    """Where expanded models are kept: ``<irb140_fast cache>/naive``."""
    return cache_root() / "naive"


def cache_path(chain: Chain) -> Path:
    key = f"{chain.content_hash()[:24]}-sympy{sp.__version__}-v{FORMAT_VERSION}"
    return cache_dir() / f"{key}.json.gz"


def load_or_build(chain: Chain, parts: Sequence[str] = PARTS, budget_s: float | None = None,
                  use_cache: bool = True, rebuild: bool = False) -> NaiveModel:
    """The cached model if it has every requested part, else build (and cache) it.

    ``rebuild`` builds afresh (timing the expansion) and rewrites the cache. Build times
    recorded in the cache are carried in ``build_seconds`` either way.
    """
    path = cache_path(chain)
    if use_cache and not rebuild:
        model = _load(path, chain)
        if model is not None and all(p in model.polys for p in parts):
            return model
    model = build(chain, parts, budget_s)
    if use_cache:
        _save(path, chain, model)
    return model


def _save(path: Path, chain: Chain, model: NaiveModel) -> None:
    doc = {"format": FORMAT_VERSION, "chain_sha256": chain.content_hash(),
           "sympy": sp.__version__, "n": model.n, "build_seconds": model.build_seconds,
           "polys": {k: [[[c, list(m)] for c, m in e] for e in v]
                     for k, v in model.polys.items()}}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    with gzip.open(tmp, "wt") as f:
        json.dump(doc, f)
    os.replace(tmp, path)  # atomic: a concurrent reader sees the old file or the new one


def _load(path: Path, chain: Chain) -> NaiveModel | None:
    try:
        with gzip.open(path, "rt") as f:
            doc = json.load(f)
    except (OSError, ValueError, EOFError):
        return None
    if doc.get("format") != FORMAT_VERSION or doc.get("chain_sha256") != chain.content_hash():
        return None
    s = _plain_symbols(chain)
    polys = {k: [[(float(c), tuple(m)) for c, m in e] for e in v]
             for k, v in doc["polys"].items()}
    return NaiveModel(chain.n, generators(chain, s), list(s.q), list(s.qd), polys,
                      dict(doc.get("build_seconds", {})), cached=True)


# Evaluation ---------------------------------------------------------------------------------


def subs_evalf(model: NaiveModel, q: np.ndarray, qd: np.ndarray,
               parts: Sequence[str] = PARTS) -> dict:
    """Evaluate parts at one state by ``subs`` then ``evalf`` (the Maple way).

    Returns part → float64 array: ``"M"`` (n, n), ``"G"`` and ``"cqd"`` (n,).
    """
    vals = dict(zip(model.q + model.qd, [*map(float, q), *map(float, qd)], strict=True))
    out = {}
    for part in parts:
        nums = [float(e.subs(vals).evalf()) for e in model.expressions(part)]
        out[part] = _assemble(part, nums, model.n)
    return out


def _assemble(part: str, values: Sequence[float], n: int) -> np.ndarray:
    if part != "M":
        return np.array(values, dtype=float)
    M = np.empty((n, n))
    it = iter(values)
    for i in range(n):
        for j in range(i + 1):
            M[i, j] = M[j, i] = next(it)
    return M


def lambdified(model: NaiveModel, backend: str = "numpy",
               parts: Sequence[str] = PARTS) -> Callable:
    """``f(q, qd) -> dict`` of the expanded parts through ``sympy.lambdify`` (no CSE).

    ``backend`` is ``"numpy"`` or ``"math"``. With numpy, ``f.batch(Q, QD)`` evaluates
    (N, n) batches in one vectorised call (M then has shape (N, n, n)).
    """
    _check_backend(backend)
    exprs = [model.expressions(p) for p in parts]
    return _lambdify(model.q + model.qd, exprs, parts, model.n, backend)


def _check_backend(backend: str) -> None:
    if backend not in ("numpy", "math"):
        raise ValueError(f"backend: expected 'numpy' or 'math', got {backend!r}")


CHUNK = 200  # terms per printed sum: CPython's compiler recurses once per `+` of a long sum


def _lambdify(args: list, exprs: list, parts: Sequence[str], n: int, backend: str) -> Callable:
    """lambdify every entry, long sums split into chunks that are added up afterwards."""
    _check_backend(backend)
    flat: list[sp.Expr] = []
    spans: list[list[tuple[int, int]]] = []
    for entries in exprs:
        part_spans = []
        for e in entries:
            pieces = _chunks(e)
            part_spans.append((len(flat), len(flat) + len(pieces)))
            flat.extend(pieces)
        spans.append(part_spans)
    f = sp.lambdify(args, flat, modules=backend, cse=False)

    def evaluate(q: np.ndarray, qd: np.ndarray) -> dict:
        raw = f(*q, *qd)
        return {p: _assemble(p, [sum(raw[a:b]) for a, b in sp_], n)
                for p, sp_ in zip(parts, spans, strict=False)}

    def evaluate_batch(q: np.ndarray, qd: np.ndarray) -> dict:
        raw = f(*q.T, *qd.T)
        rows = q.shape[0]
        return {p: _assemble_batch(p, [np.broadcast_to(sum(raw[a:b]), (rows,))
                                       for a, b in sp_], n)
                for p, sp_ in zip(parts, spans, strict=False)}

    evaluate.batch = evaluate_batch  # type: ignore[attr-defined]
    return evaluate


def _chunks(e: sp.Expr) -> list:
    if not e.is_Add or len(e.args) <= CHUNK:
        return [e]
    args = e.args
    return [sp.Add(*args[k:k + CHUNK]) for k in range(0, len(args), CHUNK)]


def _assemble_batch(part: str, columns: Sequence[np.ndarray], n: int) -> np.ndarray:
    if part != "M":
        return np.stack(columns, axis=-1)
    rows = columns[0].shape[0]
    M = np.empty((rows, n, n))
    it = iter(columns)
    for i in range(n):
        for j in range(i + 1):
            M[:, i, j] = M[:, j, i] = next(it)
    return M


def recursive_expressions(chain: Chain, parts: Sequence[str] = PARTS) -> dict:
    """The recursive sympy model with every temporary inlined: no CSE, no expansion.

    Returns part → list of expressions, stored like :class:`NaiveModel` (M lower triangle).
    """
    s, plain = _symbols(chain), _plain_symbols(chain)
    rename = dict(zip(s.q + s.qd, plain.q + plain.qd, strict=False))
    out = {}
    for part in [p for p in PARTS if p in parts]:
        prog, outs = _programs(chain, s, part)
        env: dict = dict(rename)
        for sym, e in live_assignments(prog, outs):
            env[sym] = e.xreplace(env)
        out[part] = [sp.sympify(o).xreplace(env) for o in outs]
    return out


def lambdify_recursive(chain: Chain, parts: Sequence[str] = PARTS,
                       backend: str = "math") -> Callable:
    """``f(q, qd) -> dict`` of the inlined recursive model through ``lambdify`` (no CSE)."""
    _check_backend(backend)
    exprs = recursive_expressions(chain, parts)
    s = _plain_symbols(chain)
    return _lambdify(list(s.q) + list(s.qd), [exprs[p] for p in parts if p in exprs],
                     [p for p in parts if p in exprs], chain.n, backend)
