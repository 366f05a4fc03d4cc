"""cffi build script for the prebuilt IRB 140 extension (named in setup.py)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _cffi_build import make_builder  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ffibuilder = make_builder("irb140_fast._irb140", ROOT / "generated" / "irb140",
                          relative=True)

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
