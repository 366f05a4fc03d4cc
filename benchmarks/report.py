"""Machine information, the aligned results table and the JSON document of a benchmark run."""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
from pathlib import Path
from typing import Any

from irb140_fast.codegen.spec import KERNELS

from .timing import Result, Skip

OP_ORDER = (*(k.name for k in KERNELS), "ik", "ik-ur5", "ikn-panda-random", "ikn-panda-near",
            "terms", "naive-G", "naive-M00", "naive-GM",
            "tracking", "stepper-period", "load", "codegen", "compile")
OP_TITLES = {
    "ik-ur5": "UR5 closed-form IK (example-robot-data, tool0)",
    "ikn-panda-random": "Panda numerical IK from random seeds (fingers locked)",
    "ikn-panda-near": "Panda numerical IK from seeds 0.05 rad away (as on a path)",
    "terms": "M, C·qd, G at one state",
    "naive-G": "G only (subset)",
    "naive-M00": "M[0,0] only (subset)",
    "naive-GM": "M and G only (subset)",
    "tracking": "5 s tracking run, 1 kHz RK4 (5000 steps: 1 rnea + 4 fd each)",
    "stepper-period": "one period of the Stepper loop, by part",
    "load": "a cached robot's load in a fresh process, timed inside it (issue 10: ≤ 20 ms)",
    "codegen": "code generation (sympy → C)",
    "compile": "C compile of the generated kernels",
}
# Published operation counts for a hand-optimised 6-DOF PUMA (the SYM package).
PUBLISHED_OPS = {"rnea": 340, "fk": 69, "jacobian": 71}
SCHEMA = 1


def machine_info(extra: dict) -> dict:
    """CPU, OS, Python and library versions, plus the compiler details in ``extra``."""
    info: dict[str, Any] = {"cpu": _cpu_model(), "logical_cpus": os.cpu_count(),
            "platform": platform.platform(), "python": platform.python_version(),
            "load_average_1_5_15min_at_end": [round(x, 2) for x in os.getloadavg()]}
    versions: dict[str, str | None] = {}
    for mod in ("numpy", "cffi", "sympy", "pinocchio", "irb140_fast"):
        try:
            m = __import__(mod)
            versions[mod] = getattr(m, "__version__", "?")
        except ImportError:
            versions[mod] = None
    info["versions"] = versions
    info.update(extra)
    return info


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def now_utc() -> str:
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")


def fmt_time(s: float) -> str:
    """Seconds as ns / µs / ms / s / min / h with three significant digits."""
    if not math.isfinite(s):
        return "—"
    for scale, unit in ((3600.0, "h"), (60.0, "min"), (1.0, "s"), (1e-3, "ms"),
                        (1e-6, "µs")):
        if s >= scale * (1 if unit not in ("h", "min") else 2):
            return f"{s / scale:.3g} {unit}"
    return f"{s / 1e-9:.3g} ns"


def fmt_ratio(r: float | None) -> str:
    if r is None:
        return "—"
    if r >= 100:
        return f"{r:,.0f}×"
    return f"{r:.3g}×"


def ratios(results: list[Result], baseline: str) -> dict[str, float | None]:
    """id → median / median of the baseline path for the same op (None when absent)."""
    base = {r.op: r.median for r in results if r.path == baseline}
    return {r.id: (r.median / base[r.op] if r.op in base else None) for r in results}


def _sorted(results: list[Result]) -> list[Result]:
    order = {op: k for k, op in enumerate(OP_ORDER)}
    return sorted(results, key=lambda r: (order.get(r.op, len(order)), r.op, r.median))


def table(results: list[Result], skips: list[Skip], baselines: list[str]) -> str:
    """The aligned text table: one block per operation, fastest path first."""
    rats = [ratios(results, b) for b in baselines]
    head = ("path", "median", "IQR", *[f"× {b}" for b in baselines], "per", "")
    nnum = 3 + len(baselines)  # right-aligned columns after the label
    rows: list[tuple] = []
    notes: list[str] = []
    last_op = None
    for r in _sorted(results):
        if r.op != last_op:
            rows.append((f"{r.op}: {OP_TITLES.get(r.op, '')}".rstrip(": "),))
            last_op = r.op
        mark = ""
        if r.extrapolated:
            notes.append(f"[{len(notes) + 1}] {r.id}: extrapolated — {r.basis}")
            mark = f"extrapolated [{len(notes)}]"
        elif r.note:  # one footnote per distinct note
            text = f"{r.note}"
            known = [k for k, line in enumerate(notes) if line.endswith("] " + text)]
            if not known:
                notes.append(f"[{len(notes) + 1}] {text}")
            mark = f"[{known[0] + 1 if known else len(notes)}]"
        iqr = f"{fmt_time(r.q1)}–{fmt_time(r.q3)}" if r.repeats > 1 else f"n={r.repeats}"
        rows.append(("  " + r.label, fmt_time(r.median), iqr,
                     *[fmt_ratio(rt[r.id]) for rt in rats], r.per, mark))
    widths = [max(len(str(row[i])) for row in rows + [head] if len(row) > i)
              for i in range(len(head))]
    widths[0] = min(widths[0], 78)
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=False)).rstrip()]
    for row in rows:
        if len(row) == 1:
            lines.append(row[0])
            continue
        cells = [str(row[0])[:widths[0]].ljust(widths[0])]
        cells += [str(c).rjust(w) if i < nnum - 1 else str(c).ljust(w)
                  for i, (c, w) in enumerate(zip(row[1:], widths[1:], strict=False))]
        lines.append("  ".join(cells).rstrip())
    if notes:
        lines += ["", *notes]
    if skips:
        lines += ["", "not measured in this run:"]
        lines += [f"  {s.id} ({s.label}): {s.reason}" for s in skips]
    return "\n".join(lines)


def ops_table(ops: dict, source: str) -> str:
    """Our operation counts beside the published hand-optimised PUMA figures."""
    if not ops:
        return f"operation counts: not available ({source})"
    w = max(18, 2 + max(len(k) for k in ops))
    lines = [f"operation counts ({source}); published: SYM package, hand-optimised 6-DOF PUMA",
             f"  {'kernel':<{w}}{'add':>6}{'mul':>6}{'div':>5}{'sin/cos':>8}{'calls':>6}"
             f"{'flops':>7}{'published':>11}"]
    for k, c in ops.items():
        flops = c.get("add", 0) + c.get("mul", 0) + c.get("div", 0)
        pub = PUBLISHED_OPS.get(k)
        lines.append(f"  {k:<{w}}{c.get('add', 0):>6}{c.get('mul', 0):>6}{c.get('div', 0):>5}"
                     f"{c.get('sincos', 0):>8}{c.get('call', 0):>6}{flops:>7}"
                     f"{pub if pub else '':>11}")
    return "\n".join(lines)


def document(results: list[Result], skips: list[Skip], baselines: list[str], machine: dict,
             extra: dict) -> dict:
    """The JSON document: every result with its ratios to each baseline path."""
    rats = {b: ratios(results, b) for b in baselines}
    rows = []
    for r in _sorted(results):
        d = r.as_dict()
        d["ratios"] = {b: rt[r.id] for b, rt in rats.items()}
        rows.append(d)
    return {"schema": SCHEMA, "date": now_utc(), "machine": machine,
            "results": rows, "skipped": [s.as_dict() for s in skips], **extra}


def write_json(doc: dict, path: Path) -> None:
    Path(path).write_text(json.dumps(doc, indent=2, default=_jsonable) + "\n")


def _jsonable(x: object) -> object:
    if hasattr(x, "tolist"):
        return x.tolist()
    return str(x)
