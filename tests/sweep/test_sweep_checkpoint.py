"""Per-chunk checkpoints: an interrupted sweep resumed equals an uninterrupted one and runs
only what was missing; a directory of another sweep is refused."""

from __future__ import annotations

import json

import pandas as pd
import pytest

import irb140_fast as irb

S = irb.sweep
RUNS = 120


def make_sweep(**kw):
    args = {"scenario": "tracking-pid-vs-flat", "case": "flat, 1 kHz zero-order hold",
            "options": {"duration": 0.5, "noise_q": 1e-5}, "runs": RUNS, "seed": 5,
            "chunk_size": 10, "vary": {"k1": S.grid([100.0, 400.0]),
                                       "noise_seed": S.seeds(),
                                       "qd0_offset_j2": S.uniform(-0.05, 0.05)}}
    return S.Sweep(**{**args, **kw})


def same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.drop(columns="wall_time_s"), b.drop(columns="wall_time_s"),
                                  check_exact=True)


class StopSweepError(Exception):
    pass


def interrupted(out, after: int, **kw):
    """Run until ``after`` runs are checkpointed, then stop as a kill would."""
    def stop(done, total):
        if done >= after:
            raise StopSweepError
    with pytest.raises(StopSweepError):
        S.run(make_sweep(), out=out, progress=stop, **kw)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole")
    return S.run(make_sweep(), workers=2, out=out), out


def test_uninterrupted_run_writes_table_and_chunks(whole):
    table, out = whole
    assert table["run"].tolist() == list(range(RUNS))
    same(table, pd.read_parquet(out / "runs.parquet"))
    assert len(list((out / "chunks").glob("*.parquet"))) == RUNS // 10
    assert json.loads((out / "sweep.json").read_text())["token"] == make_sweep().token


def test_resumed_equals_uninterrupted(whole, tmp_path):
    out = tmp_path / "part"
    interrupted(out, after=30, workers=1)
    on_disk = S.Checkpoint(out, make_sweep(), resume=True).done()
    assert 30 <= len(on_disk) < RUNS
    seen = []
    table = S.run(make_sweep(), workers=2, out=out, resume=True,
                  progress=lambda done, total: seen.append(done))
    assert seen[0] == len(on_disk)  # resumed from what was on disk ...
    assert seen[-1] == RUNS and len(seen) == 1 + (RUNS - len(on_disk)) // 10  # ... ran the rest
    same(whole[0], table)
    same(whole[0], pd.read_parquet(out / "runs.parquet"))


def test_resume_reruns_a_lost_chunk_only(whole, tmp_path):
    out = tmp_path / "lost"
    S.run(make_sweep(), out=out)
    lost = sorted((out / "chunks").glob("*.parquet"))[3]
    missing = set(pd.read_parquet(lost)["run"])
    lost.unlink()
    seen = []
    table = S.run(make_sweep(), out=out, resume=True, progress=lambda d, t: seen.append(d))
    assert seen == [RUNS - len(missing), RUNS]
    same(whole[0], table)


def test_resume_of_a_finished_sweep_runs_nothing(whole):
    table, out = whole
    seen = []
    again = S.run(make_sweep(), out=out, resume=True, progress=lambda d, t: seen.append(d))
    assert seen == [RUNS]
    same(table, again)


def test_other_sweep_or_no_resume_refused(whole):
    _, out = whole
    with pytest.raises(ValueError, match="another sweep"):
        S.run(make_sweep(seed=6), out=out, resume=True)
    with pytest.raises(ValueError, match="--resume"):
        S.run(make_sweep(), out=out)


def test_kept_traces(tmp_path):
    table = S.run(make_sweep(keep=3), out=tmp_path / "k")
    traces = table.attrs["traces"]
    assert sorted(traces) == [0, 1, 2]
    assert traces[0]["q"].shape == (501, 6) and traces[0]["t"][-1] == pytest.approx(0.5)
    on_disk = sorted(p.name for p in (tmp_path / "k" / "traces").glob("*.npz"))
    assert on_disk == ["run-000000000.npz", "run-000000001.npz", "run-000000002.npz"]
    err = abs(traces[1]["q"] - traces[1]["q_ref"]).max()
    assert err == table.loc[1, "max_error_rad"]


def keep_large(row: dict) -> bool:
    return row["k1"] == 100.0 and row["run"] < 20


def test_kept_by_predicate():
    table = S.run(make_sweep(keep=keep_large), executor="processes", workers=2)
    assert sorted(table.attrs["traces"]) == [i for i in range(0, 20, 2)]
