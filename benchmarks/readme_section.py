"""Render the README's benchmark section from one `irb140-bench --json` document.

    irb140-bench --json benchmarks/results/README_SECTION.json  # one full run (minutes)
    python -m irb140_fast.benchmarks.readme_section benchmarks/results/README_SECTION.json \
        [--note TEXT] > benchmarks/results/README_SECTION.md

Every number comes from that JSON; extrapolated figures keep their mark and basis.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

# The README's kernel rows: the spec kernels Pinocchio also has (not fk_all, jdot_qdot), and ik.
README_KERNELS = ("fk", "jacobian", "rnea", "mass_matrix", "coriolis", "gravity", "nle",
           "forward_dynamics", "rnea_derivatives", "forward_dynamics_derivatives", "ik")
# One row per path: M, C·qd, G at one state (op "terms") beside the whole scenario.
ROWS = (
    ("c", "generated C, C loop (bench harness)"),
    ("simulate", "irb.simulate: the whole loop in C"),
    ("stepper", "irb.Stepper: controller in a Python loop"),
    ("controller", "the Stepper loop's Python controller alone, no dynamics (its floor)"),
    ("pin-cpp", "Pinocchio C++ (crba + nle + gravity; rnea + 4 aba per step)"),
    ("python", "Robot API from Python (3 calls; rnea + 4 fd per step)"),
    ("pin-python", "Pinocchio from Python"),
    ("naive-lambdify-numpy-batch", "expanded closed form, lambdify (numpy), vectorised batch, "
                                   "per state"),
    ("naive-lambdify-math", "expanded closed form, lambdify (math)"),
    ("naive-recursive", "recursive sympy model, lambdify (math), no CSE"),
    ("naive-lambdify-numpy", "expanded closed form, lambdify (numpy)"),
    ("naive-subs", "expanded closed form, subs/evalf"),
)


def fmt(s: float | None) -> str:
    if s is None:
        return "—"
    for scale, unit in ((3600.0, "h"), (60.0, "min"), (1.0, "s"), (1e-3, "ms"),
                        (1e-6, "µs")):
        if s >= scale * (2 if unit in ("h", "min") else 1):
            return f"{s / scale:.3g} {unit}"
    return f"{s * 1e9:.3g} ns"


def ratio(a: float | None, b: float | None) -> str:
    if a is None or b is None:
        return "—"
    r = a / b
    return f"{r:,.0f}×" if r >= 100 else f"{r:.2g}×"


class Doc:
    def __init__(self, doc: dict) -> None:
        self.doc = doc
        self.by_id = {r["id"]: r for r in doc["results"]}
        self.skipped = {s["id"]: s for s in doc["skipped"]}
        self.notes: list[str] = []

    def med(self, op: str, path: str) -> float | None:
        r = self.by_id.get(f"{op}/{path}")
        return r["median"] if r else None

    def cell(self, op: str, path: str) -> str:
        r = self.by_id.get(f"{op}/{path}")
        if r is None:
            return "not run" if f"{op}/{path}" in self.skipped else "—"
        text = fmt(r["median"])
        if r["extrapolated"]:
            self.notes.append(r["basis"])
            text += f" (extrapolated [{len(self.notes)}])"
        return text


def kernels_table(d: Doc) -> list[str]:
    rows = ["| kernel | generated C, C loop | Pinocchio C++ | C / Pinocchio C++ | Robot API, "
            "1 state | Pinocchio from Python | Robot API, per row of a batch |",
            "|---|---:|---:|---:|---:|---:|---:|"]
    for k in README_KERNELS:
        if d.med(k, "c") is None and d.med(k, "python") is None:
            continue
        rows.append(f"| {k} | {d.cell(k, 'c')} | {d.cell(k, 'pin-cpp')} | "
                    f"{ratio(d.med(k, 'c'), d.med(k, 'pin-cpp'))} | {d.cell(k, 'python')} | "
                    f"{d.cell(k, 'pin-python')} | {d.cell(k, 'python-batch')} |")
    return rows


def side_by_side(d: Doc) -> list[str]:
    rows = ["| path | M, C·qd, G at one state | × C | 5 s tracking run (1 kHz RK4) | × C |",
            "|---|---:|---:|---:|---:|"]
    c_terms, c_run = d.med("terms", "c"), d.med("tracking", "c")
    for path, label in ROWS:
        t, r = d.med("terms", path), d.med("tracking", path)
        if t is None and r is None:
            continue
        rows.append(f"| {label} | {d.cell('terms', path) if t else '—'} | {ratio(t, c_terms)} | "
                    f"{d.cell('tracking', path) if r else '—'} | {ratio(r, c_run)} |")
    return rows


def builds(d: Doc) -> list[str]:
    naive = d.doc.get("naive", {})
    out = []
    cg = d.med("codegen", "sympy")
    cc = [(p, d.med("compile", p)) for p in ("gcc-O2", "gcc-O3")]
    if cg:
        out.append(f"- Code generation (sympy → C, every kernel): {fmt(cg)}; C compile of the "
                   "generated kernels: " + ", ".join(f"{p[4:]} {fmt(s)}" for p, s in cc if s)
                   + ".")
    exp = naive.get("expansion_seconds", {})
    if exp:
        where = "this run" if not naive.get("cached") else "when the cache was built"
        lam = [f"{lbl} {fmt(d.med('naive-lambdify-build', p))}"
               for p, lbl in (("naive-lambdify-numpy", "numpy"), ("naive-lambdify-math", "math"),
                              ("naive-recursive", "recursive model"))
               if d.med("naive-lambdify-build", p)]
        out.append(
            f"- Naive path, expanding M, C·qd and G (measured {where}): "
            + ", ".join(f"{k} {fmt(v)}" for k, v in exp.items())
            + "; building the sympy expressions from the cached terms "
            + fmt(naive.get("sympy_expressions_seconds"))
            + ("; lambdify: " + ", ".join(lam) if lam else "") + ".")
    terms = naive.get("terms", {})
    if terms:
        out.append(f"- Size of the expanded closed forms: M[0,0] {terms.get('M[0,0]')} terms, "
                   f"all of M {terms.get('M')}, C·qd {terms.get('cqd')}, G {terms.get('G')}.")
    return out


def ops(d: Doc) -> list[str]:
    counts = d.doc.get("ops", {})
    pub = d.doc.get("published_ops", {})
    if not counts:
        return []
    rows = ["| kernel | generated C: add + mul + div (sin/cos calls) | published, hand-optimised "
            "6-DOF PUMA (SYM) |", "|---|---:|---:|"]
    for k in ("fk", "jacobian", "rnea", "mass_matrix", "coriolis", "gravity",
              "forward_dynamics"):
        c = counts.get(k)
        if c:
            flops = c.get("add", 0) + c.get("mul", 0) + c.get("div", 0)
            rows.append(f"| {k} | {flops} ({c.get('call', 0)}) | {pub.get(k, '—')} |")
    return rows


def render(doc: dict, note: str = "") -> str:
    d = Doc(doc)
    m = doc["machine"]
    v = m["versions"]
    lines = [
        "## Benchmarks",
        "",
        f"One run of `irb140-bench` on {doc['date']}: {m['cpu']}, {m['logical_cpus']} logical "
        f"CPUs ({m['platform']}), {m['c_compiler']}; generated C built with "
        f"`{m['extension_cflags']}`; Python {m['python']}, numpy {v.get('numpy')}, "
        f"sympy {v.get('sympy')}, Pinocchio {v.get('pinocchio')}. Medians over repeats after "
        "a warm-up, repeats of competing paths interleaved; the machine is shared (load "
        f"average {doc.get('load_average_at_start', ['?'])[0]} at the start on "
        f"{m['logical_cpus']} CPUs), so absolute times are noisy (the JSON has the "
        "quartiles)." + (f" {note}" if note else ""),
        "",
        "### Per evaluation and for the whole paper scenario",
        "",
        "The paper's 5 s tracking run: flat feedback (K1 = 400, K0 = 40) computed once per "
        "1 ms step (one inverse dynamics), RK4 with four forward dynamics per step, 5000 "
        "steps. A naive path evaluates M, C·qd and G five times per step.",
        "",
        *side_by_side(d),
        "",
        "### Kernels",
        "",
        *kernels_table(d),
        "",
        *builds(d),
        "",
    ]
    op_rows = ops(d)
    if op_rows:
        lines += ["### Operation counts", "", *op_rows, ""]
    if d.notes:
        lines += ["Extrapolated figures:", ""]
        lines += [f"{k}. {n}" for k, n in enumerate(d.notes, 1)]
        lines.append("")
    not_run = [s for s in doc["skipped"] if s["path"] in ("simulate", "stepper", "pin-cpp", "c",
                                                          "python")]
    if not_run:
        lines += ["Not measured in that run:", ""]
        lines += [f"- `{s['id']}`: {s['reason']}" for s in not_run]
        lines.append("")
    lines.append("Reproduce: `irb140-bench` (full, a few minutes) or `irb140-bench --quick` "
                 "(< 30 s); `--json FILE` keeps every figure, `--baseline PATH` changes the "
                 "ratio column.")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json", type=Path, help="output of irb140-bench --json")
    ap.add_argument("--note", default="", help="a sentence appended to the run description")
    args = ap.parse_args(argv)
    sys.stdout.write(render(json.loads(args.json.read_text()), args.note))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
