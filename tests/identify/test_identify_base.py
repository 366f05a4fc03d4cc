"""Base parameters against the rank of stacked Pinocchio regressors, and the identity
Y_b (B π) = Y π for random π."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from support.pin_regressor import PinRegressorRobot
from support.random_robots import random_dh_doc, to_toml

from irb140_fast import ModelWarning
from irb140_fast.description import load_dh, load_urdf
from irb140_fast.identify import base_parameters
from irb140_fast.identify.parameters import random_states
from irb140_fast.robot import DEFAULT_URDF

DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "data"
ROBOTS = ["irb140", "puma560_standard", "scara_modified", "free_space_modified",
          "random_3", "random_5"]


def chain_of(name: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        if name == "irb140":
            return load_urdf(DEFAULT_URDF)
        if name.startswith("random_"):
            n = int(name.split("_")[1])
            doc = random_dh_doc(np.random.default_rng(n), n, "modified", name=name)
            return load_dh(to_toml(doc))
        return load_dh(DATA / f"{name}.toml")


@pytest.fixture(scope="module", params=ROBOTS)
def case(request):
    robot = PinRegressorRobot(chain_of(request.param))
    return request.param, robot, base_parameters(robot)


def stacked_pinocchio_rank(model: pin.Model, offsets: np.ndarray, states) -> int:
    """Rank (SVD, relative tolerance) of Pinocchio's regressor plus friction columns."""
    data = model.createData()
    rows = [np.hstack([pin.computeJointTorqueRegressor(model, data, q + offsets, qd, qdd),
                       np.diag(qdd), np.diag(qd), np.diag(np.sign(qd))])
            for q, qd, qdd in zip(*states, strict=True)]
    w = np.vstack(rows)
    s = np.linalg.svd(w, compute_uv=False)
    return int(np.linalg.matrix_rank(w, tol=1e-9 * s[0]))


def test_count_equals_rank_of_stacked_pinocchio_regressors(case):
    name, robot, base = case
    states = random_states(robot, 150, np.random.default_rng(99))  # not base's states
    offsets = np.array([j.offset for j in robot.chain.joints])
    assert base.count == stacked_pinocchio_rank(robot.model, offsets, states)


def test_irb140_counts_against_pinocchio_urdf_model():
    """36 inertial base parameters of 60, 52 of 78 with armature and friction, measured on
    Pinocchio's own URDF model (not the adapter's)."""
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    data = model.createData()
    robot = PinRegressorRobot(chain_of("irb140"))
    q, qd, qdd = random_states(robot, 150, np.random.default_rng(5))
    w = np.vstack([pin.computeJointTorqueRegressor(model, data, *s)
                   for s in zip(q, qd, qdd, strict=True)])
    s = np.linalg.svd(w, compute_uv=False)
    assert np.linalg.matrix_rank(w, tol=1e-9 * s[0]) == 36
    assert base_parameters(robot).count == 52
    assert stacked_pinocchio_rank(model, np.zeros(6), (q, qd, qdd)) == 52


def test_adapter_matches_pinocchio_urdf_regressor():
    """The adapter (a Pinocchio model built from our chain) has the URDF model's columns."""
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    data = model.createData()
    robot = PinRegressorRobot(chain_of("irb140"))
    for q, qd, qdd in zip(*random_states(robot, 5, np.random.default_rng(2)), strict=True):
        ref = pin.computeJointTorqueRegressor(model, data, q, qd, qdd)
        np.testing.assert_allclose(robot.regressor(q, qd, qdd)[:, :60], ref, rtol=0,
                                   atol=1e-10 * np.abs(ref).max())


def test_adapter_matches_compiled_robot(irb140):
    robot = PinRegressorRobot(irb140.chain)
    q, qd, qdd = random_states(robot, 10, np.random.default_rng(3))
    want = irb140.inverse_dynamics(q, qd, qdd)
    got = np.einsum("kij,j->ki", robot.regressor(q, qd, qdd), robot.parameter_vector())
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())


def test_base_regressor_identity_for_random_parameters(case):
    _, robot, base = case
    rng = np.random.default_rng(7)
    q, qd, qdd = random_states(robot, 20, rng)
    y = robot.regressor(q, qd, qdd)
    yb = base.regressor(q, qd, qdd)
    assert yb.shape == (20, robot.n, base.count)
    for _ in range(5):
        pi = rng.normal(size=13 * robot.n)
        want = y @ pi
        np.testing.assert_allclose(yb @ base(pi), want, rtol=0,
                                   atol=1e-10 * np.abs(want).max())


def test_matrix_shape_and_independent_columns(case):
    _, robot, base = case
    assert base.matrix.shape == (base.count, 13 * robot.n)
    np.testing.assert_array_equal(base.matrix[:, base.independent], np.eye(base.count))


TERM = re.compile(r"\s*([+-]?)\s*(?:([0-9.e+-]+)\*)?([A-Za-z]+_\d+)")


def test_printed_names_evaluate_to_the_base_parameters(case):
    """Parse every printed relation back and evaluate it: it is B π (to printing precision)."""
    _, robot, base = case
    pi = np.random.default_rng(11).normal(size=13 * robot.n)
    value = dict(zip(base.standard_names, pi, strict=True))
    for k, text in enumerate(base.names):
        head, rhs = text.split(" = ")
        assert head == f"beta_{k + 1}"
        total, pos = 0.0, 0
        rhs = rhs.replace(" - ", " -").replace(" + ", " +")
        for m in TERM.finditer(rhs):
            sign = -1.0 if m.group(1) == "-" else 1.0
            total += sign * float(m.group(2) or 1.0) * value[m.group(3)]
            pos = m.end()
        assert pos == len(rhs), f"unparsed tail in {text!r}"
        assert total == pytest.approx(base(pi)[k], rel=1e-5, abs=1e-6 * np.abs(pi).max())


def test_bad_arguments():
    robot = PinRegressorRobot(chain_of("scara_modified"))
    with pytest.raises(ValueError, match="samples"):
        base_parameters(robot, samples=3)
    with pytest.raises(ValueError, match="tol"):
        base_parameters(robot, tol=2.0)
