"""The Robot API's contract on shapes and bad input (the prebuilt IRB 140).

Batch equals single-state bit for bit; N = 0 works; every output has its documented shape;
anything convertible to float64 is accepted; wrong shapes, NaN/inf, strings, complex
values, mixed batch sizes raise ValueError/TypeError naming the argument.
"""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb

N = 6
# kernel -> (argument names, output shape of one state)
SIGNATURES = {
    "fk": (("q",), (4, 4)), "fk_all": (("q",), (N + 1, 4, 4)), "jacobian": (("q",), (6, N)),
    "jdot_qdot": (("q", "qd"), (6,)), "inverse_dynamics": (("q", "qd", "qdd"), (N,)),
    "rnea": (("q", "qd", "qdd"), (N,)), "mass_matrix": (("q",), (N, N)),
    "coriolis": (("q", "qd"), (N, N)), "gravity": (("q",), (N,)), "nle": (("q", "qd"), (N,)),
    "forward_dynamics": (("q", "qd", "tau"), (N,)), "aba": (("q", "qd", "tau"), (N,)),
}
KERNELS = list(SIGNATURES)


def _batch(robot, rows, seed=0):
    rng = np.random.default_rng(seed)
    return {"q": robot.random_configuration(rows, rng), "qd": rng.normal(size=(rows, N)),
            "qdd": rng.normal(size=(rows, N)), "tau": rng.normal(size=(rows, N))}


@pytest.mark.parametrize("kernel", KERNELS)
def test_batch_equals_single_state_bitwise(irb140, kernel):
    names, out = SIGNATURES[kernel]
    s = _batch(irb140, 50)
    f = getattr(irb140, kernel)
    batch = f(*[s[a] for a in names])
    assert batch.shape == (50,) + out
    for k in range(50):
        single = f(*[s[a][k] for a in names])
        assert single.shape == out
        np.testing.assert_array_equal(single, batch[k])


@pytest.mark.parametrize("kernel", KERNELS)
def test_empty_batch(irb140, kernel):
    names, out = SIGNATURES[kernel]
    result = getattr(irb140, kernel)(*[np.zeros((0, N)) for _ in names])
    assert result.shape == (0,) + out and result.dtype == np.float64


@pytest.mark.parametrize("kernel", ["fk", "inverse_dynamics", "forward_dynamics"])
def test_convertible_inputs_give_identical_results(irb140, kernel):
    """Lists, tuples, int / float32 / bool arrays, Fortran order and strided views."""
    names, _ = SIGNATURES[kernel]
    f = getattr(irb140, kernel)
    s = _batch(irb140, 8, seed=1)
    rounded = {k: np.round(v * 64) / 64 for k, v in s.items()}  # exact in float32
    want = f(*[rounded[a] for a in names])
    variants = [
        lambda a: a.tolist(),
        lambda a: tuple(map(tuple, a)),
        lambda a: a.astype(np.float32),
        lambda a: np.asfortranarray(a),
        lambda a: np.repeat(a, 2, axis=0)[::2],
        lambda a: np.repeat(a, 2, axis=1)[:, ::2],
    ]
    for make in variants:
        np.testing.assert_array_equal(f(*[make(rounded[a]) for a in names]), want)
    ints = f(*[np.ones((8, N), dtype=np.int64) for _ in names])
    np.testing.assert_array_equal(ints, f(*[np.ones((8, N)) for _ in names]))
    bools = f(*[np.ones((8, N), dtype=bool) for _ in names])
    np.testing.assert_array_equal(bools, ints)


def test_outputs_are_fresh_arrays(irb140):
    q = np.zeros(N)
    a, b = irb140.fk(q), irb140.fk(q)
    assert a is not b and not np.shares_memory(a, b)
    a[:] = 0
    assert irb140.fk(q)[3, 3] == 1.0


# Bad input ---------------------------------------------------------------------------------

@pytest.mark.parametrize("bad, shape", [
    (np.zeros(5), r"\(5,\)"), (np.zeros(7), r"\(7,\)"), (np.zeros((2, 3, 6)), r"\(2, 3, 6\)"),
    (np.zeros((4, 5)), r"\(4, 5\)"), (0.0, r"\(\)"), (np.zeros((6, 1)), r"\(6, 1\)"),
])
def test_wrong_shape_names_argument_and_shapes(irb140, bad, shape):
    with pytest.raises(ValueError, match=r"^q: expected shape \(6,\) or \(N, 6\), got " + shape):
        irb140.fk(bad)


