"""Shared fixtures: a private kernel cache per session, the default robot, tolerances."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

TESTS = Path(__file__).resolve().parent
if str(TESTS) not in sys.path:  # so `from oracles import ...` works under any import mode
    sys.path.insert(0, str(TESTS))

DATA = TESTS / "data"


@pytest.fixture(scope="session", autouse=True)
def _kernel_cache(tmp_path_factory: pytest.TempPathFactory):
    """Compile user robots into a fresh cache (``IRB140_FAST_TEST_CACHE`` to reuse one)."""
    old = os.environ.get("IRB140_FAST_CACHE")
    os.environ["IRB140_FAST_CACHE"] = os.environ.get(
        "IRB140_FAST_TEST_CACHE", str(tmp_path_factory.mktemp("kernel-cache")))
    yield
    if old is None:
        os.environ.pop("IRB140_FAST_CACHE", None)
    else:
        os.environ["IRB140_FAST_CACHE"] = old


@pytest.fixture(scope="session")
def irb140():
    import irb140_fast as irb

    return irb.IRB140()


@pytest.fixture(scope="session")
def urdf_path() -> Path:
    from irb140_fast.robot import DEFAULT_URDF

    return DEFAULT_URDF
