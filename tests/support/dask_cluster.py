"""The Dask cluster of the sweep tests: one LocalCluster (2 worker processes, 1 thread
each) per test session, started by the tests themselves and shared by every test module
that names ``dask_client`` (imported as a plugin by those modules, not a conftest.py:
tests/cli's `from conftest import ...` must find tests/conftest.py). A test that kills a
worker waits for its replacement, so later tests find 2 workers."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def dask_client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    client.wait_for_workers(2, timeout=120)
    yield client
    client.close()
    cluster.close()
