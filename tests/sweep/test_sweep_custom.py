"""A sweep of a custom robot / trajectory / controller / options (no scenario): it pickles
(the robot as a description), runs the same on threads and processes, and reproduces
``irb.simulate``."""

from __future__ import annotations

import pickle

import numpy as np
import pandas as pd

import irb140_fast as irb

S = irb.sweep


def make_sweep(robot):
    traj = irb.rest_to_rest(np.zeros(6), np.full(6, 0.3), 0.6)
    ctrl = irb.sim.flat_feedback(k0=100.0, k1=20.0, model=robot)
    return S.Sweep(robot=robot, trajectory=traj, controller=ctrl,
                   options={"control": "zoh", "control_rate": 500.0, "integrator": "euler"},
                   vary={"ki": S.uniform(0.0, 5.0), "qd0_offset_j1": S.normal(0.0, 0.1)},
                   runs=10, seed=9, chunk_size=3)


def test_custom_target_pickles_and_runs_alike(robot):
    sweep = make_sweep(robot)
    assert sweep.robot == S.RobotSpec("default")  # the IRB 140 travels as a name
    assert pickle.loads(pickle.dumps(sweep)).token == sweep.token
    threads = S.run(sweep, workers=2)
    assert pickle.loads(pickle.dumps(sweep)).token == sweep.token  # still pickles after a run
    procs = S.run(sweep, executor="processes", workers=2)
    pd.testing.assert_frame_equal(threads.drop(columns="wall_time_s"),
                                  procs.drop(columns="wall_time_s"), check_exact=True)
    traj = irb.rest_to_rest(np.zeros(6), np.full(6, 0.3), 0.6)
    for row in threads.itertuples():
        ctrl = irb.sim.flat_feedback(k0=100.0, k1=20.0, ki=row.ki, model=robot)
        qd0 = np.zeros(6)
        qd0[0] = row.qd0_offset_j1
        res = irb.simulate(robot, traj, ctrl, control="zoh", control_rate=500.0,
                           integrator="euler", qd0=qd0)
        assert row.status == res.status and row.max_error_rad == res.max_abs_error_rad
        assert row.case == "flat" and row.controller == "flat"
