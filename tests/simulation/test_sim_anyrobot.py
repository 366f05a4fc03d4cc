"""Scenarios on arms other than the IRB 140: run them or refuse them naming the requirement;
``simulate`` on a Cartesian path; runtime errors in the user's terms (issue 10, items 3, 7, 8).
"""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.conventions import paper_to_abb
from irb140_fast.errors import ScenarioRefusedError
from irb140_fast.sim.scenarios import PAPER_STUDY, build, requirements, run_scenario
from irb140_fast.sim.trajectory import PAPER_GOAL, PAPER_REST, PAPER_START

JOINT_SCENARIOS = [n for n in PAPER_STUDY if not n.startswith("task-")]

# Two massless links on continuous joints: M ≡ 0, and no range to place a posture in.
MASSLESS_URDF = """<robot name="massless_planar">
  <link name="base"/><link name="upper"/><link name="lower"/>
  <joint name="shoulder" type="continuous">
    <parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="upper"/><child link="lower"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def massless(robots):
    return robots.urdf_text(MASSLESS_URDF, "massless_planar", tool="lower")


def _fractions(robot, q):
    lim = robot.joint_limits
    return (q - lim[:, 0]) / (lim[:, 1] - lim[:, 0])


# The IRB 140 keeps the paper's set-up exactly -------------------------------------------------

@pytest.mark.parametrize("name", PAPER_STUDY)
def test_every_paper_scenario_meets_its_requirements_on_the_irb140(name):
    assert requirements(name) == []


def test_the_irb140_keeps_the_papers_postures_exactly(irb140):
    sc, _ = build("open-loop-zero-torque", irb140)
    assert np.array_equal(sc.cases[0].trajectory(0.0), paper_to_abb(PAPER_REST))
    sc, _ = build("tracking-pid-vs-flat", irb140)
    ref = irb.paper_trajectory("abb")
    t = np.linspace(0.0, 5.0, 11)
    assert np.array_equal(sc.cases[0].trajectory(t), ref(t))


# Another arm: the same fractions of its joint ranges --------------------------------------------

def test_postures_go_to_the_irb140_fractions_of_the_ur5_ranges(irb140, ur5):
    for name, q_paper, t in (("open-loop-zero-torque", PAPER_REST, 0.0),
                             ("tracking-pid-vs-flat", PAPER_START, 0.0),
                             ("tracking-pid-vs-flat", PAPER_GOAL, 5.0)):
        sc, _ = build(name, ur5)
        want = _fractions(irb140, paper_to_abb(q_paper))
        np.testing.assert_allclose(_fractions(ur5, sc.cases[0].trajectory(t)), want,
                                   rtol=0, atol=1e-12)


def test_a_seventh_joint_goes_mid_range_and_the_paper_scenarios_run_on_the_panda(panda):
    sc, _ = build("tracking-pid-vs-flat", panda)
    q0 = sc.cases[0].trajectory(0.0)
    assert q0.shape == (7,)
    assert _fractions(panda, q0)[6] == pytest.approx(0.5, abs=1e-12)
    res = run_scenario("tracking-pid-vs-flat", case="flat, continuous control", robot=panda)
    assert res.ok and res.max_abs_error_rad < 1e-8  # exact model: round-off only


@pytest.mark.parametrize("name", JOINT_SCENARIOS)
def test_every_case_starts_and_stays_inside_the_ur5_limits(ur5, name):
    sc, _ = build(name, ur5)
    lim = ur5.joint_limits
    for case in sc.cases:
        t = np.linspace(case.trajectory.t_start, case.trajectory.t_end, 101)
        q = np.vstack([case.trajectory(t), case.defaults.get("q0", case.trajectory(0.0))])
        assert np.all((q >= lim[:, 0]) & (q <= lim[:, 1])), case.label


# Refusals name the requirement that fails ------------------------------------------------------

def test_a_rest_posture_outside_the_limits_is_refused_naming_the_joint(robots):
    """The Kinova report: a posture outside the limits used to run and report "ok" rad off."""
    from support.paths import DATA

    puma = robots.dh_file(DATA / "puma560_standard.toml")
    rest = np.zeros(6)
    rest[2] = puma.joint_limits[2, 1] + 0.5
    with pytest.raises(ScenarioRefusedError) as info:
        run_scenario("open-loop-gravity-comp", robot=puma, rest=rest)
    msg = str(info.value)
    assert f"robot {puma.name!r}" in msg and "start inside the joint limits" in msg
    assert f"joint {puma.joint_names[2]} starts at {rest[2]:.4g} rad" in msg
    assert info.value.unmet == requirements("open-loop-gravity-comp", puma, rest=rest)
    # by default the rest posture is placed inside its ranges and the scenario runs
    assert requirements("open-loop-gravity-comp", puma) == []


def test_a_target_whose_reference_leaves_the_limits_is_refused(ur5):
    goal = ur5.joint_limits[:, 1] - 0.1
    goal[1] = ur5.joint_limits[1, 1] + 1.0
    unmet = requirements("tracking-pid-vs-flat", ur5, goal=goal)
    assert unmet and all("a reference inside the joint limits" in u for u in unmet)
    assert f"joint {ur5.joint_names[1]} reaches" in unmet[0]


def test_a_robot_without_joint_ranges_is_refused_not_blamed_on_a_trajectory(massless):
    """n ≠ 6 used to be "the paper's trajectory has 6 joints", a trajectory never passed."""
    for name in JOINT_SCENARIOS:
        unmet = requirements(name, massless)
        assert any("finite joint ranges" in u for u in unmet), (name, unmet)
        assert not any("trajectory has 6 joints" in u for u in unmet)
    with pytest.raises(ScenarioRefusedError, match="6 joints: the task-space controller needs a "
                       r"square Jacobian \(6 joints\), robot 'massless_planar' has 2"):
        run_scenario("task-line", robot=massless)


def test_the_task_scenarios_refuse_a_7_joint_arm(panda):
    for name in ("task-line", "task-arc"):
        assert requirements(name, panda) == [
            "6 joints: the task-space controller needs a square Jacobian (6 joints), robot "
            "'panda' has 7"]


def test_a_wrong_sized_explicit_posture_is_a_requirement_message(ur5):
    (msg,) = requirements("setpoint-pd-vs-flat", ur5, rest=np.zeros(4))
    assert msg == "rest posture: expected 6 finite joint positions (rad) for robot 'ur5', " \
                  "got shape (4,)"


# Task space on the UR5: a path from its workspace ---------------------------------------------

@pytest.mark.parametrize("name", ["task-line", "task-arc"])
def test_the_ur5_tracks_a_path_derived_from_its_workspace(ur5, name):
    sc, _ = build(name, ur5)
    case = next(c for c in sc.cases if c.label == "task-space flat, continuous")
    task = case.controller.task
    T0 = task.sample(0.0).poses[0]
    q0 = case.trajectory(0.0)
    np.testing.assert_allclose(ur5.fk(q0), T0, atol=1e-10)  # the reference starts on it
    cond = np.linalg.cond(ur5.jacobian(case.trajectory(np.linspace(0, task.duration, 50))))
    assert np.max(cond) < 1e3  # far from singular along the way
    res = case.run()
    tool = irb.sim.tool_errors(ur5, task, res.t, res.q).summary()
    assert res.ok and res.notes["tool"] == tool
    assert tool["max_position_error_mm"] < 1e-6 and tool["max_orientation_error_mrad"] < 1e-6


# simulate on a Cartesian path ------------------------------------------------------------------

@pytest.mark.parametrize("label", ["task-space flat, continuous", "task-space flat, 1 kHz ZOH"])
def test_simulate_on_the_path_equals_the_task_scenario_run(irb140, label):
    sc, _ = build("task-line", irb140)
    case = next(c for c in sc.cases if c.label == label)
    want = case.run()
    task, ctrl = case.controller.task, case.controller
    mine = irb.simulate(irb140, task, irb.sim.task_flat_feedback(kp=ctrl.k0, kd=ctrl.k1),
                        q0=case.trajectory(0.0), **{k: v for k, v in case.defaults.items()})
    also = irb.simulate(irb140, task.path, irb.sim.task_flat_feedback(kp=ctrl.k0, kd=ctrl.k1),
                        duration=task.duration, q0=case.trajectory(0.0), **case.defaults)
    for got in (mine, also):
        assert got.status == want.status == "ok"
        for key in ("t", "q", "qd", "qdd", "tau"):
            assert np.array_equal(getattr(got, key), getattr(want, key)), key
        assert got.loop == want.loop
    expected = irb.sim.tool_errors(irb140, task, want.t, want.q).summary()
    assert mine.notes["tool"] == expected


def test_simulate_on_a_path_starts_at_the_ik_of_its_start_by_default(irb140):
    sc, _ = build("task-arc", irb140)
    task = next(c.controller.task for c in sc.cases if c.controller.kind == "task")
    res = irb.simulate(irb140, task, irb.sim.task_flat_feedback())
    np.testing.assert_allclose(irb140.fk(res.q[0]), task.sample(0.0).poses[0], atol=1e-10)
    assert res.ok and res.notes["tool"]["max_position_error_mm"] < 1e-6


def test_simulate_on_a_path_refuses_what_does_not_fit(irb140):
    sc, _ = build("task-line", irb140)
    task = next(c.controller.task for c in sc.cases if c.controller.kind == "task")
    with pytest.raises(TypeError, match="tracked by the task-space controller"):
        irb.simulate(irb140, task, irb.sim.flat_feedback())
    with pytest.raises(ValueError, match="duration: a CartesianPath needs the time"):
        irb.simulate(irb140, task.path, irb.sim.task_flat_feedback())
    with pytest.raises(ValueError, match="has no tool path: pass the Cartesian path"):
        irb.simulate(irb140, irb.paper_trajectory(), irb.sim.task_flat_feedback())
    other = irb.sim.TaskReference(task.path, 2.0 * task.duration)
    with pytest.raises(ValueError, match="tracks its own task reference"):
        irb.simulate(irb140, task, irb.sim.task_flat_feedback(other))


# Runtime errors name the robot and the method ---------------------------------------------------

def test_a_massless_robot_error_names_robot_method_and_links(massless):
    with pytest.raises(FloatingPointError) as info:
        massless.forward_dynamics(np.zeros(2), np.zeros(2), np.ones(2))
    msg = str(info.value)
    assert msg.startswith("robot 'massless_planar' forward_dynamics: result is not finite")
    assert "the mass matrix is singular" in msg
    for j in range(2):
        assert massless.chain.joints[j].link in msg and massless.chain.joints[j].name in msg
    assert massless.prefix not in msg  # no C symbol
    with pytest.raises(FloatingPointError, match=r"forward_dynamics: result is not finite at "
                                                 r"batch row 0"):
        massless.forward_dynamics(np.zeros((2, 2)), np.zeros((2, 2)), np.ones((2, 2)))


def test_a_7_joint_arm_gets_a_panel_per_joint(panda):
    from irb140_fast.sim.scenarios import scenario_report
    from irb140_fast.study.plots import angles_figure, errors_figure

    report = scenario_report("open-loop-gravity-comp", robot=panda, duration=0.2)
    for draw in (angles_figure, errors_figure):
        fig = draw(report)
        names = sorted(t.get_text() for ax in fig.axes for t in ax.texts
                       if t.get_text().startswith("joint "))
        assert names == [f"joint {j}" for j in range(1, 8)], names
        assert len(fig.axes) == 7
