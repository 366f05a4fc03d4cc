"""The benchmark's records and table: summaries, extrapolation marks, ratios, formatting."""

from __future__ import annotations

from pathlib import Path

import pytest
from irb140_fast.benchmarks.cli import default_json_path
from irb140_fast.benchmarks.report import document, fmt_time, ratios, table
from irb140_fast.benchmarks.timing import Skip, extrapolate, summarise


def test_summarise_median_and_quartiles():
    r = summarise("rnea", "c", "C", [5e-9, 1e-9, 3e-9, 2e-9, 4e-9], units=100)
    assert (r.min, r.q1, r.median, r.q3) == pytest.approx((1e-9, 2e-9, 3e-9, 4e-9))
    assert r.repeats == 5 and r.units == 100 and r.id == "rnea/c" and not r.extrapolated


@pytest.mark.parametrize("bad", [[], [0.0], [-1e-9], [float("nan")], [float("inf")]])
def test_summarise_rejects_non_positive_or_non_finite(bad):
    with pytest.raises(ValueError, match="rnea/c"):
        summarise("rnea", "c", "C", bad, units=1)


def test_extrapolation_is_marked_with_its_basis():
    base = summarise("tracking", "naive-subs", "subs", [2.0], units=1, per="run")
    e = extrapolate(base, 5000, "tracking", "naive-subs", "subs", basis="1 of 5000 steps")
    assert e.extrapolated and e.basis == "1 of 5000 steps"
    assert e.median == pytest.approx(10000.0)
    text = table([e], [], ["c"])
    assert "extrapolated [1]" in text and "1 of 5000 steps" in text


def test_ratios_per_operation():
    c = summarise("rnea", "c", "C", [1e-7], 1)
    py = summarise("rnea", "python", "Py", [3e-6], 1)
    other = summarise("fk", "python", "Py", [2e-6], 1)
    rat = ratios([c, py, other], "c")
    assert rat["rnea/c"] == pytest.approx(1.0)
    assert rat["rnea/python"] == pytest.approx(30.0)
    assert rat["fk/python"] is None  # no baseline measured for fk


def test_table_lists_skips_with_reasons_and_document_keeps_them():
    c = summarise("rnea", "c", "C", [1e-7, 2e-7], 1)
    s = Skip("ik", "c", "IK", "no IK kernel in this build")
    text = table([c], [s], ["c", "pin-cpp"])
    assert "not measured in this run" in text and "no IK kernel in this build" in text
    doc = document([c], [s], ["c", "pin-cpp"], {"cpu": "x"}, {"quick": True})
    assert doc["results"][0]["ratios"] == {"c": 1.0, "pin-cpp": None}
    assert doc["skipped"][0]["reason"] == "no IK kernel in this build"


@pytest.mark.parametrize("seconds, text", [(1.5e-7, "150 ns"), (2.5e-6, "2.5 µs"),
                                           (0.0123, "12.3 ms"), (3.0, "3 s"),
                                           (600.0, "10 min"), (36000.0, "10 h")])
def test_fmt_time(seconds, text):
    assert fmt_time(seconds) == text


def test_default_json_path_only_in_a_checkout(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert default_json_path(quick=True) is None  # nowhere to write outside a checkout
    (tmp_path / "benchmarks" / "results").mkdir(parents=True)
    path = default_json_path(quick=True)
    assert path.parent == Path("benchmarks") / "results"
    assert path.name.startswith("bench-") and path.name.endswith("-quick.json")
    assert not default_json_path(quick=False).name.endswith("-quick.json")
