"""Argument checking and the call path shared by every kernel wrapper.

One state is shape (n,), a batch (N, n); outputs follow. Arrays that are already float64,
C-contiguous and of the right shape go straight to C through ``_fastcall`` (a CPython
extension reading the array data directly); anything else, and any non-finite status, takes
the general path here, which converts once or raises a message naming the argument and the
shapes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np

from ._fastcall import Kernel

F64 = np.dtype(np.float64)


def as_array(x: object, name: str, tail: tuple[int, ...]) -> np.ndarray:
    """Convert ``x`` to a C-contiguous float64 array of shape ``tail`` or ``(N,) + tail``.

    Only real numbers are accepted (bool, integer or floating dtypes): strings, which NumPy
    would parse, complex values, whose imaginary part a cast would drop, objects and None
    raise TypeError. The shape is checked before conversion, so a scalar reports shape ().
    """
    if x is None or isinstance(x, (str, bytes)):
        raise TypeError(f"{name}: expected an array of numbers of shape {_expected(tail)}, "
                        f"got {type(x).__name__}")
    try:
        a = np.asarray(x)
    except ValueError as exc:  # ragged nested sequences
        raise ValueError(f"{name}: cannot form an array of shape {_expected(tail)} "
                         f"({exc})") from None
    except TypeError as exc:
        raise TypeError(f"{name}: cannot convert {type(x).__name__} to float64 ({exc})") from None
    if a.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real numbers (convertible to float64), got an array "
                        f"of dtype {a.dtype}")
    if a.shape != tail and not (a.ndim == len(tail) + 1 and a.shape[1:] == tail):
        raise ValueError(f"{name}: expected shape {_expected(tail)}, got {a.shape}")
    return np.ascontiguousarray(a, dtype=F64)


def real_array(x: object, name: str, expected: str) -> np.ndarray:
    """``x`` as a C-contiguous float64 array of any shape; TypeError naming ``name`` and the
    ``expected`` description for anything but real numbers (see ``as_array``)."""
    if x is None or isinstance(x, (str, bytes)):
        raise TypeError(f"{name}: expected {expected}, got {type(x).__name__}")
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise ValueError(f"{name}: expected {expected}, cannot form an array ({exc})") from None
    if a.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected {expected} (real numbers), got an array of dtype "
                        f"{a.dtype}")
    return np.asarray(a, dtype=F64, order="C")  # (ascontiguousarray would make 0-d 1-d)


def as_vector(x: object, name: str, n: int) -> np.ndarray:
    """``x`` as a finite float64 vector of shape (n,), or TypeError/ValueError naming it."""
    a = real_array(x, name, f"a vector of {n} numbers")
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {a.shape}")
    msg = nonfinite_message(name, a, (n,))
    if msg:
        raise ValueError(msg)
    return a


def as_scalar(x: object, name: str, unit: str = "", positive: bool = False) -> float:
    """``x`` as a finite real number (> 0 with ``positive``), or TypeError/ValueError naming
    it. Strings are refused even when they spell a number."""
    a = real_array(x, name, f"a number{unit}")
    if a.ndim != 0:
        raise ValueError(f"{name}: expected a number{unit}, got an array of shape {a.shape}")
    v = float(a)
    if not np.isfinite(v) or (positive and not v > 0):
        raise ValueError(f"{name}: expected a finite number{' > 0' if positive else ''}{unit}, "
                         f"got {v!r}")
    return v


def as_integer(x: object, name: str, minimum: int | None = None) -> int:
    """``x`` as a Python int (bool excluded) of at least ``minimum``, or TypeError/ValueError."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
        raise TypeError(f"{name}: expected an integer, got {type(x).__name__} {x!r}")
    if minimum is not None and x < minimum:
        raise ValueError(f"{name}: expected an integer >= {minimum}, got {x}")
    return int(x)


def _expected(tail: tuple[int, ...]) -> str:
    return f"{tail} or (N, {', '.join(map(str, tail))})"


def nonfinite_message(name: str, a: np.ndarray, tail: tuple[int, ...]) -> str | None:
    """Describe the first NaN/inf in ``a``, or None when it is all finite."""
    bad = np.argwhere(~np.isfinite(a))
    if bad.size == 0:
        return None
    idx = tuple(int(i) for i in bad[0])
    where = f"row {idx[0]}, " if a.ndim > len(tail) else ""
    return f"{name}: contains NaN or inf ({where}index {idx[-len(tail):]}: {a[idx]})"


