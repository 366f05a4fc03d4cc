"""Input contract of the public functions beyond the kernels (test_api_inputs.py covers those):
IK, manipulability, dls_step, simulate, Stepper.step, run_scenario options, paper_to_abb and
the trajectory constructors.

Every representation of the same numbers (lists, float32 holding exact values, int arrays,
Fortran order, strided views) gives bit-identical results; N = 0 batches work; complex,
string and object inputs are TypeErrors and wrong shapes or NaN are ValueErrors, each naming
the argument (and the shapes).
"""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.sim import flat_feedback

N = 6


def _views(a: np.ndarray) -> list:
    """The same values as a list, Fortran order, a strided view, float32 and, if integral,
    int64 (callers pass values exact in float32)."""
    wide = np.repeat(a[..., None], 2, axis=-1)[..., 0]  # strided: every other double
    out = [a.tolist(), np.asfortranarray(a), wide, a.astype(np.float32)]
    assert not wide.flags.c_contiguous or a.size <= 1
    if np.all(a == np.round(a)):
        out.append(a.astype(np.int64))
    return out


def _q(rows: int | None = None) -> np.ndarray:
    """Joint positions on a 1/64 grid (exact in float32), inside the IRB 140's limits."""
    rng = np.random.default_rng(5)
    q = np.round(rng.uniform(-0.8, 0.8, size=(rows or 1, N)) * 64) / 64
    return q[0] if rows is None else q


# Representations give identical results ------------------------------------------------------

def test_ik_accepts_every_representation_of_a_pose(robot: irb.Robot) -> None:
    q = _q(4)
    poses = np.round(robot.fk(q) * 2 ** 20) / 2 ** 20  # rigid to 1e-6: accepted poses
    poses[:, :3, :3] = robot.fk(q)[:, :3, :3]
    want = robot.ik(poses, seed=q)
    for view in _views(poses)[:3]:  # float32 would round the rotation beyond 1e-9
        np.testing.assert_array_equal(robot.ik(view, seed=q), want)
    for view in _views(q):
        np.testing.assert_array_equal(robot.ik(poses, seed=view), want)
    strided = np.repeat(poses, 2, axis=0)[::2]
    np.testing.assert_array_equal(robot.ik(strided, seed=q), want)
    np.testing.assert_array_equal(robot.ik(poses[1].tolist(), seed=q[1]), want[1])


def test_manipulability_and_dls_step_accept_every_representation(robot: irb.Robot) -> None:
    q = _q(5)
    want = robot.manipulability(q)
    for view in _views(q):
        np.testing.assert_array_equal(robot.manipulability(view), want)
    T = robot.fk(q[1])
    step = robot.dls_step(q[0], T, 0.01)
    for view in _views(q[0]):
        np.testing.assert_array_equal(robot.dls_step(view, T, 0.01), step)
    for view in _views(T)[:3]:
        np.testing.assert_array_equal(robot.dls_step(q[0], view, 0.01), step)
    np.testing.assert_array_equal(robot.dls_step(q[0], T, np.float32(0.01)),
                                  robot.dls_step(q[0], T, float(np.float32(0.01))))


def test_simulate_and_stepper_accept_every_representation(robot: irb.Robot) -> None:
    q0 = _q()
    traj = irb.hold(q0, 0.02)
    want = irb.simulate(robot, traj, flat_feedback(), q0=q0 + 0.125)
    for view in _views(q0 + 0.125):
        got = irb.simulate(robot, traj, flat_feedback(), q0=view)
        np.testing.assert_array_equal(got.q, want.q)
    tau = np.round(robot.gravity(q0) * 8) / 8
    reference = irb.Stepper(robot, q0=q0)
    reference.step(tau)
    for view in _views(tau):
        st = irb.Stepper(robot, q0=view if np.ndim(view) == 1 else q0)
        st.reset(q0)
        st.step(view)
        np.testing.assert_array_equal(st.q, reference.q)
        np.testing.assert_array_equal(st.qd, reference.qd)


