"""Is a fixed-step run resolvable at all? Linearised closed-loop stability per step.

The paper's PD gains (k1 = 400 N·m·s/rad) on a wrist of inertia ~1e-5 kg·m² put a loop pole
near −4e7 1/s: explicit RK4 at 1 ms is then unstable by a factor ~1e17 per step, and a
digital PD sampled at 1 kHz is unstable as a sampled-data loop. With torque saturation the
state may stay bounded while being meaningless (a limit cycle at the torque limits), so a
blow-up check alone cannot catch it. This module computes the spectral radius of the one-step
map of the closed loop x = (q, q̇, z) linearised about the reference states (q*(t), q̇*(t), 0):
the analytic Jacobian of the C right-hand side (``irbf_sim_rhs_jacobian``: the plant's
``forward_dynamics_derivatives`` chained through the controller model's derivatives, gravity
and Coriolis included; saturation and noise left out). Above 1 the run's numbers are not a
solution of the model. ``jacobian="fd"`` uses forward differences of the right-hand side
instead (the former, reference method).
"""

from __future__ import annotations

import threading
import weakref
from typing import Any, Protocol

import numpy as np

from .._typing import RobotLike
from ._cbind import CSim
from .closed_loop import ClosedLoop
from .controllers import Controller
from .lqr import expm_batch
from .trajectory import Trajectory

#: Spectral radius above which a one-step map is unstable (round-off margin).
UNSTABLE = 1.0 + 1e-9
#: Growth per step beyond the exact flow's exp(h max Re λ) that marks a step artefact.
EXCESS = 1e-7
#: Controllers whose loop is checked (the others are open loop: nothing to resolve).
CLOSED_LOOP = ("flat", "pd", "task", "lqr")


