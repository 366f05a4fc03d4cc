"""Bad sweep configurations are refused when declared or before anything runs."""

from __future__ import annotations

import subprocess
import sys

import pytest

import irb140_fast as irb

S = irb.sweep
CASE = "flat, 1 kHz zero-order hold"
SCEN = "tracking-pid-vs-flat"


def sweep(**kw):
    args = {"scenario": SCEN, "case": CASE, "runs": 4, "vary": {"k1": S.uniform(100, 400)}}
    return S.Sweep(**{**args, **kw})


@pytest.mark.parametrize("vary, match", [
    ({"k9": S.uniform(0, 1)}, "unknown parameter 'k9'"),
    ({"payload_kg": S.uniform(0, 1)}, "unknown parameter"),
    ({"k1": 3.0}, "expected exactly one kind|expected \\{kind"),
    ({"noise_seed": S.uniform(0, 1)}, "noise_seed"),
    ({"integrator": S.grid([1, 2])}, "names"),
    ({"controller": S.grid(["flat", "nope"])}, "controller"),
    ({"k1": S.grid(["a"])}, "numbers"),
    ({"payload_mass": S.uniform(-1.0, 6.0)}, ">= 0"),
    ({"dt": S.grid([0.0, 1e-3])}, "> 0"),
    ({"mass_scale_j17": S.uniform(0.9, 1.1)}, "joint 17"),
])
def test_bad_parameters_refused(vary, match):
    with pytest.raises((ValueError, TypeError), match=match):
        sweep(vary=vary)


@pytest.mark.parametrize("make, match", [
    (lambda: S.uniform(1.0, 1.0), "empty range"),
    (lambda: S.uniform(2.0, 1.0), "empty range"),
    (lambda: S.log_uniform(0.0, 1.0), "0 < low"),
    (lambda: S.normal(0.0, 0.0), "std"),
    (lambda: S.grid([]), "empty list"),
    (lambda: S.choice([]), "empty list"),
    (lambda: S.grid([1, 1]), "repeated"),
    (lambda: S.choice([1, 2], p=[0.2, 0.2]), "summing to 1"),
    (lambda: S.uniform(0.0, float("nan")), "finite"),
    (lambda: S.latin_hypercube(3.0, 3.0), "empty range"),
    (lambda: S.sobol(0.0, 1.0, log=True), "0 < low"),
])
def test_bad_distributions_refused(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("kw, match", [
    ({"runs": 0}, "runs"), ({"runs": -3}, "runs"), ({"runs": 2.5}, "runs"),
    ({"runs": True}, "runs"), ({"seed": -1}, "seed"),
    ({"runs": 2, "vary": {"k1": S.grid([1, 2, 3])}}, "fewer than the 3 grid cells"),
    ({"scenario": "nope"}, "scenario"),
    ({"scenario": None}, "either scenario"),
    ({"trajectory": irb.paper_trajectory()}, "not both"),
    ({"keep": -1}, "keep"), ({"chunk_size": 0}, "chunk_size"),
])
def test_bad_sweeps_refused(kw, match):
    with pytest.raises((ValueError, TypeError), match=match):
        sweep(**kw)


def test_custom_target_options_checked():
    with pytest.raises(ValueError, match="unknown simulate options"):
        S.Sweep(trajectory=irb.paper_trajectory(), runs=2, options={"dtt": 1e-3})
    with pytest.raises(ValueError, match="case: only with a scenario"):
        S.Sweep(trajectory=irb.paper_trajectory(), runs=2, case="x")


@pytest.mark.parametrize("kw, match", [
    ({"case": "no such case"}, "case"),
    ({"vary": {"q0_offset_j7": S.uniform(0, 0.1)}}, "6 joints"),
    ({"vary": {"case": S.grid([CASE, "other"])}}, "unknown case labels"),
    ({"options": {"no_such_builder_option": 1}}, "no_such_builder_option"),
])
def test_refused_before_anything_runs(tmp_path, kw, match):
    out = tmp_path / "out"
    with pytest.raises((ValueError, TypeError), match=match):
        S.run(sweep(**kw), out=out)
    assert not out.exists()  # no checkpoint directory, no run


def test_bad_executor_refused(tmp_path):
    with pytest.raises(ValueError, match="executor"):
        S.run(sweep(), executor="gpu")
    with pytest.raises(ValueError, match="workers"):
        S.run(sweep(), workers=0)
    with pytest.raises(ValueError, match="resume: needs out"):
        S.run(sweep(), resume=True)


def test_toml_refusals(tmp_path):
    path = tmp_path / "s.toml"
    cases = [("runs = 3\n", "missing 'scenario'"),
             (f'scenario = "{SCEN}"\n', "missing 'runs'"),
             (f'runs = 3\nscenario = "{SCEN}"\nwhat = 1\n', "unknown keys \\['what'\\]"),
             (f'runs = 3\nscenario = "{SCEN}"\n[vary]\nk1 = {{uniform = [1]}}\n', "two numbers"),
             (f'runs = 3\nscenario = "{SCEN}"\n[vary]\nk1 = {{gauss = [1, 2]}}\n', "one kind"),
             (f'runs = 3\nscenario = "{SCEN}"\n[robot]\nurdf = "missing.urdf"\n', "no such file"),
             ("runs = = 3\n", "malformed TOML")]
    for text, match in cases:
        path.write_text(text)
        with pytest.raises(ValueError, match=match):
            S.Sweep.from_toml(path)


def test_toml_forms():
    sw = S.Sweep.from_config({"runs": 6, "scenario": SCEN, "case": CASE, "vary": {
        "k1": {"grid": [100, 400]}, "k0": [10, 20, 40], "noise_seed": "seeds",
        "dt": {"log_uniform": [5e-4, 1e-3]}, "controller": {"choice": ["flat", "pid"]},
        "q0_offset": {"normal": [0.0, 0.01]}, "ki": {"sobol": [1, 2], "log": True},
        "mass_scale": {"latin_hypercube": [0.9, 1.1]}}})
    assert sw.vary == {"k1": S.grid([100, 400]), "k0": S.grid([10, 20, 40]),
                       "noise_seed": S.seeds(), "dt": S.log_uniform(5e-4, 1e-3),
                       "controller": S.choice(["flat", "pid"]), "q0_offset": S.normal(0, 0.01),
                       "ki": S.sobol(1, 2, log=True), "mass_scale": S.latin_hypercube(0.9, 1.1)}


def test_import_needs_neither_pandas_nor_dask():
    code = ("import sys, irb140_fast as irb; s = irb.sweep.Sweep(scenario='tracking-pid-vs-flat',"
            " runs=2, vary={'k1': irb.sweep.grid([1, 2])}); import irb140_fast.cli;"
            " print(sorted(m for m in ('pandas', 'dask', 'distributed', 'pyarrow')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
