"""Kernels are reentrant and release the GIL: threads of batch calls equal serial results."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

import irb140_fast as irb

THREADS, CALLS, ROWS = 4, 25, 2000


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
    with ThreadPoolExecutor(THREADS) as pool:
        threaded = list(pool.map(job, work * THREADS))
    for k, result in enumerate(threaded):
        for a, b in zip(result, serial[k % CALLS]):
            assert np.array_equal(a, b)
