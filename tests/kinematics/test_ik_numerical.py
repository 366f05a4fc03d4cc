"""The numerical IK in C (csrc/ik_numerical.c) on chains without a closed form: the Panda
(fingers locked), the Kinova j2s6s200 (forced numerical; its fingers are fixed joints in the
URDF), a prismatic DH arm (Stanford), a 5-joint DH arm with a prismatic joint,
the IRB 140 forced numerical, random URDF and DH chains. Poses are FK of random
configurations inside the limits (reachable by construction); every answer is checked
independently: FK(q) of the Python kernel against the target with the numpy pose error,
and q inside the limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from irb140_fast.codegen.ik_class import ik_class
from support.ik_robots import offset_wrist_chain
from support.panda import locked_panda_urdf
from support.random_robots import random_dh_doc, random_urdf, to_toml
from support.robot_data import robot_data_file

import irb140_fast as irb
from irb140_fast.description import load_urdf
from irb140_fast.kinematics import ik as ikm
from irb140_fast.kinematics.so3 import pose_error

DATA = Path(__file__).resolve().parents[1] / "data"
POSES = 2000
TOL = 1e-9  # m and rad: the success criterion of the issue
KINOVA = "robots/kinova_description/robots/kinova.urdf"
KINOVA_TOOL = "j2s6s200_end_effector"


def kinova_urdf() -> Path:
    """The Kinova Jaco 2 (j2s6s200: 6 DOF, spherical wrist) of example-robot-data."""
    return robot_data_file(KINOVA)


class _Robots(dict):
    """The robots by name, each compiled on first use (a test selected with -k compiles
    only its own)."""

    def __init__(self, tmp: Path) -> None:
        super().__init__()
        self.tmp = tmp

    def __missing__(self, name: str) -> irb.Robot:
        robot = self[name] = _build(name, self.tmp)
        return robot


def _build(name: str, tmp: Path) -> irb.Robot:
    rng = np.random.default_rng(14)
    fixed = {"panda": lambda: irb.Robot.from_urdf(locked_panda_urdf(tmp), tool="panda_hand"),
             "kinova": lambda: irb.Robot.from_urdf(kinova_urdf(), tool=KINOVA_TOOL),
             "stanford": lambda: irb.Robot.from_dh(DATA / "stanford_standard.toml"),
             "free_space5": lambda: irb.Robot.from_dh(DATA / "free_space_modified.toml"),
             "irb140": irb.IRB140}
    if name in fixed:
        return fixed[name]()
    texts = {}  # the random chains, drawn in one fixed order from one generator
    for n in (6, 7):
        texts[f"random_urdf{n}"] = random_urdf(rng, n, name=f"random_urdf{n}")
    texts["random_dh6"] = to_toml(random_dh_doc(rng, 6, "standard", prismatic=0.4,
                                                name="random_dh6"))
    path = tmp / (f"{name}.toml" if name == "random_dh6" else f"{name}.urdf")
    path.write_text(texts[name])
    return irb.Robot.from_dh(path) if name == "random_dh6" else irb.Robot.from_urdf(path)


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> dict[str, irb.Robot]:
    return _Robots(tmp_path_factory.mktemp("iknum"))


NAMES = ["panda", "kinova", "stanford", "free_space5", "irb140", "random_urdf6", "random_urdf7",
         "random_dh6"]


def _errors(robot: irb.Robot, T: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Independent residuals: Python FK and the numpy pose error (m, rad)."""
    F = robot.fk(q)
    e = np.array([pose_error(T[k], F[k]) for k in range(len(q))])
    return np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)


def _solved(robot: irb.Robot, T: np.ndarray, res: ikm.IKResult) -> np.ndarray:
    """Poses truly solved: FK(q) within TOL of T and q inside the limits."""
    ok = np.zeros(len(T), dtype=bool)
    rows = np.flatnonzero(np.isfinite(res.q).all(axis=1))
    ep, er = _errors(robot, T[rows], res.q[rows])
    lim = robot.joint_limits
    inside = np.all((res.q[rows] >= lim[:, 0]) & (res.q[rows] <= lim[:, 1]), axis=1)
    ok[rows] = (ep <= TOL) & (er <= TOL) & inside
    return ok


