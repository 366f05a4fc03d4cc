"""What a varied parameter takes: random distributions, grids, seeds and QMC designs.

Every distribution is a small frozen dataclass (picklable, comparable) that checks itself when
built, so an empty range or an empty grid is refused before anything runs. How values are
drawn per run index lives in ``plan``; here each kind only says how to turn its random input
into a value:

- *independent* kinds (``uniform``, ``normal``, ``log_uniform``, ``choice``, ``seeds``) draw
  from the run's own generator: ``draw(rng)``;
- ``grid`` values are enumerated: the grid parameters form a Cartesian product and run i
  takes cell i mod (number of cells);
- *design* kinds (``latin_hypercube``, ``sobol``) are one joint scipy.stats.qmc design over all
  runs and every parameter of that kind: ``from_unit(u)`` maps its column in [0, 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import SupportsFloat

import numpy as np

#: Largest seed ``seeds()`` draws (the C simulator takes a 64-bit seed; Parquet an int64).
SEED_BOUND = 2 ** 63 - 1


def _finite(x: object, what: str) -> float:
    if isinstance(x, str | bytes) or not isinstance(x, SupportsFloat):
        raise ValueError(f"{what}: expected a finite number, got {x!r}")
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"{what}: expected a finite number, got {x!r}")
    return v


def _range(low: object, high: object, kind: str) -> tuple[float, float]:
    lo, hi = _finite(low, f"{kind} low"), _finite(high, f"{kind} high")
    if not lo < hi:
        raise ValueError(f"{kind}({lo!r}, {hi!r}): empty range, expected low < high")
    return lo, hi


class Distribution:
    """Base of every kind; ``mode`` is "independent", "grid" or "design"."""

    mode = "independent"

    def draw(self, rng: np.random.Generator) -> object:
        """One run's value from its own generator (independent kinds only)."""
        raise TypeError(f"{type(self).__name__}: values are enumerated (grid) or designed "
                        f"(QMC), not drawn per run")

    def describe(self) -> dict:
        """JSON-ready {kind: arguments} (the TOML schema), for sweep.json and summaries."""
        raise NotImplementedError


@dataclass(frozen=True)
class Uniform(Distribution):
    low: float
    high: float

    def __post_init__(self) -> None:
        lo, hi = _range(self.low, self.high, "uniform")
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))

    def describe(self) -> dict:
        return {"uniform": [self.low, self.high]}


@dataclass(frozen=True)
class Normal(Distribution):
    mean: float
    std: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "mean", _finite(self.mean, "normal mean"))
        std = _finite(self.std, "normal std")
        if not std > 0:
            raise ValueError(f"normal std: expected a standard deviation > 0, got {self.std!r}")
        object.__setattr__(self, "std", std)

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.normal(self.mean, self.std))

    def describe(self) -> dict:
        return {"normal": [self.mean, self.std]}


@dataclass(frozen=True)
class LogUniform(Distribution):
    low: float
    high: float

    def __post_init__(self) -> None:
        lo, hi = _range(self.low, self.high, "log_uniform")
        if not lo > 0:
            raise ValueError(f"log_uniform({lo!r}, {hi!r}): expected 0 < low < high")
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    def draw(self, rng: np.random.Generator) -> float:
        return float(np.exp(rng.uniform(np.log(self.low), np.log(self.high))))

    def describe(self) -> dict:
        return {"log_uniform": [self.low, self.high]}


def _values(values: object, kind: str) -> tuple:
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence | np.ndarray):
        raise ValueError(f"{kind}: expected a list of values, got {values!r}")
    out = tuple(v.item() if isinstance(v, np.generic) else v for v in values)
    if not out:
        raise ValueError(f"{kind}: empty list, expected at least one value")
    if len(set(map(repr, out))) != len(out):
        raise ValueError(f"{kind}: repeated values in {list(out)!r}")
    for v in out:
        if not isinstance(v, (bool, int, float, str)) or (isinstance(v, float)
                                                          and not math.isfinite(v)):
            raise ValueError(f"{kind}: expected finite numbers or strings, got {v!r}")
    return out


@dataclass(frozen=True)
class Grid(Distribution):
    values: tuple
    mode = "grid"

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _values(self.values, "grid"))

    def describe(self) -> dict:
        return {"grid": list(self.values)}


@dataclass(frozen=True)
class Choice(Distribution):
    values: tuple
    p: tuple | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _values(self.values, "choice"))
        if self.p is not None:
            p = np.asarray(self.p, dtype=float)
            if (p.shape != (len(self.values),) or not np.all(np.isfinite(p)) or np.any(p < 0)
                    or not abs(p.sum() - 1.0) < 1e-9):
                raise ValueError(f"choice p: expected {len(self.values)} probabilities >= 0 "
                                 f"summing to 1, got {self.p!r}")
            object.__setattr__(self, "p", tuple(float(x) for x in p))

    def draw(self, rng: np.random.Generator) -> object:
        return self.values[int(rng.choice(len(self.values), p=self.p))]

    def describe(self) -> dict:
        return {"choice": list(self.values)} | ({} if self.p is None else {"p": list(self.p)})


