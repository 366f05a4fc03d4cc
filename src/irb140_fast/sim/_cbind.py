"""The C structs of one simulation setup (``irbf_sim``, ``irbf_controller``, state), built in
the plant robot's cffi module, with every buffer they point to kept alive here."""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np

from .._cconst import (  # noqa: F401 - for simulate, stepper
    BAD_WHAT,
    INTEGRATORS,
    SIM_BAD_SETUP,
    SIM_DIVERGED,
    SIM_NO_CONVERGENCE,
    SIM_SINGULAR,
)
from .._cconst import CONTROL_MODES as MODES
from .._typing import RobotLike
from .controllers import KINDS, Controller
from .lqr import gain_table, weight_matrices
from .trajectory import Trajectory

# How a C run ended, as SimResult.status names it (no entry: ok or a bad setup).
FAILURES = {SIM_DIVERGED: "diverged", SIM_SINGULAR: "singular",
            SIM_NO_CONVERGENCE: "not_converged"}


class _RobotPointers:
    """What every setup of one robot points to, made once per robot (a sweep sets up
    thousands of runs of a few robots): its model table and model vector, and its joint
    limits (lower, upper), with the arrays the pointers point into. Read-only for C."""

    def __init__(self, robot: RobotLike) -> None:
        self.ffi = ffi = robot.c_library.ffi
        self.model = ffi.cast("const irbf_model*", robot.model_table)
        self.theta = ffi.from_buffer("double[]", robot.theta)
        lim = robot.joint_limits
        self.limits = [np.ascontiguousarray(lim[:, 0], dtype=np.float64),
                       np.ascontiguousarray(lim[:, 1], dtype=np.float64)]
        self.lower, self.upper = (ffi.from_buffer("double[]", a) for a in self.limits)
        self.keep = (robot.theta, self.limits)


_POINTERS: weakref.WeakKeyDictionary[Any, _RobotPointers] = weakref.WeakKeyDictionary()


def _pointers(robot: RobotLike) -> _RobotPointers:
    """``robot``'s _RobotPointers, made on first use (two threads may both make them: the
    same values, one kept); made afresh for a robot that cannot be a weak key."""
    try:
        found = _POINTERS.get(robot)
        if found is None:
            found = _POINTERS.setdefault(robot, _RobotPointers(robot))
    except TypeError:  # not hashable or no weak references: nothing to cache it under
        return _RobotPointers(robot)
    return found


