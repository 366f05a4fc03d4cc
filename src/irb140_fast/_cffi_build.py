"""Build a cffi extension from a generated robot directory plus the shared C sources.

Used by ``setup.py`` for the prebuilt IRB 140 and at run time for user robots. The cdef is
the headers themselves with preprocessor lines removed (MuJoCo's habit: one documented
header is the API), so the bindings can never drift from the C.
"""

from __future__ import annotations

import re
from pathlib import Path

from cffi import FFI

CSRC = Path(__file__).resolve().parent / "csrc"
# Measured in one C loop over the same kernels (100,000 states), both without effect on
# results (neither is a floating-point flag):
# -fno-semantic-interposition: an extension is a shared object, where GCC otherwise assumes
#   any global function may be replaced at load time and so neither inlines nor specialises
#   calls between the generated kernels' global entry points (rnea 120 -> 108 ns, forward
#   dynamics 198 -> 179 ns: a static build's times);
# -fno-wrapv: undoes the -fwrapv of Python's own CFLAGS (sysconfig), which setuptools puts
#   first; with it rnea took 117-123 ns against 107 ns, FD 190-193 against 177 ns. The C
#   relies on no signed overflow (UBSan checks it in `make sanitize`).
CFLAGS = ["-O3", "-std=c99", "-fno-math-errno", "-fno-semantic-interposition", "-fno-wrapv",
          "-Wall", "-Wextra"]
# The C interface of csrc/ (the rest of its headers are private to its C files).
PUBLIC_HEADERS = ("irbf_model.h", "sim.h", "ik_numerical.h")
_DEFINE = re.compile(r"^#define\s+\w+\s+-?\d+\s*$")


def cdef_text(header: str) -> str:
    """Header text that cffi's cdef accepts: preprocessor lines dropped but integer defines."""
    keep = [line for line in header.splitlines()
            if not line.lstrip().startswith("#") or _DEFINE.match(line.strip())]
    return "\n".join(keep)


def headers(gen_dir: Path) -> list[Path]:
    """The public shared headers (the model table first), then the robot's generated headers.

    Private headers of ``csrc/`` (shared between its C files only) stay out of the cdef.
    """
    return [CSRC / name for name in PUBLIC_HEADERS] + sorted(Path(gen_dir).glob("*.h"))


def sources(gen_dir: Path) -> list[Path]:
    """Every C file compiled into a robot's extension: the generated ones, then ``csrc/``."""
    return sorted(Path(gen_dir).glob("*.c")) + sorted(CSRC.glob("*.c"))


def _rel(path: Path) -> str:
    """setuptools insists on paths relative to setup.py; runtime builds may be anywhere."""
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(path)


def make_builder(module: str, gen_dir: Path, relative: bool = False) -> FFI:
    """An FFI builder for extension ``module`` from the C in ``gen_dir`` and ``csrc/``.

    ``relative`` (for setup.py) writes paths relative to the working directory; run-time
    builds keep them absolute because cffi's ``compile`` changes into its temporary dir.
    """
    gen_dir = Path(gen_dir).resolve()
    rel = _rel if relative else str
    ffi = FFI()
    ffi.cdef("\n".join(cdef_text(h.read_text()) for h in headers(gen_dir)))
    includes = "\n".join(f'#include "{h.name}"' for h in headers(gen_dir))
    ffi.set_source(module, includes, sources=[rel(s) for s in sources(gen_dir)],
                   include_dirs=[rel(CSRC), rel(gen_dir)], extra_compile_args=CFLAGS,
                   libraries=["m"])
    return ffi
