"""Base parameters against the rank of stacked Pinocchio regressors, and the identity
Y_b (B π) = Y π for random π."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from irb140_fast.codegen.base_columns import independent_columns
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
        return load_urdf(DEFAULT_URDF) if name == "irb140" else load_dh(DATA / f"{name}.toml")


def compiled(name: str, irb140, robots):
    """The compiled robot ``name``: the packaged IRB 140, a DH file, or a random DH robot."""
    if name == "irb140":
        return irb140
    if name.startswith("random_"):
        n = int(name.split("_")[1])
        doc = random_dh_doc(np.random.default_rng(n), n, "modified", name=name)
        return robots.dh_text(to_toml(doc), name)
    return robots.dh_file(DATA / f"{name}.toml")


@pytest.fixture(scope="module", params=ROBOTS)
def case(request, irb140, robots):
    robot = compiled(request.param, irb140, robots)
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
    model = PinRegressorRobot(robot.chain).model
    assert base.count == stacked_pinocchio_rank(model, offsets, states)


def test_irb140_counts_against_pinocchio_urdf_model(irb140):
    """36 inertial base parameters of 60, 52 of 78 with armature and friction, measured on
    Pinocchio's own URDF model (not the adapter's)."""
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    data = model.createData()
    robot = irb140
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


def test_compiled_regressor_matches_the_pinocchio_adapter(case):
    """The compiled regressor (every column, friction included) against Pinocchio's."""
    _, robot, _ = case
    q, qd, qdd = random_states(robot, 10, np.random.default_rng(3))
    want = PinRegressorRobot(robot.chain).regressor(q, qd, qdd)
    np.testing.assert_allclose(robot.regressor(q, qd, qdd), want, rtol=0,
                               atol=1e-10 * np.abs(want).max())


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


def test_bad_arguments(robots):
    robot = robots.dh_file(DATA / "scara_modified.toml")
    with pytest.raises(ValueError, match="samples"):
        base_parameters(robot, samples=3)
    with pytest.raises(ValueError, match="tol"):
        base_parameters(robot, tol=2.0)


def test_base_regressor_is_the_generated_kernel(case):
    """``base.regressor`` is the generated ``regressor_base`` kernel (single and batch), equal
    to the numerical base regressor: the full C regressor's columns ``base.independent``."""
    _, robot, base = case
    assert base.kernel
    np.testing.assert_array_equal(base.independent, robot.base_columns)
    q, qd, qdd = random_states(robot, 20, np.random.default_rng(8))
    numerical = robot.regressor(q, qd, qdd)[..., base.independent]
    got = robot.regressor_base(q, qd, qdd)
    assert got.shape == (20, robot.n, base.count) == robot.regressor_base(q, qd, qdd).shape
    np.testing.assert_allclose(got, numerical, rtol=0, atol=1e-12 * np.abs(numerical).max())
    np.testing.assert_array_equal(robot.regressor_base(q[3], qd[3], qdd[3]), got[3])
    np.testing.assert_array_equal(base.regressor(q, qd, qdd), got)


def test_compiled_column_choice_matches_pinocchio_regressors(case):
    """The compiler chose the columns on its own numerical regressor; the same rule on
    stacked Pinocchio regressors (the independent oracle) picks the same columns."""
    _, robot, _ = case
    states = random_states(robot, 60, np.random.default_rng(9))
    w = PinRegressorRobot(robot.chain).regressor(*states)
    np.testing.assert_array_equal(independent_columns(w.reshape(-1, w.shape[-1])),
                                  robot.base_columns)


def test_base_regressor_times_beta_is_inverse_dynamics(case):
    """Y_b(q, qd, qdd) @ (B π) == inverse dynamics to 1e-10, for random valid parameters (each
    link scaled, random friction) carried at run time by the same compiled code (validation
    relaxed: some test descriptions' own links are not physically consistent)."""
    _, robot, base = case
    rng = np.random.default_rng(10)
    n = robot.n
    q, qd, qdd = random_states(robot, 30, rng)
    for _ in range(3):
        other = robot.with_parameters(
            inertial=robot.inertial_parameters * rng.uniform(0.5, 1.5, n)[:, None],
            friction=rng.uniform(0.0, 1.0, (n, 3)), validate=False)
        want = other.inverse_dynamics(q, qd, qdd)
        got = other.regressor_base(q, qd, qdd) @ base(other.parameter_vector())
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())
