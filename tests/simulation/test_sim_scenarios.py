"""Named scenarios, the whole study and the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast.cli import main
from irb140_fast.sim import flat_feedback, flat_feedforward
from irb140_fast.sim.scenarios import PAPER_STUDY, SCENARIOS
from irb140_fast.sim.variants import with_payload
from irb140_fast.study.run import run_study

JSON_KEYS = {"scenario", "controller", "status", "steps", "wall_time_s", "max_abs_error_rad",
             "max_abs_error_rad_per_joint", "rms_error_rad", "max_abs_torque_nm"}


def test_registry_is_a_plain_name_to_builder_dict() -> None:
    assert isinstance(SCENARIOS, dict) and set(PAPER_STUDY) <= set(SCENARIOS)
    for name in PAPER_STUDY:
        sc = SCENARIOS[name]()
        assert sc.name == name and sc.cases


def test_run_scenario_returns_a_result_and_honours_options() -> None:
    res = irb.run_scenario("tracking-pid-vs-flat", controller="flat", duration=1.0, dt=5e-4,
                           control="zoh", control_rate=500.0, integrator="rk4")
    assert isinstance(res, irb.SimResult) and res.ok
    assert res.scenario == "tracking-pid-vs-flat" and res.controller == "flat"
    assert res.t[-1] == pytest.approx(1.0) and res.steps == 2000 and res.t.size == 501
    assert res.control == "zoh"


def test_a_controller_without_a_case_runs_on_the_default_setup() -> None:
    res = irb.run_scenario("flat-feedforward", controller="flat")
    assert res.ok and res.controller == "flat" and res.max_abs_error_rad < 1e-9


def test_paper_study_writes_every_figure_and_summary(tmp_path: object) -> None:
    summary = run_study(tmp_path, progress=False)
    names = [s["scenario"] for s in summary["scenarios"]]
    assert names == PAPER_STUDY
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["scenarios"][0]["runs"][0].keys() >= JSON_KEYS
    md = (tmp_path / "summary.md").read_text()
    for s in summary["scenarios"]:
        assert f"## {s['scenario']}" in md
        for fig in s["figures"]:
            assert (tmp_path / fig).stat().st_size > 10_000  # a real PNG
            assert f"]({fig})" in md
    runs = {(r["scenario"], r["case"]): r for s in summary["scenarios"] for r in s["runs"]}
    flat = runs[("tracking-pid-vs-flat", "flat, continuous control")]
    assert flat["status"] == "ok" and flat["max_abs_error_rad"] <= 1e-9
    zoh = runs[("tracking-pid-vs-flat", "flat, 1 kHz zero-order hold")]
    assert zoh["max_abs_error_rad"] <= 1e-4
    match = runs[("flat-feedforward", "feedforward + G, matching IC")]
    drift = [r for k, r in runs.items() if k[0] == "flat-feedforward" and "off by" in k[1]][0]
    assert drift["max_abs_error_rad"] > 1e6 * match["max_abs_error_rad"]
    stiff = runs[("setpoint-pd-vs-flat", "PD + G, paper gains, RK4 1 ms")]
    assert stiff["status"] in ("unstable", "diverged") and stiff["max_abs_error_rad"] is None
    assert "**unstable**" in md or "**diverged**" in md
    # the poles quoted in the study are computed
    assert summary["notes"]["flat_error_poles_per_s"][1] == pytest.approx(-0.1, abs=1e-3)


def test_cli_simulate_writes_json_and_plot(tmp_path: object, capsys: object) -> None:
    out, fig = tmp_path / "run.json", tmp_path / "run.png"
    code = main(["simulate", "--scenario", "tracking-pid-vs-flat", "--controller", "flat",
                 "--duration", "2", "--dt", "0.001", "--json", str(out), "--plot", str(fig)])
    assert code == 0
    data = json.loads(out.read_text())
    assert data.keys() >= JSON_KEYS
    assert data["scenario"] == "tracking-pid-vs-flat" and data["steps"] == 2000
    assert len(data["max_abs_error_rad_per_joint"]) == 6 and data["max_abs_error_rad"] < 1e-9
    assert fig.stat().st_size > 10_000
    assert "tracking-pid-vs-flat: flat, continuous control" in capsys.readouterr().out


def test_cli_reports_divergence_with_a_nonzero_exit(tmp_path: object) -> None:
    out = tmp_path / "pd.json"
    code = main(["simulate", "--scenario", "setpoint-pd-vs-flat", "--case",
                 "PD + G, paper gains, RK4 1 ms", "--json", str(out)])
    data = json.loads(out.read_text())
    assert code == 3 and data["status"] in ("unstable", "diverged")
    assert data["max_abs_error_rad"] is None


def test_cli_errors_are_messages_not_tracebacks(capsys: object) -> None:
    assert main(["simulate", "--scenario", "no-such"]) == 1
    assert "scenario" in capsys.readouterr().err
    assert main(["simulate", "--scenario", "flat-feedforward", "--dt", "-1"]) == 1
    assert "dt" in capsys.readouterr().err


def test_cli_list(capsys: object) -> None:
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    for name in SCENARIOS:
        assert name in text


@pytest.fixture(scope="module")
def heavy() -> irb.Robot:
    """The IRB 140 with an unmodelled 1 kg payload (a run-time parameter change)."""
    return with_payload(irb.IRB140(), 1.0)


def test_payload_variant_is_physical(heavy: irb.Robot) -> None:
    nominal = irb.IRB140()
    q = nominal.random_configuration(rng=np.random.default_rng(0))
    assert heavy.inertial_parameters[-1, 0] == pytest.approx(
        nominal.inertial_parameters[-1, 0] + 1.0)
    assert np.all(np.linalg.eigvalsh(heavy.mass_matrix(q) - nominal.mass_matrix(q)) > -1e-12)
    # 1 kg more at the flange: about 9.81 N·m more per metre of lever on joint 2
    assert abs(heavy.gravity(q)[1]) != pytest.approx(abs(nominal.gravity(q)[1]))


def test_controller_on_a_different_model_than_the_plant(heavy: irb.Robot) -> None:
    nominal, paper = irb.IRB140(), irb.paper_trajectory()
    exact = irb.simulate(heavy, paper, flat_feedback(model=heavy))
    blind_fb = irb.simulate(heavy, paper, flat_feedback(model=nominal))
    blind_ff = irb.simulate(heavy, paper, flat_feedforward(model=nominal))
    assert exact.ok and exact.max_abs_error_rad < 1e-9
    assert blind_fb.ok and 1e-6 < blind_fb.max_abs_error_rad < 1.0
    assert blind_ff.max_abs_error_rad > 3 * blind_fb.max_abs_error_rad
    with pytest.raises(ValueError, match="controller model"):
        irb.simulate(nominal, paper, flat_feedback(model=_FiveJoints()))


class _FiveJoints:
    """Only what the size check reads: a model with 5 joints."""

    n = 5
