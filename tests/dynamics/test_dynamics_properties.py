"""Structural properties of the generated dynamics that hold for any correct model.

M symmetric positive definite; dM/dt − 2C skew-symmetric with dM/dt by central finite
differences; C qd + G = nle; FD(q, qd, ID(q, qd, qdd)) = qdd; energy conserved in free motion
(RK4 written here); friction and armature entering exactly as documented.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from support.figures import count
from support.oracle_checks import random_states
from support.oracles.newton_euler import from_chain
from support.paths import DATA
from support.tolerances import DYNAMICS_RTOL, assert_close

PROPERTY_ROBOTS = ["irb140", "puma560_standard.toml", "scara_modified.toml",
                   "free_space_modified.toml"]


@pytest.fixture(scope="module", params=PROPERTY_ROBOTS)
def robot(request, irb140, robots):
    if request.param == "irb140":
        return irb140
    return robots.dh_file(DATA / request.param)


def test_mass_matrix_symmetric_positive_definite(robot):
    s = random_states(robot, np.random.default_rng(1), 500)
    m = robot.mass_matrix(s["q"])
    scale = np.abs(m).max(axis=(1, 2))
    assert np.all(np.abs(m - m.transpose(0, 2, 1)).max(axis=(1, 2)) <= 1e-14 * scale)
    eig = np.linalg.eigvalsh(m)
    assert eig.min() > 0, f"{robot.name}: smallest eigenvalue {eig.min()}"
    np.linalg.cholesky(m)  # raises LinAlgError if not positive definite
    count("random states compared", 500)


def test_mdot_minus_2c_is_skew_symmetric(robot):
    """dM/dt by central differences along qd (h = 1e-5), error O(h²) + rounding / h."""
    s = random_states(robot, np.random.default_rng(2), 200)
    q, qd = s["q"], s["qd"]
    h = 1e-5
    mdot = (robot.mass_matrix(q + h * qd) - robot.mass_matrix(q - h * qd)) / (2 * h)
    skew = mdot - 2 * robot.coriolis(q, qd)
    sym = skew + skew.transpose(0, 2, 1)
    scale = np.maximum(1.0, np.abs(mdot).max(axis=(1, 2)))
    worst = (np.abs(sym).max(axis=(1, 2)) / scale).max()
    assert worst < 1e-7, f"{robot.name}: |(Mdot - 2C) + (Mdot - 2C)^T| / |Mdot| = {worst:.2e}"
    # and the property is not vacuous: C is far from symmetric
    assert np.abs(skew).max() > 1e3 * np.abs(sym).max()


def test_coriolis_times_qd_plus_gravity_is_nle(robot):
    s = random_states(robot, np.random.default_rng(3), 300)
    q, qd = s["q"], s["qd"]
    lhs = np.einsum("kij,kj->ki", robot.coriolis(q, qd), qd) + robot.gravity(q)
    assert_close(lhs, robot.nle(q, qd), DYNAMICS_RTOL, batch=True, what="C qd + G vs nle")


def test_forward_dynamics_inverts_inverse_dynamics(robot):
    s = random_states(robot, np.random.default_rng(4), 500)
    q, qd, qdd = s["q"], s["qd"], s["qdd"]
    back = robot.forward_dynamics(q, qd, robot.inverse_dynamics(q, qd, qdd))
    assert_close(back, qdd, DYNAMICS_RTOL, batch=True, what="FD(ID(qdd))")
    count("random states compared", 500)


def test_inverse_dynamics_is_m_qdd_plus_nle_plus_friction(robot):
    """ID = M qdd + C qd + G + viscous·qd + coulomb·sign(qd), M with armature on its diagonal."""
    s = random_states(robot, np.random.default_rng(5), 300)
    q, qd, qdd = s["q"], s["qd"], s["qdd"]
    joints = robot.chain.joints
    viscous = np.array([j.viscous for j in joints])
    coulomb = np.array([j.coulomb for j in joints])
    expect = (np.einsum("kij,kj->ki", robot.mass_matrix(q), qdd) + robot.nle(q, qd)
              + viscous * qd + coulomb * np.sign(qd))
    assert_close(robot.inverse_dynamics(q, qd, qdd), expect, DYNAMICS_RTOL, batch=True,
                 what="ID decomposition")


def test_armature_sits_on_the_mass_matrix_diagonal(robot):
    """M − diag(armature) is the rigid-body mass matrix of the oracle without rotors."""
    oracle = dataclasses.replace(from_chain(robot.chain), armature=np.zeros(robot.n))
    armature = np.array([j.armature for j in robot.chain.joints])
    for q in random_states(robot, np.random.default_rng(6), 20)["q"]:
        assert_close(robot.mass_matrix(q) - np.diag(armature), oracle.mass_matrix(q),
                     DYNAMICS_RTOL, what="rigid-body part of M")


def test_friction_robots_have_friction():
    """The friction checks above are not vacuous: these files carry all three terms."""
    import warnings

    import irb140_fast as irb
    from irb140_fast.description import load_dh

    for name in ("puma560_standard.toml", "scara_modified.toml"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", irb.ModelWarning)
            joints = load_dh(DATA / name).joints
        assert all(j.armature > 0 and j.viscous > 0 and j.coulomb > 0 for j in joints)


def test_coulomb_friction_is_zero_at_rest(irb140, robots):
    """sign(0) = 0: a joint at rest gets no Coulomb torque (the documented convention)."""
    robot = robots.dh_file(DATA / "scara_modified.toml")
    q = robot.random_configuration(rng=np.random.default_rng(8))
    qdd = np.array([0.3, -0.2, 0.1, 0.4])
    zero = np.zeros(4)
    expect = robot.mass_matrix(q) @ qdd + robot.gravity(q)
    assert_close(robot.inverse_dynamics(q, zero, qdd), expect, DYNAMICS_RTOL, what="qd = 0")


# Energy ---------------------------------------------------------------------------------

def _rk4(robot, q, qd, dt, steps, tau=None):
    """Motion under constant ``tau`` (default 0, free motion) by classical RK4 on (q, qd)."""
    tau = np.zeros(robot.n) if tau is None else tau

    def f(x, v):
        return v, robot.forward_dynamics(x, v, tau)

    for _ in range(steps):
        k1 = f(q, qd)
        k2 = f(q + 0.5 * dt * k1[0], qd + 0.5 * dt * k1[1])
        k3 = f(q + 0.5 * dt * k2[0], qd + 0.5 * dt * k2[1])
        k4 = f(q + dt * k3[0], qd + dt * k3[1])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return q, qd


def _energy_drift(robot, seed, speed=1.0, duration=0.5, dt=1e-3):
    rng = np.random.default_rng(seed)
    oracle = from_chain(robot.chain)
    q0 = robot.random_configuration(rng=rng)
    qd0 = speed * rng.normal(size=robot.n)
    e0 = oracle.energy(q0, qd0)
    # the robot's own kinetic energy agrees with the oracle's (from link velocities)
    kinetic = 0.5 * qd0 @ robot.mass_matrix(q0) @ qd0
    assert kinetic == pytest.approx(e0 - oracle.energy(q0, 0 * qd0), rel=1e-12)
    q1, qd1 = _rk4(robot, q0, qd0, dt, round(duration / dt))
    moved = np.abs(q1 - q0).max()
    assert moved > 0.05, "the test must actually move the robot"
    return abs(oracle.energy(q1, qd1) - e0) / abs(e0)


def test_energy_conserved_without_gravity_irb140(irb140, robots):
    chain = dataclasses.replace(irb140.chain, gravity=(0.0, 0.0, 0.0), name="irb140_no_g")
    robot = robots.chain(chain)
    for seed in (10, 11):
        drift = _energy_drift(robot, seed, speed=1.5)
        print(f"irb140 without gravity, seed {seed}: relative energy drift {drift:.1e}")
        assert drift < 1e-10, f"relative energy drift {drift:.2e}"


def test_energy_conserved_without_gravity_dh_prismatic(robots):
    robot = robots.dh_file(DATA / "free_space_modified.toml")
    assert robot.gravity_vector.tolist() == [0.0, 0.0, 0.0]
    assert any(j.type == "prismatic" for j in robot.chain.joints)
    for seed in (12, 13):
        drift = _energy_drift(robot, seed, speed=1.0)
        print(f"free_space DH, seed {seed}: relative energy drift {drift:.1e}")
        assert drift < 1e-10, f"relative energy drift {drift:.2e}"


def test_energy_conserved_with_gravity_irb140(irb140):
    """With gravity and no friction, kinetic + potential is conserved too."""
    drift = _energy_drift(irb140, 14, speed=1.0)
    print(f"irb140 with gravity: relative energy drift {drift:.1e}")
    assert drift < 1e-10, f"relative energy drift {drift:.2e}"


def test_rk4_detects_a_wrong_model(irb140, robots):
    """The energy test can fail: a torque leak of 1e-4 N·m shows as a drift far above 1e-9."""
    chain = dataclasses.replace(irb140.chain, gravity=(0.0, 0.0, 0.0), name="irb140_no_g")
    robot = robots.chain(chain)
    rng = np.random.default_rng(15)
    oracle = from_chain(chain)
    q, qd = robot.random_configuration(rng=rng), 1.5 * rng.normal(size=6)
    e0 = oracle.energy(q, qd)
    q, qd = _rk4(robot, q, qd, 1e-3, 500, tau=np.full(6, 1e-4))
    assert abs(oracle.energy(q, qd) - e0) / abs(e0) > 1e-7
