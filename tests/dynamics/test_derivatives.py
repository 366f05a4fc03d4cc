"""Derivatives of the dynamics: rnea_derivatives, forward_dynamics_derivatives, linearize.

Two oracles. Pinocchio's computeRNEADerivatives / computeABADerivatives on the same URDF
(no friction, no armature: Pinocchio's URDF models have neither), on the IRB 140, random URDF
robots and a random URDF with prismatic joints, over 1000 random states in one batch call:
relative 1e-9 (tolerances.py). Central differences of our own inverse_dynamics /
forward_dynamics with armature, viscous and Coulomb friction (Coulomb's sign contributes no
derivative away from qd = 0): 1e-6. linearize is checked against both.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import cffi
import numpy as np
import pinocchio as pin
import pytest
from support.figures import count
from support.pin_reference import PinReference
from support.random_robots import random_urdf
from support.tolerances import DYNAMICS_RTOL, assert_close

from irb140_fast._cffi_build import CSRC

N_STATES = 1000
FD_RTOL = 1e-6
URDF_SEEDS = (3, 11)


def _prismatic_urdf() -> str:
    """The first seeded random URDF with at least two prismatic joints (deterministic)."""
    for seed in range(1000):
        text = random_urdf(np.random.default_rng(seed), 4, name=f"prism{seed}")
        if text.count('type="prismatic"') >= 2:
            return text
    raise AssertionError("no seed gives prismatic joints")


@pytest.fixture(scope="module")
def cases(irb140, urdf_path, robots):
    """(robot, PinReference) of the IRB 140, random URDF robots and a prismatic one."""
    out = [(irb140, PinReference(urdf_path, "tool0"))]
    texts = [random_urdf(np.random.default_rng(s), 3 + s % 3, name=f"deriv{s}")
             for s in URDF_SEEDS] + [_prismatic_urdf()]
    for k, text in enumerate(texts):
        out.append((robots.urdf_text(text, f"deriv_{k}"), PinReference(text)))
    assert any(j.type == "prismatic" for j in out[-1][0].chain.joints)
    return out


def _states(robot, rng, count_: int = N_STATES) -> tuple[np.ndarray, ...]:
    lim = np.clip(robot.joint_limits, -np.pi, np.pi)
    n = robot.n
    q = rng.uniform(lim[:, 0], lim[:, 1], (count_, n))
    return q, rng.normal(size=(count_, n)), rng.normal(size=(count_, n))


def _pin_rnea_derivatives(pref: PinReference, q, qd, qdd):
    dq, dqd = [], []
    for a, b, c in zip(q, qd, qdd, strict=True):
        out = pin.computeRNEADerivatives(pref.model, pref.data, pref.q_pin(a), b, c)
        dq.append(np.array(out[0]))  # copies: the results are views of pref.data
        dqd.append(np.array(out[1]))
    return np.array(dq), np.array(dqd)


def _pin_aba_derivatives(pref: PinReference, q, qd, tau):
    rows = [[], [], []]
    for a, b, c in zip(q, qd, tau, strict=True):
        out = pin.computeABADerivatives(pref.model, pref.data, pref.q_pin(a), b, c)
        for k in range(3):
            rows[k].append(np.array(out[k]))
    dq, dqd, minv = (np.array(r) for r in rows)
    upper = np.triu(minv)  # Pinocchio fills Minv's upper triangle
    return dq, dqd, upper + np.swapaxes(np.triu(minv, 1), 1, 2)


def test_rnea_derivatives_match_pinocchio(cases):
    rng = np.random.default_rng(1201)
    for robot, pref in cases:
        q, qd, qdd = _states(robot, rng)
        dq, dqd = robot.rnea_derivatives(q, qd, qdd)
        assert dq.shape == dqd.shape == (N_STATES, robot.n, robot.n)
        ref_q, ref_qd = _pin_rnea_derivatives(pref, q, qd, qdd)
        assert_close(dq, ref_q, DYNAMICS_RTOL, batch=True, what=f"{robot.name} dtau/dq")
        assert_close(dqd, ref_qd, DYNAMICS_RTOL, batch=True, what=f"{robot.name} dtau/dqd")
        count("derivative states compared with Pinocchio", N_STATES)


def test_forward_dynamics_derivatives_match_pinocchio(cases):
    rng = np.random.default_rng(1202)
    for robot, pref in cases:
        q, qd, tau = _states(robot, rng)
        dq, dqd, minv = robot.forward_dynamics_derivatives(q, qd, tau)
        ref = _pin_aba_derivatives(pref, q, qd, tau)
        for got, want, what in zip((dq, dqd, minv), ref, ("dqdd/dq", "dqdd/dqd", "Minv")):
            assert_close(got, want, DYNAMICS_RTOL, batch=True, what=f"{robot.name} {what}")
        count("derivative states compared with Pinocchio", N_STATES)


def test_linearize_matches_pinocchio(cases):
    rng = np.random.default_rng(1203)
    robot, pref = cases[-1]  # the prismatic robot
    n = robot.n
    q, qd, tau = _states(robot, rng, 200)
    A, B = robot.linearize(q, qd, tau)
    assert A.shape == (200, 2 * n, 2 * n) and B.shape == (200, 2 * n, n)
    dq, dqd, minv = _pin_aba_derivatives(pref, q, qd, tau)
    want_a = np.zeros_like(A)
    want_a[:, :n, n:] = np.eye(n)
    want_a[:, n:, :n], want_a[:, n:, n:] = dq, dqd
    want_b = np.zeros_like(B)
    want_b[:, n:] = minv
    assert_close(A, want_a, DYNAMICS_RTOL, batch=True, what="A")
    assert_close(B, want_b, DYNAMICS_RTOL, batch=True, what="B")


# Central differences of our own kernels, with armature and friction ------------------------

def _with_friction(robot, rng):
    """The robot with armature, viscous and Coulomb friction on every joint."""
    fr = np.column_stack([rng.uniform(0.01, 0.5, robot.n), rng.uniform(0.1, 3.0, robot.n),
                          rng.uniform(0.1, 2.0, robot.n)])
    return robot.with_parameters(friction=fr)


def _central(f, args: list[np.ndarray], which: int, h: float) -> np.ndarray:
    """(N, m, n) central differences of f (batch) with respect to args[which] (N, n)."""
    x = args[which]
    cols = []
    for j in range(x.shape[1]):
        e = np.zeros(x.shape[1])
        e[j] = h
        plus = [a + e if k == which else a for k, a in enumerate(args)]
        minus = [a - e if k == which else a for k, a in enumerate(args)]
        cols.append((f(*plus) - f(*minus)) / (2 * h))
    return np.stack(cols, axis=-1)


def _away_from_zero(qd: np.ndarray) -> np.ndarray:
    """Velocities with |qd| ≥ 0.05, so that the differences never cross Coulomb's step."""
    return np.where(np.abs(qd) < 0.05, np.copysign(0.05, qd) + qd, qd)


