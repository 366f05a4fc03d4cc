"""Extra generated sources beside the dynamics kernels: the closed-form IK.

``write_extras(chain, directory, prefix)`` writes ``<prefix>_ik.c`` and ``<prefix>_ik.h``
into the generated directory when the chain is in the closed-form class (see
:mod:`.ik_geometry`) and returns their manifest entries (kernel name → op counts). A chain
outside the class gets no IK files (and any stale ones are removed).
"""

from __future__ import annotations

from pathlib import Path

from irb140_fast.model import Chain

from .ik_emit import emit_ik


def write_extras(chain: Chain, directory: Path, prefix: str) -> dict:
    """Write the IK sources for ``chain`` if it has a closed form; return manifest entries."""
    header, source = directory / f"{prefix}_ik.h", directory / f"{prefix}_ik.c"
    out = emit_ik(chain, prefix)
    if out is None:
        header.unlink(missing_ok=True)
        source.unlink(missing_ok=True)
        return {}
    h, c, ops = out
    header.write_text(h)
    source.write_text(c)
    return {"ik": ops}
