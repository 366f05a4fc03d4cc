"""`irb140-bench --quick --json out.json`: shape and sanity of its output, not speed.

One quick run (about 15 s) is shared by every test of this module.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from irb140_fast.codegen.spec import KERNELS as SPEC_KERNELS

ROOT = Path(__file__).resolve().parents[2]
KERNELS = tuple(k.name for k in SPEC_KERNELS)  # every kernel of the spec is timed
HAVE_PIN = importlib.util.find_spec("pinocchio") is not None
HAVE_SYMPY = importlib.util.find_spec("sympy") is not None


@pytest.fixture(scope="module")
def doc(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("bench") / "out.json"
    proc = subprocess.run([sys.executable, "-m", "irb140_fast.benchmarks.cli", "--quick",
                           "--json", str(out), "--no-progress"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "not measured in this run" in proc.stdout or "tracking" in proc.stdout
    return json.loads(out.read_text())


def _ids(doc: dict) -> dict:
    return {r["id"]: r for r in doc["results"]}


def _skipped(doc: dict) -> dict:
    return {s["id"]: s for s in doc["skipped"]}


def test_document_shape(doc: dict) -> None:
    assert doc["schema"] == 1 and doc["quick"] is True
    assert doc["baselines"] == ["c", "pin-cpp"]
    m = doc["machine"]
    for key in ("cpu", "logical_cpus", "platform", "python", "c_compiler", "extension_cflags"):
        assert m[key], key
    assert m["versions"]["numpy"] and m["versions"]["cffi"]
    assert doc["results"], "no results"
    for r in doc["results"]:
        assert set(r) >= {"id", "op", "path", "label", "median", "q1", "q3", "min", "repeats",
                          "units", "per", "extrapolated", "basis", "ratios"}
        assert r["id"] == f"{r['op']}/{r['path']}"
        assert r["per"] in ("call", "row", "run", "build")


def test_every_figure_positive_and_finite(doc: dict) -> None:
    for r in doc["results"]:
        for key in ("median", "q1", "q3", "min"):
            assert math.isfinite(r[key]) and r[key] > 0, (r["id"], key, r[key])
        assert r["min"] <= r["q1"] <= r["median"] <= r["q3"], r["id"]
        assert r["repeats"] >= 1 and r["units"] >= 1, r["id"]


def test_extrapolations_state_their_basis(doc: dict) -> None:
    for r in doc["results"]:
        assert bool(r["extrapolated"]) == bool(r["basis"]), r["id"]


def test_ids_are_unique(doc: dict) -> None:
    ids = [r["id"] for r in doc["results"]]
    assert len(ids) == len(set(ids))


def test_expected_paths_present(doc: dict) -> None:
    ids = _ids(doc)
    expected = [f"{k}/{p}" for k in KERNELS for p in ("c", "python", "python-batch")]
    expected += ["terms/c", "terms/python", "tracking/c", "tracking/python",
                 "tracking/controller"]
    if HAVE_PIN:
        expected += [f"{k}/pin-python" for k in ("fk", "jacobian", "rnea", "mass_matrix",
                                                 "coriolis", "gravity", "nle",
                                                 "forward_dynamics", "terms")]
        expected += ["tracking/pin-python"]
    if HAVE_SYMPY:
        expected += ["codegen/sympy", "naive-G/naive-subs", "naive-M00/naive-subs"]
        expected += [f"naive-GM/{p}" for p in ("naive-lambdify-numpy", "naive-lambdify-math",
                                               "naive-recursive", "naive-lambdify-numpy-batch")]
    if (ROOT / "generated" / "irb140" / "manifest.json").is_file():
        expected += ["compile/gcc-O2", "compile/gcc-O3", "rnea/c-O2", "rnea/c-O3"]
    missing = [e for e in expected if e not in ids]
    assert not missing, missing


def test_optional_paths_measured_or_skipped_with_reason(doc: dict) -> None:
    ids, skipped = _ids(doc), _skipped(doc)
    optional = ["ik/c", "ik/python", "tracking/simulate", "tracking/stepper"]
    for op_id in optional:
        assert op_id in ids or op_id in skipped, op_id
    parts = ("reference", "precomputed", "law", "rnea", "step", "accessors", "loop")
    assert ("stepper-period/*" in skipped) == ("tracking/stepper" in skipped)
    if "tracking/stepper" in ids:
        assert all(f"stepper-period/{p}" in ids for p in parts)
        if HAVE_PIN:
            assert set(doc["checks"]["stepper_vs_pin_python"]) == {"stepper",
                                                                   "controller_alone"}
    pin_cpp = [i for i in ids if i.endswith("/pin-cpp")]
    assert pin_cpp or "*/pin-cpp" in skipped
    for s in doc["skipped"]:
        assert s["reason"].strip(), s["id"]


def test_ratios_against_the_baseline(doc: dict) -> None:
    ids = _ids(doc)
    for r in doc["results"]:
        base = ids.get(f"{r['op']}/c")
        if r["path"] == "c":
            assert r["ratios"]["c"] == pytest.approx(1.0)
        elif base is not None:
            assert r["ratios"]["c"] == pytest.approx(r["median"] / base["median"])
        else:
            assert r["ratios"]["c"] is None


def test_sanity_checks_agree_across_paths(doc: dict) -> None:
    checks = doc["checks"]
    if HAVE_PIN:
        assert checks["pinocchio_agreement"]["rnea_rel_diff"] < 1e-9
        assert checks["pinocchio_agreement"]["aba_rel_diff"] < 1e-9
    # the same tracking run, computed by independent loops, ends in the same state
    diffs = checks["tracking_final_state_max_abs_diff_vs_c"]
    assert "python" in diffs
    for path, d in diffs.items():
        assert d < 1e-9, (path, d)
    assert checks["tracking_final_error_rad"] < 1e-3
    for key, err in checks.items():
        if key.startswith("naive"):
            assert err < 1e-9, (key, err)


def test_operation_counts_reported(doc: dict) -> None:
    # the run either found ./generated/irb140 or generated the C itself (sympy installed)
    assert (ROOT / "generated" / "irb140").is_dir() or HAVE_SYMPY
    for k in ("rnea", "fk", "jacobian"):
        c = doc["ops"][k]
        assert c["add"] > 0 and c["mul"] > 0
    assert doc["published_ops"] == {"rnea": 340, "fk": 69, "jacobian": 71}


def test_cached_load_in_fresh_processes_recorded(doc: dict) -> None:
    # issue 10 item 6: the row exists (10 fresh processes, wall and CPU time of from_urdf on
    # the packaged URDF, i.e. through the user-robot cache) and no process imported sympy
    ids = _ids(doc)
    for path in ("fresh-process", "fresh-process-cpu"):
        r = ids[f"load/{path}"]
        assert r["repeats"] == 10 and r["units"] == 1, r
        assert "Robot.from_urdf(irb140.urdf, tool='tool0')" in r["label"], r["label"]
    assert doc["checks"]["cached_load_processes_with_sympy_imported"] == "0/10"
