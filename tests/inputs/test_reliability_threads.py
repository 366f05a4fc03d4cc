"""Kernels, IK, the simulator and the Stepper are reentrant: threads (the cffi calls release
the GIL, so the C runs concurrently) give the serial results bit for bit.

Whether the threads overlap in time is a speed question for the benchmarks; here only the
results are compared. Counts go to the run's figures line ("threaded ... compared").
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from support.figures import count

import irb140_fast as irb
from irb140_fast import ik as ikm
from irb140_fast.sim import flat_feedback, pd

THREADS, CALLS, ROWS = 4, 25, 2000


def _threaded(job, work: list) -> list:
    """job over work * THREADS on THREADS threads (every item run THREADS times at once)."""
    with ThreadPoolExecutor(THREADS) as pool:
        return list(pool.map(job, work * THREADS))


def _same(a: object, b: object) -> bool:
    return np.array_equal(a, b, equal_nan=True) and np.shape(a) == np.shape(b)


def test_threads_of_batch_calls_match_serial_bit_for_bit() -> None:
    robot = irb.IRB140()
    rng = np.random.default_rng(3)
    work = []
    for _ in range(CALLS):
        q = robot.random_configuration(ROWS, rng=rng)
        qd, tau = rng.normal(size=(2, ROWS, robot.n))
        work.append((q, qd, tau))

    def job(args: tuple[np.ndarray, np.ndarray, np.ndarray]) -> list[np.ndarray]:
        q, qd, tau = args
        return [robot.forward_dynamics(q, qd, tau), robot.inverse_dynamics(q, qd, tau),
                robot.mass_matrix(q), robot.coriolis(q, qd), robot.jacobian(q), robot.fk(q)]

    serial = [job(w) for w in work]
    threaded = _threaded(job, work)
    for k, result in enumerate(threaded):
        for a, b in zip(result, serial[k % CALLS]):
            assert np.array_equal(a, b)
    count("threaded kernel batch calls compared", len(threaded) * 6)


def test_threads_of_ik_batches_match_serial_bit_for_bit() -> None:
    robot = irb.IRB140()
    rng = np.random.default_rng(4)
    work = []
    for _ in range(8):
        q = robot.random_configuration(500, rng=rng)
        poses = robot.fk(q)
        poses[::50, 0, 3] += 5.0  # some out of reach: NaN rows in the branch solutions
        seeds = q + rng.normal(scale=0.05, size=q.shape)
        path = robot.fk(q[0] + np.linspace(0, 1, 300)[:, None] * 0.3)
        work.append((poses, seeds, path, q[0]))

    def job(args: tuple) -> list[np.ndarray]:
        poses, seeds, path, start = args
        sols, status = ikm.solutions(robot, poses, seeds)
        reachable = np.ones(len(poses), bool)
        reachable[::50] = False
        nearest = robot.ik(poses[reachable], seed=seeds[reachable])
        q_path, branch = ikm.track(robot, path, seed=start)
        every = robot.ik(poses[1], seed=seeds[1], all=True)
        return [sols, status, nearest, q_path, branch, every]

    serial = [job(w) for w in work]
    threaded = _threaded(job, work)
    for k, result in enumerate(threaded):
        for a, b in zip(result, serial[k % len(work)]):
            assert _same(a, b)
    assert np.isnan(serial[0][0][0]).all()  # the unreachable rows were really there
    count("threaded IK calls compared", len(threaded) * 4)


def _simulation_jobs(robot: irb.Robot) -> list[dict]:
    paper = irb.paper_trajectory()
    start = paper(0.0)
    return [
        dict(trajectory=paper, controller=flat_feedback(), duration=0.5),
        dict(trajectory=paper, controller=flat_feedback(), duration=0.5, control="zoh",
             control_rate=500.0, noise_q=1e-3, seed=9),
        dict(trajectory=paper, controller=pd(gravity=True), duration=0.2, integrator="sdirk3",
             q0=start + 0.01),
        dict(trajectory=paper, controller="feedforward", duration=0.5, integrator="euler",
             q0=start + 0.05, saturate=robot.effort_limits / 4),
        dict(trajectory=irb.hold(start, 0.5), controller="zero", duration=0.5),
        dict(trajectory=paper, controller=pd(), duration=0.1, saturate=False),  # diverges
    ]


FIELDS = ("t", "q", "qd", "qdd", "tau", "q_ref", "saturation_time_s", "joint_limit_time_s")


def test_threads_of_simulations_match_serial_bit_for_bit() -> None:
    robot = irb.IRB140()
    jobs = _simulation_jobs(robot)

    def job(spec: dict) -> irb.SimResult:
        spec = dict(spec)
        return irb.simulate(robot, spec.pop("trajectory"), spec.pop("controller"), **spec)

    serial = [job(s) for s in jobs]
    assert {r.status for r in serial} >= {"ok", "diverged"}
    threaded = _threaded(job, jobs)
    for k, result in enumerate(threaded):
        want = serial[k % len(jobs)]
        for name in FIELDS:
            assert _same(getattr(result, name), getattr(want, name)), (k, name)
        assert (result.status, result.steps, result.first_joint_limit, result.diverged_at_s,
                result.diverged_joint) == (want.status, want.steps, want.first_joint_limit,
                                           want.diverged_at_s, want.diverged_joint)
    count("threaded simulations compared", len(threaded))


def test_threads_of_steppers_match_serial_bit_for_bit() -> None:
    robot = irb.IRB140()
    starts = robot.random_configuration(6, np.random.default_rng(5))

    def job(q0: np.ndarray) -> np.ndarray:
        stepper = irb.Stepper(robot, dt=1e-3, substeps=2, q0=q0)
        history = np.empty((400, robot.n))
        for i in range(400):  # gravity compensation plus a fixed damping, computed per step
            history[i] = stepper.step(robot.gravity(stepper.q) - 0.5 * stepper.qd)
        return history

    serial = [job(q) for q in starts]
    threaded = _threaded(job, list(starts))
    for k, result in enumerate(threaded):
        assert np.array_equal(result, serial[k % len(starts)])
    count("threaded Stepper steps compared", len(threaded) * 400)
