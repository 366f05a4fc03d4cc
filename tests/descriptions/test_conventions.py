"""The paper's Table 1 (modified DH, packaged TOML) against the URDF, through the conversion.

paper_to_abb / abb_to_paper are derived in irb140_fast/conventions.py; here the derivation is
redone numerically and the consequence checked: the Table 1 flange (frame 6) coincides with
the URDF's tool0 for every configuration to 1e-12, their orientations differ by one constant
rotation (PAPER_FLANGE_TO_TOOL0), the Jacobians agree column by column up to the joint signs,
and the URDF's inertias moved into the Table 1 frames give the same dynamics (S tau).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from support.figures import count
from support.oracles.newton_euler import from_chain, from_dh
from support.random_robots import inertia6
from support.tolerances import DYNAMICS_RTOL, assert_close

import irb140_fast as irb
from irb140_fast.conventions import (
    PAPER_FLANGE_TO_TOOL0,
    PAPER_JOINT_SIGNS,
    PAPER_ZERO_IN_PAPER,
)
from irb140_fast.robot import DATA as PACKAGE_DATA

PAPER_TOML = PACKAGE_DATA / "irb140_paper_dh.toml"
N_CONFIGS = 1000
S = np.diag(PAPER_JOINT_SIGNS)


@pytest.fixture(scope="module")
def paper(robots):
    return robots.dh_file(PAPER_TOML)


@pytest.fixture(scope="module")
def paper_oracle():
    return from_dh(tomllib.loads(PAPER_TOML.read_text()))


@pytest.fixture(scope="module")
def q_paper(paper):
    return paper.random_configuration(N_CONFIGS, np.random.default_rng(140))


def test_paper_table_is_table_1(paper):
    doc = tomllib.loads(PAPER_TOML.read_text())
    assert doc["convention"] == "modified"
    rows = [(r["alpha"], r["a"], r["d"]) for r in doc["link"]]
    h = np.pi / 2
    assert rows == [(0.0, 0.0, 0.352), (h, 0.070, 0.0), (0.0, 0.360, 0.0),
                    (h, 0.0, 0.380), (-h, 0.0, 0.0), (h, 0.0, 0.065)]
    assert all(r["offset"] == 0.0 and r["joint"] == "revolute" for r in doc["link"])
    assert paper.n == 6


def test_paper_limits_are_abb_limits_mapped(paper, irb140):
    mapped = np.sort(irb.abb_to_paper(irb140.joint_limits.T), axis=0).T
    np.testing.assert_allclose(paper.joint_limits, mapped, atol=1e-8)


def test_derivation_signs_and_zero(paper_oracle, irb140):
    """Redo the derivation: at ABB's zero pose the flanges coincide, and the joint axes in
    base coordinates are parallel (+1) or antiparallel (−1)."""
    urdf = from_chain(irb140.chain)
    q_abb0 = np.zeros(6)
    np.testing.assert_allclose(paper_oracle.fk(PAPER_ZERO_IN_PAPER)[:3, 3],
                               urdf.fk(q_abb0)[:3, 3], atol=1e-15)
    axes_paper = paper_oracle.jacobian(PAPER_ZERO_IN_PAPER)[3:]
    axes_abb = urdf.jacobian(q_abb0)[3:]
    cosines = np.einsum("ij,ij->j", axes_paper, axes_abb)
    np.testing.assert_allclose(np.abs(cosines), 1.0, atol=1e-12)
    np.testing.assert_array_equal(np.sign(cosines), PAPER_JOINT_SIGNS)
    np.testing.assert_allclose(irb.paper_to_abb(PAPER_ZERO_IN_PAPER), q_abb0, atol=0)


def test_flange_positions_agree(paper, paper_oracle, irb140, q_paper):
    """Compiled Table 1 and the DH oracle against the URDF, 1000 configurations, 1e-12 m."""
    q_abb = irb.paper_to_abb(q_paper)
    tool0 = irb140.fk(q_abb)
    frame6 = paper.fk(q_paper)
    assert np.abs(frame6[:, :3, 3] - tool0[:, :3, 3]).max() <= 1e-12
    oracle6 = np.array([paper_oracle.fk(q) for q in q_paper[:200]])
    assert np.abs(oracle6[:, :3, 3] - tool0[:200, :3, 3]).max() <= 1e-12
    count("random states compared", N_CONFIGS)


def test_flange_rotation_is_constant(paper, irb140, q_paper):
    """R6ᵀ R_tool0 is one constant rotation over all configurations (to 1e-12): a half
    turn about the flange normal, up to the URDF's 11-digit pi/2 (4.9e-12)."""
    r6 = paper.fk(q_paper)[:, :3, :3]
    r_tool0 = irb140.fk(irb.paper_to_abb(q_paper))[:, :3, :3]
    relative = np.einsum("kji,kjl->kil", r6, r_tool0)
    reference = relative[0]
    assert np.abs(relative - reference).max() <= 1e-12
    np.testing.assert_allclose(reference, PAPER_FLANGE_TO_TOOL0[:3, :3], atol=1e-11)
    composed = paper.fk(q_paper) @ PAPER_FLANGE_TO_TOOL0
    assert np.abs(composed - irb140.fk(irb.paper_to_abb(q_paper))).max() <= 1e-11


