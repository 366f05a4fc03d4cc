"""``--robot FILE [--tool LINK] [--locked JOINT=VALUE ...]``: the user's arm for a command.

A ``.urdf`` (or ``.xml``) file is a URDF, anything else a DH table (TOML). Warnings about
the model (massless links, implausible inertias) are printed once as one line each.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from ..errors import ModelWarning
from ..robot import Robot
from .codes import USAGE, CommandError

URDF_SUFFIXES = (".urdf", ".xml")


def add_flags(p: argparse.ArgumentParser) -> None:
    """The --robot, --tool and --locked flags of a subcommand."""
    p.add_argument("--robot", metavar="FILE", help="the arm: a URDF (.urdf) or a DH table "
                   "(TOML); default the IRB 140")
    p.add_argument("--tool", metavar="LINK", help="URDF only: the tool link (default: the "
                   "deepest link)")
    p.add_argument("--locked", metavar="JOINT=VALUE", nargs="+", action="extend",
                   help="URDF only: lock these joints at these values (rad or m); joints "
                   "off the base-to-tool path are locked at 0 anyway")


def load(args: argparse.Namespace) -> Robot | None:
    """The robot the flags name, or None (the IRB 140) when --robot is not given."""
    if args.robot is None:
        if args.tool is not None or args.locked:
            raise CommandError("--tool and --locked describe the arm of --robot FILE; give "
                               "--robot", USAGE)
        return None
    path = Path(args.robot)
    if not path.is_file():
        what = "is a directory" if path.is_dir() else "no such file"
        raise CommandError(f"--robot {args.robot}: {what}; expected a URDF or a DH table")
    urdf = path.suffix.lower() in URDF_SUFFIXES
    if not urdf and (args.tool is not None or args.locked):
        raise CommandError(f"--tool and --locked apply to a URDF; --robot {args.robot} is "
                           "read as a DH table (TOML)", USAGE)
    locked = _locked(args.locked or [])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ModelWarning)
        robot = (Robot.from_urdf(path, tool=args.tool, locked=locked or None) if urdf
                 else Robot.from_dh(path))
    for w in caught:
        print(f"irb140-fast: warning: {w.message}", file=sys.stderr)
    return robot


def _locked(items: list[str]) -> dict[str, float]:
    """``["j1=0.04", ...]`` as {joint: value}; a malformed item is a usage error."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            if not sep or not name:
                raise ValueError
            out[name] = float(value)
        except ValueError:
            raise CommandError(f"--locked {item}: expected JOINT=VALUE (a joint name and a "
                               "number, rad or m)", USAGE) from None
    return out
