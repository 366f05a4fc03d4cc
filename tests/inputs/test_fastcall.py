"""The direct C call path (``irb140_fast._fastcall``) against the general cffi path.

Every Robot kernel is a ``_fastcall.Kernel``: exact float64 arrays go straight to C, the rest
(lists, other dtypes, strided views, subclasses, non-finite status) to ``KernelCall.general``
(the object's ``fallback``), which is the reference here: both must give the same bits, and
the fast path must never change which error is raised. Edge cases: 0- and 1-row batches,
keyword arguments, reference counts, NaN rows, the GIL released during a large batch, and the
Stepper's direct period call. ``make sanitize`` runs this file under ASan + UBSan.
"""

from __future__ import annotations

import gc
import sys
import threading
import weakref
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from irb140_fast._fastcall import Kernel, Step
from irb140_fast.codegen.spec import KERNELS
from support.figures import count
from support.random_robots import random_dh_doc, to_toml

import irb140_fast as irb

N = 6


def _inputs(robot: irb.Robot, spec, rows: int | None, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    shape = (robot.n,) if rows is None else (rows, robot.n)
    q = robot.random_configuration(None if rows is None else rows, rng=rng)
    return [q] + [rng.normal(size=shape) for _ in spec.inputs[1:]]


def _kernel(robot: irb.Robot, spec) -> Kernel:
    k = getattr(robot, spec.methods[0])
    assert isinstance(k, Kernel)
    return k


@pytest.mark.parametrize("spec", KERNELS, ids=[k.name for k in KERNELS])
@pytest.mark.parametrize("rows", [None, 0, 1, 7])
def test_fast_path_matches_general_path_bit_for_bit(robot, spec, rows) -> None:
    k = _kernel(robot, spec)
    xs = _inputs(robot, spec, rows)
    fast = k(*xs)
    want = (() if rows is None else (rows,)) + spec.outputs[0].dims(robot.n, robot.kernel_sizes)
    assert fast.shape == want and fast.dtype == np.float64 and fast.flags.c_contiguous
    assert np.array_equal(fast, k.fallback(*xs))
    for method in spec.methods:  # every alias is the same object
        assert getattr(robot, method) is k
    count("fastcall calls compared with the general path")


@pytest.mark.parametrize("spec", KERNELS, ids=[k.name for k in KERNELS])
def test_one_row_batch_is_the_single_state(robot, spec) -> None:
    k = _kernel(robot, spec)
    xs = _inputs(robot, spec, 1, seed=1)
    assert np.array_equal(k(*xs)[0], k(*[x[0] for x in xs]))


def _variants(x: np.ndarray) -> dict[str, object]:
    """The same values in forms the fast path must hand to the general path."""
    wide = np.zeros(x.shape[:-1] + (2 * x.shape[-1],))
    wide[..., ::2] = x

    class Sub(np.ndarray):
        pass

    return {
        "list": x.tolist(),
        "strided": wide[..., ::2],
        "fortran": np.asfortranarray(x),
        "big-endian": x.astype(">f8"),
        "subclass": x.view(Sub),
        "readonly": _readonly(x),
    }


def _readonly(x: np.ndarray) -> np.ndarray:
    y = x.copy()
    y.flags.writeable = False
    return y


@pytest.mark.parametrize("rows", [None, 5])
def test_other_layouts_give_the_same_bits(robot, rows) -> None:
    for spec in KERNELS:
        k = _kernel(robot, spec)
        xs = _inputs(robot, spec, rows, seed=2)
        want = k(*xs)
        forms = [_variants(x) for x in xs]
        for name in forms[0]:
            got = k(*[f[name] for f in forms])
            assert type(got) is np.ndarray and np.array_equal(got, want), (spec.name, name)
        # one odd argument among exact ones takes the general path for the whole call
        mixed = [forms[0]["strided"]] + xs[1:]
        assert np.array_equal(k(*mixed), want)


def test_other_dtypes_are_converted_like_numpy(robot) -> None:
    q = np.arange(N, dtype=np.int64)
    want = robot.fk(q.astype(np.float64))
    assert np.array_equal(robot.fk(q), want)
    assert np.array_equal(robot.fk(q.astype(np.float32)), want)
    q32 = (np.linspace(-1, 1, N)).astype(np.float32)
    assert np.array_equal(robot.mass_matrix(q32), robot.mass_matrix(q32.astype(np.float64)))
    with pytest.raises(TypeError, match=r"^q: expected real numbers.*complex128"):
        robot.fk(np.zeros(N) + 0j)


def test_wrong_shapes_and_mixed_batches_raise_the_general_errors(robot) -> None:
    q = np.zeros(N)
    with pytest.raises(ValueError, match=r"^q: expected shape \(6,\) or \(N, 6\), got \(5,\)"):
        robot.fk(np.zeros(5))
    with pytest.raises(ValueError, match=r"^mixed single state and batch arguments"):
        robot.inverse_dynamics(q, np.zeros((2, N)), q)
    with pytest.raises(ValueError, match=r"^batch arguments differ in length"):
        robot.nle(np.zeros((2, N)), np.zeros((3, N)))
    with pytest.raises(ValueError, match=r"got \(2, 3, 6\)"):
        robot.gravity(np.zeros((2, 3, N)))


def test_keywords_and_argument_counts(robot) -> None:
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.normal(size=(3, N))
    want = robot.inverse_dynamics(q, qd, qdd)
    assert np.array_equal(robot.inverse_dynamics(q, qdd=qdd, qd=qd), want)
    assert np.array_equal(robot.rnea(qdd=qdd, q=q, qd=qd), want)
    with pytest.raises(TypeError, match=r"^inverse_dynamics: expected 3 array arguments "
                                        r"\('q', 'qd', 'qdd'\), got 2"):
        robot.inverse_dynamics(q, qd)
    with pytest.raises(TypeError, match=r"^fk: expected 1 array argument \('q',\), got 0"):
        robot.fk()
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'tau'"):
        robot.inverse_dynamics(q, qd, tau=qdd)
    with pytest.raises(TypeError, match=r"repeated keyword argument 'q'"):
        robot.jdot_qdot(q, q=qd)
    # the class methods (documented, reached through the class) take the same path
    assert np.array_equal(irb.Robot.inverse_dynamics(robot, q, qd, qdd), want)
    assert np.array_equal(robot.aba(q, qd, want), robot.forward_dynamics(q, qd, want))


@pytest.mark.parametrize("row", [0, 3, 9])
def test_nan_rows_are_named(robot, row) -> None:
    q, qd, tau = _inputs(robot, KERNELS[-1], 10, seed=4)
    qd[row, 2] = np.nan
    with pytest.raises(ValueError, match=rf"^qd: contains NaN or inf \(index \(2,\): nan\) "
                                         rf"\(batch row {row}\)$"):
        robot.forward_dynamics(q, qd, tau)
    with pytest.raises(ValueError, match=r"^qd: contains NaN or inf \(index \(2,\): nan\)$"):
        robot.forward_dynamics(q[row], qd[row], tau[row])


def test_non_finite_results_raise_floating_point_errors(robot) -> None:
    q = np.zeros((3, N))
    qd = np.zeros((3, N))
    qd[1] = 1e200  # finite input, C qd overflows
    where = r"^robot 'abb_irb140' nonlinear_effects: result is not finite"  # not a C symbol
    with pytest.raises(FloatingPointError, match=where + r" at batch row 1"):
        robot.nle(q, qd)
    with pytest.raises(FloatingPointError, match=where + r" \(status 2\)"):
        robot.nle(q[1], qd[1])


def test_reference_counts_are_balanced(robot) -> None:
    q, qd, qdd = _inputs(robot, KERNELS[4], None, seed=5)
    batch = _inputs(robot, KERNELS[4], 4, seed=5)
    nan = q.copy()
    nan[0] = np.nan
    before = [sys.getrefcount(x) for x in (q, qd, qdd, nan, *batch)]
    for _ in range(200):
        robot.inverse_dynamics(q, qd, qdd)
        robot.inverse_dynamics(*batch)
        robot.inverse_dynamics(q.tolist(), qd, qdd)
        with pytest.raises(ValueError):
            robot.inverse_dynamics(nan, qd, qdd)
        with pytest.raises(TypeError):
            robot.inverse_dynamics(q, qd)
    gc.collect()
    assert [sys.getrefcount(x) for x in (q, qd, qdd, nan, *batch)] == before
    out = robot.inverse_dynamics(q, qd, qdd)
    assert sys.getrefcount(out) == 2  # the name and getrefcount's argument: a fresh array


def test_large_batches_release_the_gil(robot) -> None:
    """While a batch of 300 000 forward dynamics runs in a worker, the main thread runs.

    The switch interval is set far beyond the call, so the interpreter never takes the GIL
    from the worker by itself: the main thread, blocked in ``start`` until the worker began,
    can only run again during the call if the C releases the GIL. ``inside`` is set just
    before the call and cleared just after, both while the worker holds the GIL, so
    ``wait`` sees it set only from inside the call (a GIL held throughout makes it time out
    after the flag is cleared).
    """
    rows = 300_000
    q, qd, tau = (np.zeros((rows, N)) for _ in range(3))
    inside = threading.Event()
    old = sys.getswitchinterval()

    def work() -> None:
        inside.set()
        robot.forward_dynamics(q, qd, tau)
        inside.clear()

    sys.setswitchinterval(100.0)
    try:
        t = threading.Thread(target=work)
        t.start()
        during_call = inside.wait(10.0)
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert during_call


def test_single_states_keep_the_gil_and_are_reentrant(robot) -> None:
    """Single-state calls do not release the GIL (it costs ~50 ns, a third of a kernel);
    from threads they still give the serial results."""
    rng = np.random.default_rng(6)
    states = [tuple(rng.normal(size=(3, N))) for _ in range(50)]
    serial = [robot.forward_dynamics(*s) for s in states]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda s: robot.forward_dynamics(*s), states * 4))
    for i, r in enumerate(threaded):
        assert np.array_equal(r, serial[i % len(states)])


