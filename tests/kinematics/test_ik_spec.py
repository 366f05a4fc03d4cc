"""The IK entries of the spec (codegen/spec.py IK_FUNCTIONS) against the compiled C: every
function the spec names is in the library with the C types the spec gives, in order, and
the header's constants agree with it. The library's types come from the header through
cffi's C parser, not from the spec, so a spec that drifts from the C fails here."""

from __future__ import annotations

from pathlib import Path

import pytest
from irb140_fast.codegen.spec import IK_FUNCTIONS, IK_SOLUTIONS

import irb140_fast as irb
from irb140_fast import _cconst

# cffi's spelling of the spec's C types (const is not part of cffi's type names).
CFFI = {"const double*": "double *", "double*": "double *", "int*": "int *", "int": "int",
        "long": "long"}


def _types(ffi, fn) -> tuple[str, list[str]]:
    t = ffi.typeof(fn)
    return t.result.cname, [a.cname for a in t.args]


@pytest.mark.parametrize("spec", IK_FUNCTIONS, ids=lambda f: f.name)
def test_every_ik_function_of_the_spec_is_in_the_library(spec) -> None:
    ffi, lib, prefix = irb.IRB140().c_library
    forms = [(spec.symbol(prefix), spec.batch_only)]
    if spec.batch:
        forms.append((spec.batch_symbol(prefix), True))
    for symbol, batch in forms:
        result, args = _types(ffi, getattr(lib, symbol))
        want = (["long"] if batch else []) + ["double *"]  # count, theta
        want += [CFFI[a.ctype] for a in spec.args]
        assert (result, args) == ("long" if batch else "int", want), symbol


def test_spec_declarations_are_the_headers() -> None:
    """Each prototype the spec renders is a line of the committed header, verbatim."""
    header = (Path(__file__).resolve().parents[2] / "generated" / "irb140" / "irb140_ik.h")
    lines = set(header.read_text().splitlines())
    for f in IK_FUNCTIONS:
        assert f.declaration("irb140") in lines
        if f.batch:
            assert f.batch_declaration("irb140") in lines


def test_constants_agree() -> None:
    assert _cconst.IK_SOLUTIONS == IK_SOLUTIONS
    ik = next(f for f in IK_FUNCTIONS if f.name == "ik")
    assert IK_SOLUTIONS == 8  # the OPW and UR classes: 2 shoulders x 2 elbows x 2 wrists
    assert ik.arg("q").dims(6) == (8, 6) and ik.arg("status").dims(6) == (8,)
