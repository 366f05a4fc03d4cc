"""``irb140-fast generate``: a robot description → a self-contained C library in ``--out``.

Everything is checked before anything is written (the output directory, the prefix, the
locks, sympy, the description); the library is written into a temporary directory beside
``--out`` and moved into place, so a refused or failed run leaves nothing behind.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import re
import shutil
import tempfile
import textwrap
from pathlib import Path
from typing import Any

from ..description import load_dh, load_urdf
from ..model import Chain
from . import outputs, terminal
from .codes import OK, CommandError

URDF_SUFFIXES = (".urdf", ".xml")
DH_SUFFIXES = (".toml",)
C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def add_parser(sub: Any, epilog: str) -> None:
    """Register ``generate`` and its flags on ``sub`` (``add_subparsers()``'s result)."""
    g = sub.add_parser(
        "generate", help="write a self-contained C library of a robot (needs sympy)",
        epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "Generate the C kinematics and dynamics of a robot (and its closed-form IK, if "
            "it has one) into --out, with the headers they include, manifest.json, a "
            "Makefile, a CMakeLists.txt and example.c. Build it with `make -C DIR` or "
            "`cmake -S DIR -B DIR/build && cmake --build DIR/build`.", 79))
    g.add_argument("file", metavar="FILE", help="URDF (.urdf, .xml) or DH table (.toml); "
                   "other names are read as URDF if the text starts with '<'")
    g.add_argument("--out", required=True, metavar="DIR",
                   help="new or empty output directory; its parent must exist")
    g.add_argument("--tool", metavar="LINK", help="URDF tool link (default: the deepest link)")
    g.add_argument("--locked", nargs="+", action="extend", default=[], metavar="J=V",
                   help="URDF joints to lock at a value (rad or m), e.g. "
                   "panda_finger_joint1=0.04")
    g.add_argument("--prefix", metavar="NAME",
                   help="C identifier prefixing every symbol (default: from the robot name)")


def generate(args: argparse.Namespace) -> int:
    """Check, load, generate into a temporary directory, move it to ``--out``."""
    out = outputs.writable_dir("--out", args.out)
    if out.exists() and any(out.iterdir()):
        raise CommandError(f"--out {args.out}: exists and is not empty; give a new or an "
                           "empty directory")
    prefix = _prefix(args.prefix)
    locked = _locks(args.locked)
    if importlib.util.find_spec("sympy") is None:
        raise CommandError("generate needs sympy: pip install 'irb140-fast[codegen]'")
    chain = load_description(args.file, args.tool, locked)
    from ..codegen.standalone import write_library  # imports sympy: only for this command

    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.absolute().parent))
    try:
        tmp.chmod(0o777 & ~_umask())  # mkdtemp's 0o700 is for its own privacy, not ours
        files = write_library(chain, tmp, prefix)
        os.replace(tmp, out)  # replaces an empty directory too (POSIX rename)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    terminal.out(f"generated robot {chain.name!r} ({chain.n} joints) into {out}: "
                 + ", ".join(p.name for p in files))
    terminal.out(f"build: make -C {out}   or   cmake -S {out} -B {out}/build && "
                 f"cmake --build {out}/build")
    return OK


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def load_description(file: str, tool: str | None, locked: dict[str, float]) -> Chain:
    """The chain of a URDF or DH file (by suffix, else by its first character)."""
    path = Path(file)
    if not path.is_file():
        raise CommandError(f"FILE {file}: " + ("is a directory" if path.is_dir()
                                               else "no such file"))
    if _is_urdf(path):
        return load_urdf(path, tool=tool, locked=locked or None)
    if tool is not None or locked:
        flag = "--tool" if tool is not None else "--locked"
        raise CommandError(f"{flag}: applies to URDF files only; {file} is a DH table (its "
                           "tool is its [tool] table)")
    return load_dh(path)


def _is_urdf(path: Path) -> bool:
    suffix = path.suffix.lower()
    if suffix in URDF_SUFFIXES or suffix in DH_SUFFIXES:
        return suffix in URDF_SUFFIXES
    try:
        with path.open("rb") as fh:
            head = fh.read(256).lstrip()
    except OSError as exc:
        raise CommandError(f"FILE {path}: cannot read ({exc.strerror or exc})") from None
    return head.startswith(b"<")


def _prefix(text: str | None) -> str | None:
    if text is not None and not C_IDENTIFIER.fullmatch(text):
        raise CommandError(f"--prefix {text!r}: expected a C identifier (letters, digits, "
                           "'_', not starting with a digit)")
    return text


def _locks(items: list[str]) -> dict[str, float]:
    locks: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not sep or not name or not math.isfinite(number):
            raise CommandError(f"--locked {item}: expected JOINT=VALUE with a finite number "
                               "(rad or m), e.g. panda_finger_joint1=0.04")
        if name in locks:
            raise CommandError(f"--locked {item}: joint {name!r} is locked twice")
        locks[name] = number
    return locks