@dataclass(frozen=True)
class Seeds(Distribution):
    """An integer seed per run (for the simulator's measurement noise), in [0, 2^63)."""

    def draw(self, rng: np.random.Generator) -> int:
        return int(rng.integers(0, SEED_BOUND))

    def describe(self) -> dict:
        return {"seeds": True}


@dataclass(frozen=True)
class Design(Distribution):
    """One column of a joint QMC design: ``method`` "latin_hypercube" or "sobol", mapped
    to [low, high) (log-uniformly with ``log=True``)."""

    method: str
    low: float
    high: float
    log: bool = False
    mode = "design"

    def __post_init__(self) -> None:
        if self.method not in ("latin_hypercube", "sobol"):
            raise ValueError(f"design method: expected 'latin_hypercube' or 'sobol', got "
                             f"{self.method!r}")
        lo, hi = _range(self.low, self.high, self.method)
        if self.log and not lo > 0:
            raise ValueError(f"{self.method}({lo!r}, {hi!r}, log=True): expected 0 < low")
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)
        object.__setattr__(self, "log", bool(self.log))

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        if self.log:
            a, b = np.log(self.low), np.log(self.high)
            return np.exp(a + (b - a) * u)
        return self.low + (self.high - self.low) * u

    def describe(self) -> dict:
        return {self.method: [self.low, self.high]} | ({"log": True} if self.log else {})


def uniform(low: float, high: float) -> Uniform:
    """Uniform on [low, high)."""
    return Uniform(low, high)


def normal(mean: float, std: float) -> Normal:
    """Gaussian N(mean, std²)."""
    return Normal(mean, std)


def log_uniform(low: float, high: float) -> LogUniform:
    """log-uniform on [low, high), 0 < low (gains, step sizes, rates)."""
    return LogUniform(low, high)


def grid(values: Sequence) -> Grid:
    """Every value in turn; several grids form their Cartesian product (the grid cells)."""
    return Grid(tuple(values) if isinstance(values, Sequence | np.ndarray) else values)


def choice(values: Sequence, p: Sequence[float] | None = None) -> Choice:
    """One of ``values`` at random per run (probabilities ``p``, default equal)."""
    return Choice(tuple(values) if isinstance(values, Sequence | np.ndarray) else values,
                  None if p is None else tuple(p))


def seeds() -> Seeds:
    """A fresh noise seed per run, derived from the run index."""
    return Seeds()


def latin_hypercube(low: float, high: float, log: bool = False) -> Design:
    """A Latin-hypercube column on [low, high): all such parameters form one design."""
    return Design("latin_hypercube", low, high, log)


def sobol(low: float, high: float, log: bool = False) -> Design:
    """A scrambled Sobol' column on [low, high): all such parameters form one design."""
    return Design("sobol", low, high, log)


#: TOML/dict form {kind: arguments} → constructor (``from_config``).
KINDS: dict[str, Callable[..., Distribution]] = {
    "uniform": uniform, "normal": normal, "log_uniform": log_uniform, "grid": grid,
    "choice": choice, "seeds": seeds, "latin_hypercube": latin_hypercube, "sobol": sobol}


def from_config(name: str, spec: object) -> Distribution:
    """A distribution from its TOML form: ``{uniform = [0, 6]}``, ``{grid = [40, 100]}``,
    ``{choice = ["flat", "pid"], p = [0.5, 0.5]}``, ``"seeds"``, ``{sobol = [1, 2], log = true}``,
    or a bare list (a grid)."""
    if isinstance(spec, Distribution):
        return spec
    if spec == "seeds" or spec == {"seeds": True}:
        return seeds()
    if isinstance(spec, list):
        return grid(spec)
    if not isinstance(spec, dict):
        raise ValueError(f"vary.{name}: expected {{kind = arguments}} with kind one of "
                         f"{sorted(KINDS)}, got {spec!r}")
    kinds = [k for k in spec if k in KINDS]
    extra = sorted(set(spec) - set(kinds) - {"p", "log"})
    if len(kinds) != 1 or extra:
        raise ValueError(f"vary.{name}: expected exactly one kind of {sorted(KINDS)} (plus "
                         f"'p' for choice, 'log' for a design), got keys {sorted(spec)}")
    kind, args = kinds[0], spec[kinds[0]]
    try:
        if kind in ("grid", "choice"):
            return KINDS[kind](args, **({"p": spec["p"]} if "p" in spec else {}))
        if not isinstance(args, list) or len(args) != 2:
            raise ValueError(f"expected two numbers [a, b], got {args!r}")
        more = {"log": spec["log"]} if "log" in spec else {}
        return KINDS[kind](*args, **more)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"vary.{name}: {exc}") from None
