"""Shared, costly fixtures of the identification tests: the compiled IRB 140's base
parameters and one optimised excitation. Imported by the test modules that use them, not a
conftest.py: tests/cli's `from conftest import ...` must find tests/conftest.py."""

from __future__ import annotations

import pytest

from irb140_fast.identify import base_parameters, excitation


@pytest.fixture(scope="session")
def irb140_base(irb140):
    return base_parameters(irb140)


@pytest.fixture(scope="session")
def exciting(irb140, irb140_base):
    """A short, lightly optimised excitation (5 s, 4 harmonics)."""
    return excitation(irb140, harmonics=4, base_frequency=0.2, samples=60, maxiter=10,
                      base=irb140_base)