def test_conversions_and_trajectories_accept_every_representation() -> None:
    q = _q(3)
    for view in _views(q):
        np.testing.assert_array_equal(irb.paper_to_abb(view), irb.paper_to_abb(q))
        np.testing.assert_array_equal(irb.abb_to_paper(view), irb.abb_to_paper(q))
    times = np.array([0.0, 0.5, 1.25])
    want = irb.via_points(times, q)
    for view in _views(q):
        got = irb.via_points(times.tolist(), view)
        np.testing.assert_array_equal(got.coefficients, want.coefficients)
    quintic = irb.quintic(q[0], q[1], 2.0, qd0=q[2])
    for view in _views(q[2]):
        np.testing.assert_array_equal(irb.quintic(q[0], q[1], 2, qd0=view).coefficients,
                                      quintic.coefficients)
    t = np.linspace(0, 1.25, 6)
    for view in _views(t)[:3]:
        np.testing.assert_array_equal(want.evaluate(view)[0], want.evaluate(t)[0])


KERNEL_ARITY = {"fk": 1, "fk_all": 1, "jacobian": 1, "jdot_qdot": 2, "inverse_dynamics": 3,
                "mass_matrix": 1, "coriolis": 2, "gravity": 1, "nle": 2, "forward_dynamics": 3}


@pytest.mark.parametrize("kernel", list(KERNEL_ARITY))
def test_single_state_views_take_the_general_path(robot: irb.Robot, kernel: str) -> None:
    """A strided (6,) float64 view passes the lean path's dtype and shape checks; the
    contiguity check (cffi's from_buffer) must still send it through a copy."""
    f, k = getattr(robot, kernel), KERNEL_ARITY[kernel]
    rows = np.arange(3 * 2 * N, dtype=float).reshape(3, 2 * N) * 0.05 - 0.4
    views = [r[::2] for r in rows]  # every other element: distinct values, stride 16 bytes
    assert not views[0].flags.c_contiguous
    np.testing.assert_array_equal(f(*views[:k]), f(*[v.copy() for v in views[:k]]))
    np.testing.assert_array_equal(f(*[v[::-1] for v in views[:k]]),
                                  f(*[v[::-1].copy() for v in views[:k]]))


def test_random_configuration_arguments(robot: irb.Robot) -> None:
    assert robot.random_configuration(0).shape == (0, N)
    assert robot.random_configuration(np.int64(2)).shape == (2, N)
    with pytest.raises(ValueError, match=r"^count: expected an integer >= 0, got -1"):
        robot.random_configuration(-1)
    with pytest.raises(TypeError, match=r"^count: expected an integer, got float"):
        robot.random_configuration(2.5)
    with pytest.raises(TypeError, match=r"^rng: expected a numpy Generator, got int"):
        robot.random_configuration(2, rng=5)


# Empty batches ------------------------------------------------------------------------------

def test_empty_batches(robot: irb.Robot) -> None:
    assert robot.ik(np.empty((0, 4, 4))).shape == (0, N)
    assert robot.ik(np.empty((0, 4, 4)), seed=np.zeros((0, N))).shape == (0, N)
    q_all, counts = robot.ik(np.empty((0, 4, 4)), all=True)
    assert q_all.shape == (0, 0, N) and counts.shape == (0,)
    solutions, status = irb.ik.solutions(robot, np.empty((0, 4, 4)))
    assert solutions.shape == (0, 8, N) and status.shape == (0, 8)
    q, branch = irb.ik.track(robot, np.empty((0, 4, 4)))
    assert q.shape == (0, N) and branch.shape == (0,)
    assert robot.manipulability(np.empty((0, N))).shape == (0,)
    for f in (irb.paper_to_abb, irb.abb_to_paper):
        assert f(np.empty((0, N))).shape == (0, N)
    out = irb.paper_trajectory().evaluate(np.empty(0))
    assert [a.shape for a in out] == [(0, N)] * 4


