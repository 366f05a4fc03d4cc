"""Run index → varied values: deterministic, independent of who asks, with the declared
distributions."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

import irb140_fast as irb

S = irb.sweep


def plan(vary, runs=400, seed=7):
    return S.Plan(S.Sweep(scenario="tracking-pid-vs-flat", runs=runs, seed=seed, vary=vary))


VARY = {"k1": S.grid([40, 100, 400]), "dt": S.grid([1e-3, 5e-4]),
        "payload_mass": S.uniform(0.0, 6.0), "mass_scale": S.normal(1.0, 0.05),
        "noise_q": S.log_uniform(1e-6, 1e-3), "controller": S.choice(["flat", "pid"]),
        "noise_seed": S.seeds(), "k0": S.latin_hypercube(10.0, 50.0),
        "ki": S.sobol(1.0, 4.0)}


def test_values_do_not_depend_on_which_indices_are_asked():
    p = plan(VARY)
    whole = p.values(np.arange(400))
    rng = np.random.default_rng(0)
    for _ in range(3):  # arbitrary chunks in arbitrary order
        idx = rng.permutation(400)[:57]
        part = p.values(idx)
        for k in VARY:
            assert np.array_equal(part[k], whole[k][idx]), k
    again = plan(VARY).values(np.arange(400))  # a new plan (another process) agrees
    for k in VARY:
        assert np.array_equal(again[k], whole[k])


def test_adding_a_parameter_keeps_the_others():
    a = plan({"payload_mass": S.uniform(0, 6), "q0_offset": S.normal(0, 0.01)}).values(
        np.arange(50))
    b = plan({"q0_offset": S.normal(0, 0.01), "k1": S.uniform(1, 2),
              "payload_mass": S.uniform(0, 6)}).values(np.arange(50))
    assert np.array_equal(a["payload_mass"], b["payload_mass"])
    assert np.array_equal(a["q0_offset"], b["q0_offset"])


def test_seed_changes_values():
    a = plan({"k1": S.uniform(1, 2)}, seed=1).values(np.arange(20))["k1"]
    b = plan({"k1": S.uniform(1, 2)}, seed=2).values(np.arange(20))["k1"]
    assert not np.any(a == b)


def test_grid_is_the_cartesian_product_evenly():
    p = plan(VARY, runs=12 * 30)
    v = p.values(np.arange(12 * 30))
    cells = list(zip(v["k1"].tolist(), v["dt"].tolist()))
    expected = list(itertools.product([40, 100, 400], [1e-3, 5e-4]))
    assert cells[:6] == expected  # first grid slowest, run i in cell i mod 6
    assert {c: cells.count(c) for c in expected} == dict.fromkeys(expected, 60)
    assert v["k1"].dtype == np.int64 and v["dt"].dtype == np.float64


def test_distributions_have_their_laws():
    n = 4000
    v = plan(VARY, runs=n).values(np.arange(n))
    assert stats.kstest(v["payload_mass"], stats.uniform(0, 6).cdf).pvalue > 1e-3
    assert stats.kstest(v["mass_scale"], stats.norm(1.0, 0.05).cdf).pvalue > 1e-3
    assert stats.kstest(np.log(v["noise_q"]),
                        stats.uniform(np.log(1e-6), np.log(1e3)).cdf).pvalue > 1e-3
    share = np.mean(v["controller"] == "flat")
    assert 0.45 < share < 0.55 and set(v["controller"]) == {"flat", "pid"}
    assert v["noise_seed"].dtype == np.int64 and len(set(v["noise_seed"].tolist())) == n


@pytest.mark.parametrize("runs", [1, 37, 400])
def test_latin_hypercube_fills_every_stratum_once(runs):
    v = plan({"k0": S.latin_hypercube(10.0, 50.0), "k1": S.latin_hypercube(1.0, 2.0)},
             runs=runs).values(np.arange(runs))
    for name, (lo, hi) in (("k0", (10.0, 50.0)), ("k1", (1.0, 2.0))):
        strata = np.floor((v[name] - lo) / (hi - lo) * runs).astype(int)
        assert sorted(strata.tolist()) == list(range(runs)), name


def test_sobol_is_balanced():
    runs = 256  # a power of two: each of the 16 equal bins holds 16 points
    v = plan({"ki": S.sobol(1.0, 4.0)}, runs=runs).values(np.arange(runs))["ki"]
    counts = np.bincount(np.floor((v - 1.0) / 3.0 * 16).astype(int), minlength=16)
    assert counts.tolist() == [16] * 16


def test_index_outside_refused():
    with pytest.raises(IndexError, match="outside"):
        plan(VARY, runs=10).run_values(10)
