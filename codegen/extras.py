"""Extra generated sources beside the dynamics kernels (closed-form IK lands here).

``write_extras(chain, directory, prefix)`` writes any further ``<prefix>_*.c/.h`` files into
the generated directory and returns their manifest entries (kernel name → op counts).
"""

from __future__ import annotations

from pathlib import Path

from irb140_fast.model import Chain


def write_extras(chain: Chain, directory: Path, prefix: str) -> dict:
    """No extra kernels yet."""
    return {}
