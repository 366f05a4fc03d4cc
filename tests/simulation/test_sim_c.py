"""The simulator's C compiles warning-free on its own, at every optimisation level."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

import irb140_fast as irb

CSRC = Path(irb.__file__).parent / "csrc"


@pytest.mark.parametrize("opt", ["-O0", "-O2", "-O3"])
def test_sim_c_compiles_without_warnings(tmp_path: Path, opt: str) -> None:
    cc = shutil.which("gcc") or shutil.which("cc")
    result = subprocess.run(
        [cc, "-std=c99", opt, "-Wall", "-Wextra", "-Werror", "-pedantic", "-c",
         str(CSRC / "sim.c"), f"-I{CSRC}", "-o", str(tmp_path / "sim.o")],
        capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