def test_construction_is_checked(robot) -> None:
    k = robot.fk
    args = dict(single=1, batch=1, names=("q",), n=6, out_shape=(4, 4), fallback=k.fallback,
                name="fk", theta=robot.theta)
    for bad, exc in [(dict(names=()), ValueError), (dict(names=("a", "b", "c", "d")),
                                                    ValueError),
                     (dict(names=(1,)), TypeError), (dict(n=0), ValueError),
                     (dict(out_shape=()), ValueError), (dict(out_shape=(4, 0)), ValueError),
                     (dict(out_shape=(1, 2, 3, 4)), ValueError), (dict(fallback=3), TypeError),
                     (dict(single=0), ValueError), (dict(batch=-1), OverflowError),
                     (dict(theta=robot.theta.tolist()), TypeError),
                     (dict(theta=robot.theta.astype(np.float32)), TypeError),
                     (dict(theta=robot.theta[::2]), TypeError),
                     (dict(theta=np.zeros((2, 3))), TypeError), (dict(theta=np.zeros(0)),
                                                                  TypeError)]:
        with pytest.raises(exc):
            Kernel(**{**args, **bad})
    assert k.names == ("q",) and k.n == N and k.out_shape == (4, 4) and k.name == "fk"
    assert k.theta is robot.theta


