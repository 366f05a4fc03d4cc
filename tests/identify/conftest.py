"""Shared, costly fixtures of the identification tests: the adapter robot and one
optimised excitation."""

from __future__ import annotations

import pytest
from support.pin_regressor import PinRegressorRobot

from irb140_fast.description import load_urdf
from irb140_fast.identify import base_parameters, excitation
from irb140_fast.robot import DEFAULT_URDF


@pytest.fixture(scope="session")
def pin_irb140():
    """The IRB 140 with a Pinocchio regressor (until Robot.regressor lands)."""
    return PinRegressorRobot(load_urdf(DEFAULT_URDF))


@pytest.fixture(scope="session")
def pin_irb140_base(pin_irb140):
    return base_parameters(pin_irb140)


@pytest.fixture(scope="session")
def exciting(pin_irb140, pin_irb140_base):
    """A short, lightly optimised excitation (5 s, 4 harmonics)."""
    return excitation(pin_irb140, harmonics=4, base_frequency=0.2, samples=60, maxiter=10,
                      base=pin_irb140_base)