def loop_jacobians(loop: Linearisable, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The linearised loop at (t, x): (A, A_held), each (3n, 3n).

    A is d x'/d x with the controller evaluated (continuous control); A_held the same with
    the controller's torque at x held constant (zero-order hold: only the plant varies)."""
    a = loop.jacobian(t, x)
    _, tau = loop.rhs(t, x)
    return a, loop.jacobian(t, x, tau_held=tau)


def step_map(a: np.ndarray, n: int, integrator: str, control: str, h: float,
             period: float, a_held: np.ndarray | None = None) -> np.ndarray:
    """One-step (continuous control) or one-period (zoh) map of ẋ = A x, x = (q, q̇, z).

    zoh: the plant A_held (default: the double integrator q̈ = 0) driven over the period by
    the acceleration the controller commanded at the sample, (A − A_held) x_k, held; the
    integral z gains period · ż(x_k). Exact (matrix exponential) for the linearised loop."""
    m = 3 * n
    eye = np.eye(m)
    if control == "zoh":
        return _zoh_map(a, n, period, a_held)
    if integrator == "euler":  # semi-implicit: v first, then x with the new v
        s = eye.copy()
        s[n:2 * n] += h * a[n:2 * n]
        s[:n] += h * s[n:2 * n]
        s[2 * n:] += h * a[2 * n:]
        return s
    if integrator == "sdirk3":  # stage by stage on x' = A x: (I - γZ) K_i = Z (x + Σ a_ij K_j)
        return _sdirk3_map(h * a)
    z = h * a  # RK4: the stability polynomial of the matrix
    z2 = z @ z
    return eye + z + z2 / 2 + z2 @ z / 6 + z2 @ z2 / 24


def _zoh_map(a: np.ndarray, n: int, period: float, a_held: np.ndarray | None) -> np.ndarray:
    m = 3 * n
    if a_held is None:
        a_held = np.zeros((m, m))
        a_held[:n, n:2 * n] = np.eye(n)
    return _zoh_maps(a[None], a_held[None], n, period)[0]


def _zoh_maps(a: np.ndarray, a_held: np.ndarray, n: int, period: float) -> np.ndarray:
    """``_zoh_map`` of a batch: a, a_held (k, 3n, 3n) -> (k, 3n, 3n).

    With the torque held the plant does not depend on the integral z (its columns of A_held
    are zero) and z is updated apart: the exponential is then taken over (q, q̇, u) alone,
    (2n + n) square instead of (3n + n)."""
    m = 3 * n
    if np.any(a_held[:, :2 * n, 2 * n:]):  # a plant reading z: the whole augmented system
        aug = np.zeros((a.shape[0], m + n, m + n))  # (x, held acceleration u)
        aug[:, :m, :m] = a_held
        aug[:, n:2 * n, m:] = np.eye(n)
        aug[:, 2 * n:m, :] = 0.0  # the integral is updated once per period, below
        flow = expm_batch(period * aug)
        s = flow[:, :m, :m] + flow[:, :m, m:] @ (a - a_held)[:, n:2 * n]
    else:
        aug = np.zeros((a.shape[0], m, m))  # (q, qd, held acceleration u)
        aug[:, :2 * n, :2 * n] = a_held[:, :2 * n, :2 * n]
        aug[:, n:2 * n, 2 * n:] = np.eye(n)
        flow = expm_batch(period * aug)
        s = np.zeros_like(a)
        s[:, :2 * n, :2 * n] = flow[:, :2 * n, :2 * n]
        s[:, :2 * n] += flow[:, :2 * n, 2 * n:] @ (a - a_held)[:, n:2 * n]
    s[:, 2 * n:] = np.eye(m)[2 * n:] + period * a[:, 2 * n:]
    return s


_GAMMA = 0.43586652150845899942
_SDIRK_A = ((0.0, 0.0), (0.28206673924577050029, 0.0),
            (1.20849664917601007033, -0.64436317068446906975))


def _sdirk3_map(z: np.ndarray) -> np.ndarray:
    eye = np.eye(z.shape[0])
    solve = np.linalg.inv(eye - _GAMMA * z) @ z
    ks: list[np.ndarray] = []
    for i in range(3):
        ks.append(solve @ (eye + sum(_SDIRK_A[i][j] * ks[j] for j in range(i))))
    b = (_SDIRK_A[2][0], _SDIRK_A[2][1], _GAMMA)
    return eye + sum(bj * kj for bj, kj in zip(b, ks))


class Linearisable(Protocol):
    """What ``check_loop`` linearises: a ClosedLoop, or a simulation's own C setup wrapped by
    ``setup_loop`` (saturation and noise left out either way)."""

    def rhs(self, t: float, x: np.ndarray,
            tau_held: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]: ...

    def jacobian(self, t: float, x: np.ndarray,
                 tau_held: np.ndarray | None = None) -> np.ndarray: ...


class _SetupLoop:
    """A finished run's CSim as the unsaturated, analytic ClosedLoop ``check_loop`` needs:
    the same plant, controller (its LQR gain table included), reference and theta, without
    building (and, for the LQR, recomputing the gains of) a second setup."""

    def __init__(self, csim: CSim) -> None:
        csim.sim.tau_limit = csim.ffi.NULL  # the linearisation leaves saturation out
        csim.sim.fd_jacobian = 0            # and is analytic, as ClosedLoop's default
        self._csim = csim

    def rhs(self, t: float, x: np.ndarray,
            tau_held: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        return self._csim.rhs(t, x, tau_held)

    def jacobian(self, t: float, x: np.ndarray,
                 tau_held: np.ndarray | None = None) -> np.ndarray:
        return self._csim.rhs_jacobian(t, x, tau_held)


def setup_loop(csim: CSim) -> Linearisable:
    """``csim`` (a run's C setup, not used for running afterwards: its torque limits are
    dropped) as the loop ``check_loop`` linearises."""
    return _SetupLoop(csim)


#: The sample times and reference states check_loop linearises at, per trajectory.
_STATES: weakref.WeakKeyDictionary[Trajectory, dict[int, tuple[np.ndarray, np.ndarray]]] = \
    weakref.WeakKeyDictionary()
_STATES_LOCK = threading.Lock()


def _reference_states(traj: Trajectory, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """(times (k,), states (k, 3n)): ``samples`` times spread over ``traj`` (0: its start
    only) and (q*(t), q̇*(t), 0) at each; computed once per trajectory (read-only arrays)."""
    with _STATES_LOCK:
        known = _STATES.setdefault(traj, {})
        if samples in known:
            return known[samples]
    times = np.array([traj.t_start]) if samples == 0 \
        else np.linspace(traj.t_start, traj.t_end, samples)
    q, qd = traj.evaluate(times)[:2]
    x = np.concatenate([q, qd, np.zeros_like(q)], axis=1)
    times.setflags(write=False)
    x.setflags(write=False)
    with _STATES_LOCK:
        return known.setdefault(samples, (times, x))


def check_loop(plant: RobotLike, ctrl: Controller, traj: Trajectory, integrator: str, control: str,
               h: float, period: float, samples: int = 3,
               jacobian: str = "analytic", loop: Linearisable | None = None) -> dict | None:
    """Worst spectral radius of the linearised loop's step map along the reference.

    The loop is linearised at ``samples`` reference states (q*(t), q̇*(t), 0) spread over the
    trajectory (the task-space controller: at the path's start only, where its joint state
    is on the tool path), without saturation or noise. ``jacobian``: "analytic" or "fd".
    ``loop``: the loop to linearise, if already built for this plant, controller and
    reference (``setup_loop`` of a finished run; analytic); None builds a ClosedLoop.

    Returns None for open-loop controllers, else a dict: ``spectral_radius``,
    ``exact_growth`` (exp(h max Re λ), the model's own growth per step),
    ``fastest_pole_per_s`` (largest |eigenvalue| of A), ``joint`` (0-based, dominating the
    runaway mode; None when stable), ``stable`` (False when the step map grows faster than
    the model: the run is an artefact), ``continuous_loop_stable`` and ``basis``.
    """
    if ctrl.kind not in CLOSED_LOOP:
        return None
    n = plant.n
    if loop is None:
        loop = ClosedLoop(plant, ctrl, traj, control_period=period,
                          fd_jacobian=jacobian == "fd")
    h_eff = period if control == "zoh" else h
    times, states = _reference_states(traj, 0 if ctrl.kind == "task" else samples)
    pairs = []  # (A, A_held or None if not finite) per sample, in order
    end = None  # the verdict of the first sample whose loop overflows: the samples stop there
    for t, x in zip(times, states):
        with np.errstate(over="ignore", invalid="ignore"):  # huge gains: checked below
            try:
                a, a_held = loop_jacobians(loop, float(t), x)
            except ArithmeticError:  # the loop cannot even be evaluated on its reference
                end = _overflowing(np.full((3 * n, 3 * n), np.inf), n, integrator, control)
                break
        if not np.isfinite(a).all():
            end = _overflowing(a, n, integrator, control)
            break
        pairs.append((a, a_held if np.isfinite(a_held).all() else None))
    maps = _step_maps(pairs, n, integrator, control, h, period)
    for (a, _), s in zip(pairs, maps):  # an earlier sample's overflowing map comes first
        if not np.isfinite(s).all():
            return _overflowing(a, n, integrator, control)
    if end is not None:
        return end
    # One LAPACK call per matrix either way; batched, numpy loops over them in C.
    eig = np.linalg.eigvals(np.stack([a for a, _ in pairs] + maps))
    worst: dict[str, Any] | None = None
    for i, s in enumerate(maps):
        lam = eig[i]
        rho = float(np.max(np.abs(eig[len(maps) + i])))
        # The exact flow grows by exp(h max Re λ) per step: only growth beyond that is an
        # artefact of the step (or of the sampling), not the model's own (in)stability.
        exact = float(np.exp(h_eff * np.max(lam.real)))
        if worst is None or rho - exact > worst["spectral_radius"] - worst["exact_growth"]:
            worst = {"spectral_radius": rho, "exact_growth": exact,
                     "fastest_pole_per_s": float(np.max(np.abs(lam))), "joint": None,
                     "stable": not (rho > UNSTABLE and rho > exact + EXCESS),
                     "continuous_loop_stable": bool(np.max(lam.real) <= 0.0), "_s": s}
    assert worst is not None  # samples >= 1
    s = worst.pop("_s")
    if not worst["stable"]:  # name the joint that dominates the runaway mode
        mu, vec = np.linalg.eig(s)
        mode = np.abs(vec[:, int(np.argmax(np.abs(mu)))]).reshape(3, n)[:2].max(axis=0)
        worst["joint"] = int(np.argmax(mode))
    worst["basis"] = ("closed loop linearised at the reference states ("
                      + ("analytic" if jacobian == "analytic" else "finite-difference")
                      + " Jacobian; saturation and noise left out); "
                      + ("per control period (zoh)" if control == "zoh"
                         else f"per {integrator} step"))
    return worst


def _step_maps(pairs: list[tuple[np.ndarray, np.ndarray | None]], n: int, integrator: str,
               control: str, h: float, period: float) -> list[np.ndarray]:
    """``step_map`` of every (A, A_held) pair; A itself where A_held is not finite (as
    before: its spectral radius is then judged). The zero-order-hold maps of finite pairs
    share one batched matrix exponential."""
    with np.errstate(over="ignore", invalid="ignore"):
        if control != "zoh":
            return [step_map(a, n, integrator, control, h, period) if held is not None else a
                    for a, held in pairs]
        ok = [i for i, (_, held) in enumerate(pairs) if held is not None]
        maps = [a for a, _ in pairs]
        if ok:
            batch = _zoh_maps(np.stack([pairs[i][0] for i in ok]),
                              np.stack([pairs[i][1] for i in ok]), n, period)  # type: ignore[misc]
            for i, s in zip(ok, batch):
                maps[i] = s
        return maps


def _overflowing(a: np.ndarray, n: int, integrator: str, control: str) -> dict:
    """The verdict when the linearised loop itself overflows (gains near 1e308): unstable,
    blamed on the joint with the largest feedback entry."""
    gains = np.abs(a[n:2 * n])
    row = np.where(np.isfinite(gains), gains, np.inf).max(axis=1)
    return {"spectral_radius": float("inf"), "exact_growth": float("nan"),
            "fastest_pole_per_s": float("inf"), "joint": int(np.argmax(row)), "stable": False,
            "continuous_loop_stable": False,
            "basis": "the linearised loop overflows float64 (" + ("per control period (zoh)"
                                                                  if control == "zoh" else
                                                                  f"per {integrator} step)")}