def test_signatures_are_checked_before_building(robot) -> None:
    call = robot.inverse_dynamics.fallback.__self__  # the KernelCall behind the kernel
    with pytest.raises(TypeError, match=r"^irb140_rnea: expected C arguments \(double \*, "
                                        r"double \*, double \*, double \*\), got"):
        call.address("irb140_rnea", 2)


def test_a_cached_user_robot_uses_the_same_path(robots) -> None:
    doc = random_dh_doc(np.random.default_rng(21), 3, "standard", friction=True,
                        name="fastcall3")
    robot = robots.dh_text(to_toml(doc), "fastcall3")
    for spec in KERNELS:
        k = _kernel(robot, spec)
        for rows in (None, 0, 4):
            xs = _inputs(robot, spec, rows, seed=7)
            assert np.array_equal(k(*xs), k.fallback(*xs)), (spec.name, rows)


# Stepper -----------------------------------------------------------------------------------

def _run(robot, taus: list) -> np.ndarray:
    st = irb.Stepper(robot, dt=1e-3, q0=np.full(N, 0.1))
    return np.array([st.step(t).copy() for t in taus])


def test_stepper_direct_path_matches_the_general_path(robot) -> None:
    rng = np.random.default_rng(8)
    taus = list(rng.normal(scale=20.0, size=(20, N)))
    st = irb.Stepper(robot)
    assert isinstance(st.step, Step)
    fast = _run(robot, taus)
    assert np.array_equal(_run(robot, [t.tolist() for t in taus]), fast)
    wide = np.zeros((20, 2 * N))
    wide[:, ::2] = taus
    assert np.array_equal(_run(robot, list(wide[:, ::2])), fast)  # strided views
    ints = [np.arange(N)] * 3
    assert np.array_equal(_run(robot, ints), _run(robot, [np.arange(N, dtype=float)] * 3))