class CSim:
    """A ready-to-run C simulation: ``sim`` (irbf_sim*), ``state`` (irbf_sim_state*).

    Args:
        plant: the simulated Robot.
        controller: a Controller, or None (the caller supplies torques: Stepper).
        trajectory: the joint reference (None: a controller evaluated outside the loop).
        integrator, mode: keys of INTEGRATORS and MODES.
        dt: integrator step, s; substeps: integrator steps per sample period.
        tau_limit: (n,) saturation or None; noise_q, noise_qd: (n,) std or None.
        fd_jacobian: SDIRK3's Newton Jacobian (and ``rhs_jacobian``) by forward differences
            of the right-hand side instead of analytically (the reference to compare with).
        newton_tol: SDIRK3's Newton tolerance, or 0.0: the C default (1e-12).
    """

    def __init__(self, plant: RobotLike, controller: Controller | None,
                 trajectory: Trajectory | None, *, integrator: str, mode: str, dt: float,
                 substeps: int, tau_limit: np.ndarray | None, noise_q: np.ndarray | None,
                 noise_qd: np.ndarray | None, blowup: float, fd_jacobian: bool = False,
                 newton_tol: float = 0.0) -> None:
        ffi, lib, _ = plant.c_library
        self.ffi, self.lib, self.n = ffi, lib, plant.n
        self._keep: list[object] = [plant]
        plant_pointers = _pointers(plant)
        s = ffi.new("irbf_sim*")
        s.plant, s.theta = self._model(plant), self._theta(plant)
        s.integrator, s.mode = INTEGRATORS[integrator], MODES[mode]
        s.dt, s.substeps, s.blowup = dt, substeps, blowup
        s.fd_jacobian = int(bool(fd_jacobian))
        s.newton_tol = newton_tol  # 0: the C default (1e-12)
        s.tau_limit = self._vector(tau_limit)
        s.q_lower, s.q_upper = plant_pointers.lower, plant_pointers.upper
        self._keep.append(plant_pointers)
        s.noise_q, s.noise_qd = self._vector(noise_q), self._vector(noise_qd)
        if controller is not None:
            s.control = self._controller(controller, plant)
            if controller.kind == "lqr":
                self._lqr_gains(s.control, controller, plant, trajectory, dt * substeps)
        if trajectory is not None:
            s.traj = trajectory.c_struct(ffi)
            self._keep.append(trajectory)
        self.sim = s
        self.state = ffi.new("irbf_sim_state*")
        self.x = np.frombuffer(ffi.buffer(self.state.x), dtype=np.float64)  # (3 * MAX_DOF,)

    def _model(self, robot: RobotLike) -> Any:
        self._keep.append(robot)
        pointers = _pointers(robot)
        if pointers.ffi is self.ffi:
            return pointers.model
        return self.ffi.cast("const irbf_model*", robot.model_table)  # another module's

    def _theta(self, robot: RobotLike) -> Any:
        """The robot's own model vector (its parameters, payload, tool), kept alive here."""
        pointers = _pointers(robot)
        if pointers.ffi is self.ffi:
            self._keep.append(pointers)
            return pointers.theta
        ptr = self.ffi.from_buffer("double[]", robot.theta)  # a robot of another module
        self._keep += [robot.theta, ptr]
        return ptr

    def _vector(self, a: np.ndarray | None) -> Any:
        if a is None:
            return self.ffi.NULL
        arr = np.ascontiguousarray(a, dtype=np.float64)
        ptr = self.ffi.from_buffer("double[]", arr)
        self._keep += [arr, ptr]
        return ptr

    def _controller(self, c: Controller, plant: RobotLike) -> Any:
        model: Any = c.model if c.model is not None else plant  # checked below
        if not hasattr(model, "n"):
            raise TypeError(f"controller model: expected an irb140_fast Robot, got "
                            f"{type(model).__name__}")
        if model.n != plant.n:
            raise ValueError(f"controller model: expected {plant.n} joints like the plant, "
                             f"got {model.n} ({model!r})")
        k0, k1, ki = c.gains(plant.n)
        cs = self.ffi.new("irbf_controller*")
        cs.kind, cs.gravity, cs.model = KINDS[c.kind], int(bool(c.gravity)), self._model(model)
        cs.theta = self._theta(model)
        cs.k0, cs.k1, cs.ki = self._vector(k0), self._vector(k1), self._vector(ki)
        if c.kind == "task":
            if plant.n != 6:
                raise ValueError(f"controller {c.name!r}: the task-space controller needs 6 "
                                 f"joints (a square Jacobian), the robot has {plant.n}")
            if c.task is None:
                raise ValueError(f"controller {c.name!r}: the task-space controller has no tool "
                                 "path: pass the Cartesian path to simulate (simulate(robot, "
                                 "path, controller)) or task= to task_flat_feedback")
            cs.path, cs.max_condition = c.task.c_struct(self.ffi), float(c.max_condition)
            self._keep.append(c.task)
        self._keep.append(cs)
        return cs

    def _lqr_gains(self, cs: Any, c: Controller, plant: RobotLike,
                   trajectory: Trajectory | None, period: float) -> None:
        """The LQR gain table along the reference at the control period, kept alive here."""
        if trajectory is None:
            raise ValueError(f"controller {c.name!r}: LQR gains are computed along a "
                             "reference trajectory; none was given")
        model = c.model if c.model is not None else plant
        Q, R = weight_matrices(c, plant.n)
        t0, K = gain_table(model, trajectory, Q, R, period)
        cs.gains, cs.gain_count = self._vector(K.reshape(-1)), K.shape[0]
        cs.gain_t0, cs.gain_period = t0, period
        self.lqr_gains = K

    def reset(self, q0: np.ndarray, qd0: np.ndarray, t0: float, seed: int) -> None:
        """Initial state (q0, qd0, zero error integral) at time t0; counters and noise reset."""
        n = self.n
        self.x[:] = 0.0
        self.x[:n], self.x[n:2 * n] = q0, qd0
        self.state.t0 = t0
        self.lib.irbf_sim_seed(self.state, seed & 0xFFFFFFFFFFFFFFFF)

    # The closed loop's right-hand side and its Jacobian (noise-free) ------------------------

    def rhs(self, t: float, x: np.ndarray,
            tau_held: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(x' (3n,), applied torque (n,) N·m) at time t (s) and x = (q, qd, z) (3n,);
        tau_held (n,): that torque applied (zero-order hold: z' = 0), None: the controller
        evaluated (and saturated)."""
        out, tau = np.empty(3 * self.n), np.empty(self.n)
        self._call("irbf_sim_rhs", t, x, tau_held, out, tau)
        return out, tau

    def rhs_jacobian(self, t: float, x: np.ndarray,
                     tau_held: np.ndarray | None = None) -> np.ndarray:
        """(3n, 3n) d x'_i / d x_j of ``rhs`` at the same arguments: analytic, or by forward
        differences if the setup was made with fd_jacobian (see irbf_sim_rhs_jacobian)."""
        out = np.empty((3 * self.n, 3 * self.n))
        self._call("irbf_sim_rhs_jacobian", t, x, tau_held, out)
        return out

    def loop_jacobians(self, times: np.ndarray,
                       states: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """``rhs_jacobian`` at each (times[i] s, states[i] (3n,)), and again with the torque
        ``rhs`` applies there held: (A (k, 3n, 3n), A_held (k, 3n, 3n), done). The samples
        are taken in order and stop at the first one the loop cannot be evaluated at (done
        < k; A[done:], A_held[done:] undefined). The same C calls as ``rhs_jacobian``,
        ``rhs``, ``rhs_jacobian(tau_held=)`` per sample, without their per-call wrapping
        (the stability check makes them for every run)."""
        n, m = self.n, 3 * self.n
        xs = np.ascontiguousarray(states, dtype=np.float64)
        ts = np.asarray(times, dtype=np.float64).reshape(-1).tolist()
        if xs.shape != (len(ts), m):
            raise ValueError(f"states: expected ({len(ts)}, {m}) (one (q, qd, z) per time), "
                             f"got shape {xs.shape}")
        k = len(ts)
        work = np.empty(2 * k * m * m + k * n + m)  # A, A_held, torques, x' in one buffer
        a, held = work[:2 * k * m * m].reshape(2, k, m, m)
        px, pa = self.ffi.from_buffer("double[]", xs), self.ffi.from_buffer("double[]", work)
        ph, pt = pa + k * m * m, pa + 2 * k * m * m
        pd, lib, sim, null = pt + k * n, self.lib, self.sim, self.ffi.NULL
        for i, t in enumerate(ts):
            x, pti = px + i * m, pt + i * n
            if (lib.irbf_sim_rhs_jacobian(sim, t, x, null, pa + i * m * m)
                    or lib.irbf_sim_rhs(sim, t, x, null, pd, pti)
                    or lib.irbf_sim_rhs_jacobian(sim, t, x, pti, ph + i * m * m)):
                return a, held, i
        return a, held, len(ts)

    def _call(self, name: str, t: float, x: np.ndarray, tau_held: np.ndarray | None,
              *outputs: Any) -> None:
        xs = np.ascontiguousarray(x, dtype=np.float64)
        if xs.shape != (3 * self.n,):
            raise ValueError(f"x: expected ({3 * self.n},) (q, qd, z), got shape {xs.shape}")
        held = self.ffi.NULL if tau_held is None else self._vector(tau_held)
        buf = self.ffi.from_buffer
        ptrs = [buf("double[]", o) for o in outputs]
        rc = getattr(self.lib, name)(self.sim, float(t), buf("double[]", xs), held, *ptrs)
        if rc != 0:
            raise ArithmeticError(f"{name} failed at t = {t:g} s (status {rc}): the loop "
                                  "cannot be evaluated there (non-finite state, torque or "
                                  "singular task Jacobian)")

    # Results ------------------------------------------------------------------------------

    def time(self) -> float:
        return self.state.t0 + self.state.steps * self.sim.dt

    def per_joint(self, field_name: str) -> np.ndarray:
        """A per-joint double[IRBF_MAX_DOF] field of the state, its first n values (a copy)."""
        return np.frombuffer(self.ffi.buffer(getattr(self.state, field_name)),
                             dtype=np.float64)[:self.n].copy()

    def divergence(self) -> tuple[float, int, str] | None:
        """(time s, joint index, what) when the run failed (see ``failure``), else None; a
        singular task-space Jacobian is (time s, -1, "jacobian"); an implicit step that did
        not converge names its least converged component ("q", "qd" or "integral")."""
        st = self.state
        if st.status not in FAILURES:
            return None
        return float(st.bad_time), int(st.bad_joint), BAD_WHAT.get(st.bad_what, "state")

    def failure(self) -> str | None:
        """How the run failed: "diverged", "singular", "not_converged", or None."""
        return FAILURES.get(self.state.status)
