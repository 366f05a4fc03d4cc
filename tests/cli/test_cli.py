"""The ``irb140-fast`` command as people use it: every case runs the installed command in a
subprocess and checks its exit code, its stderr, and what it wrote (nothing, when refused)."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import shlex
import struct
import subprocess
import sys
import termios
from importlib.metadata import version
from pathlib import Path

import pytest

from irb140_fast.sim.scenarios import PAPER_STUDY, SCENARIOS

ENTRY = Path(sys.executable).parent / "irb140-fast"
COMMAND = [str(ENTRY)] if ENTRY.exists() else [sys.executable, "-m", "irb140_fast.cli"]
ZOH_CASE = "flat, 1 kHz zero-order hold"
PD_RK4 = "PD + G, paper gains, RK4 1 ms"


def _env() -> dict:
    # os.environ at call time: conftest's session fixture points the kernel cache at tmp.
    return {**os.environ, "COLUMNS": "80", "PYTHONWARNINGS": "ignore"}


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*COMMAND, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600, env=_env())


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def refused(proc: subprocess.CompletedProcess, code: int, *words: str) -> str:
    """The command exited ``code`` with one line on stderr containing ``words``, printed
    nothing on stdout (nothing ran) and no traceback."""
    err = proc.stderr
    assert proc.returncode == code, (proc.returncode, err)
    assert "Traceback" not in err and proc.stdout == ""
    assert err.startswith("irb140-fast") and err.count("\n") == 1, err
    for word in words:
        assert word in err, (word, err)
    return err


def unwritable_dir(tmp_path: Path) -> Path:
    """A directory this process cannot create files in: mode 0o500, or for root (whom
    permission bits do not stop) sysfs, where the kernel refuses to create files."""
    if os.geteuid() == 0:
        return Path("/sys")
    ro = tmp_path / "read-only"
    ro.mkdir()
    ro.chmod(0o500)
    return ro


SIM = ["simulate", "--scenario", "tracking-pid-vs-flat"]


# 10. Pipes closed early ---------------------------------------------------------------------


@pytest.mark.parametrize("args", [["list"], ["--help"], SIM + ["--duration", "0.2"]])
def test_a_closed_pipe_is_a_quiet_exit(tmp_path: Path, args: list[str]) -> None:
    # The reader is gone before the command writes anything: every write is EPIPE.
    proc = subprocess.Popen([*COMMAND, *args], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=_env())
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=600) == 0 and err == ""


def test_list_into_head(tmp_path: Path) -> None:
    shell = f"set -o pipefail; {shlex.join(COMMAND)} list | head -3"
    proc = subprocess.run(["bash", "-c", shell], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600, env=_env())
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.splitlines()[0] == next(iter(SCENARIOS))
    assert len(proc.stdout.splitlines()) == 3


def test_a_closed_pipe_does_not_lose_the_files(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    proc = subprocess.Popen([*COMMAND, *SIM, "--duration", "0.2", "--json", str(out)],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=_env())
    proc.stdout.close()
    assert proc.wait(timeout=600) == 0 and proc.stderr.read() == b""
    assert json.loads(out.read_text())["status"] == "ok"


# 11. Output paths, checked before anything runs ---------------------------------------------


@pytest.mark.parametrize("args, words", [
    (SIM + ["--json", "missing/run.json"], ["missing/run.json", "missing does not exist"]),
    (SIM + ["--json", "."], ["--json .", "is a directory"]),
    (SIM + ["--json", "sub/"], ["--json sub/", "is a directory"]),
    (SIM + ["--plot", "."], ["--plot .", "is a directory"]),
    (SIM + ["--plot", "figure"], ["--plot figure", ".png"]),
    (SIM + ["--plot", "missing/fig.png"], ["missing/fig.png", "does not exist"]),
    (SIM + ["--plot", "fig.png", "--dpi", "0"], ["--dpi 0", "dots per inch"]),
    (SIM + ["--json", "same.png", "--plot", "same.png"], ["same file", "same.png"]),
    (SIM + ["--animate", "."], ["--animate .", "is a directory", ".gif"]),
    (SIM + ["--animate", "arm.png"], ["--animate arm.png", "ending in .gif"]),
    (SIM + ["--animate", "missing/arm.gif"], ["missing/arm.gif", "does not exist"]),
    (SIM + ["--json", "same.gif", "--animate", "same.gif"], ["same file", "same.gif"]),
    (SIM + ["--animate", "arm.gif", "--dpi", "0"], ["--dpi 0"]),
    (["paper", "--out", "missing/a/b"], ["--out missing/a/b", "missing/a does not exist"]),
    (["paper", "--dpi", "0"], ["--dpi 0"]),
    (["paper", "--dpi", "100000"], ["--dpi 100000"]),
])
def test_bad_output_paths_are_refused_and_nothing_is_written(
        tmp_path: Path, args: list[str], words: list[str]) -> None:
    refused(run(*args, cwd=tmp_path), 1, *words)
    assert tree(tmp_path) == set()  # not even paper-study/ for a bad --dpi


def test_a_file_where_a_directory_is_needed(tmp_path: Path) -> None:
    (tmp_path / "afile").write_text("mine")
    for args in (SIM + ["--json", "afile/run.json"], ["paper", "--out", "afile"],
                 ["paper", "--out", "afile/study"]):
        refused(run(*args, cwd=tmp_path), 1, "afile")
    assert tree(tmp_path) == {"afile"} and (tmp_path / "afile").read_text() == "mine"


def test_an_unwritable_place_is_refused(tmp_path: Path) -> None:
    ro = unwritable_dir(tmp_path)
    before = tree(tmp_path)
    for flag, args in (("--json", SIM + ["--json", str(ro / "run.json")]),
                       ("--plot", SIM + ["--plot", str(ro / "fig.png")]),
                       ("--animate", SIM + ["--animate", str(ro / "arm.gif")]),
                       ("--out", ["paper", "--out", str(ro / "study")])):
        refused(run(*args, cwd=tmp_path), 1, flag, str(ro), "cannot write")
    assert tree(tmp_path) == before and not (ro / "run.json").exists()
    assert not (ro / "study").exists()


# 12. Values checked against each other; exit codes; advice that flags can follow ------------


@pytest.mark.parametrize("args, code, words", [
    (["--dt", "10"], 1, ["--dt = 10 s", "longer than the run", "5 s trajectory"]),
    (["--duration", "0.0001"], 1, ["dt = 0.001 s", "--duration 0.0001 s"]),
    (["--control", "zoh", "--control-rate", "0.1"], 1, ["1/--control-rate = 10 s"]),
    (["--case", ZOH_CASE, "--controller", "pd"], 2, ["controller 'flat'", "--controller 'pd'"]),
    (["--case", ZOH_CASE, "--control", "continuous"], 2,
     ["--control zoh, not continuous", "label"]),
    (["--case", ZOH_CASE, "--control-rate", "500"], 2, ["--control-rate 1000, not 500"]),
    (["--case", "no such case"], 1, ["--case 'no such case'", ZOH_CASE]),
    (["--controller", "no-such"], 1, ["no-such", "--controller"]),
    (["--dt", "-1"], 1, ["dt", "(flags: --dt)"]),
    (["--no-such-flag"], 2, []),
])
def test_values_that_contradict_each_other(tmp_path: Path, args: list[str], code: int,
                                           words: list[str]) -> None:
    proc = run(*SIM, *args, "--json", "run.json", cwd=tmp_path)
    if code == 2 and not words:  # argparse: usage and the error, nothing else
        assert proc.returncode == 2 and "unrecognized arguments" in proc.stderr
    else:
        refused(proc, code, *words)
    assert tree(tmp_path) == set()


def test_the_controller_picks_the_case_that_matches_the_flags(tmp_path: Path) -> None:
    proc = run(*SIM, "--controller", "flat", "--control", "zoh", "--duration", "0.2",
               "--json", "zoh.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    zoh = json.loads((tmp_path / "zoh.json").read_text())
    assert zoh["case"] == ZOH_CASE and zoh["control"] == "zoh"
    # no flat case runs at dt = 0.5 ms: the controller runs under its own name, not a label
    proc = run(*SIM, "--controller", "flat", "--dt", "0.0005", "--duration", "0.2",
               "--json", "fine.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    fine = json.loads((tmp_path / "fine.json").read_text())
    assert fine["case"] == "flat" and fine["dt_s"] == 0.0005 and fine["steps"] == 400


def test_an_unstable_run_exits_3_and_still_writes_its_summary(tmp_path: Path) -> None:
    proc = run("simulate", "--scenario", "setpoint-pd-vs-flat", "--case", PD_RK4, "--json",
               "pd.json", cwd=tmp_path)
    assert proc.returncode == 3 and proc.stderr == ""
    data = json.loads((tmp_path / "pd.json").read_text())
    assert data["status"] in ("unstable", "diverged") and "unstable" in proc.stdout


def test_animate_writes_a_gif_of_the_run(tmp_path: Path) -> None:
    from PIL import Image

    proc = run("simulate", "--scenario", "task-line", "--controller", "task-flat",
               "--duration", "0.5", "--dpi", "30", "--animate", "arm.gif", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert "animation: arm.gif" in proc.stdout and tree(tmp_path) == {"arm.gif"}
    with Image.open(tmp_path / "arm.gif") as gif:
        assert gif.format == "GIF" and gif.n_frames > 1


def test_animate_on_a_run_without_numbers_says_so_and_writes_nothing(tmp_path: Path) -> None:
    proc = run("simulate", "--scenario", "setpoint-pd-vs-flat", "--case", PD_RK4,
               "--animate", "pd.gif", cwd=tmp_path)
    assert proc.returncode == 3 and "Traceback" not in proc.stderr
    assert "--animate pd.gif: not written" in proc.stderr and tree(tmp_path) == set()


PD_STIFF = ["--scenario", "setpoint-pd-vs-flat", "--controller", "pd-gravity", "--duration",
            "0.02"]


@pytest.mark.parametrize("args, advised, followed", [
    (["--duration", "100", "--max-steps", "1000"], "--max-steps",
     ["--duration", "100", "--max-steps", "200000"]),
    (PD_STIFF + ["--integrator", "dop853", "--max-steps", "2000"], "--integrator",
     PD_STIFF + ["--integrator", "radau"]),
])
def test_every_advice_can_be_followed_with_a_flag(tmp_path: Path, args: list[str],
                                                  advised: str, followed: list[str]) -> None:
    err = refused(run(*SIM, *args, cwd=tmp_path), 1, "max_steps", "--max-steps", advised)
    helptext = run("simulate", "--help", cwd=tmp_path).stdout
    for flag in re.findall(r"--[a-z][a-z-]+", err):
        assert flag in helptext, flag
    proc = run(*SIM, *followed, cwd=tmp_path)  # doing what it says
    assert proc.returncode == 0 and proc.stderr == ""
    assert tree(tmp_path) == set()


def test_help_documents_the_exit_codes_and_version(tmp_path: Path) -> None:
    for args in (["--help"], ["simulate", "--help"], ["paper", "--help"]):
        proc = run(*args, cwd=tmp_path)
        assert proc.returncode == 0 and proc.stderr == ""
        text = proc.stdout
        assert "exit codes:" in text
        for code, meaning in (("0", "ok"), ("1", "bad input or I/O"), ("2", "usage"),
                              ("3", "diverged or was unstable")):
            assert re.search(rf"^\s+{code}\s+.*{re.escape(meaning)}", text, re.M), code
    proc = run("--version", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip() == f"irb140-fast {version('irb140-fast')}"


# 13. Output that fits a terminal, progress for a terminal or a log ---------------------------


@pytest.mark.parametrize("args", [
    SIM + ["--duration", "0.5"],
    ["simulate", "--scenario", "setpoint-pd-vs-flat", "--case", PD_RK4],
    ["simulate", "--scenario", "task-line", "--controller", "task-flat"],
])
def test_the_run_summary_is_a_block_that_fits_80_columns(tmp_path: Path,
                                                         args: list[str]) -> None:
    proc = run(*args, cwd=tmp_path)
    assert proc.returncode in (0, 3) and proc.stderr == ""
    lines = proc.stdout.splitlines()
    assert len(lines) >= 5 and max(len(line) for line in lines) <= 80
    assert "|---" not in proc.stdout and lines[0].startswith(args[2] + ": ")
    if proc.returncode == 0:
        rows = [line.split()[0] for line in lines if re.match(r"\s+j\d+\s", line)]
        assert rows == [f"j{j}" for j in range(1, 7)]


def test_paper_progress_in_a_log_is_one_line_per_run(tmp_path: Path) -> None:
    proc = run("paper", "--scenario", "open-loop-zero-torque", "--out", "study",
               cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "study" / "summary.json").read_text())
    labels = [r["case"] for s in summary["scenarios"] for r in s["runs"]]
    assert "\r" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == len(labels) == 2
    for k, (line, label) in enumerate(zip(lines, labels), start=1):
        assert line.endswith(f"{k}/{len(labels)} {label}")
    assert max(len(line) for line in proc.stdout.splitlines()) <= 80
    quiet = run("paper", "--scenario", "open-loop-zero-torque", "--out", "study", "--quiet",
                cwd=tmp_path)
    assert quiet.returncode == 0 and quiet.stderr == ""


def test_paper_progress_on_a_terminal_is_redrawn_within_its_width(tmp_path: Path) -> None:
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 60, 0, 0))
    proc = subprocess.Popen([*COMMAND, "paper", "--scenario", "open-loop-zero-torque",
                             "--out", "study"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=slave, env=_env())
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(master)
    assert proc.wait(timeout=600) == 0
    text = b"".join(chunks).decode()
    assert "\r" in text and "2/2" in text
    drawn = [s for s in re.split(r"[\r\n]", text) if s.strip()]
    assert drawn and max(len(s) for s in drawn) < 60


# 14. list shows every scenario, its controllers and cases ------------------------------------


@pytest.fixture(scope="module")
def listing(tmp_path_factory: pytest.TempPathFactory) -> subprocess.CompletedProcess:
    return run("list", cwd=tmp_path_factory.mktemp("list"))


def _parse(text: str) -> set[tuple[str, str, str]]:
    """(scenario, controller, case label) triples from the listing's indentation."""
    triples, scenario, controller = set(), None, None
    for line in text.splitlines():
        if not line.startswith(" "):
            scenario = line.split()[0]
        elif line.strip().startswith("--controller "):
            controller = line.split()[1]
        elif line.strip().startswith("--case "):
            triples.add((scenario, controller, shlex.split(line.strip())[1]))
    return triples


def test_list_shows_every_scenario_controller_and_case(listing: subprocess.CompletedProcess
                                                       ) -> None:
    assert listing.returncode == 0 and listing.stderr == ""
    assert "tracking-model-mismatch" in listing.stdout
    expected = {(name, c.controller.name, c.label) for name, build in SCENARIOS.items()
                for c in build().cases}
    assert _parse(listing.stdout) == expected
    assert max(len(line) for line in listing.stdout.splitlines()) <= 80
    for name in set(SCENARIOS) - set(PAPER_STUDY):
        assert re.search(rf"^{name}\s.*paper --all", listing.stdout, re.M)


def test_a_listed_controller_and_case_run_together(listing: subprocess.CompletedProcess,
                                                   tmp_path: Path) -> None:
    scenario, controller, label = next(t for t in _parse(listing.stdout) if t[2] == ZOH_CASE)
    proc = run("simulate", "--scenario", scenario, "--controller", controller, "--case",
               label, "--duration", "0.2", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.startswith(f"{scenario}: {label}\n")
