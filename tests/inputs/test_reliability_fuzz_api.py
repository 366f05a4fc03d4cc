"""Fuzz the public API with hypothesis: random shapes, dtypes, layouts and NaN/inf arrays.

Every argument of every public function is, independently, either a valid value (possibly
as a list, in Fortran order, strided, float32 or int), a mutation of one (a NaN, inf or huge
entry, a row or column dropped or added, a complex, object or string dtype), a random array
of any shape and real dtype, or an oddball (None, a string, a ragged list, a dict, ...).
The call must either return an output of the documented shape, finite where documented, or
raise ValueError / TypeError (IKError is a ValueError) or a documented domain error
(FloatingPointError for a state whose dynamics overflow, SimulationDivergedError from the
Stepper); strings, complex and object values must be refused, never parsed or cast; anything
else (IndexError, AttributeError, LinAlgError, RuntimeError, a crash, a
ComplexWarning from silently dropping imaginary parts) fails. IRB140_FAST_FUZZ=K runs K
examples per test.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from support.figures import count

import irb140_fast as irb
from irb140_fast.sim import flat_feedback, pd

EXAMPLES = int(os.environ.get("IRB140_FAST_FUZZ", "0"))
N = 6


def fuzz(examples: int) -> settings:
    return settings(max_examples=EXAMPLES or examples, deadline=None, database=None,
                    derandomize=not EXAMPLES,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


ROBOT = irb.IRB140()
_RNG = np.random.default_rng(11)
Q = ROBOT.random_configuration(3, _RNG)
POSES = ROBOT.fk(Q)
TRAJ = irb.rest_to_rest(Q[0], Q[1], 0.02)

# Values --------------------------------------------------------------------------------------

SPECIAL = [np.nan, np.inf, -np.inf, 1e308, -1e308, 1e154, 5e-324, -0.0]
ODDBALLS = [None, "abc", b"\x00", "", 1j, {}, [], [[]], [[1.0, 2.0], [3.0]], object(), True,
            -1, 0, 2.5, np.nan, np.inf, 1e300, (1.0,), slice(None), Ellipsis]


def _layouts(a: np.ndarray) -> st.SearchStrategy:
    """The same values in other containers and layouts."""
    forms = [st.just(a), st.just(a.tolist())]
    if a.ndim >= 1:
        forms += [st.just(np.asfortranarray(a)),
                  st.just(np.repeat(a[..., None], 2, axis=-1)[..., 0]),  # strided
                  st.just(a[::-1][::-1])]
    if a.dtype.kind == "f":
        with np.errstate(over="ignore"):
            forms.append(st.just(a.astype(np.float32)))
    return st.one_of(forms)


@st.composite
def _mutations(draw, valid: np.ndarray) -> object:
    a = np.array(valid, dtype=float, copy=True)
    op = draw(st.sampled_from(["special", "drop", "add", "transpose", "complex", "object",
                               "string", "int", "bool", "batch", "scale"]))
    if op == "special" and a.size:
        a.flat[draw(st.integers(0, a.size - 1))] = draw(st.sampled_from(SPECIAL))
    elif op == "drop" and a.ndim:
        axis = draw(st.integers(0, a.ndim - 1))
        a = np.delete(a, 0, axis=axis) if a.shape[axis] else a
    elif op == "add" and a.ndim:
        axis = draw(st.integers(0, a.ndim - 1))
        a = np.concatenate([a, a.take([0] if a.shape[axis] else [], axis=axis)], axis=axis)
    elif op == "transpose":
        a = a.T
    elif op == "complex":
        return a + 1j * draw(st.sampled_from([0.0, 1.0]))
    elif op == "object":
        return a.astype(object)
    elif op == "string":
        return a.astype(str)
    elif op == "int":
        return np.round(np.nan_to_num(a, posinf=1e9, neginf=-1e9)).clip(-1e9, 1e9).astype(int)
    elif op == "bool":
        return a != 0
    elif op == "batch":
        return np.repeat(a[None], draw(st.integers(0, 3)), axis=0)
    elif op == "scale":
        with np.errstate(over="ignore", invalid="ignore"):
            a = a * draw(st.sampled_from([1e300, -1e-300, 1e10, np.inf]))
    return draw(_layouts(a))


_FLOATS = st.one_of(st.floats(-4, 4), st.sampled_from(SPECIAL))
_SHAPES = st.one_of(st.sampled_from([(N,), (2, N), (0, N), (4, 4), (2, 4, 4), (0, 4, 4), ()]),
                    hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=7))
_RANDOM_ARRAYS = st.one_of(
    hnp.arrays(np.float64, _SHAPES, elements=_FLOATS),
    hnp.arrays(st.sampled_from([np.int64, np.int8, np.uint16]), _SHAPES,
               elements=st.integers(0, 3)),
    hnp.arrays(np.bool_, _SHAPES),
    hnp.arrays(np.float32, _SHAPES, elements=st.floats(-4, 4, width=32)))


def arg(valid: object) -> st.SearchStrategy:
    """A valid value (in some layout) half the time, else a mutation, random array or oddball."""
    if isinstance(valid, np.ndarray):
        good = _layouts(valid)
        bad = st.one_of(_mutations(valid), _RANDOM_ARRAYS, st.sampled_from(ODDBALLS))
    else:
        good = st.just(valid)
        bad = st.one_of(_RANDOM_ARRAYS, st.sampled_from(ODDBALLS), _FLOATS,
                        st.integers(-10, 10))
    return st.one_of(good, bad)


# The contract ---------------------------------------------------------------------------------

ALLOWED = (ValueError, TypeError)


def _call(f, *args, **kwargs) -> object:
    """f(*args) under the contract: the result, or None after an allowed exception."""
    count("API fuzz calls")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        try:
            out = f(*args, **kwargs)
        except np.linalg.LinAlgError as exc:  # a ValueError, but never a documented one
            raise AssertionError(f"LinAlgError escaped: {exc}") from exc
        except irb.SimulationDivergedError:
            return None
        except FloatingPointError as exc:  # the kernels' documented overflow report
            assert "result is not finite" in str(exc), exc
            return None
        except ALLOWED as exc:
            assert str(exc), f"{type(exc).__name__} without a message"
            return None
    count("API fuzz calls that returned a result")
    return out


def _non_real(x: object) -> bool:
    """Strings, bytes, complex or object values: never accepted as numbers, even when NumPy
    could parse or cast them."""
    if isinstance(x, (str, bytes, complex)):
        return True
    return isinstance(x, np.ndarray) and x.dtype.kind in "OUSc"


def _refused_if_non_real(out: object, *values: object) -> None:
    bad = [v for v in values if _non_real(v)]
    assert out is None or not bad, f"accepted non-real input {bad[0]!r}"


def _batch(x: object, tail: tuple[int, ...]) -> tuple[int, ...]:
    """The leading batch shape of an accepted input: () or (N,)."""
    shape = np.shape(x)
    return shape[: len(shape) - len(tail)]


KERNELS = {
    "fk": (1, (4, 4)), "fk_all": (1, (N + 1, 4, 4)), "jacobian": (1, (6, N)),
    "jdot_qdot": (2, (6,)), "inverse_dynamics": (3, (N,)), "mass_matrix": (1, (N, N)),
    "coriolis": (2, (N, N)), "gravity": (1, (N,)), "nle": (2, (N,)),
    "forward_dynamics": (3, (N,)),
}


@pytest.mark.parametrize("kernel", list(KERNELS))
@fuzz(40)
@given(data=st.data())
def test_kernels(kernel: str, data: st.DataObject) -> None:
    arity, out_shape = KERNELS[kernel]
    valid = Q if data.draw(st.booleans()) else Q[0]
    args = [data.draw(arg(valid)) for _ in range(arity)]
    out = _call(getattr(ROBOT, kernel), *args)
    _refused_if_non_real(out, *args)
    if out is not None:
        assert isinstance(out, np.ndarray) and out.dtype == np.float64
        assert out.shape == _batch(args[0], (N,)) + out_shape
        assert np.all(np.isfinite(out))


@fuzz(120)
@given(T=arg(POSES), seed=st.one_of(st.none(), arg(Q), arg(Q[0])), all_=st.booleans())
def test_ik(T: object, seed: object, all_: bool) -> None:
    out = _call(ROBOT.ik, T, seed=seed, all=all_)
    _refused_if_non_real(out, T, seed)
    if out is None:
        return
    batch = _batch(T, (4, 4))
    if all_ and batch:  # padded (count, k_max, N) solutions and their counts
        q, counts = out
        assert q.shape == (batch[0], counts.max(initial=0), N) and counts.shape == batch
        for s, k in zip(q, counts):
            assert k >= 1 and np.isfinite(s[:k]).all() and np.isnan(s[k:]).all()
    elif all_:
        assert out.ndim == 2 and out.shape[1] == N and len(out) >= 1
        assert np.isfinite(out).all()
    else:
        assert out.shape == batch + (N,) and np.isfinite(out).all()


@fuzz(60)
@given(q=arg(Q))
def test_manipulability(q: object) -> None:
    out = _call(ROBOT.manipulability, q)
    _refused_if_non_real(out, q)
    if out is not None:
        assert np.shape(out) == _batch(q, (N,)) and np.all(np.asarray(out) >= 0)


@fuzz(100)
@given(q=arg(Q[0]), T=arg(POSES[1]), dt=arg(0.01), twist=st.one_of(st.none(), arg(np.ones(6))),
       gain=arg(10.0), damping=arg(0.05))
def test_dls_step(q, T, dt, twist, gain, damping) -> None:
    out = _call(ROBOT.dls_step, q, T, dt, twist=twist, gain=gain, damping=damping)
    _refused_if_non_real(out, q, T, dt, twist, gain, damping)
    if out is not None:
        assert isinstance(out, np.ndarray) and out.shape == (N,)


SIM_DEFAULTS = {"duration": 0.02, "dt": 1e-3, "q0": Q[0], "qd0": np.zeros(N),
                "control_rate": 500.0, "seed": 3, "blowup": 1e6, "saturate": ROBOT.effort_limits,
                "noise_q": 1e-4, "max_steps": 1000, "rtol": 1e-8}


@fuzz(80)
@given(data=st.data())
def test_simulate(data: st.DataObject) -> None:
    keys = data.draw(st.lists(st.sampled_from(sorted(SIM_DEFAULTS)), min_size=1, max_size=3,
                              unique=True))
    kwargs = {k: data.draw(arg(SIM_DEFAULTS[k])) for k in keys}
    kwargs.setdefault("duration", 0.02)
    kwargs["control"] = data.draw(st.sampled_from(["continuous", "zoh"]))
    kwargs["integrator"] = data.draw(st.sampled_from(["rk4", "euler", "sdirk3", "rk45"]))
    if kwargs["control"] == "continuous":
        kwargs.pop("control_rate", None)
    controller = data.draw(st.sampled_from([flat_feedback(), pd(gravity=True), "zero"]))
    res = _call(irb.simulate, ROBOT, TRAJ, controller, **kwargs)
    _refused_if_non_real(res, *[v for key, v in kwargs.items()
                                if key not in ("control", "integrator")])
    if res is None:
        return
    k = res.t.size
    assert res.status in ("ok", "diverged", "unstable")
    for name in ("q", "qd", "qdd", "tau", "q_ref"):
        assert getattr(res, name).shape == (k, N)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.qd))
    assert isinstance(res.message, str) and isinstance(res.summary(), dict)


@fuzz(120)
@given(tau=arg(ROBOT.gravity(Q[0])), first=st.booleans())
def test_stepper_step(tau: object, first: bool) -> None:
    st_ = irb.Stepper(ROBOT, q0=Q[0])
    if not first:
        st_.step(np.zeros(N))
    before = st_.q.copy(), st_.steps
    out = _call(st_.step, tau)
    _refused_if_non_real(out, tau)
    if out is None:
        if st_.steps == before[1]:  # refused input: the state is kept
            np.testing.assert_array_equal(st_.q, before[0])
        return
    assert out is st_.q and out.shape == (N,) and np.all(np.isfinite(out))


@fuzz(60)
@given(dt=arg(1e-3), substeps=arg(2), q0=st.one_of(st.none(), arg(Q[0])), t0=arg(0.5),
       blowup=arg(1e6), saturate=st.one_of(st.booleans(), arg(ROBOT.effort_limits)))
def test_stepper_construction(dt, substeps, q0, t0, blowup, saturate) -> None:
    st_ = _call(irb.Stepper, ROBOT, dt=dt, substeps=substeps, q0=q0, t0=t0, blowup=blowup,
                saturate=saturate)
    _refused_if_non_real(st_, dt, substeps, q0, t0, blowup, saturate)
    if st_ is not None:
        assert np.isfinite(st_.t) and st_.q.shape == (N,)


SCENARIO_DEFAULTS = {"offset": 0.02, "dt": 1e-3, "q0": Q[0], "qd0": np.zeros(N),
                     "integrator": "rk4", "saturate": True, "seed": 1}


@fuzz(40)
@given(data=st.data())
def test_run_scenario_options(data: st.DataObject) -> None:
    key = data.draw(st.sampled_from(sorted(SCENARIO_DEFAULTS)))
    value = data.draw(arg(SCENARIO_DEFAULTS[key]))
    res = _call(irb.run_scenario, "flat-feedforward", duration=0.02, **{key: value})
    if key != "integrator":
        _refused_if_non_real(res, value)
    if res is not None:
        assert res.q.shape == (res.t.size, N) and res.scenario == "flat-feedforward"


@pytest.mark.parametrize("convert", [irb.paper_to_abb, irb.abb_to_paper])
@fuzz(60)
@given(q=arg(Q))
def test_angle_conversions(convert, q: object) -> None:
    out = _call(convert, q)
    _refused_if_non_real(out, q)
    if out is not None:
        assert out.shape == np.shape(q) and np.isfinite(out).all()


def _check_trajectory(traj: object) -> None:
    assert isinstance(traj, irb.Trajectory) and 1 <= traj.n <= 16
    for t in (traj.t_start, 0.5 * (traj.t_start + traj.t_end), traj.t_end + 1.0):
        q, qd, qdd, jerk = traj.evaluate(t)
        assert q.shape == qd.shape == qdd.shape == jerk.shape == (traj.n,)


@fuzz(100)
@given(q0=arg(Q[0]), q1=arg(Q[1]), duration=arg(2.0), qd0=arg(0.0), qdd1=arg(np.ones(N)),
       t0=arg(0.0))
def test_quintic(q0, q1, duration, qd0, qdd1, t0) -> None:
    traj = _call(irb.quintic, q0, q1, duration, qd0=qd0, qdd1=qdd1, t0=t0)
    _refused_if_non_real(traj, q0, q1, duration, qd0, qdd1, t0)
    if traj is not None:
        _check_trajectory(traj)


@fuzz(60)
@given(q=arg(Q[0]), duration=arg(1.0), t0=arg(0.0))
def test_hold_and_rest_to_rest(q, duration, t0) -> None:
    for traj in (_call(irb.hold, q, duration, t0=t0),
                 _call(irb.rest_to_rest, q, Q[2], duration, t0=t0)):
        _refused_if_non_real(traj, q, duration, t0)
        if traj is not None:
            _check_trajectory(traj)


@fuzz(100)
@given(times=arg(np.array([0.0, 0.5, 1.5])), positions=arg(Q),
       velocities=st.one_of(st.none(), arg(np.zeros((3, N)))),
       accelerations=st.one_of(st.none(), arg(np.ones((3, N)))))
def test_via_points(times, positions, velocities, accelerations) -> None:
    traj = _call(irb.via_points, times, positions, velocities, accelerations)
    _refused_if_non_real(traj, times, positions, velocities, accelerations)
    if traj is not None:
        _check_trajectory(traj)


@fuzz(100)
@given(breaks=arg(np.array([0.0, 1.0, 2.0])), coefficients=arg(np.ones((2, N, 4))),
       t=arg(np.linspace(-1.0, 3.0, 5)))
def test_trajectory_and_evaluate(breaks, coefficients, t) -> None:
    traj = _call(irb.Trajectory, breaks, coefficients)
    _refused_if_non_real(traj, breaks, coefficients)
    if traj is None:
        return
    _check_trajectory(traj)
    out = _call(traj.evaluate, t)
    _refused_if_non_real(out, t)
    if out is not None:
        assert all(o.shape == np.shape(t) + (traj.n,) for o in out)


def test_the_strategies_reach_successful_calls() -> None:
    """Not every example is refused: valid layouts get through each function."""
    assert _call(ROBOT.fk, Q.tolist()).shape == (3, 4, 4)
    assert _call(ROBOT.ik, np.asfortranarray(POSES), seed=Q).shape == (3, N)
    assert _call(irb.simulate, ROBOT, TRAJ, "flat", q0=Q[0].astype(np.float32)).ok
    assert _call(irb.via_points, [0, 1, 2], Q.tolist()).n == N
