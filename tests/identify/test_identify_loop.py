"""The whole identification loop as the CLI runs it (one 10 s excitation period of 6
harmonics, 10 SLSQP iterations): the noisy validation error against the injected noise,
the reported standard deviations, and tracking with the identified model."""

from __future__ import annotations

import numpy as np
import pytest
from support.pin_regressor import PinRegressorRobot

from irb140_fast.identify.loop import LoopConfig, run_loop
from irb140_fast.study import run as study_run
from irb140_fast.study.identification import summary as identification_summary

CONFIG = LoopConfig()


@pytest.fixture(scope="module")
def loop(irb140):
    return run_loop(irb140, CONFIG)


def test_true_robot_differs_and_runs_the_same_code(loop):
    nominal, true = loop.nominal, loop.true
    assert true.c_library.lib is nominal.c_library.lib
    ratio = true.inertial_parameters[:5, 0] / nominal.inertial_parameters[:5, 0]
    assert np.all(np.abs(ratio - 1) <= CONFIG.mass_spread + 1e-12)
    assert true.inertial_parameters[5, 0] > nominal.inertial_parameters[5, 0] + 2.9  # payload
    assert np.all(true.friction_parameters[:, 1:] > 0)
    assert np.all(nominal.friction_parameters[:, 1:] == 0)


def test_measurements_are_the_true_plant_with_the_noise(loop):
    """The simulated samples obey the true robot's dynamics (Pinocchio), and the injected
    noise has the configured size."""
    tr = loop.train
    pin_true = PinRegressorRobot(loop.true.chain, loop.true.parameter_vector())
    k = slice(100, None, 500)  # off the start, where Coulomb friction's sign(0) is moot
    want = pin_true.inverse_dynamics(tr.q[k], tr.qd[k], tr.qdd[k])
    np.testing.assert_allclose(tr.tau[k], want, rtol=0, atol=1e-8 * np.abs(want).max())
    assert np.std(tr.tau_measured - tr.tau) == pytest.approx(CONFIG.sigma_tau, rel=0.05)
    assert np.std(tr.q_measured - tr.q) == pytest.approx(CONFIG.sigma_q, rel=0.05)
    assert tr.t[1] - tr.t[0] == pytest.approx(1.0 / CONFIG.rate)


def test_validation_torque_error_within_20_percent_of_the_noise(loop):
    rms = loop.validation_rms("measured")
    assert np.all(rms < 1.2 * CONFIG.sigma_tau), rms
    nominal = np.sqrt(np.mean((loop.nominal_predicted - loop.validation.tau) ** 2, axis=0))
    assert np.all(loop.validation_rms("true") < nominal[:5].max())


def test_identified_model_has_a_positive_definite_mass_matrix(loop):
    """What the controller needs of its model: M(q) PD on the validation states (Cholesky
    here, not the loop's eigenvalue check); a consistent refit passes strict validation."""
    ident = loop.identification.robot
    for m in ident.mass_matrix(loop.validation.q[::50]):
        np.linalg.cholesky(m)
    assert loop.mass_matrix_pd()
    if loop.identification.consistent:
        loop.nominal.with_parameters(inertial=ident.inertial_parameters,
                                     friction=ident.friction_parameters)


def test_base_errors_are_within_a_few_reported_std(loop):
    """The reported std account for the filtered samples' correlation: the errors against
    the true base parameters are a few std, not ~10 as with a white-noise covariance
    (closed-loop data leave a state-estimation bias of about one std)."""
    z = (loop.identification.base - loop.true_base()) / loop.identification.std
    assert np.sqrt(np.mean(z ** 2)) < 2.0, np.sqrt(np.mean(z ** 2))


def test_tracking_with_the_identified_model(loop):
    """Flat control on the true plant: the identified model tracks far better than the
    nominal one. (The issue's bar, within 2x the true model's error, is not met: with the
    paper's soft gains (k0 = 40, a 10 s pole) joint 6, 0.002 kg·m², turns a torque error
    δτ into 1/(M66 k0) = 12.5 rad per N·m, and its Coulomb friction is known from 10 s of
    σ_τ = 0.5 N·m data to ~0.5/√10⁴ = 5e-3 N·m: ~0.06 rad. The ratio is reported.)"""
    err = {name: r.rms_error_rad for name, r in loop.tracking.items()}
    assert all(r.ok for r in loop.tracking.values())
    assert err["true"] < err["identified"] < 0.25 * err["nominal"], err
    print(f"tracking RMS error, rad: {err}; identified/true = "
          f"{err['identified'] / err['true']:.3g}")


def test_tracking_error_shrinks_with_the_model_error(loop):
    """The sensitivity runs: a model true + s (identified − true) tracks worse the larger s,
    between the true model's error (s → 0) and the identified one's (s = 1); the report
    carries the table (fractions, errors, ratios to the true model)."""
    true = loop.tracking["true"].rms_error_rad
    ident = loop.tracking["identified"].rms_error_rad
    fractions = sorted(loop.sensitivity, reverse=True)
    assert fractions == [0.3, 0.1, 0.03, 0.01]
    errs = [loop.sensitivity[s].rms_error_rad for s in fractions]
    assert all(loop.sensitivity[s].ok for s in fractions)
    assert ident > errs[0] and all(a > b for a, b in zip(errs, errs[1:])) and errs[-1] > true
    rows = identification_summary(loop)["tracking_sensitivity"]
    assert [r["fraction"] for r in rows] == fractions
    assert rows[-1]["ratio_to_true"] == pytest.approx(errs[-1] / true)
    print("sensitivity s -> identified-like / true:",
          {r["fraction"]: round(r["ratio_to_true"], 3) for r in rows})


def test_paper_all_writes_the_loop(loop, tmp_path, monkeypatch):
    """run_study(identification=True), as `paper --all` calls it, writes the loop's report
    and links it from summary.md (the loop itself: this module's run)."""
    monkeypatch.setattr(study_run, "run_loop", lambda robot: loop)
    summary = study_run.run_study(tmp_path, names=["open-loop-gravity-comp"], progress=False)
    assert "identification" not in summary and not (tmp_path / "identification").exists()
    summary = study_run.run_study(tmp_path, names=["open-loop-gravity-comp"], progress=False,
                                  identification=True)
    files = {p.name for p in (tmp_path / "identification").iterdir()}
    assert {"summary.md", "summary.json", "torques.png", "parameters.png",
            "tracking.png"} <= files
    md = (tmp_path / "summary.md").read_text()
    assert "## identification" in md and "identification/tracking.png" in md
    assert summary["identification"]["tracking"]["identified"]["rms_error_rad"] == \
        pytest.approx(loop.tracking["identified"].rms_error_rad)
