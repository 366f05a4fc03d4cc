"""The robustness study of ``paper --all`` (study/robustness.py): its sweep is flat vs PID + G
on an unknown payload and a mis-scaled model, its rows are those ``irb.simulate`` gives on
``robot.with_payload`` / ``with_parameters``, its tables count every run once."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

import irb140_fast as irb

pytest.importorskip("pandas")
pytest.importorskip("matplotlib")
from irb140_fast.study import robustness  # noqa: E402  (after the skips: needs pandas)

RUNS = 8


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness")
    return out, robustness.run_robustness(out, runs=RUNS, workers=2)


def test_sweep_declares_payload_mass_error_and_both_controllers():
    sweep = robustness.robustness_sweep()
    assert sweep.runs == 1000
    assert sweep.vary["payload_mass"].describe() == {"uniform": [0.0, 6.0]}
    assert sweep.vary["model_mass_scale"].describe() == {"uniform": [0.9, 1.1]}
    assert sweep.vary["case"].describe() == {"grid": list(robustness.CASES)}


def test_rows_are_simulate_on_the_payload_and_scaled_model(robot):
    table = irb.sweep.run(robustness.robustness_sweep(runs=4), workers=2)
    scenario, options = irb.sim.scenarios.build(robustness.SCENARIO, **robustness.OPTIONS)
    assert options == {"newton_tol": robustness.NEWTON_TOL}
    cases = {c.label: c for c in scenario.cases}
    assert list(table["case"]) == [robustness.CASES[i % 2] for i in range(4)]
    for row in table.itertuples():
        case = cases[row.case]
        model = robot.with_parameters(inertial=robot.inertial_parameters
                                      * row.model_mass_scale)
        ctrl = dataclasses.replace(case.controller, model=model)
        res = irb.simulate(robot.with_payload(row.payload_mass), case.trajectory, ctrl,
                           **case.defaults, **options)
        assert row.status == res.status == "ok"
        assert row.max_error_rad == res.max_abs_error_rad
        assert row.peak_torque_nm == res.max_abs_torque_nm


def test_the_pid_case_is_the_paper_case_at_the_stated_step():
    """Only the step differs from the paper study's case (and its label says so); the
    paper study itself keeps 1 ms."""
    scenario, options = irb.sim.scenarios.build(robustness.SCENARIO, **robustness.OPTIONS)
    sweep_cases = {c.label: c for c in scenario.cases}
    paper_cases = {c.label: c for c in irb.sim.scenarios.build(robustness.SCENARIO)[0].cases}
    coarse, fine = sweep_cases[robustness.CASES[1]], paper_cases[robustness.REFERENCE_CASE]
    assert robustness.CASES[1] == "PID + G, paper gains, SDIRK3 20 ms"
    assert coarse.defaults == {"integrator": "sdirk3", "dt": robustness.STIFF_STEP}
    assert fine.defaults == {"integrator": "sdirk3", "dt": 1e-3}
    assert coarse.controller == fine.controller and coarse.trajectory is not None
    assert options == {"newton_tol": 1e-9}  # the flat runs (RK4) ignore it
    assert robustness.CASES[0] in paper_cases  # the flat case is the paper study's own
    assert not any("20 ms" in label for label in paper_cases)


def test_pid_max_error_at_the_sweep_step_agrees_with_1ms(robot):
    """The sweep's PID + G rows (first runs of the real sweep: its draws) against the same
    run at the paper study's 1 ms step, within the stated MAX_ERROR_RTOL."""
    table = irb.sweep.run(robustness.robustness_sweep(runs=12), workers=2)
    case = {c.label: c for c in irb.sim.scenarios.build(robustness.SCENARIO)[0].cases}[
        robustness.REFERENCE_CASE]
    pid = table[table["case"] == robustness.CASES[1]]
    assert len(pid) == 6
    for row in pid.itertuples():
        model = robot.with_parameters(inertial=robot.inertial_parameters
                                      * row.model_mass_scale)
        ctrl = dataclasses.replace(case.controller, model=model)
        fine = irb.simulate(robot.with_payload(row.payload_mass), case.trajectory, ctrl,
                            **case.defaults)
        assert row.status == fine.status == "ok"
        assert row.max_error_rad == pytest.approx(fine.max_abs_error_rad,
                                                  rel=robustness.MAX_ERROR_RTOL)


@pytest.mark.parametrize(("payload_kg", "scale"), [(0.0, 1.1), (6.0, 0.9)])
def test_sdirk3_at_the_sweep_step_matches_radau(robot, payload_kg, scale):
    """The PID + G loop at the sweep's step and Newton tolerance against Radau at tight
    tolerances (scipy: an independent adaptive implicit method) on the same 20 ms sample
    grid, the whole 5 s."""
    scenario, options = irb.sim.scenarios.build(robustness.SCENARIO, **robustness.OPTIONS)
    case = {c.label: c for c in scenario.cases}[robustness.CASES[1]]
    model = robot.with_parameters(inertial=robot.inertial_parameters * scale)
    ctrl = dataclasses.replace(case.controller, model=model)
    plant = robot.with_payload(payload_kg)
    sdirk = irb.simulate(plant, case.trajectory, ctrl, **case.defaults, **options)
    radau = irb.simulate(plant, case.trajectory, ctrl, dt=robustness.STIFF_STEP,
                         integrator="radau", rtol=1e-10, atol=1e-12)
    assert sdirk.ok and radau.ok, (sdirk.message, radau.message)
    # the run's max |e| (the sweep's figure) within the stated tolerance; per joint, the
    # 20 ms step's truncation error shows on the wrist's tiny errors (measured ~1e-7 rad)
    assert sdirk.max_abs_error_rad == pytest.approx(radau.max_abs_error_rad,
                                                    rel=robustness.MAX_ERROR_RTOL)
    np.testing.assert_allclose(sdirk.max_abs_error_rad_per_joint,
                               radau.max_abs_error_rad_per_joint,
                               rtol=robustness.MAX_ERROR_RTOL, atol=robustness.JOINT_ATOL)


def test_study_checks_its_step_against_1ms(study):
    check = study[1]["step_check"]
    assert len(check["runs"]) == robustness.CHECKED_RUNS
    assert check["worst_relative_difference"] <= check["rtol"] == robustness.MAX_ERROR_RTOL
    assert "re-run at 1 ms" in study[1]["markdown"]


def test_writes_figures_and_tables_counting_every_run(study):
    out, entry = study
    assert entry["runs"] == RUNS and sum(entry["statuses"].values()) == RUNS
    for name in entry["figures"]:
        assert (out / name).stat().st_size > 1000
    md = entry["markdown"]
    for label in ("payload (kg)", "model mass ×"):
        head = md.index(f"| {label} |")
        rows = [line for line in md[head:].split("\n\n")[0].splitlines()[2:]]
        assert sum(int(r.split("|")[3]) for r in rows) == RUNS
        assert {r.split("|")[1].strip() for r in rows} <= set(robustness.CASES)
    assert re.search(r"\| 0–2 \|", md) or re.search(r"\| 2–4 \|", md) or "| 4–6 |" in md
    per = entry["per_controller"]
    assert {k: v["runs"] for k, v in per.items()} == {c: RUNS // 2 for c in robustness.CASES}


def test_default_paper_study_has_no_robustness_sweep(tmp_path):
    from irb140_fast.study.run import run_study

    summary = run_study(tmp_path, names=["open-loop-gravity-comp"], progress=False)
    assert "robustness" not in summary
    assert "robustness" not in (tmp_path / "summary.md").read_text()
    assert not np.any([p.name.startswith("robustness") for p in tmp_path.iterdir()])
