"""Output paths checked before anything runs: a run of minutes must not end in a traceback
because its ``--json`` cannot be written, and a refused command must leave nothing behind.

Writability is probed by creating and removing a temporary file: ``os.access`` says yes to
root everywhere, also where the kernel refuses (read-only mounts, /proc, /sys).
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
from pathlib import Path

from .codes import CommandError

#: Figure resolutions accepted (dots per inch): a 10 × 5 in figure from 50 × 26 px to
#: 6000 × 3100 px; beyond that a figure takes seconds and hundreds of MB.
DPI_RANGE = (5, 600)


def writable_file(flag: str, text: str, suffix: str | None = None) -> Path:
    """The file ``text`` (as given to ``flag``) can be created or replaced.

    Raises CommandError naming the path and the problem: a directory, a wrong suffix, a
    missing or unwritable parent, an existing non-regular or unwritable file.
    """
    path = Path(text)
    if text.endswith(("/", os.sep)) or path.is_dir():
        raise CommandError(f"{flag} {text}: is a directory; expected a file name"
                           + (f" ending in {suffix}" if suffix else ""))
    if suffix is not None and path.suffix.lower() != suffix:
        raise CommandError(f"{flag} {text}: expected a file name ending in {suffix}")
    _writable_directory(flag, text, path.parent)
    if path.exists() and not path.is_file():
        raise CommandError(f"{flag} {text}: exists and is not a regular file")
    if path.exists() and not os.access(path, os.W_OK):
        raise CommandError(f"{flag} {text}: exists and is not writable")
    return path


def writable_dir(flag: str, text: str) -> Path:
    """The directory ``text`` exists and is writable, or can be created in an existing
    writable parent (only the last component is ever created: no surprise trees)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise CommandError(f"{flag} {text}: exists and is not a directory")
    if path.exists():
        _writable_directory(flag, text, path)
    else:
        _writable_directory(flag, text, path.parent)
    return path


def distinct(named: dict[str, Path | None]) -> None:
    """No two output flags name the same file."""
    seen: dict[Path, str] = {}
    for flag, path in named.items():
        if path is None:
            continue
        key = path.resolve()
        if key in seen:
            raise CommandError(f"{seen[key]} and {flag} name the same file: {path}")
        seen[key] = flag


def dpi(value: int) -> int:
    """A figure resolution inside DPI_RANGE."""
    low, high = DPI_RANGE
    if not low <= value <= high:
        raise CommandError(f"--dpi {value}: expected a resolution from {low} to {high} dots "
                           "per inch")
    return value


def need(module: str, why: str, extra: str = "study") -> None:
    """The optional dependency ``module`` is installed, else a line saying how to get it."""
    if importlib.util.find_spec(module) is None:
        raise CommandError(f"{why} needs {module}: pip install 'irb140-fast[{extra}]'")


def _writable_directory(flag: str, text: str, directory: Path) -> None:
    where = directory if str(directory) else Path(".")
    if not where.exists():
        raise CommandError(f"{flag} {text}: directory {where} does not exist")
    if not where.is_dir():
        raise CommandError(f"{flag} {text}: {where} is not a directory")
    try:
        fd, probe = tempfile.mkstemp(prefix=".irb140-fast-probe-", dir=where)
    except OSError as exc:
        raise CommandError(f"{flag} {text}: cannot write in {where} "
                           f"({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)
