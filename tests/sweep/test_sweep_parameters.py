"""How one run's values change the nominal set-up, against the run-time parameter API's
contract (``with_parameters`` / ``with_payload`` / ``inertial_parameters`` /
``friction_parameters``), on a stand-in robot that records what it was asked."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

import irb140_fast as irb
from irb140_fast.sweep.parameters import Setup, apply

ROOT = Path(__file__).resolve().parents[2]


class FakeRobot:
    n = 6

    def __init__(self, inertial=None, friction=None, payload=0.0, parent=None):
        self.inertial_parameters = (np.arange(60.0).reshape(6, 10) + 1 if inertial is None
                                    else inertial)
        self.friction_parameters = (np.arange(18.0).reshape(6, 3) + 1 if friction is None
                                    else friction)
        self.payload, self.parent = payload, parent

    def with_parameters(self, inertial=None, friction=None):
        return FakeRobot(self.inertial_parameters if inertial is None else inertial,
                         self.friction_parameters if friction is None else friction,
                         self.payload, self)

    def with_payload(self, mass, com=(0.0, 0.0, 0.0), inertia=None):
        return FakeRobot(self.inertial_parameters, self.friction_parameters,
                         self.payload + mass, self)


def setup():
    traj = irb.paper_trajectory()
    return Setup(FakeRobot(), traj, irb.sim.flat_feedback(), {"control": "zoh"}, "x")


def test_nothing_varied_is_the_nominal_setup():
    s = setup()
    plant, traj, ctrl, opts = apply(s, {})
    assert plant is s.robot and ctrl is s.controller and opts == {"control": "zoh"}


def test_plant_scale_links_friction_then_payload():
    s = setup()
    plant, _, ctrl, _ = apply(s, {"mass_scale": 1.1, "mass_scale_j3": 0.5, "viscous": 2.0,
                                  "payload_mass": 3.0})
    expected = s.robot.inertial_parameters * 1.1
    expected[2] *= 0.5
    np.testing.assert_array_equal(plant.inertial_parameters, expected)
    f = s.robot.friction_parameters.copy()
    f[:, 1] = 2.0
    np.testing.assert_array_equal(plant.friction_parameters, f)
    assert plant.payload == 3.0 and plant.parent.payload == 0.0  # payload last, not scaled
    assert ctrl.model is s.robot  # the controller keeps the nominal model
    np.testing.assert_array_equal(s.robot.inertial_parameters,
                                  np.arange(60.0).reshape(6, 10) + 1)  # nominal untouched


def test_zero_payload_is_the_robot_itself():
    s = setup()
    plant, _, ctrl, _ = apply(s, {"payload_mass": 0.0})
    assert plant is s.robot and ctrl.model is None


def test_model_mismatch_leaves_the_plant():
    s = setup()
    plant, _, ctrl, _ = apply(s, {"model_mass_scale": 0.9, "model_coulomb": 1.5, "k1": 50.0})
    assert plant is s.robot and ctrl.k1 == 50.0 and ctrl.k0 == s.controller.k0
    np.testing.assert_array_equal(ctrl.model.inertial_parameters,
                                  s.robot.inertial_parameters * 0.9)
    assert np.all(ctrl.model.friction_parameters[:, 2] == 1.5)


def test_options_offsets_and_seed():
    s = setup()
    _, traj, _, opts = apply(s, {"q0_offset": 0.01, "q0_offset_j2": 0.02, "qd0_offset_j6": -1.0,
                                 "noise_seed": 7, "dt": 5e-4, "integrator": "euler"})
    q, qd = traj.evaluate(traj.t_start)[:2]
    np.testing.assert_array_equal(opts["q0"], q + [0.01, 0.03, 0.01, 0.01, 0.01, 0.01])
    np.testing.assert_array_equal(opts["qd0"], qd + [0, 0, 0, 0, 0, -1.0])
    assert (opts["seed"], opts["dt"], opts["integrator"]) == (7, 5e-4, "euler")


def test_readme_toml_example_is_a_valid_sweep(tmp_path):
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```toml\n(runs = .*?)```", text, re.S).group(1)
    path = tmp_path / "readme.toml"
    path.write_text(block)
    sweep = irb.sweep.Sweep.from_toml(path)
    assert sweep.runs == 1000 and "payload_mass" in sweep.vary
