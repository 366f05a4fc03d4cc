"""``irb140-fast identify`` in a subprocess: the files it writes, and refusals that write
nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ENTRY = Path(sys.executable).parent / "irb140-fast"
COMMAND = [str(ENTRY)] if ENTRY.exists() else [sys.executable, "-m", "irb140_fast.cli"]


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*COMMAND, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600, env={**os.environ, "PYTHONWARNINGS": "ignore"})


def test_identify_writes_its_report(tmp_path):
    proc = run("identify", "--out", "ident", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    out = tmp_path / "ident"
    names = {p.name for p in out.iterdir()}
    assert {"summary.md", "summary.json", "torques.png", "parameters.png",
            "tracking.png"} <= names
    for png in ("torques.png", "parameters.png", "tracking.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((out / "summary.json").read_text())
    assert data["base_parameter_count"] == 52 and data["standard_parameter_count"] == 78
    assert set(data["tracking"]) == {"nominal", "identified", "true"}
    assert len(data["validation_rms_vs_measured_nm"]) == 6
    md = (out / "summary.md").read_text()
    assert "![tracking.png](tracking.png)" in md and "identified" in md
    assert "summary.md" in proc.stdout


def test_identify_refuses_a_missing_robot_file_and_parent(tmp_path):
    proc = run("identify", "--out", "ident", "--robot", "nope.urdf", cwd=tmp_path)
    assert proc.returncode == 1 and "--robot nope.urdf: no such file" in proc.stderr
    proc = run("identify", "--out", "missing/ident", cwd=tmp_path)
    assert proc.returncode == 1 and "does not exist" in proc.stderr
    assert list(tmp_path.iterdir()) == []
