"""The same sweep on threads, processes and a Dask LocalCluster gives the same table; a
worker killed mid-sweep loses and duplicates nothing; rows reproduce ``irb.simulate``."""

from __future__ import annotations

import dataclasses
import os
import signal

import numpy as np
import pandas as pd
import pytest

import irb140_fast as irb

S = irb.sweep
RUNS = 200
DURATION = 1.0


def make_sweep(**kw):
    """Gains, rates, steps, offsets, noise, controller: diverging, unstable and refused runs
    among them (PID at 1 kHz ZOH is unstable; a 0.7 ms step does not divide 1 ms)."""
    vary = {"controller": S.grid(["flat", "pid"]), "control_rate": S.grid([500.0, 1000.0]),
            "k1": S.log_uniform(50.0, 800.0), "q0_offset": S.normal(0.0, 0.01),
            "noise_q": S.uniform(0.0, 1e-4), "noise_seed": S.seeds(),
            "dt": S.choice([1e-3, 5e-4, 7e-4], p=[0.45, 0.45, 0.1])}
    args = {"scenario": "tracking-pid-vs-flat", "case": "flat, 1 kHz zero-order hold",
            "options": {"duration": DURATION}, "vary": vary, "runs": RUNS, "seed": 11}
    return S.Sweep(**{**args, **kw})


def same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Bit-identical, every column but the wall time."""
    pd.testing.assert_frame_equal(a.drop(columns="wall_time_s"), b.drop(columns="wall_time_s"),
                                  check_exact=True)


pytest_plugins = ["support.dask_cluster"]


@pytest.fixture()
def client(dask_client):
    """The session's 2-worker LocalCluster (tests/support/dask_cluster.py)."""
    dask_client.wait_for_workers(2, timeout=120)
    return dask_client


@pytest.fixture(scope="module")
def reference():
    return S.run(make_sweep(), executor="threads", workers=2)


def test_table_shape_and_statuses(reference):
    t = reference
    assert t["run"].tolist() == list(range(RUNS))
    assert list(t.columns) == S.columns(make_sweep(), 6)
    statuses = set(t["status"])
    assert "ok" in statuses and "error" in statuses and statuses & {"unstable", "diverged"}
    bad = t[t["status"] == "error"]
    assert np.allclose(bad["dt"], 7e-4) and bad["message"].str.contains("whole number").all()
    assert bad[["max_error_rad", "peak_torque_nm"]].isna().all().all()
    ok = t[t["status"] == "ok"]
    assert (ok["controller"] == "flat").all() and np.isfinite(ok["max_error_rad"]).all()
    assert (ok["message"] == "").all() and (t.loc[t.status != "ok", "message"] != "").all()


def test_rows_reproduce_simulate(reference, robot):
    traj = irb.paper_trajectory()
    plan = S.Plan(make_sweep())
    for i in (0, 1, 2, 3, 17, 42):
        v = plan.run_values(i)
        row = reference.iloc[i]
        base = (irb.sim.flat_feedback() if v["controller"] == "flat"
                else irb.sim.by_name(v["controller"]))
        ctrl = dataclasses.replace(base, k1=v["k1"])
        kw = {"control": "zoh", "control_rate": v["control_rate"], "dt": v["dt"],
              "duration": DURATION, "noise_q": v["noise_q"], "seed": v["noise_seed"],
              "q0": traj(traj.t_start) + v["q0_offset"]}
        if row["status"] == "error":
            with pytest.raises(ValueError):
                irb.simulate(robot, traj, ctrl, **kw)
            continue
        res = irb.simulate(robot, traj, ctrl, **kw)
        assert row["status"] == res.status and row["steps"] == res.steps
        got = row[[f"max_error_rad_j{j}" for j in range(1, 7)]].to_numpy(dtype=float)
        np.testing.assert_array_equal(got, res.max_abs_error_rad_per_joint)
        np.testing.assert_array_equal(row["peak_torque_nm"], res.max_abs_torque_nm)


def test_chunking_does_not_matter(reference):
    same(reference, S.run(make_sweep(chunk_size=7), executor="threads", workers=1))
    same(reference, S.run(make_sweep(chunk_size=200), executor="threads", workers=2))


def test_processes_equal_threads(reference):
    same(reference, S.run(make_sweep(), executor="processes", workers=2))


def test_local_cluster_equals_threads(reference, client):
    same(reference, S.run(make_sweep(), executor=client))


def test_killed_worker_loses_and_duplicates_nothing(reference, client, tmp_path):
    pids = list(client.run(os.getpid).values())
    assert len(pids) == 2
    killed = []

    def kill_once(done, total):
        if done > 0 and not killed:  # the first chunk is back: the other worker is mid-chunk
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    table = S.run(make_sweep(chunk_size=5), executor=client, out=tmp_path / "out",
                  progress=kill_once)
    assert killed
    assert sorted(table["run"].tolist()) == list(range(RUNS))  # every run, exactly once
    same(reference, table)
    on_disk = pd.concat([pd.read_parquet(p) for p in (tmp_path / "out" / "chunks").glob("*")])
    assert sorted(on_disk["run"].tolist()) == list(range(RUNS))  # no chunk written twice
    client.wait_for_workers(2, timeout=60)
    assert pids[0] not in client.run(os.getpid).values()


def test_row_figures_equal_simresult_properties(robot):
    """The runner's one-pass figures are SimResult's, bit for bit (ok and failed runs)."""
    from irb140_fast.sweep.runner import summarise

    traj = irb.paper_trajectory()
    for ctrl in ("flat", "pid"):
        res = irb.simulate(robot, traj, ctrl, control="zoh", control_rate=1000.0, duration=0.5)
        row = summarise(res, 6)
        np.testing.assert_array_equal(row["max_error_rad"], res.max_abs_error_rad)
        np.testing.assert_array_equal(row["rms_error_rad"], res.rms_error_rad)
        np.testing.assert_array_equal(row["final_error_rad"],
                                      np.max(res.final_error_rad_per_joint))
        np.testing.assert_array_equal(row["peak_torque_nm"], res.max_abs_torque_nm)
        np.testing.assert_array_equal([row[f"rms_error_rad_j{j}"] for j in range(1, 7)],
                                      res.rms_error_rad_per_joint)
        assert row["status"] == res.status
