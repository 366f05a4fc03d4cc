"""The Franka Panda of ``example-robot-data`` (test extra) with its fingers locked: the two
finger joints made fixed (at 0), so the chain is the 7-DOF arm and the hand is a rigid tool."""

from __future__ import annotations

import re
from pathlib import Path

from .robot_data import robot_data_file

_WANT = "robots/panda_description/urdf/panda.urdf"


def panda_urdf() -> Path:
    return robot_data_file(_WANT)


def locked_panda_urdf(out_dir: Path) -> Path:
    """A copy of panda.urdf whose finger joints are fixed (mesh paths left as they are)."""
    text = panda_urdf().read_text()
    locked = re.sub(r'(<joint name="panda_finger_joint\d" type=")prismatic(")', r"\1fixed\2", text)
    if locked == text:
        raise ValueError("panda.urdf: no prismatic finger joints found to lock")
    path = Path(out_dir) / "panda_locked.urdf"
    path.write_text(locked)
    return path
