"""Closed-form IK of UR-type arms (axes 2, 3, 4 parallel): UR3, UR5, UR10 of
example-robot-data, tool ``tool0``.

Oracles: forward kinematics (FK(IK(T)) = T), the configuration that generated each pose,
the brute-force multi-start reference of test_ik_reference.py (solution counts and
statuses), turn bookkeeping recomputed here from the URDF limits, and the generated C called
with another tool in the run-time vector theta.
"""

from __future__ import annotations

import numpy as np
import pytest
from irb140_fast.codegen.ik_class import ik_class, ik_class_reason, ur_geometry
from support.ik_robots import irb140_chain, offset_wrist_chain
from support.ur_robots import UR_NAMES, ur_urdf
from test_ik_reference import check_against_reference

import irb140_fast as irb
from irb140_fast import ik as ikm
from irb140_fast.description import load_urdf
from irb140_fast.kinematics.differential import min_singular_value

TWO_PI = 2 * np.pi


def wrap(x: np.ndarray) -> np.ndarray:
    return np.remainder(x + np.pi, TWO_PI) - np.pi


@pytest.fixture(scope="module")
def urs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, irb.Robot]:
    """Compile the three robots into the session's fresh kernel cache (tests/conftest.py:
    the UR5 is the ``ur5`` fixture's, compiled once), from a directory outside it (see
    test_ik_robots.py's fixture for why)."""
    cwd = tmp_path_factory.mktemp("cwd")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(cwd)
        return {n: irb.Robot.from_urdf(ur_urdf(n), tool="tool0") for n in UR_NAMES}


def test_class_detection() -> None:
    for name in UR_NAMES:
        chain = load_urdf(ur_urdf(name), tool="tool0")
        assert ik_class(chain) == "ur" and ik_class_reason(chain) is None
    assert ik_class(irb140_chain()) == "opw"
    why = ik_class_reason(offset_wrist_chain())
    assert "no spherical wrist" in why and "axes 2, 3, 4 are not parallel" in why
    g = ur_geometry(load_urdf(ur_urdf("ur5"), tool="tool0"))
    # UR5 DH: d1 = 89.159 mm, a2 = 425 mm, a3 = 392.25 mm, d4 + (shoulder/elbow y) = 109.15 mm
    assert g.l2 == pytest.approx(0.425, abs=1e-12) and g.l3 == pytest.approx(0.39225, abs=1e-12)
    assert g.d == pytest.approx(0.10915, abs=1e-12) and g.o1[2] == pytest.approx(0.089159)


@pytest.mark.parametrize("name", UR_NAMES)
def test_round_trip_100k_poses(urs: dict, name: str) -> None:
    robot = urs[name]
    rng = np.random.default_rng(1400 + len(name))
    lim = robot.joint_limits
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(100_000, 6))
    T = robot.fk(q)
    sols, status = ikm.solutions(robot, T)  # one batch call
    kind = status & 3
    assert np.all(np.isin(kind, [ikm.VALID, ikm.UNREACHABLE, ikm.JOINT_LIMITS]))
    assert np.all(np.isnan(sols[kind == ikm.UNREACHABLE]))
    solved = kind != ikm.UNREACHABLE
    err = np.abs(robot.fk(sols[solved]) - np.repeat(T[:, None], 8, axis=1)[solved])
    assert err.max() < 1e-10
    regular = min_singular_value(robot, q) > 1e-3
    assert regular.mean() > 0.9
    gap = np.nan_to_num(np.abs(wrap(sols - q[:, None, :])).max(axis=2), nan=np.inf)
    assert np.all(gap.min(axis=1)[regular] < 1e-8)
    v = sols[kind == ikm.VALID]
    assert np.all((v >= lim[:, 0]) & (v <= lim[:, 1]))
    # Seeded with the generating q, the nearest solution is q itself (turns included).
    near = robot.ik(T[:2000], seed=q[:2000])
    assert np.abs(near - q[:2000])[regular[:2000]].max() < 1e-8


@pytest.mark.parametrize("name", UR_NAMES)
def test_counts_and_statuses_match_brute_force(urs: dict, name: str) -> None:
    robot = urs[name]
    rng = np.random.default_rng(77)
    qs = list(rng.uniform(-np.pi, np.pi, size=(3, 6)))
    qs.append(np.array([0.3, -0.2, 0.05, 0.4, 0.6, 0.1]))  # nearly stretched arm
    counts = {check_against_reference(robot, robot.fk(q), rng) for q in qs}
    assert 8 in counts


def test_unreachable_pose(urs: dict) -> None:
    robot = urs["ur5"]
    T = robot.fk(np.array([0.3, -0.4, 0.5, 0.3, 0.7, 0.2]))
    T[:3, 3] *= 3.0
    _, status = ikm.solutions(robot, T)
    assert np.all(status == ikm.UNREACHABLE)
    assert ikm.reach_excess(robot, T) > 0.1
    with pytest.raises(ikm.IKError, match="out of reach"):
        robot.ik(T)
    inside = robot.fk(np.array([0.3, -0.4, 0.5, 0.3, 0.7, 0.2]))
    assert ikm.reach_excess(robot, inside) == 0.0


