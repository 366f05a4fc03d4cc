"""``irb140-fast sweep CONFIG.toml --out DIR``: the table, summary.md and figures."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import irb140_fast as irb
from irb140_fast.cli import main

CONFIG = """\
runs = 24
seed = 3
scenario = "tracking-pid-vs-flat"
case = "flat, 1 kHz zero-order hold"
chunk_size = 5

[options]
duration = 0.5

[vary]
k1 = {grid = [100.0, 400.0]}
controller = {grid = ["flat", "pid"]}
q0_offset = {normal = [0.0, 0.005]}
k0 = {log_uniform = [10.0, 100.0]}
"""


@pytest.fixture
def config(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(CONFIG)
    return path


def test_cli_sweep_writes_table_summary_figures(config, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(config), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    table = pd.read_parquet(out / "runs.parquet")
    api = irb.sweep.run(irb.sweep.Sweep.from_toml(config), workers=1)
    pd.testing.assert_frame_equal(table.drop(columns="wall_time_s"),
                                  api.drop(columns="wall_time_s"), check_exact=True)
    for name in ("summary.md", "errors_by_controller.png", "errors_by_parameter.png"):
        assert (out / name).stat().st_size > 0
    text = (out / "summary.md").read_text()
    assert "## Per status" in text and "## Per grid cell" in text
    # the per-cell median of max |e| over ok runs, as numpy computes it
    ok = table[(table.status == "ok") & (table.k1 == 400.0) & (table.controller == "flat")]
    median = np.quantile(ok["max_error_rad"], 0.5)
    assert f"| 400.0 | flat | 6 | {len(ok)} |" in text and f"{median:.3g}" in text
    assert "24 runs" in capsys.readouterr().out


def test_cli_resume_and_refusals(config, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(config), "--out", str(out), "--quiet", "--no-figures"]) == 0
    assert main(["sweep", str(config), "--out", str(out), "--quiet", "--no-figures"]) == 1
    assert "--resume" in capsys.readouterr().err
    assert main(["sweep", str(config), "--out", str(out), "--quiet", "--no-figures",
                 "--resume"]) == 0
    bad = tmp_path / "bad.toml"
    bad.write_text(CONFIG.replace("runs = 24", "runs = 0"))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o2")]) == 1
    err = capsys.readouterr().err
    assert "runs" in err and "bad.toml" in err
    assert not (tmp_path / "o2").exists()


def test_cli_local_cluster(config, tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    assert main(["sweep", str(config), "--out", str(out), "--local-cluster", "1", "--quiet",
                 "--no-figures"]) == 0
    assert sorted(pd.read_parquet(out / "runs.parquet")["run"]) == list(range(24))
