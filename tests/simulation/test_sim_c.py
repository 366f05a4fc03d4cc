"""The simulator's C compiles warning-free on its own, at every optimisation level, and its
interface (the public headers only) has disjoint status codes and kinds."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from irb140_fast._irb140 import lib

import irb140_fast as irb
from irb140_fast import _cffi_build

CSRC = Path(irb.__file__).parent / "csrc"
SOURCES = sorted(CSRC.glob("*.c"))


@pytest.mark.parametrize("opt", ["-O0", "-O2", "-O3"])
@pytest.mark.parametrize("src", SOURCES, ids=[p.name for p in SOURCES])
def test_sim_c_compiles_without_warnings(tmp_path: Path, opt: str, src: Path) -> None:
    cc = shutil.which("gcc") or shutil.which("cc")
    result = subprocess.run(
        [cc, "-std=c99", opt, "-Wall", "-Wextra", "-Werror", "-pedantic",
         "-Wmissing-prototypes", "-c", str(src), f"-I{CSRC}", "-o", str(tmp_path / "sim.o")],
        capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_the_split_sources_are_all_compiled(tmp_path: Path) -> None:
    """Every csrc/*.c reaches the extension; only the public headers reach the cdef."""
    assert len(SOURCES) >= 8
    assert _cffi_build.sources(tmp_path) == SOURCES  # tmp_path: a robot without C files
    public = ["irbf_model.h", "sim.h", "ik_numerical.h"]
    assert [h.name for h in _cffi_build.headers(tmp_path)] == public
    assert {h.name for h in CSRC.glob("*.h")} - set(public), "private headers"
    assert hasattr(lib, "irbf_sim_run") and not hasattr(lib, "irbfi_derivative")


def _enum_constants() -> dict[str, int]:
    """Every enum constant of the public headers, with its value read from the library."""
    names: list[str] = []
    for name in _cffi_build.PUBLIC_HEADERS:
        text = re.sub(r"/\*.*?\*/", "", (CSRC / name).read_text(), flags=re.S)
        for body in re.findall(r"enum\s+\w+\s*\{(.*?)\}", text, flags=re.S):
            names += re.findall(r"\b(IRBF_\w+)\s*=", body)
    return {n: getattr(lib, n) for n in names}


def test_status_codes_and_kinds_are_disjoint() -> None:
    consts = _enum_constants()
    assert len(consts) >= 28 and consts["IRBF_OK"] == 0 and consts["IRBF_SIM_OK"] == 0
    values = [v for n, v in consts.items() if n not in ("IRBF_OK", "IRBF_SIM_OK")]
    assert 0 not in values and len(set(values)) == len(values), consts
    assert lib.IRBF_TASK_SINGULAR != lib.IRBF_SIM_DIVERGED
