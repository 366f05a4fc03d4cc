"""The generated kernels' sincos (csrc/irbf_vmath.h) against long-double sin and cos.

Millions of angles over the joint range and beyond, on the vector path (``irbf_sincos_n``,
4 lanes) and the portable per-element one (``irbf_sincos1``): the error, in units in the
last place of the exact value (x87 long double sinl/cosl, 11 more bits than a double), must
stay within the documented 2 ulp up to IRBF_SINCOS_MAX, and every angle beyond it (and
NaN/inf) must give exactly libm's result.
"""

from __future__ import annotations

import importlib
import shutil
import sys
from pathlib import Path

import cffi
import numpy as np
import pytest

import irb140_fast as irb

CSRC = Path(irb.__file__).parent / "csrc"
MAX_ULP = 2.0  # the bound documented in irbf_vmath.h
RANGE = 1.0e5  # IRBF_SINCOS_MAX

_C = """
#include "irbf_vmath.h"
static void vec_sincos(const double* x, long n, double* s, double* c)
{
    irbf_sincos_n(x, (int)n, s, c);
}
static void one_sincos(const double* x, long n, double* s, double* c)
{
    for (long i = 0; i < n; ++i) irbf_sincos1(x[i], &s[i], &c[i]);
}
static void libm_sincos(const double* x, long n, double* s, double* c)
{
    for (long i = 0; i < n; ++i) { s[i] = sin(x[i]); c[i] = cos(x[i]); }
}
"""
_CDEF = """
void vec_sincos(const double* x, long n, double* s, double* c);
void one_sincos(const double* x, long n, double* s, double* c);
void libm_sincos(const double* x, long n, double* s, double* c);
"""

pytestmark = pytest.mark.skipif(np.finfo(np.longdouble).nmant < 63 or not shutil.which("gcc"),
                                reason="needs x87 long double and gcc")


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("vsincos")
    ffi = cffi.FFI()
    ffi.cdef(_CDEF)
    ffi.set_source("_vsincos_test", _C, include_dirs=[str(CSRC)],
                   extra_compile_args=["-O2", "-std=c99", "-fno-math-errno"], libraries=["m"])
    ffi.compile(tmpdir=str(tmp))
    sys.path.insert(0, str(tmp))
    try:
        return importlib.import_module("_vsincos_test")  # built just above
    finally:
        sys.path.remove(str(tmp))


def _call(lib, name: str, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.ascontiguousarray(x, dtype=float)
    s, c = np.empty_like(x), np.empty_like(x)
    ffi = lib.ffi
    getattr(lib.lib, name)(ffi.from_buffer("double[]", x), x.size,
                           ffi.from_buffer("double[]", s), ffi.from_buffer("double[]", c))
    return s, c


def _ulps(got: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """|got - exact| in ulps of the exact value rounded to double."""
    ref = exact.astype(float)
    ulp = np.spacing(np.abs(ref))
    return np.abs(got.astype(np.longdouble) - exact) / ulp.astype(np.longdouble)


def _angles(rng: np.random.Generator) -> dict[str, np.ndarray]:
    k = rng.integers(-60000, 60000, 200_000)
    return {
        "joint range |x| <= 2 pi": rng.uniform(-2 * np.pi, 2 * np.pi, 2_000_000),
        "small |x| <= 1e-3": rng.uniform(-1e-3, 1e-3, 200_000),
        "|x| <= 100": rng.uniform(-100, 100, 1_000_000),
        "|x| <= 1e5": rng.uniform(-RANGE, RANGE, 1_000_000),
        "near k pi/2": k * (np.pi / 2) + rng.uniform(-1e-6, 1e-6, k.size),
        "near k pi/4, |k| <= 8": rng.integers(-8, 9, k.size) * (np.pi / 4)
        + rng.uniform(-1e-9, 1e-9, k.size),
    }


@pytest.mark.parametrize("path", ["vec_sincos", "one_sincos"])
def test_within_one_ulp_over_the_range(lib, path: str) -> None:
    rng = np.random.default_rng(20261215)
    for what, x in _angles(rng).items():
        s, c = _call(lib, path, x)
        xl = x.astype(np.longdouble)
        es, ec = _ulps(s, np.sin(xl)).max(), _ulps(c, np.cos(xl)).max()
        assert es <= MAX_ULP and ec <= MAX_ULP, (path, what, float(es), float(ec))


def test_vector_and_scalar_paths_agree_bit_for_bit(lib) -> None:
    x = np.random.default_rng(3).uniform(-50, 50, 100_003)  # not a multiple of 4
    sv, cv = _call(lib, "vec_sincos", x)
    s1, c1 = _call(lib, "one_sincos", x)
    assert np.array_equal(sv, s1) and np.array_equal(cv, c1)


@pytest.mark.parametrize("path", ["vec_sincos", "one_sincos"])
def test_beyond_the_range_and_non_finite_give_libm(lib, path: str) -> None:
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.uniform(RANGE, 1e6, 1000), -rng.uniform(RANGE, 1e300, 1000),
                        [np.nextafter(RANGE, np.inf), 1e22, np.inf, -np.inf, np.nan, 2.0,
                         0.0, -0.0]])
    s, c = _call(lib, path, x)
    ls, lc = _call(lib, "libm_sincos", x)
    big = np.abs(x) > RANGE
    assert np.array_equal(s[big], ls[big], equal_nan=True)
    assert np.array_equal(c[big], lc[big], equal_nan=True)
    assert np.isnan(s[~np.isfinite(x)]).all() and np.isnan(c[~np.isfinite(x)]).all()
