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
from collections.abc import Sequence
from typing import Protocol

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
    if control == "zoh":
        return _zoh_map(a, n, period, a_held)
    return step_maps(a[None], n, integrator, h)[0]


def step_maps(a: np.ndarray, n: int, integrator: str, h: float) -> np.ndarray:
    """``step_map`` of continuous control for a batch a (k, 3n, 3n) -> (k, 3n, 3n); each map
    the same whatever else is in the batch (elementwise operations and per-matrix products)."""
    eye = np.eye(a.shape[-1])
    if integrator == "euler":  # semi-implicit: v first, then x with the new v
        s = np.broadcast_to(eye, a.shape).copy()
        s[:, n:2 * n] += h * a[:, n:2 * n]
        s[:, :n] += h * s[:, n:2 * n]
        s[:, 2 * n:] += h * a[:, 2 * n:]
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


def _zoh_maps(a: np.ndarray, a_held: np.ndarray, n: int, period: float,
              whole: bool | None = None) -> np.ndarray:
    """``_zoh_map`` of a batch: a, a_held (k, 3n, 3n) -> (k, 3n, 3n).

    With the torque held the plant does not depend on the integral z (its columns of A_held
    are zero) and z is updated apart: the exponential is then taken over (q, q̇, u) alone,
    (2n + n) square instead of (3n + n). ``whole``: take the whole augmented system (None:
    if any A_held of the batch reads z)."""
    m = 3 * n
    if whole is None:
        whole = bool(np.any(a_held[:, :2 * n, 2 * n:]))
    if whole:  # a plant reading z: the whole augmented system
        aug = np.zeros((a.shape[0], m + n, m + n))  # (x, held acceleration u)
        aug[:, :m, :m] = a_held
        aug[:, n:2 * n, m:] = np.eye(n)
        aug[:, 2 * n:m, :] = 0.0  # the integral is updated once per period, below
        flow = _distinct_expm(period * aug)
        s = flow[:, :m, :m] + flow[:, :m, m:] @ (a - a_held)[:, n:2 * n]
    else:
        aug = np.zeros((a.shape[0], m, m))  # (q, qd, held acceleration u)
        aug[:, :2 * n, :2 * n] = a_held[:, :2 * n, :2 * n]
        aug[:, n:2 * n, 2 * n:] = np.eye(n)
        flow = _distinct_expm(period * aug)
        s = np.zeros_like(a)
        s[:, :2 * n, :2 * n] = flow[:, :2 * n, :2 * n]
        s[:, :2 * n] += flow[:, :2 * n, 2 * n:] @ (a - a_held)[:, n:2 * n]
    s[:, 2 * n:] = np.eye(m)[2 * n:] + period * a[:, 2 * n:]
    return s


def _distinct_expm(x: np.ndarray) -> np.ndarray:
    """expm_batch of x (k, m, m), each distinct matrix once: runs of one plant and
    reference whose controllers apply the same torque there (the flat law at zero error,
    whatever its gains) share their held plant. Exact: expm_batch treats each matrix alone."""
    # Candidates by a linear fingerprint (equal matrices, equal fingerprints), then checked
    # bit for bit; a NaN fingerprint never equals another (each its own float object).
    if len(x) < 2:
        return expm_batch(x)
    prints = (x.reshape(len(x), -1) @ np.linspace(1.0, 2.0, x[0].size)).tolist()
    index: dict[float, int] = {}
    which: list[int] = []  # per matrix, its distinct one
    first: list[int] = []  # per distinct one, its first matrix
    for i, f in enumerate(prints):
        j = index.setdefault(f, len(index))
        if j == len(first):
            first.append(i)
        which.append(j)
    if len(first) == len(which):
        return expm_batch(x)
    bits = x.reshape(len(x), -1).view(np.int64)
    if not np.array_equal(bits, bits[first][which]):  # a fingerprint shared by chance
        return expm_batch(x)
    return expm_batch(x[first])[which]


_GAMMA = 0.43586652150845899942
_SDIRK_A = ((0.0, 0.0), (0.28206673924577050029, 0.0),
            (1.20849664917601007033, -0.64436317068446906975))


