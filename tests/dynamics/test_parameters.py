"""Run-time parameters (issue 11): with_parameters / with_payload / with_tool and the
regressor, against Pinocchio given the same inertias, on the IRB 140 and random robots.

Pinocchio's model is changed by its own API (``Inertia.FromDynamicParameters``, ``Inertia``
placed by ``SE3.act``, an added frame); none of its numbers comes from the code under test
except the perturbed parameters both are given.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from support.oracles.newton_euler import from_dh
from support.pin_reference import PinReference
from support.random_robots import random_body, random_dh_doc, random_rotation, random_urdf, to_toml
from support.tolerances import DYNAMICS_RTOL, KINEMATICS_TOL, assert_close

from irb140_fast.parameters import link_parameters

N_STATES = 40
URDF_SEEDS = (3, 11, 29)


def _states(robot, rng, count=N_STATES):
    q = robot.random_configuration(count, rng=rng)
    qd, qdd, tau = rng.normal(size=(3, count, robot.n))
    return q, qd, qdd, tau


def _random_inertial(rng, n):
    """(n, 10) random physically valid links (the random robots' own generator)."""
    return np.array([link_parameters(*random_body(rng)) for _ in range(n)])


def _set_pin_inertias(pref: PinReference, inertial: np.ndarray) -> None:
    for i, p in enumerate(inertial):
        pref.model.inertias[i + 1] = pin.Inertia.FromDynamicParameters(p)
    pref.data = pref.model.createData()


def _compare_dynamics(robot, pref: PinReference, rng, what: str) -> None:
    q, qd, qdd, tau = _states(robot, rng)
    for name, ours, args in (("rnea", robot.inverse_dynamics, (q, qd, qdd)),
                             ("mass_matrix", robot.mass_matrix, (q,)),
                             ("gravity", robot.gravity, (q,)),
                             ("nle", robot.nle, (q, qd)),
                             ("coriolis", robot.coriolis, (q, qd)),
                             ("forward_dynamics", robot.forward_dynamics, (q, qd, tau))):
        assert_close(ours(*args), pref.evaluate(name, *args), DYNAMICS_RTOL, batch=True,
                     what=f"{what}: {name}")


@pytest.fixture(scope="module")
def urdf_robots(robots):
    """(robot, URDF text) of the IRB 140 and of random URDF robots (continuous joints,
    fixed links merged, side branches)."""
    out = []
    for seed in URDF_SEEDS:
        n = 2 + seed % 4
        text = random_urdf(np.random.default_rng(seed), n, name=f"params{seed}")
        out.append((robots.urdf_text(text, f"params_{seed}"), text))
    return out


@pytest.fixture(scope="module")
def pin_irb(urdf_path):
    return PinReference(urdf_path, "tool0")


# Parameters read back ---------------------------------------------------------------------

def test_inertial_parameters_equal_pinocchio_dynamic_parameters(irb140, urdf_path, urdf_robots):
    cases = [(irb140, PinReference(urdf_path))] + [(r, PinReference(t)) for r, t in urdf_robots]
    for robot, pref in cases:
        expected = np.array([pref.model.inertias[i + 1].toDynamicParameters()
                             for i in range(robot.n)])
        np.testing.assert_allclose(robot.inertial_parameters, expected, rtol=1e-12,
                                   atol=1e-14, err_msg=robot.name)
        assert robot.parameter_vector().shape == (13 * robot.n,)
        np.testing.assert_array_equal(robot.parameter_vector()[:10 * robot.n],
                                      robot.inertial_parameters.ravel())


def test_friction_parameters_are_the_descriptions(robots):
    doc = random_dh_doc(np.random.default_rng(5), 3, "standard", friction=True, name="pfric")
    robot = robots.dh_text(to_toml(doc), "pfric")
    expected = [[row["armature"], row["viscous"], row["coulomb"]] for row in doc["link"]]
    np.testing.assert_array_equal(robot.friction_parameters, expected)
    np.testing.assert_array_equal(robot.parameter_vector()[10 * 3:],
                                  np.array(expected).T.ravel())


def test_theta_is_read_only_and_derived_robots_share_the_module(irb140):
    with pytest.raises(ValueError):
        irb140.theta[0] = 1.0
    other = irb140.with_parameters(inertial=irb140.inertial_parameters * 1.1)
    assert other._lib is irb140._lib and other.chain is irb140.chain
    assert not other.theta.flags.writeable
    np.testing.assert_array_equal(other.theta[:60], irb140.theta[:60] * 1.1)
    np.testing.assert_array_equal(other.theta[60:93], irb140.theta[60:93])
    # the derived block (regrouped inertial parameters, linear in theta[:60]) was refilled
    assert other.theta.shape == irb140.theta.shape == (23 * 6 + 15,)
    np.testing.assert_allclose(other.theta[93:], irb140.theta[93:] * 1.1, rtol=1e-14,
                               atol=1e-15)
    assert np.count_nonzero(irb140.theta[93:]) > 0


# with_parameters against Pinocchio with the same inertias ---------------------------------

def test_with_parameters_irb140_matches_pinocchio(irb140, pin_irb):
    rng = np.random.default_rng(101)
    for trial in range(3):
        inertial = _random_inertial(rng, irb140.n)
        robot = irb140.with_parameters(inertial=inertial)
        _set_pin_inertias(pin_irb, inertial)
        _compare_dynamics(robot, pin_irb, rng, f"IRB 140 perturbation {trial}")
        np.testing.assert_array_equal(robot.inertial_parameters, inertial)


def test_with_parameters_random_urdf_robots_match_pinocchio(urdf_robots):
    rng = np.random.default_rng(202)
    for robot, text in urdf_robots:
        pref = PinReference(text)
        # perturb the description's own links: scaled masses, shifted com, extra inertia
        inertial = robot.inertial_parameters
        inertial += _random_inertial(rng, robot.n)
        derived = robot.with_parameters(inertial=inertial)
        _set_pin_inertias(pref, inertial)
        _compare_dynamics(derived, pref, rng, robot.name)


def test_the_original_robot_is_unchanged(irb140, urdf_path):
    before = irb140.inverse_dynamics(np.full(6, 0.3), np.full(6, 0.2), np.full(6, -0.1))
    irb140.with_parameters(inertial=irb140.inertial_parameters * 2.0)
    pref = PinReference(urdf_path)
    expected = pref.rnea(np.full(6, 0.3), np.full(6, 0.2), np.full(6, -0.1))
    assert_close(before, expected, DYNAMICS_RTOL, what="original rnea")
    assert_close(irb140.inverse_dynamics(np.full(6, 0.3), np.full(6, 0.2), np.full(6, -0.1)),
                 expected, DYNAMICS_RTOL, what="original rnea after deriving")


def test_with_parameters_friction_matches_the_newton_euler_oracle(robots):
    """Friction and armature from theta: the independent Newton–Euler oracle with the same
    friction (it reads them from its own DH document)."""
    rng = np.random.default_rng(303)
    doc = random_dh_doc(rng, 3, "modified", friction=True, name="pfric2")
    robot = robots.dh_text(to_toml(doc), "pfric2")
    friction = rng.uniform(0.0, 2.0, (3, 3))
    for row, (arm, visc, coul) in zip(doc["link"], friction):
        row.update(armature=float(arm), viscous=float(visc), coulomb=float(coul))
    oracle = from_dh(doc)
    derived = robot.with_parameters(friction=friction)
    q, qd, qdd, tau = _states(derived, rng)
    expected = np.array([oracle.rnea(*s) for s in zip(q, qd, qdd)])
    assert_close(derived.inverse_dynamics(q, qd, qdd), expected, DYNAMICS_RTOL, batch=True,
                 what="rnea with run-time friction")
    expected_m = np.array([oracle.mass_matrix(x) for x in q])
    assert_close(derived.mass_matrix(q), expected_m, DYNAMICS_RTOL, batch=True,
                 what="M with run-time armature")
    back = derived.forward_dynamics(q, qd, derived.inverse_dynamics(q, qd, qdd))
    assert_close(back, qdd, 1e-8, batch=True, what="FD(ID) with run-time friction")


# The regressor -----------------------------------------------------------------------------

def _pin_regressor(pref: PinReference, q, qd, qdd) -> np.ndarray:
    return np.array([pin.computeJointTorqueRegressor(pref.model, pref.data, pref.q_pin(a), b, c)
                     for a, b, c in zip(q, qd, qdd)])


def test_regressor_matches_pinocchio_and_reproduces_rnea(irb140, urdf_path, urdf_robots):
    rng = np.random.default_rng(404)
    cases = [(irb140, PinReference(urdf_path))] + [(r, PinReference(t)) for r, t in urdf_robots]
    for robot, pref in cases:
        n = robot.n
        q, qd, qdd, _ = _states(robot, rng)
        Y = robot.regressor(q, qd, qdd)
        assert Y.shape == (N_STATES, n, 13 * n)
        assert_close(Y[:, :, :10 * n], _pin_regressor(pref, q, qd, qdd), 1e-10, batch=True,
                     what=f"{robot.name}: regressor vs computeJointTorqueRegressor")
        assert_close(Y @ robot.parameter_vector(), robot.inverse_dynamics(q, qd, qdd), 1e-12,
                     batch=True, what=f"{robot.name}: Y @ parameter_vector")
        single = np.array([robot.regressor(*s) for s in zip(q, qd, qdd)])
        np.testing.assert_array_equal(single, Y)


def test_regressor_with_friction_and_changed_parameters(robots):
    rng = np.random.default_rng(505)
    doc = random_dh_doc(rng, 4, "standard", friction=True, name="pregf")
    robot = robots.dh_text(to_toml(doc), "pregf")
    derived = robot.with_parameters(inertial=_random_inertial(rng, 4),
                                    friction=rng.uniform(0.0, 1.0, (4, 3)))
    q, qd, qdd, _ = _states(robot, rng)
    # the regressor does not depend on the inertial/friction part of theta
    np.testing.assert_array_equal(derived.regressor(q, qd, qdd), robot.regressor(q, qd, qdd))
    for r in (robot, derived):
        assert_close(r.regressor(q, qd, qdd) @ r.parameter_vector(),
                     r.inverse_dynamics(q, qd, qdd), 1e-12, batch=True,
                     what="Y @ parameter_vector with friction")
    Y = robot.regressor(q, qd, qdd)
    n = 4
    np.testing.assert_array_equal(Y[:, :, 10 * n:11 * n], qdd[:, :, None] * np.eye(n))
    np.testing.assert_array_equal(Y[:, :, 11 * n:12 * n], qd[:, :, None] * np.eye(n))
    np.testing.assert_array_equal(Y[:, :, 12 * n:], np.sign(qd)[:, :, None] * np.eye(n))


# with_payload --------------------------------------------------------------------------------

def test_with_payload_matches_pinocchio(irb140, urdf_robots):
    rng = np.random.default_rng(606)
    for robot, text in [(irb140, None)] + urdf_robots:
        pref = PinReference(text if text else _irb_urdf_path(), "tool0")
        mass, com, inertia = random_body(rng)
        derived = robot.with_payload(mass, com=com, inertia=inertia)
        tool = pref.model.frames[pref.frame]
        assert tool.parentJoint == robot.n
        payload = pin.Inertia(mass, com, inertia)
        pref.model.inertias[robot.n] = (pref.model.inertias[robot.n]
                                        + tool.placement.act(payload))
        pref.data = pref.model.createData()
        _compare_dynamics(derived, pref, rng, f"{robot.name} + payload")


def test_with_payload_point_mass_at_the_tool(irb140):
    """A point mass at the tool origin: gravity torque grows by J_linearᵀ (−m g)."""
    q = irb140.random_configuration(rng=np.random.default_rng(7))
    derived = irb140.with_payload(2.5)
    J = irb140.jacobian(q)
    expected = irb140.gravity(q) - J[:3].T @ (2.5 * irb140.gravity_vector)
    assert_close(derived.gravity(q), expected, DYNAMICS_RTOL, what="payload gravity")


def _irb_urdf_path():
    from irb140_fast.robot import DEFAULT_URDF

    return DEFAULT_URDF


# with_tool -------------------------------------------------------------------------------------

def _random_transform(rng) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = random_rotation(rng), rng.uniform(-0.2, 0.2, 3)
    return T


def test_with_tool_matches_a_pinocchio_frame(irb140, urdf_path, urdf_robots):
    rng = np.random.default_rng(707)
    for robot, text in [(irb140, None)] + urdf_robots:
        pref = PinReference(text if text else urdf_path, "tool0")
        T = _random_transform(rng)
        parent = pref.model.frames[pref.frame]
        joint_frame = [i for i, f in enumerate(pref.model.frames)
                       if f.parentJoint == robot.n and f.type == pin.FrameType.JOINT][0]
        fid = pref.model.addFrame(pin.Frame("probe", robot.n, joint_frame, pin.SE3(T),
                                            pin.FrameType.OP_FRAME))
        pref.data = pref.model.createData()
        pref.frame = fid
        assert parent.parentJoint == robot.n
        derived = robot.with_tool(T)
        np.testing.assert_array_equal(derived.tool_transform, T)
        q, qd, qdd, _ = _states(robot, rng, 20)
        for name in ("fk", "fk_all", "jacobian", "jdot_qdot"):
            args = (q, qd) if name == "jdot_qdot" else (q,)
            assert_close(getattr(derived, name)(*args), pref.evaluate(name, *args),
                         KINEMATICS_TOL, batch=True, what=f"{robot.name}: {name} with tool")
        np.testing.assert_array_equal(derived.inverse_dynamics(q, qd, qdd),
                                      robot.inverse_dynamics(q, qd, qdd))
        np.testing.assert_array_equal(derived.mass_matrix(q), robot.mass_matrix(q))


def test_with_tool_ik_solves_for_the_new_tool(irb140):
    rng = np.random.default_rng(808)
    derived = irb140.with_tool(_random_transform(rng))
    q = irb140.random_configuration(10, rng=rng)
    target = derived.fk(q)
    sol = derived.ik(target, seed=q)
    assert_close(derived.fk(sol), target, KINEMATICS_TOL, batch=True, what="fk(ik) new tool")


# Refused parameters ----------------------------------------------------------------------------

def _bad(robot, **kw):
    with pytest.raises(ValueError) as info:
        robot.with_parameters(**kw)
    return str(info.value)


def test_invalid_parameters_are_refused_naming_the_joint(irb140):
    good = irb140.inertial_parameters
    names = irb140.joint_names
    bad = good.copy()
    bad[2, 0] = -1.0
    msg = _bad(irb140, inertial=bad)
    assert names[2] in msg and "negative mass" in msg
    bad = good.copy()
    bad[4, 5] = np.nan
    assert "NaN" in _bad(irb140, inertial=bad)
    msg = _bad(irb140, inertial=good[:5])
    assert "(6, 10)" in msg and "(5, 10)" in msg
    bad = good.copy()  # principal moments violating the triangle inequality
    bad[3, 4:] = link_parameters(1.0, np.zeros(3), np.diag([1.0, 0.1, 0.1]))[4:]
    bad[3, :4] = [1.0, 0.0, 0.0, 0.0]
    msg = _bad(irb140, inertial=bad)
    assert names[3] in msg and "pseudo-inertia" in msg
    bad = good.copy()  # a first moment without mass
    bad[1, :4] = [0.0, 0.1, 0.0, 0.0]
    msg = _bad(irb140, inertial=bad)
    assert names[1] in msg and "pseudo-inertia" in msg
    fr = np.zeros((6, 3))
    fr[5, 1] = -0.1
    msg = _bad(irb140, friction=fr)
    assert names[5] in msg and "viscous" in msg
    assert "(6, 3)" in _bad(irb140, friction=np.zeros(6))


def test_invalid_tools_and_payloads_are_refused(irb140):
    for T, what in ((np.diag([2.0, 1.0, 1.0, 1.0]), "rotation"),
                    (np.diag([1.0, 1.0, -1.0, 1.0]), "rotation"),
                    (np.eye(3), "4x4"), (np.full((4, 4), np.nan), "NaN")):
        with pytest.raises(ValueError, match=what):
            irb140.with_tool(T)
    T = np.eye(4)
    T[3, 0] = 1.0
    with pytest.raises(ValueError, match="last row"):
        irb140.with_tool(T)
    with pytest.raises(ValueError, match="mass"):
        irb140.with_payload(-1.0)
    with pytest.raises(ValueError, match="com"):
        irb140.with_payload(1.0, com=(0.0, 0.0))
    with pytest.raises(ValueError, match="pseudo-inertia"):
        irb140.with_payload(1.0, inertia=np.diag([1.0, 0.1, 0.1]))