# Bad input is named ------------------------------------------------------------------------

POSE = np.eye(4)
POSE[:3, 3] = [0.5, 0.0, 0.6]


@pytest.mark.parametrize("call, error, match", [
    (lambda r: r.ik(np.zeros((4, 3))), ValueError, r"^T: expected shape \(4, 4\) or \(N, 4, 4\)"
                                                   r", got \(4, 3\)"),
    (lambda r: r.ik(POSE + 0j), TypeError, r"^T: expected real numbers.*complex128"),
    (lambda r: r.ik("pose"), TypeError, r"^T: expected .* got str"),
    (lambda r: r.ik(POSE, seed=[0.0] * 5), ValueError, r"^seed: expected shape \(6,\).*\(5,\)"),
    (lambda r: r.ik(POSE, seed=np.zeros(N) + 1j), TypeError, r"^seed: expected real"),
    (lambda r: r.manipulability(np.zeros((2, 5))), ValueError, r"^q: expected shape .*\(2, 5\)"),
    (lambda r: r.manipulability(np.full(N, np.inf)), ValueError, r"^q: contains NaN or inf"),
    (lambda r: r.dls_step(np.zeros(5), POSE, 0.01), ValueError, r"^q: expected shape .*\(5,\)"),
    (lambda r: r.dls_step(np.zeros((2, N)), POSE, 0.01), ValueError, r"^q: expected one state"),
    (lambda r: r.dls_step(np.zeros(N), POSE[:3], 0.01), ValueError, r"^T_des: expected shape"),
    (lambda r: r.dls_step(np.zeros(N), np.stack([POSE] * 2), 0.01), ValueError,
     r"^T_des: expected one pose"),
    (lambda r: r.dls_step(np.zeros(N), POSE * np.nan, 0.01), ValueError,
     r"^T_des: contains NaN"),
    (lambda r: r.dls_step(np.zeros(N), 2 * POSE, 0.01), ValueError, r"^T_des: expected a rigid"),
    (lambda r: r.dls_step(np.zeros(N), POSE, np.nan), ValueError, r"^dt: expected a finite"),
    (lambda r: r.dls_step(np.zeros(N), POSE, "0.01"), TypeError, r"^dt: expected a number"),
    (lambda r: r.dls_step(np.zeros(N), POSE, 0.01, twist=np.zeros(3)), ValueError,
     r"^twist: expected shape \(6,\), got \(3,\)"),
    (lambda r: r.dls_step(np.zeros(N), POSE, 0.01, gain=[1, 2]), ValueError, r"^gain: expected"),
    (lambda r: r.dls_step(np.zeros(N), POSE, 0.01, damping=-1.0), ValueError, r"damping"),
])
def test_ik_and_cartesian_tools_name_the_argument(robot: irb.Robot, call: object, error: type,
                                                  match: str) -> None:
    with pytest.raises(error, match=match):
        call(robot)


PAPER = irb.paper_trajectory()


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(q0=np.zeros(N) + 0.5j), TypeError, r"^q0: expected .*complex128"),
    (dict(qd0=np.zeros((1, N))), ValueError, r"^qd0: expected shape \(6,\), got \(1, 6\)"),
    (dict(q0=None, qd0="zeros"), TypeError, r"^qd0: expected"),
    (dict(dt="1e-3"), TypeError, r"^dt: expected a number, got str"),
    (dict(dt=np.array([1e-3, 2e-3])), ValueError, r"^dt: expected a number.*shape \(2,\)"),
    (dict(duration=np.inf), ValueError, r"^duration: expected a finite number > 0"),
    (dict(control_rate=-5.0), ValueError, r"^control_rate:"),
    (dict(max_steps=1e6), TypeError, r"^max_steps: expected an integer, got float"),
    (dict(max_steps=0), ValueError, r"^max_steps: expected an integer >= 1"),
    (dict(seed="7"), TypeError, r"^seed: expected an integer"),
    (dict(rtol=0.0), ValueError, r"^rtol: expected a finite number > 0"),
    (dict(atol="tiny"), TypeError, r"^atol:"),
    (dict(noise_q="loud"), TypeError, r"^noise_q:"),
    (dict(noise_qd=np.full(5, 1e-3)), ValueError, r"^noise_qd:"),
    (dict(saturate="yes"), TypeError, r"^saturate:"),
    (dict(saturate=np.full(N, np.nan)), ValueError, r"^saturate:"),
    (dict(blowup=-1.0), ValueError, r"^blowup:"),
    (dict(control=["zoh"]), ValueError, r"^control: expected one of"),
    (dict(integrator=4), ValueError, r"^integrator: expected one of"),
])
def test_simulate_names_the_argument(robot: irb.Robot, kwargs: dict, error: type,
                                     match: str) -> None:
    with pytest.raises(error, match=match):
        irb.simulate(robot, PAPER, "flat", **{"duration": 0.01, **kwargs})