def _targets(robot: irb.Robot, seed: int, count: int = POSES) -> tuple[np.ndarray, np.ndarray]:
    q = robot.random_configuration(count, np.random.default_rng(seed))
    return q, robot.fk(q)


@pytest.mark.parametrize("name", NAMES)
def test_random_seeds(robots: dict, name: str) -> None:
    robot = robots[name]
    _, T = _targets(robot, 1)
    seeds = robot.random_configuration(POSES, np.random.default_rng(2))
    res = robot.ik_info(T, seed=seeds, method="numerical")
    assert res.method == "numerical"
    solved = _solved(robot, T, res)
    assert solved.mean() >= 0.995, res.summary()
    # the status never claims more than the independent check finds, nor hides a solution
    assert np.array_equal(solved, res.ok)
    ep, er = _errors(robot, T[res.ok], res.q[res.ok])
    assert np.allclose(ep, res.position_error[res.ok], atol=1e-12)
    assert np.allclose(er, res.rotation_error[res.ok], atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_near_seeds_in_ten_steps(robots: dict, name: str) -> None:
    robot = robots[name]
    q, T = _targets(robot, 3)
    lim = robot.joint_limits
    near = np.clip(q + np.random.default_rng(4).normal(0.0, 0.05, q.shape), lim[:, 0], lim[:, 1])
    res = robot.ik_info(T, seed=near, method="numerical")
    fast = _solved(robot, T, res) & (res.iterations <= 10)
    assert fast.mean() >= 0.99, (res.summary(), np.percentile(res.iterations, [50, 99]))


def test_auto_picks_the_method(robots: dict) -> None:
    panda, irb140 = robots["panda"], robots["irb140"]
    q, T = _targets(panda, 5, 3)
    assert panda.ik_info(T).method == "numerical"
    assert irb140.ik_info(irb140.fk(np.zeros(6))).method == "closed_form"
    assert _solved(panda, T, panda.ik_info(T)).all()
    with pytest.raises(ikm.IKUnavailableError, match="no closed-form IK"):
        panda.ik(T, method="closed_form")
    one = panda.ik(T[0], seed=q[0] + 0.01)
    assert one.shape == (7,)
    assert np.abs(panda.fk(one) - T[0]).max() < 1e-9


def test_irb140_numerical_finds_a_closed_form_solution(robots: dict) -> None:
    """Every numerical answer is one of the closed form's solutions (mod 2π)."""
    robot = robots["irb140"]
    q, T = _targets(robot, 6, 200)
    seeds = robot.random_configuration(200, np.random.default_rng(7))
    num = robot.ik(T, seed=seeds, method="numerical")
    every, counts = robot.ik(T, all=True)
    for k in range(len(T)):
        d = np.angle(np.exp(1j * (every[k, :counts[k]] - num[k])))
        assert np.abs(d).max(axis=1).min() < 1e-7


def test_kinova_closed_form_class_and_answers(robots: dict) -> None:
    """The j2s6s200 has a spherical wrist: the OPW class is chosen (not the UR one, nor
    none); its closed form solves random poses (FK to 1e-10, the generating configuration
    among the 8 branches away from singular ones), and the numerical answers from random
    seeds are among its solutions (mod 2π)."""
    robot = robots["kinova"]
    assert robot.n == 6 and robot.joint_names[0] == "j2s6s200_joint_1"
    assert ik_class(load_urdf(kinova_urdf(), tool=KINOVA_TOOL)) == "opw"
    assert ikm.has_closed_form(robot) and robot.ik_info(robot.fk(robot.random_configuration(
        1, np.random.default_rng(0)))[0]).method == "closed_form"
    q, T = _targets(robot, 20, 500)
    sols, status = ikm.solutions(robot, T)
    assert np.all((status & 3) != ikm.UNREACHABLE)
    F = robot.fk(sols.reshape(-1, 6)).reshape(len(T), 8, 4, 4)
    assert np.abs(F - T[:, None]).max() < 1e-10
    gap = np.abs(np.angle(np.exp(1j * (sols - q[:, None, :])))).max(axis=2).min(axis=1)
    regular = np.abs(np.sin(q[:, 4])) > 1e-3  # away from the wrist singularity
    assert np.all(gap[regular] < 1e-8)
    seeds = robot.random_configuration(len(T), np.random.default_rng(21))
    num = robot.ik(T, seed=seeds, method="numerical")
    d = np.abs(np.angle(np.exp(1j * (sols - num[:, None, :])))).max(axis=2).min(axis=1)
    assert np.all(d < 1e-7)


def test_batch_failures_keep_the_other_poses(robots: dict) -> None:
    robot = robots["panda"]
    q, T = _targets(robot, 8, 4)
    far = T.copy()
    far[1, :3, 3] = [3.0, 0.0, 0.5]  # beyond the Panda's reach (about 1.2 m)
    with pytest.raises(ikm.IKError, match=r"batch row 1\) unreachable.*1 of 4 poses") as err:
        robot.ik(far, seed=q)
    res = err.value.result
    assert list(err.value.status) == [ikm.CONVERGED, ikm.UNREACHABLE, ikm.CONVERGED,
                                      ikm.CONVERGED]
    assert np.isnan(err.value.q[1]).all()
    assert np.abs(robot.fk(err.value.q[[0, 2, 3]]) - T[[0, 2, 3]]).max() < 1e-9
    assert res.position_error[1] > 1.0
    got = robot.ik(far, seed=q, errors="nan")
    assert np.isnan(got[1]).all() and np.array_equal(got[[0, 2, 3]], err.value.q[[0, 2, 3]])
    # closed form: the same contract
    irb140 = robots["irb140"]
    Ti = irb140.fk(irb140.random_configuration(3, np.random.default_rng(9)))
    Ti[2, :3, 3] = [2.0, 0.0, 0.0]
    with pytest.raises(ikm.IKError) as err:
        irb140.ik(Ti)
    assert list(err.value.status) == [ikm.CONVERGED, ikm.CONVERGED, ikm.UNREACHABLE]
    assert np.isnan(irb140.ik(Ti, errors="nan")[2]).all()


def test_not_converged_reports_the_best_attempt(robots: dict) -> None:
    robot = robots["panda"]
    _, T = _targets(robot, 10, 20)
    seeds = robot.random_configuration(20, np.random.default_rng(11))
    tight = ikm.NumericalOptions(max_iterations=2, max_attempts=1)
    res = robot.ik_info(T, seed=seeds, options=tight)
    assert (res.status == ikm.NOT_CONVERGED).any()
    bad = ~res.ok
    assert np.isnan(res.q[bad]).all() and np.isfinite(res.best[bad]).all()
    ep, er = _errors(robot, T[bad], res.best[bad])
    assert np.allclose(ep, res.position_error[bad], atol=1e-12)
    assert np.allclose(er, res.rotation_error[bad], atol=1e-12)
    assert (res.iterations <= 2).all()


def test_posture_pulls_a_redundant_arm_towards_rest(robots: dict) -> None:
    robot = robots["panda"]
    q, T = _targets(robot, 12, 200)
    rest = np.mean(robot.joint_limits, axis=1)
    seeds = np.broadcast_to(rest, q.shape)
    off = robot.ik(T, seed=seeds, options=ikm.NumericalOptions(posture_gain=0.0), rest=rest)
    on = robot.ik(T, seed=seeds, options=ikm.NumericalOptions(posture_gain=0.5), rest=rest)
    assert _solved(robot, T, robot.ik_info(T, seed=seeds, rest=rest)).mean() >= 0.99
    d_off = np.linalg.norm(off - rest, axis=1)
    d_on = np.linalg.norm(on - rest, axis=1)
    assert np.median(d_on) < np.median(d_off)


def test_restarts_are_deterministic(robots: dict) -> None:
    robot = robots["random_urdf7"]
    _, T = _targets(robot, 13, 50)
    a = robot.ik_info(T, options=ikm.NumericalOptions(rng_seed=5))
    b = robot.ik_info(T, options=ikm.NumericalOptions(rng_seed=5))
    assert np.array_equal(a.best, b.best) and np.array_equal(a.iterations, b.iterations)
    one = robot.ik_info(T[17], options=ikm.NumericalOptions(rng_seed=5))  # pose 0 of a call
    again = robot.ik_info(T[17:18], options=ikm.NumericalOptions(rng_seed=5))
    assert np.array_equal(one.best, again.best)


def test_cartesian_path_on_the_panda(robots: dict) -> None:
    robot = robots["panda"]
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    start = robot.fk(q0)
    end = start.copy()
    end[:3, 3] += [0.1, 0.15, -0.1]
    path = irb.cartesian.CartesianPath.line(start, end)
    traj = irb.cartesian.joint_trajectory(robot, path, 1.0, rate=200.0, seed=q0)
    F = robot.fk(traj.q)
    assert np.abs(F - traj.path.poses).max() < 1e-9
    assert np.abs(traj.q[0] - q0).max() < 1e-6  # the seed's branch, not a restart's
    twist = np.einsum("kij,kj->ki", robot.jacobian(traj.q), traj.qd)
    assert np.abs(twist - traj.path.twist).max() < 1e-8


def test_irb140_path_numerical_follows_the_closed_form_branch(robots: dict) -> None:
    robot = robots["irb140"]
    seed = np.array([0.0, 0.4, -0.1, 0.0, 1.27, 0.0])
    sc = irb.sim.scenarios.task.task_line(robot, rate=100.0, seed=seed)
    path = sc.path
    closed = irb.cartesian.joint_trajectory(robot, path, 3.0, rate=100.0, seed=seed)
    num = irb.cartesian.joint_trajectory(robot, path, 3.0, rate=100.0, seed=seed,
                                         method="numerical")
    assert np.abs(num.q - closed.q).max() < 1e-8
    assert np.abs(num.qd - closed.qd).max() < 1e-6


def test_task_scenario_path_without_a_closed_form() -> None:
    """The task-line reference on a 6R arm outside both closed-form classes (the IRB 140
    with an offset wrist): numerical IK along the path, each sample seeded by the last."""
    robot = irb.Robot.from_chain(offset_wrist_chain())
    assert not ikm.has_closed_form(robot)
    line = irb.sim.scenarios.task.IRB140_LINE  # the IRB 140's own line, not a workspace path
    sc = irb.sim.scenarios.task.task_line(robot, rate=100.0, start=line[0], end=line[1])
    ref = sc.reference
    assert np.abs(robot.fk(ref.q) - ref.path.poses).max() < 1e-9
    # the IRB 140's closed-form branch along the whole path, moved a little by the 1 cm
    near = irb.sim.scenarios.task.task_line(irb.IRB140(), rate=100.0).reference
    assert np.abs(ref.q - near.q).max() < 0.1


def test_bad_input(robots: dict) -> None:
    robot = robots["panda"]
    T = robot.fk(np.zeros(7))
    with pytest.raises(ValueError, match="method: expected one of"):
        robot.ik(T, method="lm")
    with pytest.raises(ValueError, match="errors: expected 'raise' or 'nan'"):
        robot.ik(T, errors="ignore")
    with pytest.raises(ValueError, match="all=True enumerates the closed-form"):
        robot.ik(T, all=True)
    with pytest.raises(ValueError, match="rigid transform"):
        robot.ik(T * 2.0)
    with pytest.raises(ValueError, match="seed"):
        robot.ik(T, seed=np.zeros(6))
    with pytest.raises(ValueError, match="seed"):
        robot.ik(T, seed=[0, 0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="rest"):
        robot.ik(T, rest=np.zeros(3))
    with pytest.raises(ValueError, match="rest"):
        robot.ik(T, rest=np.full(7, np.inf))
    with pytest.raises(TypeError, match="options"):
        robot.ik(T, options={"max_iterations": 3})
    for bad in ({"tol_position": 0.0}, {"tol_rotation": np.nan}, {"max_iterations": 0},
                {"max_attempts": 1.5}, {"posture_gain": -1.0}, {"rng_seed": -1}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            ikm.NumericalOptions(**bad)
    assert robot.ik(np.empty((0, 4, 4))).shape == (0, 7)
