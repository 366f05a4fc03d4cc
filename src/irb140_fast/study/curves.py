"""What the curves of a figure need before they are drawn, with no matplotlib: log10 of
errors with exact zeros kept apart (not clipped into a wall at a floor), and which curves
coincide on the page (so the legend can say so and the styles keep both visible)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Two curves coincide on a panel when they differ nowhere by more than this fraction of
#: the panel's vertical span: about a line width at the figures' sizes.
COINCIDE_FRACTION = 0.01
#: Gap between the lowest nonzero value and the "exact 0" band of a log panel, decades.
ZERO_GAP = 1.0


@dataclass(frozen=True)
class LogCurve:
    """log10 |e| where e ≠ 0 (NaN where e is exactly 0), and the mask of exact zeros."""

    log: np.ndarray
    zero: np.ndarray

    def drawn(self, band: float) -> np.ndarray:
        """The values as drawn: the exact zeros on the ``band`` line."""
        return np.where(self.zero, band, self.log)


def log_curve(e: np.ndarray, scale: float = 1.0) -> LogCurve:
    """log10 |scale · e| of an error array (any shape); exact zeros marked, never floored."""
    a = np.abs(scale * np.asarray(e, dtype=float))
    zero = a == 0.0
    with np.errstate(divide="ignore"):
        log = np.where(zero, np.nan, np.log10(np.where(zero, 1.0, a)))
    return LogCurve(log, zero)


def zero_band(curves: list[LogCurve]) -> float | None:
    """Where the exact zeros of these curves are drawn: ``ZERO_GAP`` decades below the
    lowest nonzero finite value (one decade below 0 if every value is zero); None when no
    curve has an exact zero, so the axis starts at the data."""
    if not any(c.zero.any() for c in curves):
        return None
    finite = [c.log[np.isfinite(c.log)] for c in curves]
    lows = [float(f.min()) for f in finite if f.size]
    return float(np.floor(min(lows)) - ZERO_GAP) if lows else -ZERO_GAP


def span(curves: list[np.ndarray]) -> float:
    """Vertical extent of these curves together (finite values only), 0 if none."""
    finite = [c[np.isfinite(c)] for c in curves]
    finite = [f for f in finite if f.size]
    if not finite:
        return 0.0
    return float(max(f.max() for f in finite) - min(f.min() for f in finite))


def coincide(ta: np.ndarray, a: np.ndarray, tb: np.ndarray, b: np.ndarray,
             tolerance: float) -> bool:
    """Whether curve (tb, b) lies within ``tolerance`` of (ta, a) everywhere: the same time
    range, b interpolated onto ta's samples; NaN (not drawn) must match NaN."""
    if ta.size == 0 or tb.size == 0:
        return False
    if abs(ta[0] - tb[0]) > 1e-9 or abs(ta[-1] - tb[-1]) > 1e-9:
        return False
    if ta.shape != tb.shape or not np.array_equal(ta, tb):
        b = np.interp(ta, tb, b)
    gaps = np.isnan(a), np.isnan(b)
    if not np.array_equal(*gaps):
        return False
    both = ~gaps[0]
    return bool(np.all(np.abs(a[both] - b[both]) <= tolerance))


def coincidences(t: list[np.ndarray], panels: list[list[np.ndarray]],
                 extra: list[np.ndarray] | None = None) -> list[list[int | None]]:
    """For curve k on panel j, the first earlier curve it coincides with there (or None).

    Args:
        t: per curve, its (N_k,) sample times.
        panels: per curve, its values on each panel: panels[k][j] is (N_k,).
        extra: values of other curves on each panel (references drawn on top), counted in
            the panel's span only.
    Returns: same[k][j] — an index i < k, or None.
    """
    n_panels = len(panels[0]) if panels else 0
    same: list[list[int | None]] = [[None] * n_panels for _ in panels]
    for j in range(n_panels):
        values = [p[j] for p in panels] + ([extra[j]] if extra is not None else [])
        tolerance = COINCIDE_FRACTION * span(values)
        for k in range(len(panels)):
            for i in range(k):
                if coincide(t[i], panels[i][j], t[k], panels[k][j], tolerance):
                    same[k][j] = i
                    break
    return same


def joint_list(joints: list[int]) -> str:
    """1-based joint numbers as "1, 3–6"."""
    runs: list[list[int]] = []
    for j in sorted(joints):
        if runs and j == runs[-1][-1] + 1:
            runs[-1].append(j)
        else:
            runs.append([j])
    return ", ".join(f"{r[0]}" if len(r) == 1 else f"{r[0]}–{r[-1]}" for r in runs)


def coincidence_note(same: list[int | None], names: list[str],
                     panels: list[str] | None = None) -> str:
    """ " (= A; = B on joints 2, 4)": what a curve's legend entry says it coincides with;
    "" if nothing. ``same`` is the curve's row of :func:`coincidences`, ``names`` the
    earlier curves' labels, ``panels`` the panels' names (default: joints 1, 2, ...)."""
    by_curve: dict[int, list[int]] = {}
    for j, i in enumerate(same):
        if i is not None:
            by_curve.setdefault(i, []).append(j + 1)
    parts = []
    for i, on in by_curve.items():
        where = "" if len(on) == len(same) else _where(on, panels)
        parts.append(f"= {names[i]}{where}")
    return f" ({'; '.join(parts)})" if parts else ""


def _where(on: list[int], panels: list[str] | None) -> str:
    if panels is None:
        return f" on joint{'s' if len(on) > 1 else ''} {joint_list(on)}"
    return " on the " + " and ".join(panels[j - 1] for j in on)


def styles(same: list[list[int | None]]) -> list[dict]:
    """Line styles that keep coinciding curves visible: a curve that lies on an earlier one
    anywhere is dashed (then dotted, dash-dotted for the next ones), narrower, drawn over
    it; a curve that others lie on is drawn wider and solid."""
    patterns = [(0, (4, 2)), (0, (1, 1.5)), (0, (5, 2, 1, 2)), (2, (4, 2))]
    covered = {i for row in same for i in row if i is not None}
    out, rank = [], 0
    for k, row in enumerate(same):
        if any(i is not None for i in row):
            out.append({"ls": patterns[rank % len(patterns)], "lw": 1.1, "zorder": 3 + rank})
            rank += 1
        elif k in covered:
            out.append({"ls": "-", "lw": 2.8, "zorder": 2, "alpha": 0.55})
        else:
            out.append({"ls": "-", "lw": 1.0, "zorder": 2})
    return out


def column(curve: LogCurve, j: int) -> LogCurve:
    """Panel ``j`` of an (N, n) log curve."""
    return LogCurve(curve.log[:, j], curve.zero[:, j])
