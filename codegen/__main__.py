"""``python -m irb140_fast.codegen``: generate C for a robot description.

Examples:
    python -m irb140_fast.codegen --urdf robot.urdf --tool tool0 --out generated/my_robot
    python -m irb140_fast.codegen --default --out generated/irb140
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from irb140_fast.description import load_dh, load_urdf
from irb140_fast.description.default import DEFAULT_PREFIX, DEFAULT_URDF

from .emit import write


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m irb140_fast.codegen", description=__doc__)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--urdf", type=Path, help="URDF file")
    src.add_argument("--dh", type=Path, help="DH table (TOML)")
    src.add_argument("--default", action="store_true", help="the packaged IRB 140 URDF")
    ap.add_argument("--tool", default=None, help="tool link name (URDF; default: the deepest link)")
    ap.add_argument("--prefix", default=None, help="C prefix (default: from the robot name)")
    ap.add_argument("--out", type=Path, required=True, help="output directory")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.default:
        chain, prefix = load_urdf(DEFAULT_URDF, tool="tool0"), DEFAULT_PREFIX
    elif args.urdf:
        chain, prefix = load_urdf(args.urdf, tool=args.tool), args.prefix
    else:
        chain, prefix = load_dh(args.dh), args.prefix
    write(chain, args.out, prefix)
    print(f"generated {args.out} in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
