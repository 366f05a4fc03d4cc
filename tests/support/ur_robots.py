"""The UR3, UR5 and UR10 of ``example-robot-data`` (test extra): URDF paths in its package
data (no import of the package: its Python module is not needed, only the files)."""

from __future__ import annotations

from pathlib import Path

from .robot_data import robot_data_file

UR_NAMES = ("ur3", "ur5", "ur10")


def ur_urdf(name: str) -> Path:
    """Path of ``<name>_robot.urdf`` (full ±2π joint ranges, tool frame ``tool0``)."""
    return robot_data_file(f"robots/ur_description/urdf/{name}_robot.urdf")
