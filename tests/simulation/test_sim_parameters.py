"""The simulator's plant and controller each run on their own model vector theta.

A payload plant or a mismatched controller model is a Robot derived with with_payload /
with_parameters (same compiled code, another theta). The references are independent of that
path: Pinocchio with the payload's inertia added to its last body, and the recorded torques
and accelerations of the run recomputed from the Robot methods of the right model.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from support.tolerances import DYNAMICS_RTOL, assert_close

import irb140_fast as irb
from irb140_fast.robot import DEFAULT_URDF
from irb140_fast.sim import flat_feedback, scaled_inertia, with_payload

PAYLOAD_KG = 3.0
OFFSET = np.array([0.01, -0.02, 0.05])


@pytest.fixture(scope="module")
def payload_plant(robot):
    return with_payload(robot, PAYLOAD_KG, OFFSET)


@pytest.fixture(scope="module")
def pin_payload(robot):
    """Pinocchio's IRB 140 with the point mass added to the last body at the tool frame."""
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    tool = model.frames[model.getFrameId("tool0")]
    point = pin.Inertia(PAYLOAD_KG, OFFSET, np.zeros((3, 3)))
    model.inertias[robot.n] = model.inertias[robot.n] + tool.placement.act(point)
    return model, model.createData()


def test_variants_share_the_compiled_module(robot, payload_plant):
    scaled = scaled_inertia(robot, 1.2)
    assert payload_plant._lib is robot._lib and scaled._lib is robot._lib
    assert payload_plant.model_table == robot.model_table
    np.testing.assert_array_equal(scaled.inertial_parameters, robot.inertial_parameters * 1.2)
    with pytest.raises(ValueError, match="mass_kg"):
        with_payload(robot, 0.0)
    with pytest.raises(ValueError, match="factor"):
        scaled_inertia(robot, -1.0)


def test_plant_runs_on_its_own_theta(robot, paper, payload_plant, pin_payload):
    """Nominal controller on the payload plant: the recorded plant acceleration is
    Pinocchio's ABA of the payload model, the torque the nominal model's flat law."""
    model, data = pin_payload
    res = irb.simulate(payload_plant, paper, flat_feedback(model=robot), dt=1e-3, duration=0.5,
                       saturate=False)
    assert res.ok
    k0, k1 = 40.0, 400.0
    for i in range(0, res.t.size, 61):
        qdd_pin = pin.aba(model, data, res.q[i], res.qd[i], res.tau[i])
        assert_close(res.qdd[i], qdd_pin, DYNAMICS_RTOL, what=f"plant qdd at sample {i}")
        q, qd, qdd, _ = paper.evaluate(res.t[i])
        v = qdd - k1 * (res.qd[i] - qd) - k0 * (res.q[i] - q)
        assert_close(res.tau[i], robot.inverse_dynamics(res.q[i], res.qd[i], v),
                     DYNAMICS_RTOL, what=f"nominal controller torque at sample {i}")
    # the mismatch is seen: tracking is worse than on the exact model
    exact = irb.simulate(payload_plant, paper, flat_feedback(), dt=1e-3, duration=0.5,
                         saturate=False)
    assert np.abs(exact.q - exact.q_ref).max() < 1e-8 < np.abs(res.q - res.q_ref).max()


def test_controller_runs_on_its_own_theta(robot, paper, payload_plant):
    """The payload-aware controller on the nominal plant: its torque is the payload model's
    flat law."""
    res = irb.simulate(robot, paper, flat_feedback(model=payload_plant), dt=1e-3,
                       duration=0.3, saturate=False)
    q, qd, qdd, _ = paper.evaluate(res.t[-1])
    v = qdd - 400.0 * (res.qd[-1] - qd) - 40.0 * (res.q[-1] - q)
    assert_close(res.tau[-1], payload_plant.inverse_dynamics(res.q[-1], res.qd[-1], v),
                 DYNAMICS_RTOL, what="payload controller torque")
    assert_close(res.qdd[-1], robot.forward_dynamics(res.q[-1], res.qd[-1], res.tau[-1]),
                 DYNAMICS_RTOL, what="nominal plant qdd")


def test_stepper_plant_is_the_derived_robot(robot, payload_plant, pin_payload):
    model, data = pin_payload
    st = irb.Stepper(payload_plant, dt=1e-3, q0=np.full(6, 0.2), saturate=False)
    tau = np.array([5.0, -20.0, 3.0, 0.5, 0.2, 0.1])
    q0, qd0 = st.q.copy(), st.qd.copy()
    st.step(tau)
    # one RK4 step of Pinocchio's ABA with the same constant torque
    h = 1e-3

    def f(x):
        return np.concatenate([x[6:], pin.aba(model, data, x[:6], x[6:], tau)])
    x = np.concatenate([q0, qd0])
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(np.concatenate([st.q, st.qd]), x, rtol=0, atol=1e-12)


def test_model_mismatch_scenario_compiles_nothing(robot, monkeypatch):
    from irb140_fast import _cache
    from irb140_fast.sim.scenarios import build

    def refuse(*_):
        raise AssertionError("a scenario compiled a robot")
    monkeypatch.setattr(_cache, "_build", refuse)
    scenario, _ = build("tracking-model-mismatch", robot)
    plants = {id(case.robot) for case in scenario.cases}
    assert len(plants) == 1
    plant = scenario.cases[0].robot
    assert plant._lib is robot._lib
    np.testing.assert_allclose(plant.inertial_parameters[-1, 0],
                               robot.inertial_parameters[-1, 0] + 1.0)
