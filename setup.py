"""setuptools shim: cffi's extension hook (``cffi_modules``) has no pyproject.toml key, and the
direct-call extension needs numpy's include directory at build time."""

import numpy
from setuptools import Extension, setup

# Hand-written CPython extension: Python-to-kernel calls without cffi's per-argument cost.
FASTCALL = Extension(
    "irb140_fast._fastcall",
    sources=["src/irb140_fast/csrc/py-ext/fastcall.c"],
    include_dirs=[numpy.get_include()],
    define_macros=[("NPY_TARGET_VERSION", "NPY_1_24_API_VERSION")],
    extra_compile_args=["-O2", "-Wall", "-Wextra"],
)

setup(cffi_modules=["src/irb140_fast/_build_default.py:ffibuilder"], ext_modules=[FASTCALL])
