"""setuptools shim: cffi's extension hook (``cffi_modules``) has no pyproject.toml key."""

from setuptools import setup

setup(cffi_modules=["src/irb140_fast/_build_default.py:ffibuilder"])