@pytest.mark.parametrize("kernel", KERNELS)
def test_wrong_shape_in_each_argument(irb140, kernel):
    names, _ = SIGNATURES[kernel]
    for k, name in enumerate(names):
        args = [np.zeros(N) for _ in names]
        args[k] = np.zeros(N - 1)
        with pytest.raises(ValueError, match=rf"^{name}: expected shape .* got \(5,\)"):
            getattr(irb140, kernel)(*args)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("kernel", KERNELS)
def test_non_finite_single_state(irb140, kernel, bad):
    names, _ = SIGNATURES[kernel]
    for k, name in enumerate(names):
        args = [np.zeros(N) for _ in names]
        args[k][3] = bad
        with pytest.raises(ValueError, match=rf"^{name}: contains NaN or inf \(index \(3,\)"):
            getattr(irb140, kernel)(*args)


@pytest.mark.parametrize("kernel", KERNELS)
def test_non_finite_in_a_batch_names_the_row(irb140, kernel):
    names, _ = SIGNATURES[kernel]
    s = _batch(irb140, 10)
    args = [s[a].copy() for a in names]
    args[-1][7, 2] = np.nan
    with pytest.raises(ValueError, match=rf"^{names[-1]}: contains NaN.*\(batch row 7\)"):
        getattr(irb140, kernel)(*args)


def test_non_finite_through_the_lean_path(irb140):
    """Exact float64 (6,) arrays skip conversion; NaN there is still caught (by C)."""
    q = np.zeros(N)
    q[0] = np.nan
    with pytest.raises(ValueError, match=r"^q: contains NaN or inf \(index \(0,\): nan\)"):
        irb140.inverse_dynamics(q, np.zeros(N), np.zeros(N))


@pytest.mark.parametrize("bad, what", [
    (["0"] * N, "dtype <U1"), (np.array(["0.5"] * N), "dtype <U3"),
    (np.zeros(N) + 0.5j, "dtype complex128"), (np.array([0.0] * N, dtype=object), "dtype object"),
    ([0.0, 1.0, None, 0.0, 0.0, 0.0], "dtype object"), ({}, "dtype object"),
    ("000000", "got str"), (b"000000", "got bytes"), (None, "got NoneType"),
])
def test_non_numeric_input_is_a_type_error(irb140, bad, what):
    with pytest.raises(TypeError, match=rf"^qd: expected .*{what}"):
        irb140.nle(np.zeros(N), bad)


def test_ragged_input(irb140):
    with pytest.raises(ValueError, match=r"^q: cannot form an array of shape \(6,\) or \(N, 6\)"):
        irb140.fk([[0.0] * 6, [0.0] * 5])


def test_mixed_batch_sizes_name_every_argument(irb140):
    with pytest.raises(ValueError, match=r"^batch arguments differ in length: "
                                         r"q=\(3, 6\), qd=\(2, 6\), qdd=\(3, 6\)"):
        irb140.inverse_dynamics(np.zeros((3, N)), np.zeros((2, N)), np.zeros((3, N)))


def test_single_state_mixed_with_batch(irb140):
    with pytest.raises(ValueError, match=r"^mixed single state and batch arguments: "
                                         r"q=\(6,\), qd=\(2, 6\)"):
        irb140.coriolis(np.zeros(N), np.zeros((2, N)))


def test_overflowing_state_is_reported_not_returned(irb140):
    with pytest.raises(FloatingPointError,
                       match="robot 'abb_irb140' inverse_dynamics: result is not finite"):
        irb140.inverse_dynamics(np.zeros(N), np.full(N, 1e200), np.zeros(N))
    with pytest.raises(FloatingPointError, match="at batch row 1"):
        irb140.inverse_dynamics(np.zeros((2, N)), np.array([np.zeros(N), np.full(N, 1e200)]),
                                np.zeros((2, N)))


def test_conversions_reject_bad_input():
    with pytest.raises(ValueError, match=r"^q_paper: expected shape \(6,\) or \(N, 6\)"):
        irb.paper_to_abb(np.zeros(5))
    with pytest.raises(ValueError, match=r"^q: contains NaN"):
        irb.abb_to_paper([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(TypeError, match=r"^q: expected"):
        irb.abb_to_paper("abcdef")
    assert irb.paper_to_abb(np.zeros((0, 6))).shape == (0, 6)
