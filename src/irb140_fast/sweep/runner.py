"""One chunk of runs → rows: what every executor (thread, process, Dask worker) calls.

A worker rebuilds the nominal set-up from the (picklable) Sweep once per process and keeps
it; a run that diverges, is unstable, or is refused for its values (a step that does not
divide the sample period, a negative mass drawn from a normal) is a row with its status and
message, never an exception that stops the sweep.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import pickle
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

import numpy as np

from ..sim import Controller, SimResult, Trajectory, by_name
from ..sim.blas_threads import one_blas_thread
from ..sim.scenarios import build, select
from ..sim.simulate import simulate_many
from .parameters import Setup, apply
from .spec import RobotSpec, Sweep

#: Row columns after the run index and the varied values; "_j<k>" columns follow per joint.
COLUMNS = ("case", "controller", "status", "max_error_rad", "rms_error_rad", "final_error_rad",
           "peak_torque_nm", "saturation_time_s", "steps", "diverged_at_s")
PER_JOINT = ("max_error_rad", "rms_error_rad")
#: Arrays of a kept trace.
TRACE = ("t", "q", "qd", "tau", "q_ref")
#: What a run may be refused for by its values (a row with status "error"); anything else is
#: a bug and propagates.
RUN_ERRORS = (ValueError, ArithmeticError)

_SETUPS: dict[str, Setup] = {}
_LOCK = threading.Lock()


def _fresh(traj: Trajectory | None) -> Trajectory:
    if traj is None:
        raise ValueError("expected a scenario or a trajectory")  # refused by Sweep already
    return Trajectory(traj.breaks, traj.coefficients)


def _with_model(ctrl: Controller, model: RobotSpec | None) -> Controller:
    return ctrl if model is None else dataclasses.replace(ctrl, model=model.build())


def build_setup(sweep: Sweep) -> Setup:
    """The nominal set-up of ``sweep`` (built here, not taken from the caller's objects)."""
    spec = sweep.robot_spec
    robot = None if spec is None else spec.build()
    if sweep.scenario is not None:
        scenario, sim_opts = build(sweep.scenario, robot, **sweep.options)
        chosen = select(scenario, sweep.controller, sweep.case)[0]
        cases = {c.label: Setup(c.robot, c.trajectory, c.controller,
                                {**c.defaults, **sim_opts}, c.label) for c in scenario.cases}
        setup = Setup(chosen.robot, chosen.trajectory, chosen.controller,
                      {**chosen.defaults, **sim_opts}, chosen.label, cases)
    else:
        ctrl = sweep.controller if sweep.controller is not None else "flat"
        ctrl = by_name(ctrl) if isinstance(ctrl, str) else _with_model(ctrl,
                                                                        sweep.controller_model)
        setup = Setup(robot if robot is not None else RobotSpec().build(),
                      _fresh(sweep.trajectory), ctrl, dict(sweep.options), ctrl.name)
    for s in [setup, *setup.cases.values()]:  # the C structs once, before threads share them
        s.trajectory.c_struct(s.robot.c_library.ffi)
    return setup


#: What a set-up does not depend on: sweeps differing only in these share it.
_NOT_SETUP = ("runs", "seed", "vary", "keep")


def setup_key(sweep: Sweep) -> str:
    """Content hash of what ``build_setup`` reads (the sweep's description without its
    runs, seed, variations and keep): a worker builds each set-up once, whatever sweeps of
    it follow (a warm-up, a resumed or a larger sweep)."""
    plain = {k: v for k, v in sweep.describe().items() if k not in _NOT_SETUP}
    return hashlib.sha256(pickle.dumps(plain, protocol=4)).hexdigest()[:16]


def setup_of(sweep: Sweep) -> Setup:
    """The set-up of ``sweep`` in this process, built once."""
    token = setup_key(sweep)
    with _LOCK:
        if token not in _SETUPS:
            _SETUPS[token] = build_setup(sweep)
        return _SETUPS[token]


def _figures(res: SimResult) -> dict:
    """The SimResult error and torque figures (same formulas, so the same bits): the C
    loop's when the run was not recorded, else each array pass made once (the properties
    recompute q − q_ref for every figure, ~0.3 ms a run)."""
    n = len(res.joint_names)
    if not res.ok or res.samples == 0:
        nan = np.full(n, np.nan)
        return {"max": nan, "rms": nan, "final": nan, "torque": nan}
    if res.figures is not None:
        f = res.figures
        return {"max": f["max_error"], "rms": f["rms_error"], "final": f["final_error"],
                "torque": f["max_torque"]}
    e = res.q - res.q_ref
    return {"max": np.max(np.abs(e), axis=0), "rms": np.sqrt(np.mean(e ** 2, axis=0)),
            "final": np.max(np.abs(e[-1:]), axis=0), "torque": np.max(np.abs(res.tau), axis=0)}


def summarise(res: SimResult, n: int) -> dict:
    """The row figures of one SimResult (n joints), without the run index and values."""
    ok = res.ok
    f = _figures(res)
    row = {"controller": res.controller, "status": res.status,
           "max_error_rad": float(np.max(f["max"])),
           "rms_error_rad": float(np.sqrt(np.mean(f["rms"] ** 2))),
           "final_error_rad": float(np.max(f["final"])),
           "peak_torque_nm": float(np.max(f["torque"])),
           "saturation_time_s": float(np.max(res.saturation_time_s)) if ok else np.nan,
           "steps": int(res.steps),
           "diverged_at_s": np.nan if res.diverged_at_s is None else float(res.diverged_at_s),
           "message": "" if ok else res.message}
    for key, values in (("max_error_rad", f["max"]), ("rms_error_rad", f["rms"])):
        row.update(zip(_joint_columns(key, n), values.tolist()))
    return row


@functools.cache
def _joint_columns(key: str, n: int) -> tuple[str, ...]:
    """The per-joint columns of figure ``key``: ``key``_j1 … ``key``_j<n>."""
    return tuple(f"{key}_j{j + 1}" for j in range(n))


def _failed(ctrl: Controller, n: int, exc: Exception) -> dict:
    row = {"controller": ctrl.name, "status": "error", "steps": 0,
           "message": f"{type(exc).__name__}: {exc}"}
    for key in ("max_error_rad", "rms_error_rad", "final_error_rad", "peak_torque_nm",
                "saturation_time_s", "diverged_at_s"):
        row[key] = np.nan
    for key in PER_JOINT:
        for j in range(n):
            row[f"{key}_j{j + 1}"] = np.nan
    return row


def run_many(setup: Setup, values: list[dict], record: list[bool]
             ) -> list[tuple[dict, SimResult | None]]:
    """(row without the run index, the SimResult or None if refused) of every run with its
    ``values``, its trace recorded only with ``record`` (else the C loop computes the row's
    figures). The simulations go through ``simulate_many``: runs of one plant advance
    together in C, with the results of each run alone."""
    n = setup.robot.n
    start = time.perf_counter()
    calls: list[dict | Exception] = []
    for v, rec in zip(values, record):
        try:
            plant, traj, ctrl, options = apply(setup, v)
            calls.append(dict(options, robot=plant, trajectory=traj, controller=ctrl,
                              record=rec))
        except RUN_ERRORS as exc:
            calls.append(exc)
    ready = [c for c in calls if isinstance(c, dict)]
    results = iter(simulate_many(ready, return_exceptions=True))
    share = (time.perf_counter() - start) / max(len(values), 1)
    out = []
    for v, call in zip(values, calls):
        res = call if isinstance(call, Exception) else next(results)
        if isinstance(res, Exception) and not isinstance(res, RUN_ERRORS):
            raise res  # a bug, not a refused value
        ctrl = setup.controller if isinstance(call, Exception) else call["controller"]
        row = _failed(ctrl, n, res) if isinstance(res, Exception) else summarise(res, n)
        row["case"] = v.get("case", setup.label)
        row["wall_time_s"] = share
        out.append((row, None if isinstance(res, Exception) else res))
    return out


def _record(sweep: Sweep, index: int) -> bool:
    """Whether run ``index`` may be kept, so must be recorded (a predicate sees every row)."""
    return sweep.keep is not None and (callable(sweep.keep) or index < sweep.keep)


def _keep(sweep: Sweep, index: int, row: dict) -> bool:
    if sweep.keep is None:
        return False
    if callable(sweep.keep):
        return bool(sweep.keep(row))
    return index < sweep.keep


def run_chunk(sweep: Sweep, indices: np.ndarray, values: Mapping[str, np.ndarray]) -> dict:
    """Run ``indices`` with their varied ``values`` (columns from ``Plan.values``).

    Returns {"columns": {name: list}, "traces": {run index: {t, q, qd, tau, q_ref}}}: one
    entry per run in ``indices`` order, the run index in column "run".
    """
    if _DRIVING[0]:  # a driver's limit holds in this process (its own threads' chunks)
        return _run_chunk(sweep, indices, values)
    with one_blas_thread():  # a worker process's, or a call of its own
        return _run_chunk(sweep, indices, values)


#: Sweeps being driven in this process, each inside its one_blas_thread (see ``driving``).
_DRIVING = [0]


@contextmanager
def driving() -> Iterator[None]:
    """``one_blas_thread`` for a sweep's driver. The limit is process-wide and only its
    thread's counts (see ``sim.blas_threads``): the chunks its worker threads run skip
    their own, which would change nothing and cost ~1 ms each (threadpoolctl looks up
    every loaded library)."""
    with one_blas_thread():
        with _LOCK:
            _DRIVING[0] += 1
        try:
            yield
        finally:
            with _LOCK:
                _DRIVING[0] -= 1


def _run_chunk(sweep: Sweep, indices: np.ndarray, values: Mapping[str, np.ndarray]) -> dict:
    setup = setup_of(sweep)
    rows, traces = [], {}
    indices = np.asarray(indices, dtype=np.int64)
    values = dict(values)  # (a LazyValues drawn here, once)
    run_values = [{k: v[pos].item() if isinstance(v[pos], np.generic) else v[pos]
                   for k, v in values.items()} for pos in range(len(indices))]
    done = run_many(setup, run_values, [_record(sweep, int(i)) for i in indices])
    for pos, (index, (row, res)) in enumerate(zip(indices, done)):
        # A varied "case" or "controller" keeps its declared value (the name it was given).
        full = {"run": int(index), **row, **{k: values[k][pos] for k in values}}
        if res is not None and _keep(sweep, int(index), full):
            traces[int(index)] = {k: getattr(res, k) for k in TRACE}
        rows.append(full)
    names = list(rows[0]) if rows else []
    return {"columns": {k: [r[k] for r in rows] for k in names}, "traces": traces}
