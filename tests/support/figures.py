"""Counts of what the tests compared, printed at the end of the run (see conftest.py)."""

from __future__ import annotations

COUNTS: dict[str, int] = {"robots compiled": 0, "random states compared": 0,
                          "malformed descriptions tried": 0, "fuzz examples": 0}


def count(what: str, k: int = 1) -> None:
    """Add ``k`` to the figure ``what``."""
    COUNTS[what] = COUNTS.get(what, 0) + k
