"""Run index → varied values, the same whoever computes them.

Run i's independent draws come from its own generator, ``SeedSequence(seed, spawn_key=(i,
crc32(name)))``: the i-th child of ``SeedSequence(seed)`` (what ``spawn`` would hand out),
split once more per parameter, so a parameter's values do not change when another
parameter is added. Grid parameters enumerate their Cartesian product: run i takes cell
i mod cells (the first grid varies slowest). QMC design columns (Latin hypercube, Sobol')
come from one scipy.stats.qmc design over all runs, seeded the same way. Nothing depends on
which executor, worker or chunk asks for an index.
"""

from __future__ import annotations

import threading
import zlib
from collections.abc import Iterator, Mapping
from functools import cached_property

import numpy as np

from .distributions import Design, Distribution, Grid, Seeds
from .spec import Sweep

DESIGN_KEY = 2 ** 32 - 1  # spawn_key (DESIGN_KEY, crc): never a run's (i, crc), i < 2^31


def _key(name: str) -> int:
    return zlib.crc32(name.encode())


def dtype_of(dist: Distribution) -> type:
    """A parameter's column type, from its distribution (so every chunk agrees): int64 for
    seeds and integer lists, object for names, float64 otherwise."""
    if isinstance(dist, Seeds):
        return np.int64
    values = getattr(dist, "values", None)
    if values is None:
        return np.float64
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.int64
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.float64
    return object


class Plan:
    """The varied values of every run of ``sweep``."""

    def __init__(self, sweep: Sweep) -> None:
        self.sweep = sweep
        self.names = list(sweep.vary)
        self.grids = {k: d for k, d in sweep.vary.items() if isinstance(d, Grid)}
        self.shape = tuple(len(d.values) for d in self.grids.values())
        self.cells = int(np.prod(self.shape)) if self.shape else 1

    @cached_property
    def _designs(self) -> dict[str, np.ndarray]:
        """Each design parameter's values for every run (one joint design per method)."""
        from scipy.stats import qmc

        out: dict[str, np.ndarray] = {}
        for method in ("latin_hypercube", "sobol"):
            names = [k for k, d in self.sweep.vary.items()
                     if isinstance(d, Design) and d.method == method]
            if not names:
                continue
            seq = np.random.SeedSequence(self.sweep.seed, spawn_key=(DESIGN_KEY, _key(method)))
            rng = np.random.default_rng(seq)
            runs = self.sweep.runs
            engine = qmc.LatinHypercube if method == "latin_hypercube" else qmc.Sobol
            try:
                sampler = engine(d=len(names), rng=rng)
            except TypeError:  # scipy < 1.15 names the generator `seed`
                sampler = engine(d=len(names), seed=rng)
            if method == "latin_hypercube":
                u = sampler.random(runs)
            else:  # a power-of-two Sobol' sequence keeps its balance; the first runs taken
                u = sampler.random_base2(max(0, int(np.ceil(np.log2(runs)))))[:runs]
            for col, name in enumerate(names):
                out[name] = self._design(name).from_unit(u[:, col])
        return out

    def _design(self, name: str) -> Design:
        dist = self.sweep.vary[name]
        assert isinstance(dist, Design)  # names were selected by kind
        return dist

    def cell(self, index: int) -> tuple[int, ...]:
        """The grid cell (one index per grid parameter) of run ``index``."""
        if not self.shape:
            return ()
        return tuple(int(c) for c in np.unravel_index(index % self.cells, self.shape))

    def run_values(self, index: int) -> dict[str, object]:
        """{name: value} of run ``index`` (0 <= index < runs)."""
        if not 0 <= index < self.sweep.runs:
            raise IndexError(f"run index {index} outside [0, {self.sweep.runs})")
        cell = dict(zip(self.grids, self.cell(index)))
        out: dict[str, object] = {}
        for name, dist in self.sweep.vary.items():
            if name in cell:
                out[name] = self.grids[name].values[cell[name]]
            elif isinstance(dist, Design):
                out[name] = float(self._designs[name][index])
            else:
                seq = np.random.SeedSequence(self.sweep.seed, spawn_key=(index, _key(name)))
                out[name] = dist.draw(np.random.default_rng(seq))
        return out

    def values(self, indices: np.ndarray) -> dict[str, np.ndarray]:
        """Columns {name: (len(indices),)} for the given run indices."""
        rows = [self.run_values(int(i)) for i in indices]
        return {name: np.array([r[name] for r in rows], dtype=dtype_of(self.sweep.vary[name]))
                for name in self.names}


class LazyValues(Mapping[str, np.ndarray]):
    """``plan.values(indices)``, computed on first use: by the thread that runs the chunk
    (a sweep on threads then draws its values in its workers, not all first in the
    driver); the same columns whoever computes them."""

    def __init__(self, plan: Plan, indices: np.ndarray) -> None:
        self._plan, self._indices = plan, indices
        self._values: dict[str, np.ndarray] | None = None
        self._lock = threading.Lock()

    def _columns(self) -> dict[str, np.ndarray]:
        with self._lock:
            if self._values is None:
                self._values = self._plan.values(self._indices)
            return self._values

    def __getitem__(self, name: str) -> np.ndarray:
        return self._columns()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns())

    def __len__(self) -> int:
        return len(self._columns())
