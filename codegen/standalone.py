"""A self-contained C library of one robot: the generated sources and headers, the shared
``irbf_model.h``, ``manifest.json``, a ``Makefile`` (static library + example), a
``CMakeLists.txt`` (library target + example) and ``example.c``, which computes inverse
dynamics and forward kinematics at one state and prints them. It builds with plain ``cc`` or
CMake, outside this package. Layout of the build files: ``templates/standalone.*.in``.
"""

from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

from irb140_fast.model import Chain

from .emit import c_prefix, write
from .templates import provenance, template

#: Headers of the package's C sources that generated code includes.
SHARED_HEADERS = ("irbf_model.h", "irbf_vmath.h")

#: Build files written from ``templates/standalone.<name>.in``.
BUILD_FILES = ("Makefile", "CMakeLists.txt", "example.c")


def write_library(chain: Chain, directory: Path, prefix: str | None = None) -> list[Path]:
    """Write the standalone library of ``chain`` into ``directory`` (created if missing);
    returns the files written, sorted by name."""
    prefix = prefix or c_prefix(chain.name)
    write(chain, directory, prefix)
    csrc = resources.files("irb140_fast.csrc")
    for name in SHARED_HEADERS:
        with resources.as_file(csrc / name) as src:
            shutil.copyfile(src, directory / name)
    sources = sorted(p.name for p in directory.glob("*.c") if p.name != "example.c")
    headers = sorted(p.name for p in directory.glob("*.h"))
    fill = dict(provenance(chain, prefix), n=chain.n, sources=" ".join(sources),
                headers=" ".join(headers), theta=_theta_argument(directory, prefix))
    for name in BUILD_FILES:
        (directory / name).write_text(template(f"standalone.{name}.in").substitute(fill))
    return sorted(p for p in directory.iterdir() if p.is_file())


def _theta_argument(directory: Path, prefix: str) -> str:
    """The example's first kernel argument: the description's own model vector when the
    kernels take one (ABI.md: ``<prefix>_theta0``), else nothing."""
    header = (directory / f"{prefix}.h").read_text()
    return f"{prefix}_theta0, " if f"{prefix}_theta0[" in header else ""
