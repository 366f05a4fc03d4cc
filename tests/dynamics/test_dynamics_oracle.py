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
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from support.figures import count
from support.oracle_checks import compare_with_oracle
from support.oracles.newton_euler import from_chain, from_dh
from support.paths import DATA
from support.pin_reference import PinReference
from support.random_robots import random_dh_doc, random_urdf, to_toml
from support.tolerances import DYNAMICS_RTOL, KINEMATICS_TOL, assert_close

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
    count("random robots checked against the oracle")


@settings(max_examples=EXTENDED or 2, **ROBOT_SETTINGS)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 3))
def test_random_urdf_robot_matches_oracle_and_pinocchio(robots, seed, n):
    rng = np.random.default_rng(seed)
    text = random_urdf(rng, n, name=f"rurdf{seed}")
    robot = robots.urdf_text(text, f"rurdf_{seed}_{n}")
    assert robot.n == n
    oracle = from_chain(robot.chain)
    compare_with_oracle(robot, oracle, rng, frames_oracle=oracle, pin=PinReference(text))
    count("random robots checked against the oracle")


DEGENERATE_URDF = """<?xml version="1.0"?>
<robot name="massless_tip">
  <link name="base"/>
  <link name="upper"><inertial><origin xyz="0.1 0.02 0.3" rpy="0.3 0 0"/><mass value="3.0"/>
    <inertia ixx="0.05" ixy="0.001" ixz="0" iyy="0.04" iyz="0" izz="0.03"/></inertial></link>
  <link name="tip"/>
  <link name="tool0"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="wrist" type="revolute"><parent link="upper"/><child link="tip"/>
    <origin xyz="0.3 0 0.1" rpy="0 0.4 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/>
  </joint>
  <joint name="flange" type="fixed"><parent link="tip"/><child link="tool0"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/></joint>
</robot>
"""


def test_joint_moving_no_mass_compiles_and_reports_singular_dynamics(robots):
    """A massless last link (common in URDFs) makes M singular: the kernels still compile,
    everything but forward dynamics matches Pinocchio, and forward dynamics raises."""
    robot = robots.urdf_text(DEGENERATE_URDF, "massless_tip")
    pin = PinReference(DEGENERATE_URDF)
    rng = np.random.default_rng(3)
    q, qd, qdd = robot.random_configuration(20, rng), rng.normal(size=(20, 2)), \
        rng.normal(size=(20, 2))
    m = robot.mass_matrix(q)
    assert np.all(m[:, 1, :] == 0) and np.all(m[:, :, 1] == 0)
    assert_close(m, pin.evaluate("mass_matrix", q), DYNAMICS_RTOL, batch=True, what="M")
    assert_close(robot.inverse_dynamics(q, qd, qdd), pin.evaluate("rnea", q, qd, qdd),
                 DYNAMICS_RTOL, batch=True, what="ID")
    assert_close(robot.fk(q), pin.evaluate("fk", q), KINEMATICS_TOL, batch=True, what="fk")
    with pytest.raises(FloatingPointError, match="mass matrix is singular"):
        robot.forward_dynamics(q[0], qd[0], qdd[0])
    with pytest.raises(FloatingPointError, match="at batch row 0"):
        robot.forward_dynamics(q, qd, qdd)
