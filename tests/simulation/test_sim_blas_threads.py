"""sim.blas_threads: one BLAS thread inside the library's parallel work, the user's setting
restored after (nested calls, exceptions and calls from other threads included)."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import irb140_fast as irb
from irb140_fast import sweep as sw
from irb140_fast.sim.blas_threads import one_blas_thread


def blas_threads() -> set[int]:
    return {lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}


@pytest.fixture
def two_threads():
    """Every BLAS at 2 threads (the user's setting) for the test, whatever the machine."""
    np.ones((2, 2)) @ np.ones((2, 2))  # numpy's OpenBLAS loaded
    if not blas_threads():
        pytest.fail("no BLAS library found by threadpoolctl: numpy should ship OpenBLAS")
    with threadpool_limits(limits=2, user_api="blas"):
        yield


def test_one_thread_inside_and_the_setting_restored_after(two_threads) -> None:
    assert blas_threads() == {2}
    with one_blas_thread():
        assert blas_threads() == {1}
        with one_blas_thread():  # nested: still one, and not lifted by the inner exit
            assert blas_threads() == {1}
        assert blas_threads() == {1}
    assert blas_threads() == {2}


def test_restored_after_an_exception(two_threads) -> None:
    with pytest.raises(RuntimeError, match="boom"), one_blas_thread():
        raise RuntimeError("boom")
    assert blas_threads() == {2}


def test_worker_threads_run_inside_the_callers_limit_and_leave_nothing_changed(
        two_threads) -> None:
    seen: list[set[int]] = []

    def worker() -> None:
        with one_blas_thread():  # as run_chunk in a thread of the sweep's pool
            seen.append(blas_threads())
        seen.append(blas_threads())  # the outer limit still holds after a worker's exit

    with one_blas_thread():
        threads = [threading.Thread(target=worker) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(10)
        assert blas_threads() == {1}
    assert seen == [{1}] * 4
    assert blas_threads() == {2}


def test_a_sweep_restores_the_users_setting(two_threads) -> None:
    seen: list[set[int]] = []
    s = sw.Sweep(robot=irb.IRB140(), trajectory=irb.paper_trajectory(), controller="flat",
                 options={"control": "zoh", "control_rate": 1000.0, "duration": 0.1},
                 vary={"k1": sw.grid([100.0, 400.0])}, runs=4,
                 keep=lambda row: seen.append(blas_threads()) is not None)
    table = sw.run(s, executor="threads", workers=2)
    assert len(table) == 4
    assert seen == [{1}] * 4  # every run (in the pool's threads) with one BLAS thread
    assert blas_threads() == {2}
