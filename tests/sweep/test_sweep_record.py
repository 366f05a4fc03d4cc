"""``simulate(..., record=False)``: what a sweep runs. The C loop keeps no arrays and
accumulates the error and torque figures of every sample itself; they are the recorded
run's, bit for bit (the same sums in the same order), and the sweep's rows use them."""

from __future__ import annotations

import numpy as np
import pytest

import irb140_fast as irb

FIGURES = ("max_abs_error_rad_per_joint", "rms_error_rad_per_joint",
           "final_error_rad_per_joint", "max_abs_torque_nm_per_joint")

CASES = {  # (controller, simulate options): ZOH, continuous with noise, implicit, Euler
    "flat zoh": ("flat", {"control": "zoh", "control_rate": 1000.0}),
    "flat noisy": ("flat", {"noise_q": 1e-4, "noise_qd": 1e-3, "seed": 3, "duration": 2.0}),
    "pd sdirk3": ("pd", {"integrator": "sdirk3", "duration": 1.0}),
    "flat euler 2 substeps": ("flat", {"integrator": "euler", "dt": 5e-4, "control": "zoh",
                                       "control_rate": 1000.0, "duration": 2.0}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_unrecorded_figures_equal_recorded(robot, paper, case):
    ctrl, opts = CASES[case]
    full = irb.simulate(robot, paper, ctrl, **opts)
    bare = irb.simulate(robot, paper, ctrl, record=False, **opts)
    assert full.ok and bare.status == full.status and bare.steps == full.steps
    assert bare.t.shape == (0,) and bare.q.shape == (0, robot.n)  # nothing kept
    assert bare.samples == full.t.size and bare.t_end == full.t[-1]
    for name in FIGURES:
        a, b = getattr(full, name), getattr(bare, name)
        assert np.all(np.isfinite(a)) and np.array_equal(a, b), name
    # independent of the accumulators: the figures straight from the recorded arrays
    e = full.q - full.q_ref
    assert np.array_equal(bare.max_abs_error_rad_per_joint, np.abs(e).max(axis=0))
    assert np.allclose(bare.rms_error_rad_per_joint, np.sqrt((e * e).mean(axis=0)),
                       rtol=1e-14, atol=0)
    assert np.array_equal(bare.final_error_rad_per_joint, np.abs(e[-1]))
    assert np.array_equal(bare.max_abs_torque_nm_per_joint, np.abs(full.tau).max(axis=0))
    assert bare.message == full.message
    a, b = full.summary(), bare.summary()
    for key in ("samples", "duration_s", "max_abs_error_rad", "rms_error_rad", "status"):
        assert a[key] == b[key], key


def test_unrecorded_failed_run_reports_no_figures(robot, paper):
    """A diverging run (huge gains at a coarse step): no figure from a blown-up state."""
    ctrl = irb.sim.flat_feedback(k0=1e9, k1=1e5)
    full = irb.simulate(robot, paper, ctrl, dt=5e-3, duration=1.0, saturate=False)
    bare = irb.simulate(robot, paper, ctrl, dt=5e-3, duration=1.0, saturate=False,
                        record=False)
    assert full.status != "ok" and bare.status == full.status
    assert bare.diverged_at_s == full.diverged_at_s and bare.message == full.message
    for name in FIGURES:
        assert np.all(np.isnan(getattr(bare, name))), name


def test_record_refused_where_it_cannot_apply(robot, paper):
    with pytest.raises(TypeError, match="record: expected True or False"):
        irb.simulate(robot, paper, record="no")
    with pytest.raises(ValueError, match="record=False: only for the fixed-step C"):
        irb.simulate(robot, paper, integrator="dop853", record=False, duration=0.1)


def test_sweep_records_only_the_runs_it_may_keep(robot):
    """keep=N: runs below N are recorded (their traces kept), the rest not; the rows are the
    same either way, and equal a sweep that keeps every trace."""
    sweep = irb.sweep.Sweep(scenario="tracking-pid-vs-flat", case="flat, 1 kHz zero-order hold",
                            options={"duration": 1.0}, runs=6, seed=5, keep=2,
                            vary={"k1": irb.sweep.uniform(100.0, 600.0)})
    some = irb.sweep.run(sweep, workers=1)
    every = irb.sweep.run(irb.sweep.Sweep(**{**_fields(sweep), "keep": 6}), workers=1)
    assert sorted(some.attrs["traces"]) == [0, 1]
    assert some.drop(columns="wall_time_s").equals(every.drop(columns="wall_time_s"))
    kept = some.attrs["traces"][1]
    assert kept["q"].shape == (1001, robot.n)


def _fields(sweep):
    return {k: getattr(sweep, k) for k in ("scenario", "case", "options", "runs", "seed",
                                           "vary")}


def test_setup_shared_by_sweeps_differing_only_in_runs_seed_or_variations():
    """A worker builds one set-up for a warm-up and the sweep that follows; sweeps whose
    set-up differs (options, case) do not share it."""
    from irb140_fast.sweep.runner import setup_key, setup_of

    base = {"scenario": "tracking-pid-vs-flat", "case": "flat, 1 kHz zero-order hold",
            "options": {"duration": 1.0}, "runs": 4, "seed": 0,
            "vary": {"k1": irb.sweep.uniform(100.0, 600.0)}}
    a = irb.sweep.Sweep(**base)
    b = irb.sweep.Sweep(**{**base, "runs": 40, "seed": 9, "keep": 2,
                           "vary": {"q0_offset": irb.sweep.normal(0.0, 1e-3)}})
    c = irb.sweep.Sweep(**{**base, "options": {"duration": 2.0}})
    d = irb.sweep.Sweep(**{**base, "case": "flat, continuous control"})
    assert setup_key(a) == setup_key(b) and setup_of(a) is setup_of(b)
    assert len({setup_key(a), setup_key(c), setup_key(d)}) == 3
    assert setup_of(c).options["duration"] == 2.0
