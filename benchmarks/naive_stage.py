"""The naive symbolic paths, measured: expanded closed forms by subs/evalf and lambdify, and
the recursive sympy model lambdified without CSE (:mod:`.naive`, which needs sympy).

An evaluation (op ``terms``) is M(q), C(q, qd)·qd and G(q) at one state, which is what a
simulation step needs per dynamics call. ``--quick`` evaluates a subset (stated in the label)
and skips the naive scenario rows.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from irb140_fast.robot import Robot

from .scenario import Tracking, python_loop, terms_dynamics
from .timing import Progress, Skip, extrapolate, summarise

if TYPE_CHECKING:
    from .naive import NaiveModel


@dataclass
class NaiveConfig:
    quick: bool
    repeats: int            # timed evaluations for the fast paths
    subs_repeats: int       # timed subs/evalf evaluations (each takes seconds)
    scenario_steps: int     # prefix length for the lambdified paths
    subs_steps: int         # prefix length for subs/evalf
    batch_rows: int


@dataclass
class NaiveReport:
    results: list = field(default_factory=list)
    skips: list = field(default_factory=list)
    info: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)


def _states(robot: Robot, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    # fresh states for every timed evaluation: sympy caches results of repeated arguments
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(count, rng)
    qd = rng.uniform(-1.0, 1.0, (count, robot.n))
    return list(zip(q, qd, strict=False))


def _reference(robot: Robot, q: np.ndarray, qd: np.ndarray) -> dict:
    g = robot.gravity(q)
    return {"M": robot.mass_matrix(q), "G": g, "cqd": robot.nle(q, qd) - g}


def _rel_err(got: dict, robot: Robot, q: np.ndarray, qd: np.ndarray) -> float:
    ref = _reference(robot, q, qd)
    err = 0.0
    for k, v in got.items():
        r = ref[k]
        if v.shape != r.shape:  # a subset (one M entry)
            r = r.ravel()[: v.size].reshape(v.shape)
        err = max(err, float(np.max(np.abs(v - r)) / max(1e-300, np.max(np.abs(r)))))
    return err


def run(robot: Robot, scn: Tracking, cfg: NaiveConfig, progress: Progress) -> NaiveReport:
    """Every naive row; on ImportError (no sympy) everything is a Skip."""
    rep = NaiveReport()
    try:
        from . import naive  # sympy: optional
    except ImportError as exc:
        for path in ("naive-subs", "naive-lambdify-numpy", "naive-lambdify-math",
                     "naive-recursive"):
            rep.skips.append(Skip("terms", path, "naive symbolic path",
                                  f"needs sympy (pip install 'irb140-fast[codegen]'): {exc}"))
        return rep
    progress.step("naive: expanded closed forms (" + ("load or build" if cfg.quick
                                                     else "build, timed") + ")")
    t0 = time.perf_counter()
    model = naive.load_or_build(robot.chain, rebuild=not cfg.quick)
    load_s = time.perf_counter() - t0
    rep.info.update(terms=model.terms(), cached=model.cached,
                    cache_file=str(naive.cache_path(robot.chain)),
                    expansion_seconds=model.build_seconds,
                    load_or_build_seconds=load_s)
    if model.cached:
        rep.info["note"] = ("loaded from the disk cache in this run; expansion_seconds were "
                            "measured when the cache was built")
    else:
        for part, s in model.build_seconds.items():
            rep.results.append(summarise(f"naive-build-{part}", "sympy", f"expand {part} "
                                         "(polynomial ring over the recursive program)",
                                         [s], 1, per="build"))
    parts = ("G", "M") if cfg.quick else naive.PARTS
    subset = "" if not cfg.quick else " [subset: G and M only, --quick]"
    t0 = time.perf_counter()
    for p in parts:
        model.expressions(p)
    rep.info["sympy_expressions_seconds"] = time.perf_counter() - t0
    _subs(robot, model, naive, cfg, rep, progress)
    evaluators = _lambdified(robot, model, naive, cfg, parts, subset, rep, progress)
    if cfg.quick:
        for path in ("naive-subs", *evaluators):
            rep.skips.append(Skip("tracking", path, "naive path, 5 s scenario",
                                  "--quick builds G and M only; C·qd is needed"))
        return rep
    _scenario(robot, scn, cfg, model, naive, evaluators, rep, progress)
    return rep


def _subs(robot: Robot, model: NaiveModel, naive: ModuleType, cfg: NaiveConfig, rep: NaiveReport,
          progress: Progress) -> None:
    states = _states(robot, cfg.subs_repeats + 1, seed=11)
    if cfg.quick:
        progress.step("naive: subs/evalf of G and M[0,0]")
        e00 = model.mass_entry(0, 0)

        def m00(q: np.ndarray, qd: np.ndarray) -> dict:
            vals = dict(zip(model.q, map(float, q), strict=True))
            return {"M": np.array([[float(e00.subs(vals).evalf())]])}

        for what, fn in (("G", lambda q, qd: naive.subs_evalf(model, q, qd, ("G",))),
                         ("M[0,0]", m00)):
            samples = []
            for q, qd in states[1:]:
                t0 = time.perf_counter()
                got = fn(q, qd)
                samples.append(time.perf_counter() - t0)
            rep.checks[f"naive-subs {what} rel err"] = _rel_err(got, robot, q, qd)
            op = "naive-G" if what == "G" else "naive-M00"
            rep.results.append(summarise(op, "naive-subs", f"subs/evalf of expanded {what}",
                                         samples, 1))
        return
    progress.step("naive: subs/evalf of M, C·qd, G (seconds each)")
    samples = []
    for q, qd in states[1:]:
        t0 = time.perf_counter()
        got = naive.subs_evalf(model, q, qd)
        samples.append(time.perf_counter() - t0)
    rep.checks["naive-subs rel err"] = _rel_err(got, robot, q, qd)
    rep.results.append(summarise("terms", "naive-subs", "subs/evalf of expanded M, C·qd, G",
                                 samples, 1))


def _lambdified(robot: Robot, model: NaiveModel, naive: ModuleType, cfg: NaiveConfig,
                parts: tuple, subset: str, rep: NaiveReport, progress: Progress) -> dict:
    """Build and time the lambdified paths; returns path → evaluator."""
    op = "terms" if not cfg.quick else "naive-GM"
    states = _states(robot, 64, seed=12)
    out: dict[str, Callable] = {}
    builders = {
        "naive-lambdify-numpy": ("lambdify (numpy) of expanded",
                                 lambda: naive.lambdified(model, "numpy", parts)),
        "naive-lambdify-math": ("lambdify (math) of expanded",
                                lambda: naive.lambdified(model, "math", parts)),
        "naive-recursive": ("lambdify (math) of the recursive model, no CSE",
                            lambda: naive.lambdify_recursive(robot.chain, parts, "math")),
    }
    for path, (label, make) in builders.items():
        progress.step(f"naive: {label}")
        t0 = time.perf_counter()
        fn = make()
        build = time.perf_counter() - t0
        rep.results.append(summarise(f"naive-lambdify-build{'-GM' if cfg.quick else ''}",
                                     path, f"{label}: lambdify time{subset}", [build], 1,
                                     per="build"))
        fn(*states[0])  # warm-up
        samples = []
        for r in range(cfg.repeats):
            q, qd = states[1 + r % (len(states) - 1)]
            t0 = time.perf_counter()
            got = fn(q, qd)
            samples.append(time.perf_counter() - t0)
        rep.checks[f"{path} rel err"] = _rel_err(got, robot, q, qd)
        rep.results.append(summarise(op, path, f"{label}{subset}", samples, 1))
        out[path] = fn
        if path == "naive-lambdify-numpy":
            _batch(robot, fn, cfg, op, path, f"{label}, vectorised batch{subset}", rep)
    return out


def _batch(robot: Robot, fn: Callable, cfg: NaiveConfig, op: str, path: str, label: str,
           rep: NaiveReport) -> None:
    rng = np.random.default_rng(13)
    Q = robot.random_configuration(cfg.batch_rows, rng)
    QD = rng.uniform(-1.0, 1.0, Q.shape)
    samples = []
    for _ in range(3):
        t0 = time.perf_counter()
        fn.batch(Q, QD)  # type: ignore[attr-defined]  # set by naive._lambdify
        samples.append((time.perf_counter() - t0) / cfg.batch_rows)
    rep.results.append(summarise(op, path + "-batch", label + f" (per row, N={cfg.batch_rows})",
                                 samples, cfg.batch_rows, per="row"))


def _scenario(robot: Robot, scn: Tracking, cfg: NaiveConfig, model: NaiveModel, naive: ModuleType,
              evaluators: dict, rep: NaiveReport, progress: Progress) -> None:
    paths = {"naive-subs": (lambda q, qd: naive.subs_evalf(model, q, qd), cfg.subs_steps),
             **{p: (f, cfg.scenario_steps) for p, f in evaluators.items()}}
    labels = {"naive-subs": "subs/evalf of expanded M, C·qd, G",
              "naive-lambdify-numpy": "lambdify (numpy) of expanded",
              "naive-lambdify-math": "lambdify (math) of expanded",
              "naive-recursive": "lambdify (math) of the recursive model, no CSE"}
    for path, (fn, steps) in paths.items():
        progress.step(f"naive scenario: {labels[path]} ({steps} steps)")
        rnea, fd = terms_dynamics(fn)
        # a window mid-run: at the start the robot rests at angles whose sines are exactly
        # 0, which would make subs/evalf unrepresentatively cheap
        start = scn.steps // 2
        seconds, _ = python_loop(scn, rnea, fd, steps, start=start)
        base = summarise("tracking", path, labels[path], [seconds], steps, per="run")
        rep.results.append(extrapolate(
            base, scn.steps / steps, "tracking", path,
            f"{labels[path]}, Python RK4 loop",
            basis=f"{steps} of {scn.steps} steps timed from t = {start * scn.dt:g} s "
                  f"({seconds:.3g} s; 5 evaluations of M, C·qd, G per step), scaled by "
                  f"{scn.steps // steps}"))