def _sdirk3_map(z: np.ndarray) -> np.ndarray:
    """SDIRK3's step map of each h A in z (k, m, m)."""
    eye = np.eye(z.shape[-1])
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

    def jacobians(self, times: np.ndarray,
                  states: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        return self._csim.loop_jacobians(times, states)


def setup_loop(csim: CSim) -> Linearisable:
    """``csim`` (a run's C setup, not used for running afterwards: its torque limits are
    dropped) as the loop ``check_loop`` linearises."""
    return _SetupLoop(csim)


#: The sample times and reference states check_loop linearises at, per trajectory.
_STATES: weakref.WeakKeyDictionary[Trajectory, dict[int, tuple[np.ndarray, np.ndarray]]] = \
    weakref.WeakKeyDictionary()
_STATES_LOCK = threading.Lock()


def reference_states(traj: Trajectory, samples: int) -> tuple[np.ndarray, np.ndarray]:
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
    return check_loops(plant, [ctrl], traj, integrator, control, h, period, samples, jacobian,
                       None if loop is None else [loop])[0]


def check_loops(plant: RobotLike, ctrls: Sequence[Controller], traj: Trajectory,
                integrator: str, control: str, h: float, period: float, samples: int = 3,
                jacobian: str = "analytic",
                loops: Sequence[Linearisable] | None = None) -> list[dict | None]:
    """``check_loop`` of each controller in ``ctrls`` (one plant and reference; loops[i]:
    controller i's loop, e.g. ``setup_loop`` of its own run; None: ClosedLoops are built):
    the same dicts, bit for bit (None for open-loop controllers), with the step maps, the
    eigenvalues and the reductions of all runs each taken in one batched call (every matrix
    gets the result it gets alone)."""
    if loops is not None and len(loops) != len(ctrls):
        raise ValueError(f"loops: expected one per controller ({len(ctrls)}), got {len(loops)}")
    closed = [i for i, c in enumerate(ctrls) if c.kind in CLOSED_LOOP]
    lin = []
    with np.errstate(over="ignore", invalid="ignore"):  # huge gains: checked below
        for i in closed:
            ctrl = ctrls[i]
            loop = loops[i] if loops is not None else \
                ClosedLoop(plant, ctrl, traj, control_period=period, fd_jacobian=jacobian == "fd")
            lin.append(_linearise(loop, *reference_states(traj, 0 if ctrl.kind == "task"
                                                          else samples)))
        found = _verdicts(lin, plant.n, integrator, control, h, period)
    basis = ("closed loop linearised at the reference states ("
             + ("analytic" if jacobian == "analytic" else "finite-difference")
             + " Jacobian; saturation and noise left out); "
             + ("per control period (zoh)" if control == "zoh" else f"per {integrator} step"))
    out: list[dict | None] = [None] * len(ctrls)
    for i, verdict in zip(closed, found):
        verdict.setdefault("basis", basis)  # an overflowing loop's verdict has its own
        out[i] = verdict
    return out


#: One run's linearisation: (A, A_held) (k, 3n, 3n) at the samples evaluated, in order, and
#: whether the loop could not be evaluated at the next one (which ends the samples).
_Linearised = tuple[np.ndarray, np.ndarray, bool]


def _linearise(loop: Linearisable, times: np.ndarray, states: np.ndarray) -> _Linearised:
    """The loop at each reference sample, up to the first the loop cannot be evaluated at
    (or, as the check stops there, one whose A is not finite)."""
    if isinstance(loop, _SetupLoop):  # the C calls without their per-call wrapping
        a, held, done = loop.jacobians(times, states)
        return a[:done], held[:done], done < len(times)
    pairs, failed = [], False
    for t, x in zip(times, states):
        try:
            pairs.append(loop_jacobians(loop, float(t), x))
        except ArithmeticError:  # the loop cannot even be evaluated on its reference
            failed = True
            break
        if not np.isfinite(pairs[-1][0]).all():
            break
    m = states.shape[1]
    if not pairs:
        return np.empty((0, m, m)), np.empty((0, m, m)), failed
    return np.stack([a for a, _ in pairs]), np.stack([b for _, b in pairs]), failed


def _verdicts(lin: list[_Linearised], n: int, integrator: str, control: str, h: float,
              period: float) -> list[dict]:
    """Each run's verdict (``basis`` left to the caller unless it overflows)."""
    m = 3 * n
    a, held = (lin[0][0], lin[0][1]) if len(lin) == 1 else \
        (np.concatenate([r[0] for r in lin]), np.concatenate([r[1] for r in lin])) if lin \
        else (np.empty((0, m, m)), np.empty((0, m, m)))
    finite_a = _finite(a)
    verdicts: list[dict | None] = []
    spans = []  # per run, its samples in a up to (not including) the first overflowing A
    pos = 0
    for r_a, _, failed in lin:
        done = len(r_a)
        count = finite_a[pos:pos + done].index(False) if not all(finite_a[pos:pos + done]) \
            else done
        verdicts.append(_overflowing(a[pos + count], n, integrator, control) if count < done
                        else _overflowing(np.full((m, m), np.inf), n, integrator, control)
                        if failed else None)
        spans.append(range(pos, pos + count))
        pos += done
    kept = [j for span in spans for j in span]
    if len(kept) < len(a):  # (copies: only when some run stopped early)
        a, held = a[kept], held[kept]
    maps = _maps(a, held, [len(span) for span in spans], n, integrator, control, h, period)
    finite_s = _finite(maps)
    checked, at = [], 0  # the runs whose maps are all finite: eigenvalues decide
    for r, span in enumerate(spans):
        bad = finite_s[at:at + len(span)]
        if not all(bad):  # an earlier sample's overflowing map comes first
            verdicts[r] = _overflowing(a[at + bad.index(False)], n, integrator, control)
        elif verdicts[r] is None:
            checked.append((r, range(at, at + len(span))))
        at += len(span)
    h_eff = period if control == "zoh" else h
    for (r, _), verdict in zip(checked, _worst(a, maps, [s for _, s in checked], n, h_eff)):
        verdicts[r] = verdict
    assert all(v is not None for v in verdicts)  # samples >= 1
    return verdicts  # type: ignore[return-value]


def _finite(x: np.ndarray) -> list[bool]:
    """Per matrix of x (k, m, m): all its entries finite."""
    return [bool(v) for v in np.isfinite(x).all(axis=(1, 2)).tolist()]


def _maps(a: np.ndarray, held: np.ndarray, sizes: list[int], n: int, integrator: str,
          control: str, h: float, period: float) -> np.ndarray:
    """``step_map`` of every (A, A_held) pair, runs of ``sizes`` samples one after the
    other; A itself where A_held is not finite (its spectral radius is then judged). All in
    batched calls; a zero-order-hold run takes the whole augmented system if one of its
    A_held reads z, as ``_zoh_maps`` of that run alone."""
    ok = np.isfinite(held).all(axis=(1, 2))
    every = bool(ok.all())
    if control != "zoh":
        if every:
            return step_maps(a, n, integrator, h)
        maps = a.copy()
        if ok.any():
            maps[ok] = step_maps(a[ok], n, integrator, h)
        return maps
    reads_z = ok & np.any(held[:, :2 * n, 2 * n:], axis=(1, 2))
    if every and not reads_z.any():  # the usual case: one call
        return _zoh_maps(a, held, n, period, whole=False)
    run = np.repeat(np.arange(len(sizes)), sizes)
    whole_run = np.zeros(len(sizes), dtype=bool)
    whole_run[run[reads_z]] = True
    maps = a.copy()
    for whole in (False, True):
        pick = ok & (whole_run[run] == whole)
        if pick.any():
            maps[pick] = _zoh_maps(a[pick], held[pick], n, period, whole)
    return maps


def _worst(a: np.ndarray, maps: np.ndarray, runs: list[range], n: int,
           h_eff: float) -> list[dict]:
    """Per run (its samples' indices into a and maps, all finite): the sample whose step
    map grows most beyond the exact flow, and the joint of its runaway mode if unstable."""
    pick = [j for r in runs for j in r]
    if not pick:
        return []
    # One LAPACK call per matrix either way; batched, numpy loops over them in C.
    eig = np.linalg.eigvals(np.concatenate([a, maps]) if len(pick) == len(a)
                            else np.concatenate([a[pick], maps[pick]]))
    lam, mu = eig[:len(pick)], eig[len(pick):]
    top = lam.real.max(axis=1)
    # The exact flow grows by exp(h max Re λ) per step: only growth beyond that is an
    # artefact of the step (or of the sampling), not the model's own (in)stability.
    exact, rho = np.exp(h_eff * top).tolist(), np.abs(mu).max(axis=1).tolist()
    fastest, top_l = np.abs(lam).max(axis=1).tolist(), top.tolist()
    verdicts, worst_maps, at = [], [], 0
    for r in runs:
        w = at  # the first sample of the largest excess (strictly larger ones replace it)
        for j in range(at + 1, at + len(r)):
            if rho[j] - exact[j] > rho[w] - exact[w]:
                w = j
        at += len(r)
        verdicts.append({"spectral_radius": rho[w], "exact_growth": exact[w],
                         "fastest_pole_per_s": fastest[w], "joint": None,
                         "stable": not (rho[w] > UNSTABLE and rho[w] > exact[w] + EXCESS),
                         "continuous_loop_stable": bool(top_l[w] <= 0.0)})
        worst_maps.append(pick[w])
    unstable = [k for k, v in enumerate(verdicts) if not v["stable"]]
    for k, joint in zip(unstable, _runaway_joints(maps[[worst_maps[k] for k in unstable]], n)):
        verdicts[k]["joint"] = joint
    return verdicts


def _runaway_joints(s: np.ndarray, n: int) -> list[int]:
    """Per step map in s (k, 3n, 3n): the joint (0-based) dominating its largest mode."""
    if not len(s):
        return []
    mu, vec = np.linalg.eig(s)
    mode = vec[np.arange(len(s)), :, np.argmax(np.abs(mu), axis=1)]  # (k, 3n)
    return np.argmax(np.abs(mode).reshape(-1, 3, n)[:, :2].max(axis=1), axis=1).tolist()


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
