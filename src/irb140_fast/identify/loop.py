"""The whole identification loop on simulated data, from excitation to a controller's model.

1. design an excitation (:func:`.excitation.excitation`) for the nominal robot;
2. run it on a "true" robot that differs from the nominal one (link parameters scaled by
   ±``mass_spread``, a payload at the tool, viscous and Coulomb friction the nominal model
   lacks) with ``irb.simulate``: flat feedback on the nominal model with a stiff bandwidth
   (EXPERIMENT_BANDWIDTH) tracks the excitation, sampled at ``rate`` Hz; noise on the
   measured q (σ_q rad) and τ (σ_τ N·m);
3. identify with :func:`.measurements.from_measurements`: weighted least squares on the
   base parameters. The flat controller's torque, one RNEA, depends on its model only
   through β, and what it needs beyond that, a positive definite M(q), is checked on the
   validation states; only when that fails is the physically consistent fit
   (``consistent=True``) used instead. (Always fitting consistently cost accuracy here:
   its Levenberg–Marquardt search stops short of the least-squares β, 5x off the true
   torques, because scaled point-like links of the true robot lie on the boundary of the
   PD cone, where the log-Cholesky chart diverges.);
4. validate on a second excitation (another seed): predicted torques at the simulated states
   against the noisy measured ones (and against the noise-free ones);
5. (the IRB 140 only) track the paper's trajectory on the true plant with the paper's flat
   control, its model the nominal, the identified and the true one (the simulator's
   controller theta), sampled at ``rate`` Hz through a zero-order hold with the same σ_q
   on the measured q; and with models part-way between the true and the identified one
   (:data:`SENSITIVITY`), which show how the tracking error shrinks with the model error.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelWarning
from ..robot import Robot
from ..sim.blas_threads import one_blas_thread
from ..sim.controllers import flat_feedback, gains_from_bandwidth
from ..sim.result import SimResult
from ..sim.scenarios.requirements import is_irb140
from ..sim.simulate import simulate
from ..sim.trajectory import paper_trajectory
from .base import BaseParameters, base_parameters
from .excitation import Excitation, excitation
from .least_squares import Identification
from .measurements import from_measurements

#: rad/s: the experiment's tracking bandwidth (the paper's gains are too soft to drag a
#: wrist with unmodelled friction along the excitation).
EXPERIMENT_BANDWIDTH = 30.0
#: Fractions s of the identified model's parameter error kept in the sensitivity runs: the
#: controller's model is true + s (identified − true) (all 13n parameters), so that the
#: report shows how much better than this data allows an identification would have to be
#: for a given tracking error (s = 1 is the identified model, s = 0 the true one).
SENSITIVITY = (0.3, 0.1, 0.03, 0.01)
#: Armature the nominal and the true robot share (kg·m², a catalogue value), per joint of
#: a 6-joint arm; other robots get 1 % of their largest nominal link inertia.
ARMATURE_6 = (0.05, 0.05, 0.02, 0.005, 0.005, 0.002)


@dataclass(frozen=True)
class LoopConfig:
    """Sizes and noise of the loop (defaults: the CLI's run)."""

    harmonics: int = 6
    base_frequency: float = 0.1  # Hz: one 10 s period
    #: rad/s², per joint (used when its length is the robot's n; else the excitation's
    #: default): a wrist moves ~0.002 kg·m² and must accelerate harder than the arm for its
    #: inertia to show above σ_τ.
    acceleration_limits: tuple = (10.0, 10.0, 10.0, 40.0, 40.0, 40.0)
    periods: int = 1
    maxiter: int = 10  # SLSQP iterations of each excitation
    rate: float = 1000.0  # Hz, sampling and control
    sigma_q: float = 1e-5  # rad
    sigma_tau: float = 0.5  # N·m
    mass_spread: float = 0.1  # each link's parameters scaled within 1 ± this
    payload_kg: float = 3.0
    payload_com: tuple = (0.0, 0.0, 0.05)  # m, tool axes
    friction_fraction: float = 0.005  # viscous (per rad/s) and Coulomb, of the effort limit
    seed: int = 0


@dataclass
class Experiment:
    """One simulated measurement: the run and the noisy samples."""

    excitation: Excitation
    t: np.ndarray
    q: np.ndarray  # (N, n) simulated (true) positions
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray  # (N, n) applied torques (noise-free)
    q_measured: np.ndarray
    tau_measured: np.ndarray


@dataclass
class LoopResult:
    """Everything the report draws and summarises."""

    config: LoopConfig
    nominal: Robot
    true: Robot
    base: BaseParameters
    identification: Identification
    train: Experiment
    validation: Experiment
    predicted: np.ndarray  # (N, n) identified torques at the validation states
    nominal_predicted: np.ndarray
    tracking: dict = field(default_factory=dict)  # model name -> SimResult
    timings_s: dict = field(default_factory=dict)
    #: s -> SimResult of the model true + s (identified − true) (:data:`SENSITIVITY`)
    sensitivity: dict = field(default_factory=dict)

    def validation_rms(self, against: str = "measured") -> np.ndarray:
        """(n,) RMS of identified − measured (or − "true", noise-free) validation torques."""
        ref = self.validation.tau_measured if against == "measured" else self.validation.tau
        return np.sqrt(np.mean((self.predicted - ref) ** 2, axis=0))

    def true_base(self) -> np.ndarray:
        return self.base(self.true.parameter_vector())

    def mass_matrix_pd(self) -> bool:
        """Whether the identified model's M(q) is positive definite at every validation
        state (what the flat controller needs of its model)."""
        return _positive_definite(self.identification.robot, self.validation.q)


def _positive_definite(model: object, q: np.ndarray) -> bool:
    """Whether ``model``'s M(q) is positive definite at every row of q."""
    assert isinstance(model, Robot)  # least_squares on a Robot returns one
    return bool(np.all(np.linalg.eigvalsh(model.mass_matrix(q))[:, 0] > 0))


def nominal_model(robot: Robot) -> Robot:
    """The nominal model: ``robot`` with the catalogue armature, no friction."""
    n = robot.n
    arm = np.asarray(ARMATURE_6) if n == 6 else np.full(
        n, 0.01 * max(float(np.abs(robot.inertial_parameters[:, 4:]).max()), 1e-6))
    return robot.with_parameters(friction=np.column_stack([arm, np.zeros(n), np.zeros(n)]))


def true_robot(nominal: Robot, config: LoopConfig) -> Robot:
    """The "true" robot: links scaled within 1 ± mass_spread (a uniform scale keeps a link
    physically consistent), friction the nominal lacks, and the payload."""
    rng = np.random.default_rng(config.seed)
    n = nominal.n
    scale = rng.uniform(1 - config.mass_spread, 1 + config.mass_spread, n)
    limit = np.where(np.isfinite(nominal.effort_limits), nominal.effort_limits, 100.0)
    friction = nominal.friction_parameters
    friction[:, 1] = config.friction_fraction * limit * rng.uniform(0.5, 1.5, n)
    friction[:, 2] = config.friction_fraction * limit * rng.uniform(0.5, 1.5, n)
    robot = nominal.with_parameters(inertial=nominal.inertial_parameters * scale[:, None],
                                    friction=friction)
    return robot.with_payload(config.payload_kg, com=config.payload_com)


def run_loop(robot: Robot, config: LoopConfig | None = None) -> LoopResult:
    """Run the whole loop for ``robot`` (its description's parameters, made the nominal
    model by :func:`nominal_model`), with one BLAS thread (its matrices are small: OpenBLAS's
    threads only spin, see ``sim.blas_threads``)."""
    with one_blas_thread():
        return _run_loop(robot, LoopConfig() if config is None else config)


def _run_loop(robot: Robot, config: LoopConfig) -> LoopResult:
    clock = {}
    start = time.perf_counter()
    nominal = nominal_model(robot)
    true = true_robot(nominal, config)
    base = base_parameters(nominal)
    clock["base_parameters"] = time.perf_counter() - start
    train = _experiment(nominal, true, base, config, config.seed + 1, clock, "train")
    # validation: another motion, not another optimisation (a random feasible series)
    val = _experiment(nominal, true, base, config, config.seed + 2, clock, "validation",
                      maxiter=0)
    mark = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        ident = from_measurements(nominal, train.t, train.q_measured, train.tau_measured,
                                  base=base)
        if not _positive_definite(ident.robot, val.q):
            ident = from_measurements(nominal, train.t, train.q_measured, train.tau_measured,
                                      base=base, consistent=True)
    clock["identify"] = time.perf_counter() - mark
    identified = ident.robot
    assert isinstance(identified, Robot)  # least_squares on a Robot returns one
    result = LoopResult(config, nominal, true, base, ident, train, val,
                        identified.inverse_dynamics(val.q, val.qd, val.qdd),
                        nominal.inverse_dynamics(val.q, val.qd, val.qdd), timings_s=clock)
    mark = time.perf_counter()
    reference = paper_trajectory() if is_irb140(robot) else None  # planned for it
    if reference is not None:
        def track(model: Robot) -> SimResult:
            return simulate(true, reference, flat_feedback(model=model), control="zoh",
                            control_rate=config.rate, noise_q=config.sigma_q,
                            seed=config.seed)

        for name, model in (("nominal", nominal), ("identified", identified), ("true", true)):
            result.tracking[name] = track(model)
        for s in SENSITIVITY:
            result.sensitivity[s] = track(_between(true, identified, s))
    clock["tracking"] = time.perf_counter() - mark
    clock["total"] = time.perf_counter() - start
    return result


def _between(true: Robot, identified: Robot, s: float) -> Robot:
    """The model true + s (identified − true), every standard parameter (validation only
    warns: an unconstrained estimate need not be physically consistent)."""
    def mix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return a + s * (b - a)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        return true.with_parameters(
            inertial=mix(true.inertial_parameters, identified.inertial_parameters),
            friction=mix(true.friction_parameters, identified.friction_parameters),
            validate=False)


def _experiment(nominal: Robot, true: Robot, base: BaseParameters, config: LoopConfig,
                seed: int, clock: dict, label: str, maxiter: int | None = None) -> Experiment:
    mark = time.perf_counter()
    acc = config.acceleration_limits
    exc = excitation(nominal, duration=config.periods / config.base_frequency,
                     harmonics=config.harmonics, base_frequency=config.base_frequency,
                     samples=60, maxiter=config.maxiter if maxiter is None else maxiter,
                     seed=seed, base=base,
                     acceleration_limits=np.asarray(acc) if len(acc) == nominal.n else None)
    clock[f"{label}_excitation"] = time.perf_counter() - mark
    mark = time.perf_counter()
    k0, k1 = gains_from_bandwidth(EXPERIMENT_BANDWIDTH)
    run = simulate(true, exc, flat_feedback(k0=k0, k1=k1, model=nominal),
                   control_rate=config.rate)
    if not run.ok:
        raise RuntimeError(f"{label} experiment: the simulation ended {run.status}")
    rng = np.random.default_rng(seed + 1000)
    clock[f"{label}_simulation"] = time.perf_counter() - mark
    return Experiment(exc, run.t, run.q, run.qd, run.qdd, run.tau,
                      run.q + rng.normal(0.0, config.sigma_q, run.q.shape),
                      run.tau + rng.normal(0.0, config.sigma_tau, run.tau.shape))