def test_rnea_derivatives_match_central_differences(cases):
    rng = np.random.default_rng(1204)
    for base, _ in cases:
        robot = _with_friction(base, rng)
        q, qd, qdd = _states(robot, rng)
        qd = _away_from_zero(qd)
        dq, dqd = robot.rnea_derivatives(q, qd, qdd)
        args = [q, qd, qdd]
        f = robot.inverse_dynamics
        assert_close(dq, _central(f, args, 0, 1e-6), FD_RTOL, batch=True,
                     what=f"{robot.name} dtau/dq")
        assert_close(dqd, _central(f, args, 1, 1e-6), FD_RTOL, batch=True,
                     what=f"{robot.name} dtau/dqd")
        # dtau/dqdd = M, armature included (the derivative the kernel leaves to mass_matrix)
        assert_close(robot.mass_matrix(q), _central(f, args, 2, 1e-3), FD_RTOL, batch=True,
                     what=f"{robot.name} dtau/dqdd")


def test_forward_dynamics_derivatives_match_central_differences(cases):
    rng = np.random.default_rng(1205)
    for base, _ in cases:
        robot = _with_friction(base, rng)
        q, qd, _ = _states(robot, rng)
        qd = _away_from_zero(qd)
        tau = rng.normal(size=q.shape) * 5
        dq, dqd, minv = robot.forward_dynamics_derivatives(q, qd, tau)
        args = [q, qd, tau]
        f = robot.forward_dynamics
        for got, k, what in ((dq, 0, "dqdd/dq"), (dqd, 1, "dqdd/dqd"), (minv, 2, "Minv")):
            assert_close(got, _central(f, args, k, 1e-6), FD_RTOL, batch=True,
                         what=f"{robot.name} {what}")


def test_linearize_matches_central_differences(irb140):
    rng = np.random.default_rng(1206)
    robot = _with_friction(irb140, rng)
    n = robot.n
    q, qd, _ = _states(robot, rng, 300)
    qd = _away_from_zero(qd)
    tau = rng.normal(size=q.shape) * 10
    A, B = robot.linearize(q, qd, tau)

    def xdot(x, u):
        return np.concatenate([x[:, n:], robot.forward_dynamics(x[:, :n], x[:, n:], u)], 1)

    x = np.concatenate([q, qd], 1)
    assert_close(A, _central(xdot, [x, tau], 0, 1e-6), FD_RTOL, batch=True, what="A")
    assert_close(B, _central(xdot, [x, tau], 1, 1e-6), FD_RTOL, batch=True, what="B")


# Shapes, single states, run-time parameters ------------------------------------------------