@pytest.mark.parametrize("name", UR_NAMES)
def test_wrist_singularity_keeps_the_seed_q6(urs: dict, name: str) -> None:
    robot = urs[name]
    q = np.array([0.2, -0.9, 1.1, 0.5, 0.0, 0.3])  # q5 = 0: axis 6 parallel to axes 2-4
    T = robot.fk(q)
    seed = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.3])
    sols, status = ikm.solutions(robot, T, seed)
    singular = (status & ikm.WRIST_SINGULAR) != 0
    assert singular.any()
    assert np.allclose(sols[singular][:, 5], 1.3)
    got = robot.ik(T, seed=seed)
    assert got[5] == pytest.approx(1.3, abs=1e-12)
    assert np.abs(robot.fk(got) - T).max() < 1e-10
    assert np.abs(robot.fk(robot.ik(T, seed=seed, all=True)) - T).max() < 1e-10


def test_all_lists_every_solution_and_turn(urs: dict) -> None:
    robot = urs["ur10"]
    lim = robot.joint_limits
    q = np.array([0.4, -1.3, 1.5, 0.5, 0.9, -2.5])
    T = robot.fk(q)
    sols, status = ikm.solutions(robot, T)
    expected = 0
    for s in sols[(status & 3) == ikm.VALID]:
        turns = [[x for x in s[j] + TWO_PI * np.arange(-3, 4)
                  if lim[j, 0] - 1e-12 <= x <= lim[j, 1] + 1e-12] for j in range(6)]
        expected += int(np.prod([len(t) for t in turns]))
    every = robot.ik(T, seed=q, all=True)
    assert every.shape == (expected, 6) and expected >= 8 * 32
    assert np.abs(robot.fk(every) - T).max() < 1e-10
    assert np.all((every >= lim[:, 0]) & (every <= lim[:, 1]))
    assert len({tuple(np.round(s, 9)) for s in every}) == expected
    d = ((every - q) ** 2).sum(axis=1)
    assert np.all(np.diff(d) >= -1e-12) and d[0] < 1e-16  # ties: sums in another order
    assert np.array_equal(every[0], robot.ik(T, seed=q))
    poses = robot.fk(np.stack([q, q * 0.5]))
    padded, counts = robot.ik(poses, seed=q, all=True)
    assert padded.shape == (2, counts.max(), 6)
    for k in range(2):
        assert np.array_equal(padded[k, :counts[k]], robot.ik(poses[k], seed=q, all=True))
        assert np.isnan(padded[k, counts[k]:]).all()


def test_the_tool_is_a_run_time_input(urs: dict) -> None:
    """The generated C reads the tool from theta: another tool, same compiled code."""
    robot = urs["ur5"]
    ffi, lib, prefix = robot.c_library
    n = robot.n
    q = np.array([0.3, -1.1, 1.2, -0.4, 0.8, 0.6])
    c = robot.chain
    tool = np.eye(4)
    tool[:3, :3], tool[:3, 3] = np.asarray(c.tool_rotation), np.asarray(c.tool_translation)
    flange = robot.fk(q) @ np.linalg.inv(tool)
    other = np.eye(4)
    other[:3, :3] = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    other[:3, 3] = [0.02, -0.05, 0.13]
    theta = np.zeros(13 * n + 15)
    theta[13 * n + 3:13 * n + 12] = other[:3, :3].ravel()
    theta[13 * n + 12:] = other[:3, 3]
    pose = np.ascontiguousarray(flange @ other)
    sols, status = np.empty(48), np.empty(8, dtype=np.intc)
    rc = getattr(lib, f"{prefix}_ik")(ffi.from_buffer("double[]", theta),
                                       ffi.from_buffer("double[]", pose), ffi.NULL,
                                       ffi.from_buffer("double[]", sols),
                                       ffi.from_buffer("int[]", status))
    assert rc == 0
    sols = sols.reshape(8, 6)
    assert np.abs(wrap(sols - q)).max(axis=1).min() < 1e-9
    ok = (status & 3) != ikm.UNREACHABLE
    assert np.abs(robot.fk(sols[ok]) @ np.linalg.inv(tool) @ other - pose).max() < 1e-10


def test_track_keeps_branch_and_turns_along_a_path(urs: dict) -> None:
    robot = urs["ur3"]
    s = np.linspace(0.0, 1.0, 400)[:, None]
    q0 = np.array([-4.0, -1.0, 1.2, -5.0, 1.0, 4.5])  # beyond ±π on four joints
    q = q0 + s * np.array([1.5, 0.6, -0.5, 1.0, -0.8, 1.5])  # inside the limits
    got, branch = ikm.track(robot, robot.fk(q), seed=q0)
    assert np.abs(got - q).max() < 1e-8
    assert len(set(branch.tolist())) == 1


def test_emitted_ur_ik_is_deterministic_and_class_exclusive() -> None:
    from irb140_fast.codegen import ik_opw, ik_ur

    chain = load_urdf(ur_urdf("ur5"), tool="tool0")
    first, second = ik_ur.emit_ik(chain, "ur5"), ik_ur.emit_ik(chain, "ur5")
    assert first == second and first[2]["total"] > 0
    assert ik_opw.emit_ik(chain, "ur5") is None
    assert ik_ur.emit_ik(irb140_chain(), "irb140") is None
