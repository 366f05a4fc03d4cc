"""The C the compiler emits for robots other than the IRB 140, under AddressSanitizer + UBSan.

``make sanitize`` covers the committed IRB 140 code (kernels, IK, simulator) under ASan,
UBSan and valgrind. Here the compiler generates C for a random DH robot (with friction), a
random URDF robot, an OPW-class variant and the UR5 (UR-type), each with its own
closed-form IK;
each is compiled with ``-Wall -Wextra -Werror -pedantic`` together with the simulator and
``tests/c/model_driver.c``, which drives every kernel of the robot's ``irbf_model`` table,
the simulator on its n joints and its IK with exact-size heap buffers.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from irb140_fast.codegen.emit import write
from support.figures import count
from support.ik_robots import variant_chain
from support.random_robots import random_dh_doc, random_urdf, to_toml
from support.ur_robots import ur_urdf

import irb140_fast as irb
from irb140_fast.description import load_dh, load_urdf

ROOT = Path(__file__).resolve().parents[2]
DRIVERS = ROOT / "tests" / "c"
CSRC = Path(irb.__file__).parent / "csrc"
CC = shutil.which("gcc") or shutil.which("cc")
WARNINGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
# -O0: the generated straight-line code compiles 4x faster than at -O1, checks are the same
SANITIZE = ["-g", "-O0", "-fno-omit-frame-pointer",
            "-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all"]


def _dh(seed: int, n: int, convention: str) -> irb.Chain:
    doc = random_dh_doc(np.random.default_rng(seed), n, convention, friction=True,
                        name=f"san_dh{seed}")
    return load_dh(to_toml(doc))


def _urdf(seed: int, n: int) -> irb.Chain:
    return load_urdf(random_urdf(np.random.default_rng(seed), n, name=f"san_urdf{seed}"))


# Both DH conventions become the same Chain for the emitter, so one DH robot stands for both.
ROBOTS = {
    "dh-modified-4": lambda: _dh(12, 4, "modified"),
    "urdf-3": lambda: _urdf(13, 3),
    "opw-variant-6-with-ik": variant_chain,
    "ur5-6-with-ik": lambda: load_urdf(ur_urdf("ur5"), tool="tool0"),
}


@pytest.fixture(scope="module")
def sanitizer_runtime(tmp_path_factory: pytest.TempPathFactory) -> None:
    if CC is None:
        pytest.skip("no C compiler")
    tmp = tmp_path_factory.mktemp("asan-probe")
    (tmp / "probe.c").write_text("int main(void) { return 0; }\n")
    probe = subprocess.run([CC, *SANITIZE, str(tmp / "probe.c"), "-o", str(tmp / "probe")],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"this compiler cannot link ASan/UBSan: {probe.stderr.strip()[:200]}")


@pytest.mark.parametrize("label", list(ROBOTS))
def test_generated_robot_is_warning_free_and_clean_under_asan_ubsan(
        label: str, tmp_path: Path, sanitizer_runtime: None) -> None:
    chain = ROBOTS[label]()
    prefix = "san_" + re.sub(r"\W", "_", label)
    gen = tmp_path / "gen"
    write(chain, gen, prefix)
    with_ik = (gen / f"{prefix}_ik.c").exists()
    assert with_ik == label.endswith("with-ik")  # the IK is emitted exactly for the class
    flags = [f'-DROBOT_HEADER="{prefix}.h"', f"-DPREFIX={prefix}"]
    if with_ik:
        flags += ["-DWITH_IK", f'-DIK_HEADER="{prefix}_ik.h"']
    sources = sorted(gen.glob("*.c")) + sorted(CSRC.glob("*.c")) + [
        DRIVERS / "check.c", DRIVERS / "model_driver.c"]
    exe = tmp_path / "driver"
    build = subprocess.run(
        [CC, *WARNINGS, *SANITIZE, *flags, f"-I{gen}", f"-I{CSRC}", f"-I{DRIVERS}",
         *map(str, sources), "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120,
                         env={"ASAN_OPTIONS": "detect_leaks=1", "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stdout + run.stderr
    summary = re.search(r"(\d+) checks, 0 failures; \d+ entry points, (\d+) calls", run.stdout)
    assert summary, run.stdout
    count("sanitized generated robots")
    count("sanitized calls (generated robots)", int(summary.group(2)))