def test_jacobians_agree_up_to_joint_signs(paper, irb140, q_paper):
    """Same flange origin, same body: J_paper(q) = J_abb(paper_to_abb(q)) S."""
    j_paper = paper.jacobian(q_paper)
    j_abb = irb140.jacobian(irb.paper_to_abb(q_paper))
    assert np.abs(j_paper - j_abb @ S).max() <= 1e-12


def test_round_trips_and_shapes(q_paper):
    back = irb.abb_to_paper(irb.paper_to_abb(q_paper))
    assert back.shape == q_paper.shape
    assert np.abs(back - q_paper).max() <= 1e-15
    q = irb.paper_to_abb(q_paper[0])
    assert q.shape == (6,)
    np.testing.assert_allclose(q, [q_paper[0, 0], np.pi / 2 - q_paper[0, 1], -q_paper[0, 2],
                                   q_paper[0, 3], -q_paper[0, 4], q_paper[0, 5]], atol=0)


def test_paper_poses_map_into_abb_limits(irb140):
    """The paper's rest pose and trajectory end points are reachable in ABB's angles."""
    lim = irb140.joint_limits
    for qp in ([0, 0, 0, 0, 0, 0], [0, 0, np.pi / 2, 0, -np.pi / 2, 0],
               [-np.pi / 2, 0, np.pi / 2, -np.pi, np.pi / 3, np.pi]):
        q = irb.paper_to_abb(qp)
        assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1]), (qp, q)


def test_paper_wrist_centre_formula(paper_oracle, q_paper):
    """The paper's printed wrist-centre position (Section 2.1) matches Table 1's frame 4."""
    d1, a1, a2, d4 = 0.352, 0.070, 0.360, 0.380
    for q in q_paper[:100]:
        c1, s1, c2, s2 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
        c23, s23 = np.cos(q[1] + q[2]), np.sin(q[1] + q[2])
        printed = [c1 * s23 * d4 + c1 * c2 * a2 + c1 * a1, s1 * s23 * d4 + s1 * c2 * a2 + s1 * a1,
                   -c23 * d4 + s2 * a2 + d1]
        np.testing.assert_allclose(paper_oracle.fk_all(q)[3][:3, 3], printed, atol=1e-15)


def test_kinematic_table_has_no_dynamics(paper):
    q = np.zeros(6)
    assert np.all(paper.mass_matrix(q) == 0) and np.all(paper.gravity(q) == 0)
    with pytest.raises(FloatingPointError, match="not finite"):
        paper.forward_dynamics(q, q, q)


def test_urdf_inertias_in_table_1_frames_give_the_same_dynamics(irb140, q_paper):
    """Move every URDF link's inertia into its Table 1 frame: the DH oracle's dynamics in
    paper angles then equal the URDF's, tau_paper = S tau_abb (same power tau·qd)."""
    doc = tomllib.loads(PAPER_TOML.read_text())
    dh_frames = from_dh(doc)
    urdf = from_chain(irb140.chain)
    qp0 = q_paper[0]
    link_dh, link_urdf = dh_frames.fk_all(qp0), urdf.fk_all(irb.paper_to_abb(qp0))
    for row, t_dh, t_u, j in zip(doc["link"], link_dh, link_urdf, irb140.chain.joints,
                                 strict=False):
        x = np.linalg.solve(t_dh, t_u)           # URDF link frame in the DH link frame
        row["mass"] = j.mass
        row["com"] = (x[:3, :3] @ np.array(j.com) + x[:3, 3]).tolist()
        row["inertia"] = inertia6(x[:3, :3] @ np.array(j.inertia) @ x[:3, :3].T)
    oracle = from_dh(doc)
    rng = np.random.default_rng(6)
    for qp in q_paper[:50]:
        qd, qdd = rng.normal(size=6), rng.normal(size=6)
        qa = irb.paper_to_abb(qp)
        assert_close(oracle.rnea(qp, qd, qdd),
                     S @ irb140.inverse_dynamics(qa, S @ qd, S @ qdd), DYNAMICS_RTOL,
                     what="ID")
        assert_close(oracle.mass_matrix(qp), S @ irb140.mass_matrix(qa) @ S, DYNAMICS_RTOL,
                     what="M")
        assert_close(oracle.gravity_torques(qp), S @ irb140.gravity(qa), DYNAMICS_RTOL,
                     what="G")
