"""``simulate``: one closed-loop run, the whole loop in one C call.

The time grid: the integrator step ``dt``; the sample period 1/``control_rate`` (default
``dt``), a whole number of steps. With ``control="zoh"`` the controller runs once per sample
period and its torque is held; with ``"continuous"`` it runs at every integrator stage (as
the paper's Simulink model) and samples are only recorded at that rate. Adaptive scipy
integrators (``integrator="dop853"``, ``"radau"``, …) run the same C right-hand side as a
reference, for integration-error measurements and stiff cases.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._arrays import as_integer, as_scalar, as_vector, real_array
from .._typing import RobotLike
from ..kinematics.ik import has_closed_form, numerical_ik
from ..kinematics.paths import CartesianPath
from ..robot import Robot
from ._cbind import INTEGRATORS, MODES, SIM_BAD_SETUP, CSim
from .controllers import Controller, by_name
from .result import SimResult
from .scipy_integration import DEFAULT_MAX_EVALUATIONS, SCIPY_METHODS, Outcome, run_reference
from .stability import check_loops, reference_states, setup_loop
from .task import TaskReference, tool_errors
from .trajectory import Trajectory, hold

DEFAULT_BLOWUP = 1e6        # |q| (rad) or |qd| (rad/s) beyond this is divergence
DEFAULT_MAX_STEPS = 20_000_000
DEFAULT_MAX_SAMPLES = 2_000_000
#: Runs per C group in simulate_many: enough for full lane vectors, few enough that the
#: group's states stay in cache (measured: groups of 16-80 runs, multiples of LANE_RUNS, cost
#: the same per run, 320 more).
GROUP_RUNS = 64
#: Runs per lane vector of the batch kernels on the widest lane set (AVX-512: 8 doubles; AVX2's
#: 4 divides it): a group's last part-filled vector runs padded (half full or more) or through
#: the one-state calls (3-4 times a lane row's cost), so callers cutting work into groups cut
#: at multiples.
LANE_RUNS = 8


@dataclass(frozen=True)
class _Grid:
    dt: float
    substeps: int
    periods: int
    t0: float

    @property
    def period(self) -> float:
        return self.dt * self.substeps


def simulate(robot: RobotLike, trajectory: Trajectory | CartesianPath | TaskReference,
             controller: Controller | str = "flat", *,
             duration: float | None = None, dt: float = 1e-3, integrator: str = "rk4",
             control: str = "continuous", control_rate: float | None = None,
             q0: np.ndarray | None = None, qd0: np.ndarray | None = None,
             saturate: bool | np.ndarray = True, noise_q: ArrayLike | None = None,
             noise_qd: ArrayLike | None = None, seed: int = 0,
             blowup: float = DEFAULT_BLOWUP,
             max_steps: int | None = None, rtol: float = 1e-10,
             atol: float = 1e-12, jacobian: str = "analytic",
             newton_tol: float | None = None, record: bool = True) -> SimResult:
    """Simulate ``robot`` tracking ``trajectory`` under ``controller``.

    Args:
        robot: the plant (an irb140_fast Robot). The controller uses ``controller.model`` if
            set (a different model: perturbed inertias, payload), else the plant.
        trajectory: reference in the robot's joint angles, n joints; or, for the
            task-space controller (``task_flat_feedback()``, its ``task`` left None), the
            tool's path itself: a TaskReference, or a CartesianPath run in ``duration``
            s (quintic timing). The run then starts at rest at ``q0`` (default: the IK of
            the path's start, closed form nearest 0, else numerical from 0); ``q_ref``
            records q0 held (a path has no joint reference) and ``notes["tool"]`` the tool
            errors (mm, mrad) of a run that ended ok.
        controller: a Controller, or a name for ``controllers.by_name`` ("flat", "pd", …).
        duration: simulated time, s (default: the trajectory's).
        dt: integrator step, s (fixed-step integrators; the default sample period).
        integrator: "rk4", "euler" (semi-implicit) or "sdirk3" (L-stable implicit, order 3,
            for stiff loops such as PD on a light wrist) in C; or a scipy ``solve_ivp`` method
            ("dop853", "rk45", "radau", "bdf", "lsoda") on the same C right-hand side.
        control: "continuous" or "zoh" (zero-order hold at ``control_rate``).
        control_rate: control (zoh) and sampling rate, Hz; 1/(control_rate dt) must be whole.
        q0, qd0: initial state (n,) (default: the reference at its start: matching ICs).
        saturate: clip torques at ``robot.effort_limits`` (True), not at all (False), or at
            the given (n,) limits, N·m.
        noise_q, noise_qd: standard deviation of Gaussian measurement noise (scalar or (n,)),
            rad and rad/s; drawn per control evaluation from ``seed``.
        blowup: |q| or |qd| beyond this ends the run as diverged.
        max_steps: refuse runs needing more fixed integrator steps than this (default
            20,000,000); the scipy integrators stop with a ValueError after this many
            right-hand-side evaluations (default 1,000,000: an explicit method on a stiff
            loop would otherwise run for hours).
        rtol, atol: tolerances of the scipy integrators.
        jacobian: sdirk3's Newton matrix: "analytic" (the derivative kernels of plant and
            controller model, chained through the control law; the task-space controller's
            acceleration by finite differences) or "fd" (forward differences of the whole
            right-hand side, 3n + 1 evaluations: the former method, for comparison).
        newton_tol: sdirk3's Newton tolerance on |dY| / (1 + |Y|), in (0, 1e-3] (default
            None: 1e-12, far below any step's truncation error); a looser one for a long
            step costs fewer iterations and Jacobians (see csrc/sdirk3.c). Other
            integrators ignore it.
        record: keep the sampled arrays (True); False keeps none (empty arrays) and reports
            the error and torque figures of every sample in ``SimResult.figures``, computed
            in the C loop (fixed-step integrators; not for a Cartesian path, whose tool
            errors need the trace): what a sweep of thousands of runs needs.

    Returns:
        A SimResult: arrays, error summaries, status ("ok", "diverged", "unstable",
        "singular": the task-space controller met a singular Jacobian and stopped, or
        "not_converged": sdirk3's Newton iteration failed even on a step split 32 times).
    """
    return _execute(_prepare(robot, trajectory, controller, duration, dt, integrator, control,
                             control_rate, q0, qd0, saturate, noise_q, noise_qd, seed, blowup,
                             max_steps, rtol, atol, jacobian, newton_tol, record))


def simulate_many(calls: Sequence[Mapping[str, Any]],
                  return_exceptions: bool = False) -> list[SimResult | Exception]:
    """``[simulate(**call) for call in calls]``, with the runs that can share their plant's
    forward dynamics advanced together in C.

    Runs of one compiled plant (any parameter vectors: payloads, masses), RK4 under
    zero-order hold, one step, sample period and duration and ``record=False`` (what a sweep
    runs) go to the C simulator in groups of up to GROUP_RUNS: every integrator stage
    evaluates the forward dynamics of all of them in one batch call of lane vectors. Each
    result equals its own ``simulate(**call)`` bit for bit (states, figures, status,
    stability verdict), except ``wall_time_s``: the group's time shared equally. Other runs
    are simulated one by one.

    Args:
        calls: keyword arguments of ``simulate``, one mapping per run (``robot``,
            ``trajectory``, ``controller`` included).
        return_exceptions: an error of one run (a bad value) is returned in its place
            instead of raised.

    Returns:
        One SimResult (or exception) per call, in order.
    """
    results: list[SimResult | Exception | None] = [None] * len(calls)
    groups: dict[tuple, list[tuple[int, _Run]]] = {}
    for i, call in enumerate(calls):
        try:
            run = _prepare(*_arguments(call))
        except Exception as exc:  # noqa: BLE001 - handed back when asked to
            if not return_exceptions:
                raise
            results[i] = exc
            continue
        groups.setdefault(_group_key(run, i), []).append((i, run))
    for key, members in groups.items():
        for part in range(0, len(members), GROUP_RUNS):
            chunk = members[part:part + GROUP_RUNS]
            grouped = key[0] == "group" and len(chunk) > 1
            outcomes = _run_group([r for _, r in chunk]) if grouped else None
            for pos, (i, run) in enumerate(chunk):
                try:
                    results[i] = _execute(run) if outcomes is None \
                        else _finish(run, *outcomes[pos])
                except Exception as exc:  # noqa: BLE001
                    if not return_exceptions:
                        raise
                    results[i] = exc
    return results  # type: ignore[return-value]


@dataclass
class _Run:
    """A checked ``simulate`` call with its C setup built and reset, not yet run."""

    robot: RobotLike
    ctrl: Controller
    traj: Trajectory
    task: TaskReference | None
    grid: _Grid
    csim: CSim
    integrator: str
    control: str
    record: bool
    q0: np.ndarray
    qd0: np.ndarray
    rtol: float
    atol: float
    max_steps: int


def _prepare(robot: RobotLike, trajectory: Trajectory | CartesianPath | TaskReference,
             controller: Controller | str, duration: float | None, dt: float, integrator: str,
             control: str, control_rate: float | None, q0: np.ndarray | None,
             qd0: np.ndarray | None, saturate: bool | np.ndarray, noise_q: ArrayLike | None,
             noise_qd: ArrayLike | None, seed: int, blowup: float, max_steps: int | None,
             rtol: float, atol: float, jacobian: str, newton_tol: float | None,
             record: bool) -> _Run:
    """The checks and C setup of ``simulate`` (its arguments, in its order)."""
    check_robot(robot)
    n = robot.n
    ctrl = by_name(controller) if isinstance(controller, str) else controller
    if not isinstance(ctrl, Controller):
        raise TypeError(f"controller: expected a Controller or a name, got {type(ctrl).__name__}")
    if not isinstance(record, bool):
        raise TypeError(f"record: expected True or False, got {record!r}")
    task = None
    if isinstance(trajectory, CartesianPath | TaskReference):
        if not record:
            raise ValueError("record=False: a Cartesian-path run needs its trace for the "
                             "tool errors; use record=True")
        task, ctrl, trajectory, q0 = _task_setup(robot, trajectory, ctrl, duration, q0)
    traj = _check_trajectory(trajectory, n)
    if not isinstance(control, str) or control not in MODES:
        raise ValueError(f"control: expected one of {sorted(MODES)}, got {control!r}")
    if not isinstance(integrator, str) or (integrator not in INTEGRATORS
                                           and integrator not in SCIPY_METHODS):
        raise ValueError(f"integrator: expected one of "
                         f"{sorted(INTEGRATORS) + sorted(SCIPY_METHODS)}, got {integrator!r}")
    adaptive = integrator in SCIPY_METHODS
    if adaptive and not record:
        raise ValueError(f"record=False: only for the fixed-step C integrators "
                         f"{sorted(INTEGRATORS)}, got integrator={integrator!r}")
    if max_steps is None:
        max_steps = DEFAULT_MAX_EVALUATIONS if adaptive else DEFAULT_MAX_STEPS
    max_steps, seed = as_integer(max_steps, "max_steps", 1), as_integer(seed, "seed")
    rtol, atol = positive(rtol, "rtol"), positive(atol, "atol")
    grid = _grid(traj, dt, control_rate, duration, max_steps, adaptive)
    qr0, qdr0 = reference_start(traj)  # grid.t0 is the reference's start
    q0 = qr0 if q0 is None else _vector(q0, "q0", n)
    qd0 = qdr0 if qd0 is None else _vector(qd0, "qd0", n)
    limits = tau_limits(robot, saturate)
    nq, nqd = _noise(noise_q, "noise_q", n), _noise(noise_qd, "noise_qd", n)
    blowup = positive(blowup, "blowup")
    if jacobian not in ("analytic", "fd"):
        raise ValueError(f"jacobian: expected 'analytic' or 'fd', got {jacobian!r}")
    tol = _newton_tol(newton_tol)
    csim = CSim(robot, ctrl, traj, integrator=integrator if integrator in INTEGRATORS else "rk4",
                mode=control, dt=grid.dt, substeps=grid.substeps, tau_limit=limits,
                noise_q=nq, noise_qd=nqd, blowup=blowup, fd_jacobian=jacobian == "fd",
                newton_tol=tol)
    csim.reset(q0, qd0, grid.t0, int(seed))
    if adaptive and (nq is not None or nqd is not None):
        raise ValueError(f"noise_q/noise_qd: not supported with integrator={integrator!r}")
    return _Run(robot, ctrl, traj, task, grid, csim, integrator, control, record, q0, qd0,
                rtol, atol, max_steps)


def _execute(run: _Run) -> SimResult:
    """Run one prepared simulation (C loop, or scipy on the C right-hand side)."""
    start = time.perf_counter()
    if run.integrator in SCIPY_METHODS:
        g = run.grid
        outcome = run_reference(run.csim, run.traj, g.t0, g.period, g.periods, run.q0, run.qd0,
                                run.integrator, run.control, run.rtol, run.atol, run.max_steps)
    else:
        outcome = _run_c(run.csim, run.grid, run.robot.n, run.record)
    return _finish(run, outcome, time.perf_counter() - start, _stability([run])[0])


def _stability(runs: list[_Run]) -> list[dict | None]:
    """The stability check of each finished run (one step and sample period, one control
    mode and integrator: alone, or a group's), batched per reference trajectory."""
    first = runs[0]
    if not (first.control == "zoh" or first.integrator in INTEGRATORS):
        return [None] * len(runs)  # adaptive steps resolve any pole
    by_traj: dict[int, list[int]] = {}
    for i, r in enumerate(runs):
        by_traj.setdefault(id(r.traj), []).append(i)
    out: list[dict | None] = [None] * len(runs)
    g = first.grid
    for members in by_traj.values():
        # Each run's own setup, unsaturated; plants of a group differ in theta only.
        found = check_loops(first.robot, [runs[i].ctrl for i in members], runs[members[0]].traj,
                            first.integrator, first.control, g.dt, g.period,
                            loops=[setup_loop(runs[i].csim) for i in members])
        for i, verdict in zip(members, found):
            out[i] = verdict
    return out


def _finish(run: _Run, outcome: Outcome, wall: float, loop: dict | None) -> SimResult:
    """The SimResult of a finished run: figures, its stability verdict ``loop``, status."""
    n, grid, integrator, control = run.robot.n, run.grid, run.integrator, run.control
    figures = None if run.record else _c_figures(run.csim, n)
    result = _result(run.robot, run.ctrl, outcome, wall, integrator, control, grid, loop)
    result.figures = figures
    if run.task is not None:
        _note_tool_errors(run.robot, run.task, result)
    return result


def _group_key(run: _Run, index: int) -> tuple:
    """Runs with equal keys share one C group (see simulate_many); others get a key of their
    own, run alone."""
    if run.record or run.integrator != "rk4" or run.control != "zoh" or run.task is not None:
        return ("alone", index)
    g, sim = run.grid, run.csim.sim
    plant = int(run.csim.ffi.cast("uintptr_t", sim.plant))
    return ("group", id(run.csim.lib), plant, g.dt, g.substeps, g.periods)


def _run_group(runs: list[_Run]) -> list[tuple[Outcome, float, dict | None]]:
    """(outcome, wall share s, stability verdict) of each run, all advanced together by
    irbf_sim_run_group."""
    ffi, lib = runs[0].csim.ffi, runs[0].csim.lib
    sims = ffi.new("const irbf_sim*[]", [r.csim.sim for r in runs])
    states = ffi.new("irbf_sim_state*[]", [r.csim.state for r in runs])
    written = ffi.new("long[]", len(runs))
    start = time.perf_counter()
    rc = lib.irbf_sim_run_group(sims, states, len(runs), runs[0].grid.periods, written)
    wall = (time.perf_counter() - start) / len(runs)
    if rc != 0:  # pragma: no cover - the key admits only groups the C accepts
        raise RuntimeError(f"irbf_sim_run_group rejected the group (status {rc})")
    outcomes = [_c_outcome(r.csim, _arrays(0, r.robot.n), int(written[i]), False)
                for i, r in enumerate(runs)]
    return [(o, wall, loop) for o, loop in zip(outcomes, _stability(runs))]


def reference_start(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """(q*(t_start), q̇*(t_start)) of ``traj`` (read-only, (n,) each): the default initial
    state, from the reference states the stability check caches per trajectory."""
    x = reference_states(traj, 0)[1][0]
    return x[:traj.n], x[traj.n:2 * traj.n]


def _task_setup(robot: RobotLike, path: CartesianPath | TaskReference, ctrl: Controller,
                duration: float | None,
                q0: ArrayLike | None) -> tuple[TaskReference, Controller, Trajectory, np.ndarray]:
    """The tool reference, the controller driving it, the joint trajectory the loop
    records (q0 held over the path's time) and q0, for a run given a Cartesian path."""
    if ctrl.kind != "task":
        raise TypeError(f"trajectory: a Cartesian path is tracked by the task-space "
                        f"controller (irb.sim.task_flat_feedback()), not {ctrl.name!r}; give "
                        "other controllers a joint Trajectory")
    if isinstance(path, TaskReference):
        task = path
    elif duration is None:
        raise ValueError("duration: a CartesianPath needs the time to run it, s (or pass a "
                         "TaskReference(path, duration))")
    else:
        task = TaskReference(path, positive(duration, "duration"))
    if ctrl.task is not None and ctrl.task is not task:
        raise ValueError(f"controller {ctrl.name!r} tracks its own task reference; give "
                         "task_flat_feedback() no task to run it on the path given here")
    ctrl = replace(ctrl, task=task)
    if q0 is None:
        start = task.sample(task.t0).poses[0]
        q0 = robot.ik(start) if has_closed_form(robot) else numerical_ik(robot, start)
    q0 = _vector(q0, "q0", robot.n)
    return task, ctrl, hold(q0, task.duration, t0=task.t0), q0


def _note_tool_errors(robot: RobotLike, task: TaskReference, result: SimResult) -> None:
    ok = result.ok and result.t.size > 0
    result.notes["tool"] = tool_errors(robot, task, result.t, result.q).summary() if ok \
        else None
    result.notes["reference"] = ("a Cartesian path: q_ref is q0 held (no joint reference); "
                                 "the tool errors are notes['tool']")


def _run_c(csim: CSim, grid: _Grid, n: int, record: bool = True) -> Outcome:
    out = _arrays(grid.periods + 1 if record else 0, n)  # not recorded: the figures only
    keys = ("t", "q", "qd", "qdd", "tau", "q_ref")
    buffers = ([csim.ffi.from_buffer("double[]", out[k]) for k in keys] if record
               else [csim.ffi.NULL] * len(keys))
    written = csim.lib.irbf_sim_run(csim.sim, csim.state, grid.periods, *buffers)
    return _c_outcome(csim, out, written, record)


def _arrays(count: int, n: int) -> dict[str, np.ndarray]:
    """The sample arrays of a run: t (count,), q, qd, qdd, tau, q_ref (count, n)."""
    out = {"t": np.empty(count)}
    for key in ("q", "qd", "qdd", "tau", "q_ref"):
        out[key] = np.empty((count, n))
    return out


def _c_outcome(csim: CSim, out: dict[str, np.ndarray], written: int, record: bool) -> Outcome:
    """The Outcome of a C run that wrote ``written`` samples into ``out`` (if ``record``)."""
    if csim.state.status == SIM_BAD_SETUP:  # pragma: no cover - validated in Python first
        raise RuntimeError("irbf_sim_run rejected the setup (bad size, step or mode)")
    st = csim.state
    first = None
    if st.first_limit_joint >= 0:
        first = (float(st.first_limit_time), int(st.first_limit_joint))
    outcome = Outcome({k: v[:written] if record else v for k, v in out.items()}, int(st.steps),
                      csim.divergence(), csim.per_joint("sat_time"),
                      csim.per_joint("limit_time"), first, failure=csim.failure())
    if csim.sim.integrator == INTEGRATORS["sdirk3"]:
        outcome.notes = {"jacobians": int(st.jacobians),
                         "newton_iterations": int(st.newton_iterations),
                         "step_splits": int(st.splits)}
    return outcome


def _c_figures(csim: CSim, n: int) -> dict:
    """SimResult.figures from the C loop's accumulators: the formulas of SimResult's
    properties (the squares summed in sample order, as numpy sums a column)."""
    st = csim.state
    samples = int(st.fig_samples)
    joints = csim.per_joint
    return {"samples": samples, "t_start": float(st.t0), "t_end": float(csim.time()),
            "max_error": joints("fig_err_max"),
            "rms_error": np.sqrt(joints("fig_err_sq") / max(samples, 1)),
            "final_error": np.abs(joints("fig_err_last")),
            "max_torque": joints("fig_tau_max")}


def _result(robot: RobotLike, ctrl: Controller, outcome: Outcome, wall: float, integrator: str,
            control: str, grid: _Grid, loop: dict | None) -> SimResult:
    div = outcome.divergence
    status = ("ok" if div is None else outcome.failure if outcome.failure
              else "singular" if div[2] == "jacobian" else "diverged")
    if status == "ok" and loop is not None and not loop["stable"]:
        status = "unstable"  # bounded only by saturation: not a solution of the model
    return SimResult(
        **outcome.arrays, status=status, steps=outcome.steps, loop=loop,
        wall_time_s=wall, controller=ctrl.name, integrator=integrator, control=control,
        dt=grid.dt, sample_period_s=grid.period, joint_names=robot.joint_names,
        saturation_time_s=outcome.saturation_time_s,
        joint_limit_time_s=outcome.joint_limit_time_s,
        first_joint_limit=outcome.first_joint_limit,
        diverged_at_s=None if div is None else div[0],
        diverged_joint=(loop["joint"] if status == "unstable" and loop is not None else None)
        if div is None else (div[1] if div[1] >= 0 else None),
        diverged_quantity=None if div is None else div[2], notes=dict(outcome.notes))


# Argument checks ------------------------------------------------------------------------------


def check_robot(robot: RobotLike) -> None:
    """TypeError unless ``robot`` is an irb140_fast Robot (its C library and model table)."""
    if isinstance(robot, Robot):  # (the properties below are not free: the usual case first)
        return
    if not all(hasattr(robot, a) for a in ("c_library", "model_table", "n")):
        raise TypeError(f"robot: expected an irb140_fast Robot, got {type(robot).__name__}")


def _check_trajectory(trajectory: object, n: int) -> Trajectory:
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory: expected a Trajectory (see irb.rest_to_rest, "
                        f"irb.quintic), got {type(trajectory).__name__}")
    if trajectory.n != n:
        raise ValueError(f"trajectory: expected {n} joints like the robot, got {trajectory.n}")
    return trajectory


#: The loosest Newton tolerance sdirk3 accepts (csrc/sim.h).
MAX_NEWTON_TOL = 1e-3


def _newton_tol(x: object) -> float:
    """``newton_tol`` as the C field: 0.0 for None (the C default), else a float in
    (0, MAX_NEWTON_TOL]."""
    if x is None:
        return 0.0
    tol = positive(x, "newton_tol")
    if tol > MAX_NEWTON_TOL:
        raise ValueError(f"newton_tol: expected at most {MAX_NEWTON_TOL:g} (a relative "
                         f"tolerance on the Newton update), got {tol!r}")
    return tol


def positive(x: object, name: str) -> float:
    """``x`` as a float > 0, or a ValueError naming ``name``."""
    if type(x) is float and 0.0 < x < math.inf:  # the usual case, without an array
        return x
    return as_scalar(x, name, positive=True)


def _grid(traj: Trajectory, dt: float, control_rate: float | None, duration: float | None,
          max_steps: int, adaptive: bool) -> _Grid:
    dt = positive(dt, "dt")
    rate = 1.0 / dt if control_rate is None else positive(control_rate, "control_rate")
    ratio = (1.0 / rate) / dt  # (rate * dt may underflow to 0)
    if not ratio <= max_steps:  # also inf: refused before rounding to an integer
        raise ValueError(f"control_rate: {ratio:.3g} integrator steps per sample period "
                         f"exceed max_steps={max_steps} (control_rate={rate:g} Hz, dt={dt:g} s)")
    substeps = max(1, round(ratio))
    if not adaptive and abs(substeps - ratio) > 1e-6 * ratio:
        raise ValueError(f"control_rate: 1/(control_rate*dt) must be a whole number of "
                         f"integrator steps, got control_rate={rate:g} Hz with dt={dt:g} s")
    if adaptive:  # the scipy integrators choose their own steps; only the samples matter
        dt, substeps = 1.0 / rate, 1
    span = traj.duration if duration is None else positive(duration, "duration")
    period = dt * substeps
    if not span / period * substeps <= 2 * max_steps:  # inf or huge: refused before int()
        raise ValueError(f"duration/dt: {span / period * substeps:.3g} integrator steps exceed "
                         f"max_steps={max_steps}; increase dt or max_steps")
    periods = max(1, round(span / period))
    if abs(periods * period - span) > 1e-9 * max(1.0, span):
        periods = int(np.ceil(span / period))
    if periods * substeps > max_steps:
        raise ValueError(f"duration/dt: {periods * substeps} integrator steps exceed "
                         f"max_steps={max_steps}; increase dt or max_steps")
    if periods + 1 > DEFAULT_MAX_SAMPLES:
        raise ValueError(f"duration/control_rate: {periods + 1} samples exceed "
                         f"{DEFAULT_MAX_SAMPLES}; lower control_rate")
    return _Grid(dt=dt, substeps=substeps, periods=periods, t0=traj.t_start)


def _vector(x: ArrayLike, name: str, n: int) -> np.ndarray:
    if (type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,)
            and x.flags.c_contiguous and math.isfinite(x @ x)):  # what as_vector returns
        return x  # (a sum of squares that overflows goes the long way, and passes there)
    return as_vector(x, name, n)


def tau_limits(robot: RobotLike, saturate: bool | np.ndarray) -> np.ndarray | None:
    """The saturation of ``saturate``: the robot's effort limits (True), none (False), or
    (n,) positive limits N·m."""
    if saturate is True:
        return np.asarray(robot.effort_limits, dtype=float)
    if saturate is False or saturate is None:
        return None
    lim = real_array(saturate, "saturate", f"True, False or ({robot.n},) limits (N·m)")
    if lim.shape != (robot.n,) or np.any(np.isnan(lim)) or np.any(lim <= 0):
        raise ValueError(f"saturate: expected True, False or ({robot.n},) positive limits "
                         f"(N·m), got {saturate!r}")
    return lim


def _noise(x: ArrayLike | None, name: str, n: int) -> np.ndarray | None:
    if x is None:
        return None
    a = real_array(x, name, f"a standard deviation, scalar or ({n},)")
    a = np.full(n, float(a)) if a.ndim == 0 else a
    if a.shape != (n,) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{name}: expected a standard deviation >= 0, scalar or ({n},), "
                         f"got {x!r}")
    return None if not np.any(a) else np.ascontiguousarray(a)


_SIGNATURE = inspect.signature(simulate)
#: simulate's parameters in order, with their defaults (``_EMPTY``: required).
_EMPTY = inspect.Parameter.empty
_PARAMETERS = tuple((p.name, p.default) for p in _SIGNATURE.parameters.values())
_NAMES = frozenset(name for name, _ in _PARAMETERS)
_REQUIRED = tuple(name for name, default in _PARAMETERS if default is _EMPTY)


def _arguments(call: Mapping[str, Any]) -> list[Any]:
    """Every parameter of ``simulate(**call)``, in order, defaults filled in; the TypeError
    of that call for an unknown or missing argument (``Signature.bind``'s, for the rare
    call that needs it)."""
    if not (isinstance(call, dict) and call.keys() <= _NAMES
            and all(name in call for name in _REQUIRED)):
        bound = _SIGNATURE.bind(**call)  # raises the TypeError simulate(**call) would
        bound.apply_defaults()
        return list(bound.arguments.values())
    return [call.get(name, default) for name, default in _PARAMETERS]
