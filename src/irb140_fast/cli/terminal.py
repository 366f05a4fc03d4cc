"""Output for a terminal or a log: lines that fit, a progress line only where it can be
redrawn, and quiet exits when the reader of a pipe goes away (``irb140-fast list | head``).

Standard library only: the one redrawn line does not need tqdm or rich, and the command must
work without the ``study`` extra.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import sys
import textwrap
from typing import TextIO

_reader_gone = False  # stdout's pipe was closed: further output is dropped


def reset() -> None:
    """Forget a closed stdout (``main`` may run several times in one process)."""
    global _reader_gone
    _reader_gone = False


def out(text: str = "") -> bool:
    """Print ``text`` to stdout now; False (and nothing printed, no traceback at exit) once
    the reader has closed the pipe, so a command can stop or finish its files quietly."""
    global _reader_gone
    if _reader_gone:
        return False
    try:
        print(text, flush=True)
        return True
    except BrokenPipeError:
        _reader_gone = True
        silence_stdout()
        return False


def silence_stdout() -> None:
    """Point stdout at /dev/null: Python's flush at exit must not fail on the closed pipe."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # not a real file (captured output): nothing to flush
        pass


def width() -> int:
    """Columns to fill on stdout: the terminal's (or $COLUMNS), 80 in a log, within 40–100."""
    return max(40, min(100, shutil.get_terminal_size((80, 24)).columns))


def wrapped(label: str, text: str, columns: int, indent: int = 2, field: int = 15) -> str:
    """``label`` then ``text`` wrapped to ``columns``, continuation lines aligned."""
    head = " " * indent + f"{label:<{field}}"
    return textwrap.fill(text, columns, initial_indent=head,
                         subsequent_indent=" " * (indent + field), break_on_hyphens=False)


class ProgressStream:
    """A text stream for a progress bar that redraws its line with carriage returns.

    On a terminal, each drawn line is cut to the terminal's width (a longer one wraps and
    ``\\r`` can no longer redraw it). Anywhere else (a file, a pipe, CI) each drawn state —
    one per finished item — becomes a line of its own, and no ``\\r`` reaches the log.
    """

    def __init__(self, stream: TextIO, tty: bool | None = None) -> None:
        self.stream = stream
        self.tty = _isatty(stream) if tty is None else tty
        self.line = ""

    def write(self, text: str) -> int:
        for piece in re.split(r"(\r|\n)", text):
            if piece == "\r":  # a new state of the line begins
                self._end(newline=False)
            elif piece == "\n":
                self._end(newline=True)
            else:
                self.line += piece
        return len(text)

    def flush(self) -> None:
        """A drawn state is complete: show it (terminal) or log it as a line."""
        if self.tty:
            self._draw("")
        else:
            self._end(newline=False)
        try:
            self.stream.flush()
        except (BrokenPipeError, ValueError):
            pass

    def _end(self, newline: bool) -> None:
        if self.tty and newline:
            self._draw("\n")
        elif not self.tty and self.line.strip():
            self._emit(self.line.rstrip() + "\n")
        self.line = ""

    def _draw(self, end: str) -> None:
        if not self.line:  # nothing new: keep what is on screen
            if end:
                self._emit(end)
            return
        columns = _columns(self.stream)
        self._emit("\r" + self.line.rstrip()[:columns - 1].ljust(columns - 1) + end)

    def _emit(self, text: str) -> None:
        try:
            self.stream.write(text)
        except (BrokenPipeError, ValueError):  # the log's reader is gone: keep working
            pass


def run_block(s: dict, columns: int) -> str:
    """A run's summary (``SimResult.summary()``) as lines no wider than ``columns``."""
    lines = [f"{s['scenario']}: {s['case']}"]
    control = (f"zero-order hold at {1 / s['sample_period_s']:g} Hz" if s["control"] == "zoh"
               else f"continuous, sampled every {s['sample_period_s']:g} s")
    lines.append(wrapped("controller", s["controller"], columns))
    lines.append(wrapped("integration", f"{s['integrator']}, dt {s['dt_s']:g} s, "
                         f"{s['steps']} steps, {_seconds(s['wall_time_s'])} wall", columns))
    lines.append(wrapped("control", control, columns))
    lines.append(wrapped("status", s["message"], columns))
    if s["status"] != "ok":
        return "\n".join(lines)
    tool = (s.get("notes") or {}).get("tool")
    if tool:
        lines += [wrapped(f"tool {what}", _tool_text(tool, key, unit), columns)
                  for what, key, unit in (("position", "position_error_mm", "mm"),
                                          ("rotation", "orientation_error_mrad", "mrad"))]
    first = s["first_joint_limit"]
    lines.append(wrapped("joint limits", "not left" if first is None else
                         f"first left by j{first['joint']} at {first['time_s']:.3g} s",
                         columns))
    lines += _joint_table(s)
    return "\n".join(lines)


_COLUMNS = [("max |e|", "rad", "max_abs_error_rad_per_joint"),
            ("RMS |e|", "rad", "rms_error_rad_per_joint"),
            ("final |e|", "rad", "final_error_rad_per_joint"),
            ("peak |τ|", "N·m", "max_abs_torque_nm_per_joint"),
            ("saturated", "s", "saturation_time_s_per_joint"),
            ("off limits", "s", "joint_limit_time_s_per_joint")]


def _joint_table(s: dict) -> list[str]:
    """Per joint rows, 73 characters wide whatever the number of joints."""
    rows = ["  joint" + "".join(f"{h:>11}" for h, _, _ in _COLUMNS),
            "       " + "".join(f"{u:>11}" for _, u, _ in _COLUMNS)]
    for j in range(len(s["max_abs_error_rad_per_joint"])):
        rows.append(f"  j{j + 1:<4}" + "".join(f"{_num(s[key][j]):>11}" for _, _, key in _COLUMNS))
    return rows


def _tool_text(tool: dict, key: str, unit: str) -> str:
    """Max, RMS and final tool error (``notes["tool"]`` of a task-space run)."""
    return (f"max {_num(tool['max_' + key])}, RMS {_num(tool['rms_' + key])}, final "
            f"{_num(tool['final_' + key])} ({unit})")


def _seconds(t: float) -> str:
    return f"{t * 1e3:.3g} ms" if t < 1 else f"{t:.3g} s"


def _num(x: float | None) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.3g}"


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _columns(stream: TextIO) -> int:
    try:
        return max(20, os.get_terminal_size(stream.fileno()).columns)
    except (AttributeError, OSError, ValueError):
        return 80
