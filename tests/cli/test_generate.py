"""``irb140-fast generate`` (issue 10, item 9): the standalone C library of a robot builds
with plain ``cc`` (its Makefile) and with CMake outside this package, and its example prints
what the Python API computes at the same state (to 1e-12; the example prints %.17g).

Every command runs in a subprocess; refused commands exit 1 with one line on stderr and
write nothing.
"""

from __future__ import annotations

import importlib.metadata
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from support.paths import DATA
from support.tolerances import assert_close

import irb140_fast as irb
from irb140_fast.robot import DEFAULT_URDF

ENTRY = Path(sys.executable).parent / "irb140-fast"
COMMAND = [str(ENTRY)] if ENTRY.exists() else [sys.executable, "-m", "irb140_fast.cli"]
TOL = 1e-12
PUMA = DATA / "puma560_standard.toml"


def _panda_urdf() -> Path:
    files = importlib.metadata.files("example-robot-data") or []
    (path,) = [f for f in files if str(f).endswith("panda_description/urdf/panda.urdf")]
    return Path(path.locate())


def run(*args: str, cwd: Path, command: list[str] = COMMAND) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.run([*command, "generate", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600, env=env)


def refused(proc: subprocess.CompletedProcess, *words: str) -> None:
    """Exit 1, one line on stderr naming ``words``, nothing on stdout, no traceback."""
    err = proc.stderr
    assert proc.returncode == 1, (proc.returncode, err)
    assert "Traceback" not in err and proc.stdout == ""
    assert err.startswith("irb140-fast: error: ") and err.count("\n") == 1, err
    for word in words:
        assert word in err, (word, err)


def printed(text: str) -> dict[str, np.ndarray]:
    """The example's rows ``label v1 v2 ...`` as arrays (the first line names the robot)."""
    rows = {}
    for line in text.splitlines()[1:]:
        label, *values = line.split()
        rows[label] = np.array([float(v) for v in values])
    return rows


def check_output(text: str, robot: irb.Robot) -> None:
    rows = printed(text)
    first = text.splitlines()[0]
    assert first.startswith("robot ") and first.endswith(f": {robot.n} joints"), first
    q, qd, qdd = rows["q"], rows["qd"], rows["qdd"]
    assert q.shape == qd.shape == qdd.shape == (robot.n,)
    assert_close(rows["tau"], robot.inverse_dynamics(q, qd, qdd), TOL, what="tau")
    assert_close(rows["T"].reshape(4, 4), robot.fk(q), TOL, what="T")


def build_both_ways(lib: Path, tmp: Path) -> tuple[str, str]:
    """Copy the library elsewhere (it must need nothing of this package), build it with its
    Makefile and with CMake, run both examples; their standard outputs."""
    src = tmp / "elsewhere"
    shutil.copytree(lib, src)
    make = subprocess.run(["make", "CC=cc"], cwd=src, capture_output=True, text=True,
                          timeout=600)
    assert make.returncode == 0, make.stderr
    by_make = subprocess.run(["./example"], cwd=src, capture_output=True, text=True,
                             timeout=60)
    assert by_make.returncode == 0, by_make.stderr
    build = tmp / "cmake-build"
    for step in (["cmake", "-S", str(src), "-B", str(build)],
                 ["cmake", "--build", str(build)]):
        proc = subprocess.run(step, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    (exe,) = build.glob("*_example")
    by_cmake = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert by_cmake.returncode == 0, by_cmake.stderr
    return by_make.stdout, by_cmake.stdout


def generated(tmp: Path, *args: str) -> Path:
    proc = run(*args, "--out", "lib", cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    return tmp / "lib"


def test_irb140_library_builds_and_prints_the_api(tmp_path):
    lib = generated(tmp_path, str(DEFAULT_URDF), "--tool", "tool0")
    names = {p.name for p in lib.iterdir()}
    assert names == {"abb_irb140.c", "abb_irb140.h", "abb_irb140_ik.c", "abb_irb140_ik.h",
                     "irbf_model.h", "irbf_vmath.h", "manifest.json", "Makefile",
                     "CMakeLists.txt", "example.c"}
    by_make, by_cmake = build_both_ways(lib, tmp_path)
    assert by_make == by_cmake
    check_output(by_make, irb.IRB140())


def test_dh_library_builds_and_prints_the_api(tmp_path):
    (tmp_path / "lib").mkdir()  # an existing empty --out is used
    lib = generated(tmp_path, str(PUMA), "--prefix", "puma")
    assert {"puma.c", "puma.h", "Makefile", "CMakeLists.txt", "example.c"} <= \
        {p.name for p in lib.iterdir()}
    by_make, by_cmake = build_both_ways(lib, tmp_path)
    assert by_make == by_cmake
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", irb.ModelWarning)  # the table's own warnings
        check_output(by_make, irb.Robot.from_dh(PUMA))


def test_locked_gripper_and_prefix(tmp_path):
    """--locked and --prefix reach the generated code: the Panda at its hand, fingers open."""
    panda = _panda_urdf()
    lib = generated(tmp_path, str(panda), "--tool", "panda_hand", "--locked",
                    "panda_finger_joint1=0.04", "--prefix", "panda")
    assert (lib / "panda.h").is_file() and not (lib / "panda_ik.c").exists()
    make = subprocess.run(["make"], cwd=lib, capture_output=True, text=True, timeout=600)
    assert make.returncode == 0, make.stderr
    out = subprocess.run(["./example"], cwd=lib, capture_output=True, text=True, timeout=60)
    robot = irb.Robot.from_urdf(panda, tool="panda_hand",
                                locked={"panda_finger_joint1": 0.04})
    check_output(out.stdout, robot)


# Refusals: exit 1, one line, nothing written ------------------------------------------------

def test_existing_non_empty_out_is_refused(tmp_path):
    out = tmp_path / "lib"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    refused(run(str(PUMA), "--out", "lib", cwd=tmp_path), "--out lib", "not empty")
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lib"]


@pytest.mark.parametrize("args, words", [
    (["--out", "missing/lib"], ["--out missing/lib", "does not exist"]),
    (["--out", "lib", "--prefix", "9lives"], ["--prefix '9lives'", "C identifier"]),
    (["--out", "lib", "--tool", "tool0"], ["--tool", "URDF files only"]),
    (["--out", "lib", "--locked", "joint1"], ["--locked joint1", "JOINT=VALUE"]),
])
def test_bad_flags_are_refused(tmp_path, args, words):
    refused(run(str(PUMA), *args, cwd=tmp_path), *words)
    assert list(tmp_path.iterdir()) == []


def test_bad_descriptions_are_refused(tmp_path):
    refused(run("nothing.urdf", "--out", "lib", cwd=tmp_path), "nothing.urdf", "no such file")
    refused(run(str(DEFAULT_URDF), "--tool", "tool9", "--out", "lib", cwd=tmp_path),
            "tool 'tool9' names no link", "tool0")
    refused(run(str(DEFAULT_URDF), "--locked", "joint_9=0", "--out", "lib", cwd=tmp_path),
            "joint_9", "names no joint")
    assert list(tmp_path.iterdir()) == []


def test_without_sympy_a_clear_error(tmp_path):
    """The codegen extra missing (sympy hidden from the import system): one line saying
    which extra to install."""
    hide = ("import sys; sys.modules['sympy'] = None; from irb140_fast.cli import main; "
            "sys.exit(main())")
    proc = run(str(PUMA), "--out", "lib", cwd=tmp_path,
               command=[sys.executable, "-c", hide])
    refused(proc, "needs sympy", "irb140-fast[codegen]")
    assert list(tmp_path.iterdir()) == []