class KernelCall:
    """A generated kernel with its single and batch C entry points (through cffi), bound to
    one model vector ``theta`` (a validated read-only float64 array, kept alive here and
    passed first to C).

    ``general`` is the complete call: conversion, checks, the C call and the errors. The
    fast path (:func:`fast_kernel`) hands it every call it does not take itself.
    """

    def __init__(self, ffi: Any, lib: Any, symbol: str, in_names: Sequence[str],
                 in_shape: tuple[int, ...], out_shape: tuple[int, ...], theta: np.ndarray,
                 where: str = "", explain: Callable[[], str] | None = None) -> None:
        # where: who failed in the user's terms ("robot 'ur5' forward_dynamics"), never the
        # C symbol; explain(): why a finite input gave a non-finite result
        self.where, self.explain = where or symbol, explain
        self.theta = theta
        self.theta_buf = ffi.from_buffer("double[]", theta)
        self.c_single: Callable = getattr(lib, symbol)  # (theta, inputs..., output)
        self.single: Callable = partial(self.c_single, self.theta_buf)
        self.batch: Callable = getattr(lib, symbol + "_batch")
        self._addresses: dict[tuple[str, int], int] = {}  # shared by with_theta copies
        self.symbol = symbol
        self.in_names = tuple(in_names)
        self.in_shape = in_shape
        self.out_shape = out_shape
        self.ffi, self.lib = ffi, lib
        self.buf = partial(ffi.from_buffer, "double[]")
        if len(self.in_names) not in (1, 2, 3):
            raise ValueError(f"{symbol}: kernels take 1 to 3 array inputs")

    def with_theta(self, theta: np.ndarray) -> KernelCall:
        """The same kernel bound to another model vector ``theta`` (validated, read-only);
        no symbol lookup or signature check, so cheap."""
        new = object.__new__(KernelCall)
        new.__dict__.update(self.__dict__)
        new.theta, new.theta_buf = theta, self.ffi.from_buffer("double[]", theta)
        new.single = partial(self.c_single, new.theta_buf)
        return new

    def general(self, *xs: object) -> np.ndarray:
        """Convert (or reject) the inputs, call C, raise on a non-finite input or result."""
        arrays = [as_array(x, name, self.in_shape) for x, name in zip(xs, self.in_names)]
        ndims = {a.ndim for a in arrays}
        if len(ndims) > 1:
            shapes = ", ".join(f"{n}={a.shape}" for n, a in zip(self.in_names, arrays))
            raise ValueError(f"mixed single state and batch arguments: {shapes}")
        buf = self.buf
        if arrays[0].ndim == len(self.in_shape):
            out = np.empty(self.out_shape)
            status = self.single(*[buf(a) for a in arrays], buf(out))
            if status:
                self._raise(status, arrays, None)
            return out
        count = {a.shape[0] for a in arrays}
        if len(count) > 1:
            shapes = ", ".join(f"{n}={a.shape}" for n, a in zip(self.in_names, arrays))
            raise ValueError(f"batch arguments differ in length: {shapes}")
        n_rows = count.pop()
        out = np.empty((n_rows,) + self.out_shape)
        if n_rows == 0:
            return out
        failed = self.batch(n_rows, self.theta_buf, *[buf(a) for a in arrays], buf(out))
        if failed:
            row = failed - 1
            status = self.single(*[buf(np.ascontiguousarray(a[row])) for a in arrays],
                                 buf(np.empty(self.out_shape)))
            self._raise(status, arrays, row)
        return out

    def address(self, symbol: str, inputs: int) -> int:
        """The C address of ``symbol``, after checking its cffi type has the signature the
        fast path will call it with (theta, ``inputs`` double pointers, then the output)."""
        hit = self._addresses.get((symbol, inputs))
        if hit is not None:
            return hit
        fn = self.ffi.addressof(self.lib, symbol)
        args = self.ffi.typeof(fn).args
        want = ["long"] * (symbol.endswith("_batch")) + ["double *"] * (inputs + 2)
        got = [t.cname.replace("const ", "") for t in args]
        if got != want:
            raise TypeError(f"{symbol}: expected C arguments ({', '.join(want)}), "
                            f"got ({', '.join(got)})")
        self._addresses[symbol, inputs] = address = int(self.ffi.cast("uintptr_t", fn))
        return address

    def _raise(self, status: int, arrays: list[np.ndarray], row: int | None) -> None:
        for name, a in zip(self.in_names, arrays):
            msg = nonfinite_message(name, a if row is None else a[row], self.in_shape)
            if msg:
                at = "" if row is None else f" (batch row {row})"
                raise ValueError(msg + at)
        at = "" if row is None else f" at batch row {row}"
        why = self.explain() if self.explain else ("the state overflows or the mass matrix "
                                                    "is singular")
        raise FloatingPointError(f"{self.where}: result is not finite{at} (status {status}); "
                                 f"{why}")


def fast_kernel(call: KernelCall, name: str) -> Kernel:
    """``call`` behind the direct C path: a callable taking the inputs (positionally or by
    their names) that returns the output array; ``name`` is used in argument-count errors.

    Exact float64 arrays, aligned and C-contiguous, all (n,) or all (N, n), cost ~0.1 µs
    plus the kernel; everything else goes to ``call.general`` with identical results.
    """
    (n,) = call.in_shape
    nin = len(call.in_names)
    return Kernel(call.address(call.symbol, nin), call.address(call.symbol + "_batch", nin),
                  call.in_names, n, call.out_shape, call.general, name, call.theta)
