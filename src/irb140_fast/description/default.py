"""The description packaged with irb140_fast (the ABB IRB 140), shared by compiler and runtime.

``DEFAULT_URDF`` is the URDF file, ``DEFAULT_PREFIX`` the C prefix its generated code uses
(``generated/irb140/irb140*.c``), ``DATA`` the package data folder holding it.
"""

from __future__ import annotations

from pathlib import Path

DATA = Path(__file__).resolve().parent.parent / "data"
DEFAULT_URDF = DATA / "irb140.urdf"
DEFAULT_PREFIX = "irb140"