@pytest.mark.parametrize("tau, error, match", [
    (np.zeros(N) + 1j, TypeError, r"^tau: expected .*complex128"),
    (np.array([0.0] * N, dtype=object), TypeError, r"^tau: expected .*object"),
    (None, TypeError, r"^tau: expected .*NoneType"),
    (np.zeros((N, 1)), ValueError, r"^tau: expected shape \(6,\), got \(6, 1\)"),
    (np.float64(1.0), ValueError, r"^tau: expected shape \(6,\), got \(\)"),
])
def test_stepper_step_names_tau_and_keeps_the_state(robot: irb.Robot, tau: object,
                                                    error: type, match: str) -> None:
    st = irb.Stepper(robot, q0=np.full(N, 0.1))
    with pytest.raises(error, match=match):
        st.step(tau)
    np.testing.assert_array_equal(st.q, 0.1)
    assert st.steps == 0


def test_stepper_arguments_are_named(robot: irb.Robot) -> None:
    with pytest.raises(ValueError, match=r"^t0: expected a finite number"):
        irb.Stepper(robot, t0=np.nan)
    with pytest.raises(TypeError, match=r"^t0:"):
        irb.Stepper(robot, t0="now")
    with pytest.raises(TypeError, match=r"^q0:"):
        irb.Stepper(robot, q0=np.zeros(N) + 1j)
    with pytest.raises(ValueError, match=r"^integrator:"):
        irb.Stepper(robot, integrator=None)


