"""``--robot FILE`` in every command (issue 10, item 7): the real commands in a subprocess on
the UR5 and the Panda of example-robot-data. They run, or refuse a scenario naming the unmet
requirement; flags that cannot describe an arm are refused before anything is written.

The robots are compiled once in this process (session fixtures); the subprocesses find them
in the session's kernel cache.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import PANDA_URDF, UR5_URDF, example_robot_urdf
from test_cli import COMMAND, refused, run, tree

UR5 = str(example_robot_urdf(UR5_URDF))
PANDA = str(example_robot_urdf(PANDA_URDF))
BENCH = Path(sys.executable).parent / "irb140-bench"
ON_UR5 = ["--robot", UR5, "--tool", "tool0"]
ON_PANDA = ["--robot", PANDA, "--tool", "panda_hand"]


@pytest.fixture(scope="module", autouse=True)
def _compiled(ur5, panda):
    """Both arms in the session's kernel cache before any subprocess loads them."""


def test_simulate_runs_a_task_scenario_on_the_ur5(tmp_path):
    proc = run("simulate", *ON_UR5, "--scenario", "task-line", "--case",
               "task-space flat, continuous", "--json", "run.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run.json").read_text())
    assert summary["status"] == "ok" and summary["case"] == "task-space flat, continuous"
    assert summary["notes"]["tool"]["max_position_error_mm"] < 1e-6
    assert len(summary["max_abs_error_rad_per_joint"]) == 6


def test_simulate_runs_the_papers_tracking_on_the_panda_with_locked_fingers(tmp_path):
    proc = run("simulate", *ON_PANDA, "--locked", "panda_finger_joint1=0.04",
               "panda_finger_joint2=0.04", "--scenario", "tracking-pid-vs-flat", "--case",
               "flat, continuous control", "--json", "run.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run.json").read_text())
    assert summary["status"] == "ok" and len(summary["max_abs_error_rad_per_joint"]) == 7
    assert summary["max_abs_error_rad"] < 1e-8


def test_simulate_refuses_a_task_scenario_on_the_panda_naming_the_requirement(tmp_path):
    proc = run("simulate", *ON_PANDA, "--scenario", "task-arc", "--json", "run.json",
               cwd=tmp_path)
    refused(proc, 1, "scenario 'task-arc' cannot run on robot 'panda'",
            "6 joints: the task-space controller needs a square Jacobian", "has 7")
    assert tree(tmp_path) == set()


def test_paper_runs_on_the_ur5(tmp_path):
    proc = run("paper", *ON_UR5, "--scenario", "setpoint-pd-vs-flat", "--scenario",
               "task-arc", "--out", "study", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "study" / "summary.json").read_text())
    assert summary["robot"] == "ur5" and summary["refused"] == []
    assert [s["scenario"] for s in summary["scenarios"]] == ["setpoint-pd-vs-flat", "task-arc"]
    flat = [r for r in summary["scenarios"][0]["runs"] if r["case"] == "flat, paper gains"]
    assert flat[0]["status"] == "ok"
    for s in summary["scenarios"]:
        for name in s["figures"]:
            assert (tmp_path / "study" / name).stat().st_size > 0


def test_paper_on_the_panda_lists_the_refused_scenarios(tmp_path):
    proc = run("paper", *ON_PANDA, "--scenario", "open-loop-gravity-comp", "--scenario",
               "task-line", "--out", "study", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "study" / "summary.json").read_text())
    assert [s["scenario"] for s in summary["scenarios"]] == ["open-loop-gravity-comp"]
    assert summary["refused"] == [{"scenario": "task-line", "requirements": [
        "6 joints: the task-space controller needs a square Jacobian (6 joints), robot "
        "'panda' has 7"]}]
    md = (tmp_path / "study" / "summary.md").read_text()
    assert "## Refused on panda" in md and "**task-line**: 6 joints" in md
    assert "1 scenarios refused robot 'panda'" in proc.stdout


@pytest.mark.parametrize("args, code, words", [
    (["--robot", "missing.urdf"], 1, ["--robot missing.urdf: no such file"]),
    (["--robot", "."], 1, ["--robot .: is a directory"]),
    (["--tool", "tool0"], 2, ["--tool and --locked describe the arm of --robot FILE"]),
    ([*ON_UR5, "--locked", "shoulder_pan_joint"], 2, ["--locked shoulder_pan_joint: "
                                                      "expected JOINT=VALUE"]),
    (["--robot", UR5, "--tool", "tool9"], 1, ["tool9", "tool0"]),
])
def test_robot_flags_that_describe_no_arm_are_refused(tmp_path, args, code, words):
    proc = run("simulate", *args, "--scenario", "task-line", "--json", "run.json",
               cwd=tmp_path)
    refused(proc, code, *words)
    assert tree(tmp_path) == set()


def test_tool_on_a_dh_table_is_a_usage_error(tmp_path):
    from support.paths import DATA

    proc = run("paper", "--robot", str(DATA / "puma560_standard.toml"), "--tool", "x",
               "--out", "study", cwd=tmp_path)
    refused(proc, 2, "--tool and --locked apply to a URDF", "read as a DH table")
    assert tree(tmp_path) == set()


def test_bench_quick_runs_on_the_ur5(tmp_path):
    """The robot under test comes from the file, Pinocchio loads the same URDF, and every
    loop runs the same move. The naive sympy stage is left out to keep this fast."""
    cmd = [str(BENCH)] if BENCH.exists() else [sys.executable, "-m",
                                                "irb140_fast.benchmarks.cli"]
    proc = subprocess.run([*cmd, *ON_UR5, "--quick", "--no-progress", "--skip", "naive",
                           "--json", "bench.json"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "bench.json").read_text())
    assert doc["robot"]["name"] == "ur5" and doc["robot"]["tool"] == "tool0"
    assert "on robot 'ur5' (n = 6)" in proc.stdout
    measured = {(r["op"], r["path"]) for r in doc["results"]}
    assert ("ik", "python") in measured  # the UR5 has the UR-type closed form
    assert doc["checks"]["pinocchio_agreement"]["rnea_rel_diff"] < 1e-9
    finals = doc["checks"]["tracking_final_state_max_abs_diff_vs_c"]
    assert max(finals.values()) < 1e-9  # every loop ran the same move on the same arm


def test_help_names_the_robot_flags():
    out = subprocess.run([*COMMAND, "simulate", "--help"], capture_output=True, text=True,
                         timeout=60).stdout
    assert "--robot FILE" in out and "--tool LINK" in out and "--locked JOINT=VALUE" in out
