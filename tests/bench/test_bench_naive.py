"""The naive symbolic path (benchmarks/naive.py) against Pinocchio and sympy.expand.

The expanded closed forms are a benchmark baseline, so they must compute the same dynamics:
checked against Pinocchio (an independent implementation) at random states, and the ring
expansion against sympy's own ``expand`` of the inlined recursive model.
"""

from __future__ import annotations

import numpy as np
import pytest

sp = pytest.importorskip("sympy")
pin = pytest.importorskip("pinocchio")

from irb140_fast.benchmarks import naive  # noqa: E402

from irb140_fast import IRB140  # noqa: E402
from irb140_fast.robot import DEFAULT_URDF  # noqa: E402


@pytest.fixture(scope="module")
def robot():
    return IRB140()


@pytest.fixture(scope="module")
def model(robot, tmp_path_factory):
    return naive.build(robot.chain)


@pytest.fixture(scope="module")
def oracle():
    m = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    d = m.createData()

    def terms(q, qd):
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T  # Pinocchio fills the upper triangle
        g = pin.computeGeneralizedGravity(m, d, q)
        return {"M": M, "G": g, "cqd": pin.nonLinearEffects(m, d, q, qd) - g}
    return terms


def _states(robot, count, seed):
    rng = np.random.default_rng(seed)
    return list(zip(robot.random_configuration(count, rng),
                    rng.uniform(-2.0, 2.0, (count, robot.n)), strict=True))


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_term_counts_and_parts(model):
    t = model.terms()
    assert set(model.polys) == {"G", "M", "cqd"}
    assert len(model.polys["M"]) == 21 and len(model.polys["G"]) == 6
    assert len(model.polys["cqd"]) == 6
    # fully expanded: far more terms than the recursive program has operations
    assert t["M[0,0]"] > 100 and t["cqd"] > 5000


def test_lambdified_matches_pinocchio(robot, model, oracle):
    for backend in ("math", "numpy"):
        f = naive.lambdified(model, backend, ("G", "M"))
        for q, qd in _states(robot, 20, seed=1):
            got, ref = f(q, qd), oracle(q, qd)
            assert _rel(got["M"], ref["M"]) < 1e-9
            assert _rel(got["G"], ref["G"]) < 1e-9


def _eval_terms(entries, q, qd):
    """Evaluate stored term lists with numpy (no sympy): generators sin q, cos q, qd."""
    g = np.concatenate([np.sin(q), np.cos(q), qd])
    out = []
    for terms in entries:
        c = np.array([t[0] for t in terms])
        e = np.array([t[1] for t in terms], dtype=float)
        out.append(float(c @ np.prod(g ** e, axis=1)))
    return np.array(out)


def test_expanded_coriolis_matches_pinocchio(robot, model, oracle):
    # the stored expansion of C·qd (what lambdify and subs are built from), evaluated directly
    for q, qd in _states(robot, 20, seed=2):
        assert _rel(_eval_terms(model.polys["cqd"], q, qd), oracle(q, qd)["cqd"]) < 1e-9


def test_numpy_batch_matches_pinocchio(robot, model, oracle):
    f = naive.lambdified(model, "numpy", ("G", "M"))
    states = _states(robot, 16, seed=3)
    Q = np.array([s[0] for s in states])
    QD = np.array([s[1] for s in states])
    got = f.batch(Q, QD)
    assert got["M"].shape == (16, 6, 6) and got["G"].shape == (16, 6)
    for i, (q, qd) in enumerate(states):
        ref = oracle(q, qd)
        assert _rel(got["M"][i], ref["M"]) < 1e-9
        assert _rel(got["G"][i], ref["G"]) < 1e-9


def test_subs_evalf_matches_pinocchio(robot, model, oracle):
    (q, qd), = _states(robot, 1, seed=4)
    got, ref = naive.subs_evalf(model, q, qd, ("G",)), oracle(q, qd)
    assert _rel(got["G"], ref["G"]) < 1e-9
    m00 = float(model.mass_entry(0, 0).subs(dict(zip(model.q, q, strict=True))).evalf())
    assert m00 == pytest.approx(ref["M"][0, 0], rel=1e-9)


def test_recursive_model_matches_pinocchio(robot, oracle):
    f = naive.lambdify_recursive(robot.chain, ("G", "M"), "math")
    for q, qd in _states(robot, 10, seed=5):
        got, ref = f(q, qd), oracle(q, qd)
        assert _rel(got["M"], ref["M"]) < 1e-9 and _rel(got["G"], ref["G"]) < 1e-9


def test_ring_expansion_equals_sympy_expand(robot, model):
    rec = naive.recursive_expressions(robot.chain, ("M",))["M"]
    for k in (0, 2, 5):  # M[0,0], M[1,1], M[2,2]
        ours, theirs = model.expressions("M")[k], sp.expand(rec[k])
        assert len(ours.args) == len(theirs.args)
        diff = sp.lambdify(model.q, ours - theirs, "math")
        scale = sp.lambdify(model.q, theirs, "math")
        for q, _ in _states(robot, 5, seed=6 + k):
            assert abs(diff(*q)) <= 1e-12 * max(1.0, abs(scale(*q)))


def test_cache_round_trip(robot, tmp_path, monkeypatch):
    monkeypatch.setenv("IRB140_FAST_CACHE", str(tmp_path))
    first = naive.load_or_build(robot.chain, ("G",))
    assert not first.cached and naive.cache_path(robot.chain).is_file()
    second = naive.load_or_build(robot.chain, ("G",))
    assert second.cached and second.polys == first.polys
    assert second.build_seconds == pytest.approx(first.build_seconds)
    # a request for a part the cache lacks rebuilds and rewrites it
    third = naive.load_or_build(robot.chain, ("G", "M"))
    assert not third.cached and set(third.polys) == {"G", "M"}
    naive.cache_path(robot.chain).write_bytes(b"not gzip")  # corrupt: rebuilt, not an error
    assert not naive.load_or_build(robot.chain, ("G",)).cached


def test_budget_keeps_the_first_part(robot):
    m = naive.build(robot.chain, budget_s=0.0)
    assert list(m.polys) == ["G"]


def test_bad_arguments(robot, model):
    with pytest.raises(ValueError, match="backend"):
        naive.lambdified(model, "fortran")
    with pytest.raises(ValueError, match="part"):
        naive._programs(robot.chain, naive._symbols(robot.chain), "X")