@pytest.mark.parametrize("call, error, match", [
    (lambda: irb.quintic(np.zeros(2) + 1j, np.zeros(2), 1.0), TypeError, r"^q0: .*complex"),
    (lambda: irb.quintic(np.zeros(2), np.zeros(2), 1.0, qd1="fast"), TypeError, r"^qd1:"),
    (lambda: irb.quintic(np.zeros(2), np.zeros(2), 1.0, qdd0=1j), TypeError, r"^qdd0:"),
    (lambda: irb.quintic(np.zeros(2), np.zeros(2), 1.0, qdd1=np.zeros(3)), ValueError,
     r"^qdd1: expected a scalar or shape \(2,\), got \(3,\)"),
    (lambda: irb.quintic(np.zeros(2), np.zeros(2), 1.0, t0=np.nan), ValueError, r"^t0:"),
    (lambda: irb.quintic(np.zeros(2), np.zeros(2), 1.0, t0="0"), TypeError, r"^t0:"),
    (lambda: irb.quintic(np.zeros(2), np.zeros(2), 1.0, t0=1e300), ValueError,
     r"^duration: 1.0 s is lost in rounding at t0"),
    (lambda: irb.quintic(np.zeros(17), np.zeros(17), 1.0), ValueError, r"1 to 16 joints"),
    (lambda: irb.rest_to_rest(np.zeros(2), np.zeros(2), [1.0]), ValueError, r"^duration:"),
    (lambda: irb.hold(np.zeros(2), "1 s"), TypeError, r"^duration:"),
    (lambda: irb.hold([[0.0, 1.0]], 1.0), ValueError, r"^q: expected a joint vector"),
    (lambda: irb.via_points("0 1", np.zeros((2, 2))), TypeError, r"^times:"),
    (lambda: irb.via_points([0, 1], np.zeros((2, 0))), ValueError, r"^positions:"),
    (lambda: irb.via_points([0, 1], [[0, 1j], [0, 0]]), TypeError, r"^positions:"),
    (lambda: irb.via_points([0, 1], np.zeros((2, 2)), velocities=[0, 0]), ValueError,
     r"^velocities: expected shape \(2, 2\), got \(2,\)"),
    (lambda: irb.via_points([0, 1], np.zeros((2, 2)), accelerations=np.full((2, 2), np.inf)),
     ValueError, r"^accelerations: contains NaN"),
    (lambda: irb.Trajectory([0, 1], np.zeros((1, 0, 2))), ValueError, r"1 to 16 joints"),
    (lambda: irb.Trajectory(["0", "1"], np.zeros((1, 2, 2))), TypeError, r"^breaks:"),
    (lambda: irb.Trajectory([0, 1], np.zeros((1, 2, 2)) + 1j), TypeError, r"^coefficients:"),
    (lambda: PAPER.evaluate("now"), TypeError, r"^t:"),
    (lambda: PAPER.evaluate(np.array([0.0, np.inf])), ValueError, r"^t: contains NaN"),
    (lambda: irb.paper_to_abb(np.zeros((3, 5))), ValueError, r"^q_paper: expected shape"),
    (lambda: irb.abb_to_paper(np.zeros(N) + 1j), TypeError, r"^q: expected real"),
])
def test_trajectories_and_conversions_name_the_argument(call: object, error: type,
                                                        match: str) -> None:
    with pytest.raises(error, match=match):
        call()


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(robot="irb140"), TypeError, r"^robot: expected an irb140_fast Robot"),
    (dict(offset="large"), TypeError, r"^offset: expected a number"),
    (dict(offset=np.nan), ValueError, r"^offset: expected a finite number"),
    (dict(dt=0.0), ValueError, r"^dt:"),
    (dict(integrator="leapfrog"), ValueError, r"^integrator:"),
    (dict(q0=np.zeros(3)), ValueError, r"^q0: expected shape \(6,\)"),
])
def test_run_scenario_options_are_checked(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        irb.run_scenario("flat-feedforward", **kwargs)


def test_task_acceleration_checks_every_array(robot: irb.Robot) -> None:
    """The C reads 6 values of q, qd and z: a shorter array must be refused, not read past."""
    from irb140_fast.sim.controllers import task_flat_feedback
    from irb140_fast.sim.scenarios.task import task_line
    from irb140_fast.sim.task import TaskReference
    from irb140_fast.sim.task_control import task_acceleration

    sc = task_line(robot)
    ctrl = task_flat_feedback(TaskReference(sc.path, sc.duration))
    q, qd = sc.reference.q[0], np.zeros(N)
    v, e, cond = task_acceleration(robot, ctrl, 0.0, q, qd, np.zeros(6))
    assert v.shape == e.shape == (6,) and np.isfinite(cond)
    for args, error, match in [
        ((0.0, q, qd, np.zeros(2)), ValueError, r"^z: expected shape \(6,\), got \(2,\)"),
        ((0.0, q, qd, np.full(6, np.nan)), ValueError, r"^z: contains NaN"),
        ((0.0, q[:5], qd), ValueError, r"^q: expected shape \(6,\), got \(5,\)"),
        ((0.0, q, qd + 1j), TypeError, r"^qd: expected"),
        ((np.nan, q, qd), ValueError, r"^t: expected a finite number"),
        (("0", q, qd), TypeError, r"^t: expected a number"),
    ]:
        with pytest.raises(error, match=match):
            task_acceleration(robot, ctrl, *args)
