"""DH robots in both conventions and random URDF robots against the independent oracle.

DH robots are checked against the oracle built straight from the TOML table (its own DH
products, not the package's parser); URDF robots against the oracle on their Chain and
against Pinocchio on the same file (an independent URDF parser). Random robots come from
hypothesis (seeded, fixed examples by default; ``IRB140_FAST_RANDOM_ROBOTS=K`` runs K fresh
random robots of each kind).
"""

from __future__ import annotations

import os
import tomllib

import numpy as np
import pytest
from conftest import DATA
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from oracle_checks import compare_with_oracle
from oracles.newton_euler import from_chain, from_dh
from pin_reference import PinReference
from random_robots import random_dh_doc, random_urdf, to_toml

EXTENDED = int(os.environ.get("IRB140_FAST_RANDOM_ROBOTS", "0"))
# No shrinking: every example compiles a robot (seconds); a failure reports its seed as is.
ROBOT_SETTINGS = dict(deadline=None, database=None, derandomize=not EXTENDED,
                      phases=[Phase.explicit, Phase.generate],
                      suppress_health_check=[HealthCheck.too_slow])
DH_FILES = ["puma560_standard.toml", "scara_modified.toml", "free_space_modified.toml"]


@pytest.mark.parametrize("filename", DH_FILES)
def test_dh_file_matches_oracle(robots, filename):
    path = DATA / filename
    robot = robots.dh_file(path)
    oracle = from_dh(tomllib.loads(path.read_text()))
    compare_with_oracle(robot, oracle, np.random.default_rng(7), frames_oracle=from_chain(
        robot.chain))


@settings(max_examples=EXTENDED or 4, **ROBOT_SETTINGS)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 5),
       convention=st.sampled_from(["standard", "modified"]), friction=st.booleans())
def test_random_dh_robot_matches_oracle(robots, seed, n, convention, friction):
    rng = np.random.default_rng(seed)
    doc = random_dh_doc(rng, n, convention, friction=friction, name=f"rdh{seed}")
    robot = robots.dh_text(to_toml(doc), f"rdh_{seed}_{n}_{convention}")
    assert robot.n == n
    compare_with_oracle(robot, from_dh(doc), rng, frames_oracle=from_chain(robot.chain))


@settings(max_examples=EXTENDED or 2, **ROBOT_SETTINGS)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 3))
def test_random_urdf_robot_matches_oracle_and_pinocchio(robots, seed, n):
    rng = np.random.default_rng(seed)
    text = random_urdf(rng, n, name=f"rurdf{seed}")
    robot = robots.urdf_text(text, f"rurdf_{seed}_{n}")
    assert robot.n == n
    oracle = from_chain(robot.chain)
    compare_with_oracle(robot, oracle, rng, frames_oracle=oracle, pin=PinReference(text))
