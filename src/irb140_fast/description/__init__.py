"""Robot descriptions (URDF, DH tables in TOML) → the numeric :class:`~irb140_fast.model.Chain`."""

from .dh import load_dh
from .urdf import load_urdf

__all__ = ["load_dh", "load_urdf"]
