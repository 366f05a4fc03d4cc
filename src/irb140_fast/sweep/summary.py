"""summary.md: how many runs ended how, and error quantiles per status and per grid cell."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .spec import Sweep

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
#: Figures summarised per status (NaN unless "ok": a diverged run reports none).
FIGURES = (("max_error_rad", "max \\|e\\| (rad)"), ("rms_error_rad", "RMS e (rad)"),
           ("peak_torque_nm", "peak \\|τ\\| (N·m)"))


def _fmt(x: float) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{x:.3g}"


def _quantile_cells(values: pd.Series) -> list[str]:
    v = values.to_numpy(dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return ["—"] * len(QUANTILES)
    return [_fmt(q) for q in np.quantile(v, QUANTILES)]


def _qhead() -> list[str]:
    return ["max" if q == 1.0 else f"q{int(round(q * 100)):02d}" for q in QUANTILES]


def _table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def status_table(table: pd.DataFrame) -> str:
    """Per status: count, share, and the quantiles of each error figure."""
    rows = []
    for status, group in table.groupby("status", sort=True):
        share = [str(status), str(len(group)), f"{len(group) / len(table):.1%}"]
        if status != "ok":  # no error figures from a failed run: when it stopped instead
            rows.append([*share, "stopped at t (s)", *_quantile_cells(group["diverged_at_s"])])
            continue
        for column, label in FIGURES:
            rows.append([*share, label, *_quantile_cells(group[column])])
    return _table(["status", "runs", "share", "figure", *_qhead()], rows)


def cell_table(table: pd.DataFrame, keys: list[str]) -> str:
    """Per grid cell (and controller): runs, ok runs, quantiles of max |e| over ok runs."""
    rows = []
    for values, group in table.groupby(keys, sort=True):
        values = values if isinstance(values, tuple) else (values,)
        ok = group[group["status"] == "ok"]
        rows.append([*(str(v) for v in values), str(len(group)), str(len(ok)),
                     *_quantile_cells(ok["max_error_rad"])])
    return _table([*keys, "runs", "ok", *(f"max \\|e\\| {h}" for h in _qhead())], rows)


def _varied_lines(sweep: Sweep) -> list[str]:
    return [f"- `{name}`: `{dist.describe()}`" for name, dist in sweep.vary.items()]


def summary_markdown(table: pd.DataFrame, sweep: Sweep) -> str:
    """The whole summary.md."""
    target = (f"scenario `{sweep.scenario}`, case `{sweep.case or '(first)'}`"
              if sweep.scenario else "a custom trajectory and controller")
    parts = [f"# Sweep: {sweep.runs} runs of {target}, seed {sweep.seed}", "",
             "Varied:", *_varied_lines(sweep), "",
             f"Runs in the table: {len(table)}; simulation wall time "
             f"{table['wall_time_s'].sum():.3g} s in all "
             f"({table['wall_time_s'].mean() * 1e3:.3g} ms per run).", "",
             "## Per status", "", status_table(table), ""]
    keys = sweep.grid_names
    if table["controller"].nunique() > 1 and "controller" not in keys:
        keys = [*keys, "controller"]
    if keys:
        parts += ["## Per grid cell", "", cell_table(table, keys), ""]
    failed = table[table["status"] != "ok"]
    if len(failed):
        parts += ["## Runs that did not finish ok (first 10)", ""]
        parts += [f"- run {int(r.run)}: {r.message}" for r in failed.head(10).itertuples()]
        parts.append("")
    return "\n".join(parts)


def write_summary(table: pd.DataFrame, sweep: Sweep, out: str | Path) -> Path:
    """Write ``out/summary.md``; returns its path."""
    path = Path(out) / "summary.md"
    path.write_text(summary_markdown(table, sweep))
    return path
