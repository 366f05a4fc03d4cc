"""``Stepper``: the plant in C, the controller in Python, one C call per control period."""

from __future__ import annotations

import numpy as np

from .._arrays import as_scalar
from .._arrays import as_vector as _vector
from .._cconst import SDIRK_SPLITS
from .._fastcall import Step
from .._typing import RobotLike
from ..errors import SimulationDivergedError, SimulationNotConvergedError
from ._cbind import INTEGRATORS, SIM_BAD_SETUP, SIM_NO_CONVERGENCE, CSim
from .simulate import DEFAULT_BLOWUP
from .simulate import positive as _positive
from .simulate import tau_limits as _tau_limits

_NDARRAY, _COPYTO = np.ndarray, np.copyto

#: Forward-dynamics evaluations per integrator step (sdirk3's Newton iterations vary).
_FD_PER_STEP = {"rk4": 4, "euler": 1}
#: A period of more than this many forward dynamics (~0.3 µs each) releases the GIL while it
#: runs, so other threads run meanwhile; shorter ones keep it: releasing and retaking it
#: costs 0.06–0.13 µs (measured), a tenth of a one-step RK4 period (0.9–1.5 µs).
RELEASE_GIL_ABOVE = 16


def releases_gil(integrator: str, substeps: int) -> bool:
    """Whether a period of ``substeps`` steps of ``integrator`` runs with the GIL released."""
    per = _FD_PER_STEP.get(integrator)
    return per is None or per * substeps > RELEASE_GIL_ABOVE


class Stepper:
    """Advance a robot one control period at a time under torques chosen in Python.

    Args:
        robot: the plant (an irb140_fast Robot).
        dt: control period, s; the torque passed to ``step`` is held over it.
        substeps: integrator steps per period (step dt / substeps).
        integrator: "rk4", "euler" (semi-implicit) or "sdirk3" (L-stable implicit).
        q0, qd0: initial state (n,), rad and rad/s (default zero).
        t0: initial time, s.
        saturate: clip at ``robot.effort_limits`` (True), not at all (False), or (n,) limits.
        blowup: |q| or |qd| beyond this raises SimulationDivergedError.

    ``q``, ``qd`` are read-only views of the C state, updated in place by ``step`` (no
    allocation per step); copy them to keep a history.
    """

    def __init__(self, robot: RobotLike, *, dt: float = 1e-3, substeps: int = 1,
                 integrator: str = "rk4", q0: np.ndarray | None = None,
                 qd0: np.ndarray | None = None, t0: float = 0.0,
                 saturate: bool | np.ndarray = True, blowup: float = DEFAULT_BLOWUP) -> None:
        if not isinstance(integrator, str) or integrator not in INTEGRATORS:
            raise ValueError(f"integrator: expected one of {sorted(INTEGRATORS)}, "
                             f"got {integrator!r}")
        if not isinstance(substeps, int | np.integer) or substeps < 1:
            raise ValueError(f"substeps: expected an integer >= 1, got {substeps!r}")
        self.robot, self.n = robot, robot.n
        self.dt = _positive(dt, "dt")
        self._c = CSim(robot, None, None, integrator=integrator, mode="zoh",
                       dt=self.dt / int(substeps), substeps=int(substeps),
                       tau_limit=_tau_limits(robot, saturate), noise_q=None, noise_qd=None,
                       blowup=_positive(blowup, "blowup"))
        self._tau = np.zeros(self.n)
        self._tau_ptr = self._c.ffi.from_buffer("double[]", self._tau)
        self._call = self._c.lib.irbf_sim_step_torque
        self._args = (self._c.sim, self._c.state, self._tau_ptr)
        self._shape = (self.n,)
        self.q = self._c.x[:self.n].view()
        self.qd = self._c.x[self.n:2 * self.n].view()
        self.q.flags.writeable = self.qd.flags.writeable = False
        # ``step`` is shadowed per instance by the direct C call: a float64 tau (n,) goes
        # straight into self._tau and the period runs (the GIL released if releases_gil);
        # any other tau takes the documented method below, a failed period self._raise.
        fn = self._c.ffi.addressof(self._c.lib, "irbf_sim_step_torque")
        self.step = Step(  # type: ignore[method-assign]
            self._address(fn), self._address(self._c.sim), self._address(self._c.state),
            self._tau, self.q, self._step_general, self._raise, self._c,
            releases_gil(integrator, int(substeps)))
        self.reset(q0, qd0, t0)

    def _address(self, cdata: object) -> int:
        return int(self._c.ffi.cast("uintptr_t", cdata))

    def reset(self, q0: np.ndarray | None = None, qd0: np.ndarray | None = None,
              t0: float = 0.0) -> None:
        """Restart from (q0, qd0) at t0 (default zero state)."""
        n = self.n
        q0 = np.zeros(n) if q0 is None else _vector(q0, "q0", n)
        qd0 = np.zeros(n) if qd0 is None else _vector(qd0, "qd0", n)
        self._c.reset(q0, qd0, as_scalar(t0, "t0", " (s)"), 0)

    def step(self, tau: np.ndarray) -> np.ndarray:
        """Apply tau (n,) N·m (saturated) for one period; returns ``q`` (the live view)."""
        return self._step_general(tau)

    def _step_general(self, tau: np.ndarray) -> np.ndarray:
        if type(tau) is _NDARRAY and tau.shape == self._shape:
            try:
                _COPYTO(self._tau, tau)  # real dtypes only (same_kind casting)
            except TypeError:  # complex or object values: explained by _vector
                self._tau[:] = _vector(tau, "tau", self.n)
        else:
            self._tau[:] = _vector(tau, "tau", self.n)
        status = self._call(*self._args)
        if status:
            self._raise(status)
        return self.q

    def _raise(self, status: int) -> None:
        if status == SIM_BAD_SETUP:
            raise ValueError(f"tau: contains NaN or inf: {self._tau.tolist()}")
        div = self._c.divergence()
        assert div is not None  # a failed status names its step
        t, joint, what = div
        if status == SIM_NO_CONVERGENCE:
            raise SimulationNotConvergedError(
                f"not converged at t = {t:.6g} s: sdirk3's implicit Newton iteration did not "
                f"converge even on substeps of dt/{2 ** SDIRK_SPLITS} (least converged: {what} "
                f"of joint "
                f"{joint + 1} ({self.robot.joint_names[joint]})); the state is valid, the step "
                "was not taken; call reset()", t, joint, what)
        raise SimulationDivergedError(
            f"diverged at t = {t:.6g} s: {what} of joint {joint + 1} "
            f"({self.robot.joint_names[joint]}) became non-finite or exceeded the blow-up "
            "bound; call reset()", t, joint, what)

    @property
    def t(self) -> float:
        """Current time, s."""
        return self._c.time()

    @property
    def steps(self) -> int:
        """Integrator steps taken since the last reset."""
        return int(self._c.state.steps)

    @property
    def saturation_time_s(self) -> np.ndarray:
        """(n,) time each joint's torque was clipped, s."""
        return self._c.per_joint("sat_time")
