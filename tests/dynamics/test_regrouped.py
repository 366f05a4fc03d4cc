"""The dynamics kernels run on regrouped (base) inertial parameters: still Pinocchio's results.

The kernels read theta's derived block (irb140_fast.regroup: the non-base parameters exactly
0, the base ones carrying the grouped values), filled by the generated theta_derive. Checked
here against Pinocchio, which runs on the standard parameters: the IRB 140, the UR5 of
example-robot-data and random URDF chains (random axes and origins, prismatic and continuous
joints), to 1e-12 norm-wise relative; variants made by with_parameters / with_payload (which
refill the block); and the number of base parameters against the rank of Pinocchio's own
regressor.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import UR5_URDF, example_robot_urdf
from irb140_fast.codegen.lanes import LANE_KERNELS
from irb140_fast.codegen.spec import BY_NAME as KERNEL_SPECS
from support.pin_reference import PinReference
from support.random_robots import random_urdf
from support.tolerances import worst_relative_error

from irb140_fast.reframe import dynamics_chain, parameter_shift, slides
from irb140_fast.regroup import numeric_rnea, regrouping

RTOL = 1e-12
N_STATES = 200


def _states(robot, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    lim = np.clip(robot.joint_limits, -np.pi, np.pi)
    n = robot.n
    return {"q": rng.uniform(lim[:, 0], lim[:, 1], (N_STATES, n)),
            "qd": rng.normal(size=(N_STATES, n)), "qdd": rng.normal(size=(N_STATES, n)),
            "tau": rng.normal(size=(N_STATES, n))}


def _cases(robots, urdf_path):
    yield "irb140", robots.urdf_file(urdf_path, tool="tool0"), PinReference(urdf_path)
    ur5 = example_robot_urdf(UR5_URDF)
    yield "ur5", robots.urdf_file(ur5, tool="tool0"), PinReference(ur5)
    for seed in (3, 11):
        text = random_urdf(np.random.default_rng(seed), 6, name=f"regroup_{seed}")
        yield f"random_{seed}", robots.urdf_text(text, f"regroup_{seed}"), PinReference(text)


def _compare(robot, ref, s) -> dict:
    """Worst norm-wise relative error of rnea, M and FD against Pinocchio."""
    ours = {"rnea": robot.inverse_dynamics(s["q"], s["qd"], s["qdd"]),
            "mass_matrix": robot.mass_matrix(s["q"]),
            "forward_dynamics": robot.forward_dynamics(s["q"], s["qd"], s["tau"])}
    theirs = {"rnea": np.array([ref.rnea(*r) for r in zip(s["q"], s["qd"], s["qdd"])]),
              "mass_matrix": np.array([ref.mass_matrix(q) for q in s["q"]]),
              "forward_dynamics": np.array([ref.forward_dynamics(*r)
                                            for r in zip(s["q"], s["qd"], s["tau"])])}
    return {k: worst_relative_error(ours[k], theirs[k], batch=True) for k in ours}


def test_regrouped_kernels_match_pinocchio_to_1e12(robots, urdf_path):
    worst = {}
    for name, robot, ref in _cases(robots, urdf_path):
        errs = _compare(robot, ref, _states(robot, 7))
        worst[name] = errs
        assert max(errs.values()) <= RTOL, (name, errs)
    assert len(worst) == 4


def test_with_parameters_refills_the_derived_block(irb140, urdf_path):
    """Another inertia (a payload; scaled links): the kernels still agree with Pinocchio on
    a model built with the same standard parameters."""
    rng = np.random.default_rng(5)
    heavy = irb140.with_payload(3.0, com=(0.01, 0.02, 0.05))
    scaled = irb140.with_parameters(inertial=irb140.inertial_parameters
                                    * rng.uniform(0.5, 2.0, (6, 1)))
    assert not np.array_equal(heavy.theta[93:], irb140.theta[93:])
    for variant in (heavy, scaled):
        ref = PinReference(urdf_path)
        for i, p in enumerate(variant.inertial_parameters):
            ref.model.inertias[i + 1] = pin.Inertia.FromDynamicParameters(p)
        ref.data = ref.model.createData()
        errs = _compare(variant, ref, _states(variant, 9))
        assert max(errs.values()) <= RTOL, errs


@pytest.mark.parametrize("which", ["irb140", "ur5"])
def test_base_parameter_count_is_the_rank_of_pinocchios_regressor(which, irb140, robots,
                                                                  urdf_path):
    path = urdf_path if which == "irb140" else example_robot_urdf(UR5_URDF)
    robot = irb140 if which == "irb140" else robots.urdf_file(path, tool="tool0")
    ref = PinReference(path)
    rng = np.random.default_rng(1)
    rows = []
    for _ in range(60):  # gravity is a run-time input: vary its direction too
        ref.model.gravity.linear = rng.normal(size=3) * 10.0
        q = rng.uniform(-np.pi, np.pi, robot.n)
        Y = pin.computeJointTorqueRegressor(ref.model, ref.data, ref.q_pin(q),
                                            rng.normal(size=robot.n), rng.normal(size=robot.n))
        rows.append(np.array(Y)[:, :10 * robot.n])
    W = np.vstack(rows)
    rank = np.linalg.matrix_rank(W / np.maximum(np.linalg.norm(W, axis=0), 1e-300),
                                 tol=1e-9)
    rg = regrouping(robot.chain)
    assert rg.count == rank
    # the non-base entries of the derived block are exact zeros
    block = robot.theta[13 * robot.n + 15:]
    assert np.all(block[~rg.kept] == 0.0)


def test_generated_theta0_is_what_theta_derive_writes_bit_for_bit(irb140):
    """theta0's derived block (summed at generation time) and the C's theta_derive on the
    same inputs: one value, so the simulator's theta0 default and Robot.theta agree."""
    ffi, lib, p = irb140.c_library
    theta0 = np.frombuffer(ffi.buffer(getattr(lib, f"{p}_theta0")), dtype=np.float64).copy()
    again = theta0.copy()
    again[13 * irb140.n + 15:] = np.nan
    getattr(lib, f"{p}_theta_derive")(ffi.from_buffer("double[]", again))
    assert np.array_equal(again, theta0)
    assert np.array_equal(irb140.theta, theta0)