def test_single_state_equals_batch_row(cases):
    rng = np.random.default_rng(1207)
    for robot, _ in cases[:2]:
        q, qd, x = _states(robot, rng, 5)
        dq, dqd = robot.rnea_derivatives(q, qd, x)
        fq, fqd, minv = robot.forward_dynamics_derivatives(q, qd, x)
        A, B = robot.linearize(q, qd, x)
        for i in range(5):
            s = robot.rnea_derivatives(q[i], qd[i], x[i])
            np.testing.assert_array_equal(s[0], dq[i])
            np.testing.assert_array_equal(s[1], dqd[i])
            f = robot.forward_dynamics_derivatives(q[i], qd[i], x[i])
            for got, want in zip(f, (fq[i], fqd[i], minv[i])):
                np.testing.assert_array_equal(got, want)
            a, b = robot.linearize(q[i], qd[i], x[i])
            np.testing.assert_array_equal(a, A[i])
            np.testing.assert_array_equal(b, B[i])
        stacked = robot.rnea_derivatives_stacked(q, qd, x)
        np.testing.assert_array_equal(stacked[:, 0], dq)
        np.testing.assert_array_equal(robot.forward_dynamics_derivatives_stacked(q, qd, x)[:, 2],
                                      minv)


def test_derivatives_follow_run_time_parameters(irb140, cases):
    """A payload changes the derivatives as it changes Pinocchio's model of the same body."""
    rng = np.random.default_rng(1208)
    _, pref = cases[0]
    heavy = irb140.with_payload(2.5, com=(0.02, -0.01, 0.05))
    model = pref.model.copy()
    for i in range(irb140.n):
        model.inertias[i + 1] = pin.Inertia.FromDynamicParameters(
            heavy.inertial_parameters[i])
    ref = PinReference.__new__(PinReference)
    ref.model, ref.data, ref.n = model, model.createData(), model.nv
    q, qd, x = _states(irb140, rng, 200)
    dq, dqd = heavy.rnea_derivatives(q, qd, x)
    ref_q, ref_qd = _pin_rnea_derivatives(ref, q, qd, x)
    assert_close(dq, ref_q, DYNAMICS_RTOL, batch=True, what="payload dtau/dq")
    assert_close(dqd, ref_qd, DYNAMICS_RTOL, batch=True, what="payload dtau/dqd")
    assert np.abs(dq - irb140.rnea_derivatives(q, qd, x)[0]).max() > 1e-3
    fd = _pin_aba_derivatives(ref, q, qd, x)
    for got, want in zip(heavy.forward_dynamics_derivatives(q, qd, x), fd):
        assert_close(got, want, DYNAMICS_RTOL, batch=True, what="payload FD derivatives")


def test_bad_input_names_the_argument(irb140):
    with pytest.raises(ValueError, match="qd"):
        irb140.rnea_derivatives(np.zeros(6), np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match="tau"):
        irb140.linearize(np.zeros(6), np.zeros(6), [0, 0, np.nan, 0, 0, 0])


def test_baseline_body_matches_the_wide_one(irb140, tmp_path):
    """The derivative kernels run their AVX2 body where the CPU has it (every other test
    here); the baseline body, identical C compiled without -mavx2 (-DIRBF_NO_WIDE), must give
    the same numbers: both round alike (fp-contract=off), so bit for bit."""
    gen = Path(__file__).resolve().parents[2] / "generated" / "irb140"
    so = tmp_path / "baseline.so"
    subprocess.run(["gcc", "-O1", "-std=c99", "-fno-math-errno", "-shared", "-fPIC",
                    "-DIRBF_NO_WIDE", f"-I{CSRC}", f"-I{gen}", str(gen / "irb140.c"),
                    "-lm", "-o", str(so)], check=True, capture_output=True)
    assert b"_eval_wide" not in so.read_bytes()  # (its symbol table) the baseline only
    ffi = cffi.FFI()
    ffi.cdef("int irb140_rnea_derivatives(const double*, const double*, const double*,"
             " const double*, double*);"
             "int irb140_forward_dynamics_derivatives(const double*, const double*,"
             " const double*, const double*, double*);")
    lib = ffi.dlopen(str(so))
    rng = np.random.default_rng(1240)
    theta = np.ascontiguousarray(irb140.theta)
    q, qd, x = _states(irb140, rng, 200)
    for name, size, ours in (("rnea_derivatives", 2, irb140.rnea_derivatives_stacked),
                             ("forward_dynamics_derivatives", 3,
                              irb140.forward_dynamics_derivatives_stacked)):
        want = ours(q, qd, x)
        got = np.empty_like(want)
        for k in range(len(q)):
            out = np.empty((size, 6, 6))
            args = [ffi.from_buffer("double[]", np.ascontiguousarray(a))
                    for a in (theta, q[k], qd[k], x[k])]
            assert getattr(lib, f"irb140_{name}")(*args, ffi.from_buffer("double[]", out)) == 0
            got[k] = out
        assert np.array_equal(got, want), (name, np.abs(got - want).max())
