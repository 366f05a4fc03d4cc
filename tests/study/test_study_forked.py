"""``study.forked.Forked``: a study job in a forked child, its JSON result handed back; the
job run in this process when there is no child or it failed."""

from __future__ import annotations

import os

import numpy as np
import pytest

from irb140_fast.study.forked import Forked

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")


def test_the_child_runs_the_job_and_hands_back_its_json():
    parent = os.getpid()
    job = Forked(lambda: {"pid": os.getpid(), "x": np.float64(1.5), "v": np.arange(3),
                          "t": (1, 2)})
    out = job.result()
    assert out["pid"] != parent  # ran in the child
    assert out == {"pid": out["pid"], "x": 1.5, "v": [0, 1, 2], "t": [1, 2]}


def test_a_failed_child_leaves_the_job_to_this_process():
    parent = os.getpid()

    def job() -> int:
        if os.getpid() != parent:
            raise RuntimeError("only in the child")
        return 7

    assert Forked(job).result() == 7


def test_an_error_of_the_job_surfaces_here():
    def job() -> int:
        raise ValueError("bad job")

    with pytest.raises(ValueError, match="bad job"):
        Forked(job).result()


def test_discard_waits_for_the_child(tmp_path):
    done = tmp_path / "done"
    job = Forked(lambda: done.write_text("x") and None)
    job.discard()
    assert job.pid is None and done.read_text() == "x"