def test_derived_block_is_the_regrouping_of_the_standard_parameters(irb140):
    """The block equals T θ (numpy's matrix product, another summation order) to rounding,
    and the regrouped vector, in the dynamics frames, gives the regressor's torques (the
    regrouping is exact)."""
    rg = regrouping(irb140.chain)
    heavy = irb140.with_payload(2.0, com=(0.0, 0.01, 0.04))
    block = heavy.theta[13 * heavy.n + 15:]
    np.testing.assert_allclose(block, rg.T @ heavy.theta[:60], rtol=1e-15, atol=1e-15)
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-2, 2, (3, 50, 6))
    Y = heavy.regressor(q, qd, qdd)
    pi = heavy.parameter_vector()
    rigid = Y[:, :, :60] @ pi[:60]  # the regressor's inertial columns: rigid bodies only
    g = np.broadcast_to(heavy.theta[78:81], (50, 3))
    regrouped = numeric_rnea(rg.frames, block.reshape(6, 10), q, qd, qdd, g)
    np.testing.assert_allclose(regrouped, rigid, rtol=1e-11, atol=1e-11 * np.abs(rigid).max())


def test_dynamics_frames_slide_the_irb140_offsets_away(irb140, urdf_path):
    """The IRB 140's joint frames slid along their axes: joints 2-6 keep 3 non-zero offset
    components of the URDF's 8, and the shifted parameters in those frames give
    Pinocchio's torques on the URDF (the frames and the parallel-axis map are right)."""
    chain = irb140.chain
    lam = slides(chain)
    frames = dynamics_chain(chain, lam)
    before = sum(np.count_nonzero(j.translation) for j in chain.joints[1:])
    after = sum(np.count_nonzero(j.translation) for j in frames.joints[1:])
    assert (before, after) == (8, 3)
    assert regrouping(chain).frames == frames
    ref = PinReference(urdf_path)
    s = _states(irb140, 4)
    shifted = (parameter_shift(chain, lam) @ irb140.theta[:60]).reshape(6, 10)
    g = np.broadcast_to(irb140.theta[78:81], (N_STATES, 3))
    ours = numeric_rnea(frames, shifted, s["q"], s["qd"], s["qdd"], g)
    assert not np.any(irb140.theta[60:78])  # the URDF: no armature, no friction
    theirs = np.array([ref.rnea(*r) for r in zip(s["q"], s["qd"], s["qdd"])])
    assert worst_relative_error(ours, theirs, batch=True) <= RTOL


@pytest.mark.parametrize("kernel", sorted(LANE_KERNELS))
def test_lane_batches_are_bit_identical_on_a_derived_theta(irb140, kernel):
    """The lane (8-state SIMD) batch of a variant's theta (another derived block) gives,
    row for row, exactly what the single-state kernel gives."""
    ffi, lib, p = irb140.c_library
    heavy = irb140.with_payload(3.0, com=(0.01, 0.02, 0.05))
    spec = KERNEL_SPECS[kernel]
    rng = np.random.default_rng(11)
    rows = 37
    ins = [np.ascontiguousarray(rng.uniform(-3, 3, (rows, a.length(6, irb140.kernel_sizes))))
           for a in spec.inputs]
    sizes = [a.length(6, irb140.kernel_sizes) for a in spec.outputs]
    th = ffi.from_buffer("double[]", heavy.theta)
    batch = [np.full((rows, s), np.nan) for s in sizes]
    assert getattr(lib, f"{p}_{kernel}_batch")(
        rows, th, *[ffi.from_buffer("double[]", x) for x in [*ins, *batch]]) == 0
    for i in range(rows):
        one = [np.full(s, np.nan) for s in sizes]
        assert getattr(lib, f"{p}_{kernel}")(
            th, *[ffi.from_buffer("double[]", x) for x in [*(a[i] for a in ins), *one]]) == 0
        for b, o in zip(batch, one):
            assert np.array_equal(b[i], o), (kernel, i)
