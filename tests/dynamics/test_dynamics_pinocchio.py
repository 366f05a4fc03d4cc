"""The prebuilt IRB 140 against Pinocchio on the same URDF (the external oracle).

1000 random states within the joint limits (seeded); velocities, accelerations and torques
standard normal. Dynamics to relative 1e-9, kinematics to 1e-10 (rule in tolerances.py),
through one batch call per kernel and through single-state calls.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.figures import count
from support.oracles.newton_euler import from_chain
from support.pin_reference import PinReference
from support.tolerances import DYNAMICS_RTOL, KINEMATICS_TOL, assert_close

N_STATES = 1000

# kernel name -> (input names, tolerance)
KERNELS = {
    "inverse_dynamics": (("q", "qd", "qdd"), DYNAMICS_RTOL),
    "mass_matrix": (("q",), DYNAMICS_RTOL),
    "coriolis": (("q", "qd"), DYNAMICS_RTOL),
    "gravity": (("q",), DYNAMICS_RTOL),
    "nle": (("q", "qd"), DYNAMICS_RTOL),
    "forward_dynamics": (("q", "qd", "tau"), DYNAMICS_RTOL),
    "fk": (("q",), KINEMATICS_TOL),
    "fk_all": (("q",), KINEMATICS_TOL),
    "jacobian": (("q",), KINEMATICS_TOL),
    "jdot_qdot": (("q", "qd"), KINEMATICS_TOL),
}
PIN_NAME = {"inverse_dynamics": "rnea"}


@pytest.fixture(scope="module")
def states(irb140):
    rng = np.random.default_rng(20240601)
    n = irb140.n
    lim = irb140.joint_limits
    return {"q": rng.uniform(lim[:, 0], lim[:, 1], (N_STATES, n)),
            "qd": rng.normal(size=(N_STATES, n)), "qdd": rng.normal(size=(N_STATES, n)),
            "tau": rng.normal(size=(N_STATES, n))}


@pytest.fixture(scope="module")
def pin_ref(urdf_path):
    return PinReference(urdf_path, "tool0")


@pytest.fixture(scope="module")
def reference(pin_ref, states):
    """Pinocchio's value of every kernel at every state."""
    return {k: pin_ref.evaluate(PIN_NAME.get(k, k), *[states[a] for a in ins])
            for k, (ins, _) in KERNELS.items()}


def test_states_are_within_limits(irb140, states):
    count("random states compared", N_STATES)
    lim = irb140.joint_limits
    assert states["q"].shape == (N_STATES, 6)
    assert np.all(states["q"] >= lim[:, 0]) and np.all(states["q"] <= lim[:, 1])


@pytest.mark.parametrize("kernel", list(KERNELS))
def test_batch_matches_pinocchio(irb140, states, reference, kernel):
    ins, tol = KERNELS[kernel]
    got = getattr(irb140, kernel)(*[states[a] for a in ins])
    assert_close(got, reference[kernel], tol, batch=True, what=f"{kernel} (batch)")


@pytest.mark.parametrize("kernel", list(KERNELS))
def test_single_state_matches_pinocchio(irb140, states, reference, kernel):
    ins, tol = KERNELS[kernel]
    f = getattr(irb140, kernel)
    got = np.array([f(*row) for row in zip(*[states[a] for a in ins], strict=True)])
    assert_close(got, reference[kernel], tol, batch=True, what=f"{kernel} (single)")


def test_coriolis_times_qd_matches_pinocchio(irb140, states, reference, pin_ref):
    """C qd against Pinocchio's nle − g, and our C against its computeCoriolisMatrix · qd."""
    cqd = np.einsum("kij,kj->ki", irb140.coriolis(states["q"], states["qd"]), states["qd"])
    assert_close(cqd, reference["nle"] - reference["gravity"], DYNAMICS_RTOL, batch=True,
                 what="C qd vs pin nle - g")
    pin_cqd = np.einsum("kij,kj->ki", reference["coriolis"], states["qd"])
    assert_close(cqd, pin_cqd, DYNAMICS_RTOL, batch=True, what="C qd vs pin C qd")


def test_mass_matrix_times_qdd_closes_inverse_dynamics(states, reference):
    """Pinocchio's own M qdd + nle = rnea: guards the reference (upper-triangle fill)."""
    mq = np.einsum("kij,kj->ki", reference["mass_matrix"], states["qdd"])
    assert_close(mq + reference["nle"], reference["inverse_dynamics"], 1e-12, batch=True,
                 what="pin consistency")


def test_oracle_matches_pinocchio(irb140, states, reference):
    """The NumPy oracle used for the DH and random robots, validated on the IRB 140."""
    oracle = from_chain(irb140.chain)
    for k in range(0, N_STATES, 20):
        q, qd, qdd, tau = (states[a][k] for a in ("q", "qd", "qdd", "tau"))
        checks = {
            "inverse_dynamics": (oracle.rnea(q, qd, qdd), DYNAMICS_RTOL),
            "mass_matrix": (oracle.mass_matrix(q), DYNAMICS_RTOL),
            "coriolis": (oracle.coriolis(q, qd), DYNAMICS_RTOL),
            "gravity": (oracle.gravity_torques(q), DYNAMICS_RTOL),
            "forward_dynamics": (oracle.forward_dynamics(q, qd, tau), DYNAMICS_RTOL),
            "fk": (oracle.fk(q), KINEMATICS_TOL),
            "fk_all": (oracle.fk_all(q), KINEMATICS_TOL),
            "jacobian": (oracle.jacobian(q), KINEMATICS_TOL),
            "jdot_qdot": (oracle.jdot_qdot(q, qd), KINEMATICS_TOL),
        }
        for name, (value, tol) in checks.items():
            assert_close(value, reference[name][k], tol, what=f"oracle {name} state {k}")
