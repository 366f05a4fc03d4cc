"""URDFs shipped in ``example-robot-data``'s wheel (test extra), found by path suffix in its
package data (its Python module is not imported: only the files are needed)."""

from __future__ import annotations

from importlib import metadata
from pathlib import Path


def robot_data_file(suffix: str) -> Path:
    """Path of the package-data file ending in ``suffix`` (e.g.
    ``"robots/ur_description/urdf/ur5_robot.urdf"``); FileNotFoundError if absent."""
    for f in metadata.files("example-robot-data") or []:
        if str(f).endswith(suffix):
            return Path(str(f.locate()))
    raise FileNotFoundError(f"{suffix} is not in example-robot-data's package data")