def test_stepper_direct_path_errors(robot) -> None:
    st = irb.Stepper(robot)
    with pytest.raises(ValueError, match=r"^tau: contains NaN or inf: \[nan"):
        st.step(np.full(N, np.nan))
    assert st.t == 0.0  # refused before the period
    with pytest.raises(ValueError, match=r"^tau: expected shape \(6,\)"):
        st.step(np.zeros(5))
    with pytest.raises(TypeError):
        st.step()
    assert st.step(np.zeros(N)) is st.q and st.t == pytest.approx(1e-3)


def test_stepper_is_collected(robot) -> None:
    """The direct call refers back to the Stepper (its general path): the GC frees both."""
    st = irb.Stepper(robot)
    st.step(np.zeros(N))
    ref = weakref.ref(st)
    del st
    gc.collect()
    assert ref() is None


def test_long_stepper_periods_release_the_gil(robot) -> None:
    """A period of 200 RK4 substeps (800 forward dynamics) runs with the GIL released (the
    main thread runs during it, as in the batch test above); a one-step RK4 period keeps
    it (releasing costs ~0.1 µs of a ~1 µs period).

    The worker steps until the main thread has seen it inside (or a cap of 20,000 periods,
    a few seconds): each period is short (~0.2 ms), so a loaded machine may not schedule the
    main thread within any fixed number of them, but it cannot run it at all before the cap
    unless a period releases the GIL."""
    assert not irb.Stepper(robot).step.release
    assert irb.Stepper(robot, integrator="sdirk3").step.release
    st = irb.Stepper(robot, dt=0.2, substeps=200, q0=np.full(N, 0.1))
    assert st.step.release
    inside, seen = threading.Event(), threading.Event()
    old = sys.getswitchinterval()
    tau = np.zeros(N)
    cap, calls = 20_000, [0]

    def work() -> None:
        inside.set()
        while not seen.is_set() and calls[0] < cap:
            st.step(tau)
            calls[0] += 1
        inside.clear()

    sys.setswitchinterval(100.0)
    try:
        t = threading.Thread(target=work)
        t.start()
        during_call = inside.wait(10.0)
        seen.set()
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert during_call and 1 <= calls[0] < cap
    assert st.t == pytest.approx(0.2 * calls[0])
