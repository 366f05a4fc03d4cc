"""Assemble kernel programs into ``<prefix>.c``, ``<prefix>.h``, the closed-form IK files
``<prefix>_ik.c``/``.h`` (when the chain has one) and ``manifest.json``.

Text layout lives in ``templates/`` (string.Template files); this module only fills them.
Output bytes depend on the chain, the sympy version and this package, nothing else (no
timestamps, no hash-ordered iteration).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from string import Template

import sympy as sp

from irb140_fast.model import Chain
from irb140_fast.parameters import n_theta, theta_from_chain

from . import GENERATOR_VERSION, ik_opw, ik_ur
from .c_printer import CPrinter, number
from .derivatives import WIDE_KERNELS, kernel_tail
from .derive import derive_source
from .kernels import KERNELS, Kernel
from .lanes import LANE_KERNELS, THETA_LANE_KERNELS, gather_trig, scalar_trig, vector_body
from .program import Program, live_assignments
from .reassociate import reassociate
from .regressor_base import base_columns, sizes
from .spec import IK_FUNCTIONS, IK_SOLUTIONS
from .symbols import Symbols
from .templates import provenance, template


def c_prefix(name: str) -> str:
    """A C identifier prefix from a robot name (``abb_irb140`` → ``abb_irb140``)."""
    p = re.sub(r"[^0-9a-zA-Z_]", "_", name).lower().strip("_") or "robot"
    return p if not p[0].isdigit() else f"r_{p}"


@dataclass
class Emitted:
    """Generated sources plus the operation counts for the manifest."""

    header: str
    source: str
    ops: dict = field(default_factory=dict)


# Kernels printed in the order their programs were built (:mod:`.reassociate` regroups the
# rest): the regressors' values, bit for bit, set the identification's excitation design
# (SLSQP makes it sensitive to the last bit), and fk's tool frame is fk_all's last frame,
# bit for bit (fk_all's frames are outputs, so its sums would be regrouped otherwise).
KEEP_ORDER = frozenset({"regressor", "regressor_base", "fk", "fk_all"})


def emit_kernel(k: Kernel, chain: Chain, prefix: str) -> tuple[str, str, dict]:
    """One kernel: (header declaration block, C definition block, op counts)."""
    n, dims = chain.n, sizes(chain)
    prog = Program()
    outputs = k.build(prog, chain, Symbols.make(n))
    flat = [sp.sympify(e) for out in outputs for e in out]
    # A kernel with a C tail (derivatives.py) fills local scratch arrays, the tail the outputs.
    tail = kernel_tail(k.name, n)
    targets = tail.scratch if tail else tuple((a.name, a.length(n, dims)) for a in k.outputs)
    for (name, length), exprs in zip(targets, outputs, strict=True):
        if len(exprs) != length:
            raise AssertionError(f"{k.name}: {name} has {len(exprs)} entries")
    used = {s.name.split("[")[0] for e in flat + [e for _, e in live_assignments(prog, flat)]
            for s in e.free_symbols} | (tail.reads if tail else set())
    trig, live, flat = gather_trig(live_assignments(prog, flat), flat)
    if k.name not in KEEP_ORDER:
        live, flat = reassociate(live, flat)
    per_arg, at = [], 0
    for (name, _), exprs in zip(targets, outputs):
        per_arg.append((name, flat[at:at + len(exprs)]))
        at += len(exprs)
    pr = CPrinter()
    lines = (tail.declarations() if tail else []) + scalar_trig(trig, pr)
    stores = [(name, i, e) for name, exprs in per_arg for i, e in enumerate(exprs)]
    lines += _interleaved(live, stores, pr) if not tail else (
        [f"    const double {sym.name} = {pr(e)};" for sym, e in live]
        + [f"    {name}[{i}] = {pr(e)};" for name, i, e in stores] + list(tail.lines))
    pr.ops.update(tail.ops if tail else {})
    unused = [f"    (void){a.name};" for a in k.spec.shared + k.inputs if a.name not in used]
    lanes = k.name in LANE_KERNELS
    if lanes and (tail or k.name in WIDE_KERNELS):
        raise AssertionError(f"{k.name}: a kernel with a C tail or a wide body has no lanes")
    vbody = vector_body(trig, live, per_arg, [a.name for a in k.inputs]) if lanes else []
    tbody = vector_body(trig, live, per_arg, [a.name for a in k.spec.shared + k.inputs]) \
        if k.name in THETA_LANE_KERNELS else []
    ops = dict(sorted(pr.ops.items()))
    ops["total"] = sum(pr.ops.values())
    fill = _fill(k, prefix, n, dims)
    fill.update(body="\n".join(unused + lines), ops=ops["total"],
                vbody="\n".join(unused + vbody), tbody="\n".join(unused + tbody))
    decl = template("kernel.h.in").substitute(fill)
    plain = "kernel_wide.c.in" if k.name in WIDE_KERNELS else "kernel.c.in"
    defn = template("kernel_lanes.c.in" if lanes else plain).substitute(fill)
    if tbody:
        decl += _theta_batch_decl(k, prefix, fill)
        defn += template("kernel_lanes_theta.c.in").substitute(fill)
    return decl, defn, ops


def _interleaved(live: list, stores: list, pr: CPrinter) -> list[str]:
    """The assignments, each output stored just after the last value it reads (outputs
    that read none first): held to the end, the regressor's 183 computed entries spill,
    and its FP stores are what bounds it (llvm-mca); 4.5-8 % faster measured. The eval's
    pointers are restrict: the public entry copies inputs that overlap the output."""
    at = {sym: k for k, (sym, _) in enumerate(live)}
    after: dict[int, list[str]] = {}
    for name, i, e in stores:
        k = max((at[x] for x in sp.sympify(e).free_symbols if x in at), default=-1)
        after.setdefault(k, []).append(f"    {name}[{i}] = {pr(e)};")
    lines = after.get(-1, [])
    for k, (sym, e) in enumerate(live):
        lines.append(f"    const double {sym.name} = {pr(e)};")
        lines += after.get(k, [])
    return lines


def _theta_batch_decl(k: Kernel, prefix: str, fill: dict) -> str:
    return (f"/* {prefix}_{k.name}_batch with a model vector per row: theta is count x n_theta "
            "(the rows\n * of every other argument as in the batch). */\n"
            f"long {prefix}_{k.name}_batch_theta(long count, {fill['params']});\n")


def _fill(k: Kernel, prefix: str, n: int, dims: dict) -> dict:
    shared = k.spec.shared
    ins = [f"const double* {a.name}" for a in shared + k.inputs]
    outs = [f"double* {a.name}" for a in k.outputs]
    vins = [f"const double* {a.name}" for a in shared]
    vins += [f"const irbf_vd* {a.name}" for a in k.inputs]
    vouts = [f"irbf_vd* {a.name}" for a in k.outputs]
    docs = [f" *   {a.name:<5} [in]  ({a.length(n, dims)}) {a.doc}" for a in shared + k.inputs]
    docs += [f" *   {a.name:<5} [out] ({a.length(n, dims)}) {a.doc}" for a in k.outputs]
    # theta is validated once by its owner (Robot), so only the state is checked per call.
    checks = " || ".join(f"!irbf_finite({a.name}, {a.length(n, dims)})" for a in k.inputs)
    out_ok = " && ".join(f"irbf_finite({a.name}, {a.length(n, dims)})" for a in k.outputs)
    args = ", ".join(a.name for a in shared + k.inputs + k.outputs)
    eparams = [f"const double* restrict {a.name}" for a in shared + k.inputs]
    eparams += [f"double* restrict {a.name}" for a in k.outputs]

    def strided(row: str) -> str:
        return ", ".join([a.name for a in shared]
                         + [f"{a.name} + {a.length(n, dims)}*{row}" for a in k.inputs + k.outputs])

    def strided_all(row: str) -> str:  # theta rows too
        return ", ".join(f"{a.name} + {a.length(n, dims)}*{row}"
                         for a in shared + k.inputs + k.outputs)

    return dict(
        prefix=prefix, name=k.name, doc=k.doc, params=", ".join(ins + outs),
        eparams=", ".join(eparams), call="\n".join(_call(k, prefix, n, dims, args)),
        args=args, argdocs="\n".join(docs), checks=checks, out_ok=out_ok,
        strided=strided("i"), strided_j=strided("j"), vparams=", ".join(vins + vouts),
        params_i=", ".join(ins + outs + ["long i"]), args_i=f"{args}, i",
        vrows="\n".join(_vrows(k, prefix, n, dims)),
        tparams=", ".join([f"const irbf_vd* {a.name}" for a in shared + k.inputs] + vouts),
        tstrided=strided_all("i"), tstrided_j=strided_all("j"),
        trows="\n".join(_vrows(k, prefix, n, dims, theta_lanes=True)),
        tail="\n".join(_tail(k, prefix, n, dims)),
        ttail="\n".join(_tail(k, prefix, n, dims, theta_lanes=True)),
    )


def _call(k: Kernel, prefix: str, n: int, dims: dict, args: str) -> list[str]:
    """The public entry's call of the eval, whose pointers are restrict: inputs that
    overlap the output (a caller computing in place) are copied first, so any call
    computes what it did when every output was stored last."""
    size = {a.name: a.length(n, dims) for a in k.spec.shared + k.inputs + k.outputs}
    ins = k.spec.shared + k.inputs
    (out,) = k.outputs
    apart = " && ".join(f"irbf_apart({out.name}, {size[out.name]}, {a.name}, {size[a.name]})"
                        for a in ins)
    copies = ", ".join(f"{a.name}_c[{size[a.name]}]" for a in ins)
    lines = [f"    if ({apart}) {{",
             f"        {prefix}_{k.name}_eval({args});",
             "    } else {",
             f"        double {copies};"]
    lines += [f"        memcpy({a.name}_c, {a.name}, sizeof {a.name}_c);" for a in ins]
    lines += [f"        {prefix}_{k.name}_eval({', '.join(a.name + '_c' for a in ins)}, "
              f"{out.name});",
              "    }"]
    return lines


def _tail(k: Kernel, prefix: str, n: int, dims: dict, theta_lanes: bool = False) -> list[str]:
    """The last part-filled group of a lane batch (rest = count - i rows, 0 < rest < IRBF_W),
    in lanes too when it is at least half full: its rows copied into IRBF_W-row buffers
    padded with copies of its last row, one ``vrows`` call, its rows copied back. A row costs
    about 3-4 lane rows alone, so fewer rows are cheaper in the per-row loop, which also
    redoes a group with a non-finite entry, for its status."""
    per_row = (k.spec.shared if theta_lanes else ()) + k.inputs
    size = {a.name: a.length(n, dims) for a in per_row + k.outputs}
    lines = [f"        double {a.name}_t[IRBF_W * {size[a.name]}];"
             for a in per_row + k.outputs]
    lines.append("        for (long r = 0; r < IRBF_W; ++r) {")
    lines.append("            const long src = i + (r < rest ? r : rest - 1);")
    lines += [f"            memcpy({a.name}_t + {size[a.name]}*r, {a.name} + {size[a.name]}*src, "
              f"{size[a.name]} * sizeof(double));" for a in per_row]
    lines.append("        }")
    args = [a.name if a not in per_row else f"{a.name}_t" for a in k.spec.shared] \
        + [f"{a.name}_t" for a in k.inputs + k.outputs]
    lines.append(f"        if ({prefix}_{k.name}_vrows{'t' if theta_lanes else ''}"
                 f"({', '.join(args)}, 0) == 0) {{")
    lines += [f"            memcpy({a.name} + {size[a.name]}*i, {a.name}_t, "
              f"(size_t)rest * {size[a.name]} * sizeof(double));" for a in k.outputs]
    lines.append("            i = count;")
    lines.append("        }")
    return lines


def _vrows(k: Kernel, prefix: str, n: int, dims: dict, theta_lanes: bool = False) -> list[str]:
    """Body of ``<kernel>_vrows``: rows into lanes, one evaluation, the finiteness of every
    input and output lane as one sum of x*0.0 (NaN iff some entry is not finite), then the
    lanes back into rows only if that sum is zero. ``theta_lanes``: theta is per row too
    (``<kernel>_vrowst``; its finiteness is its owner's, as in the single call)."""
    ins = (k.spec.shared if theta_lanes else ()) + k.inputs
    lanes = ins + k.outputs
    size = {a.name: a.length(n, dims) for a in lanes}
    lines = [f"    irbf_vd {a.name}_v[{size[a.name]}];" for a in lanes]
    lines += [f"    irbf_vgather({a.name}_v, {a.name} + {size[a.name]}*i, {size[a.name]});"
              for a in ins]
    vargs = ([] if theta_lanes else [a.name for a in k.spec.shared]) \
        + [f"{a.name}_v" for a in lanes]
    lines.append(f"    {prefix}_{k.name}_veval{'t' if theta_lanes else ''}({', '.join(vargs)});")
    lines.append("    irbf_vd bad = irbf_vzero();")
    lines += [f"    irbf_vnonfinite(&bad, {a.name}_v, {size[a.name]});"
              for a in k.inputs + k.outputs]
    lines.append("    if (irbf_vany(&bad)) return 1;")
    lines += [f"    irbf_vscatter({a.name} + {size[a.name]}*i, {a.name}_v, {size[a.name]});"
              for a in k.outputs]
    lines.append("    return 0;")
    return lines


def theta0_initializer(chain: Chain) -> str:
    """The description's theta as C initializer lines (exact doubles, 4 per line)."""
    vals = [number(sp.Float(x)) if x != 0 else "0.0" for x in theta_from_chain(chain)]
    rows = [", ".join(vals[i:i + 4]) for i in range(0, len(vals), 4)]
    return ",\n".join(f"    {r}" for r in rows)


#: Batch entry points in the irbf_model table (beside every single-state kernel): those the
#: hand-written C calls, the simulator's lockstep runs (csrc/sim_lockstep.c): the plant's
#: forward dynamics and the flat controllers' rnea.
MODEL_BATCHES = ("rnea", "forward_dynamics")
#: ... and with a model vector per row (runs of one plant with different payloads or masses).
MODEL_THETA_BATCHES = THETA_LANE_KERNELS


def emit(chain: Chain, prefix: str | None = None) -> Emitted:
    """Generate every kernel for ``chain``."""
    prefix = prefix or c_prefix(chain.name)
    decls, defns, ops = [], [], {}
    for k in KERNELS:
        d, c, o = emit_kernel(k, chain, prefix)
        decls.append(d)
        defns.append(c)
        ops[k.name] = o
    d, c, ops["theta_derive"] = derive_source(chain, prefix)  # once per theta, not per call
    decls.append(d)
    defns.append(c)
    # Designated initializers, one per spec name (= irbf_model field): order cannot mis-wire.
    table = "\n".join([f"    .{k.name} = {prefix}_{k.name}," for k in KERNELS]
                      + [f"    .{name}_batch = {prefix}_{name}_batch," for name in MODEL_BATCHES]
                      + [f"    .{name}_batch_theta = {prefix}_{name}_batch_theta,"
                         for name in sorted(MODEL_THETA_BATCHES)])
    decls.append(_base_columns_decl(chain, prefix))
    defns.append(_base_columns_defn(chain, prefix))
    common = dict(provenance(chain, prefix), n=chain.n, n_theta=n_theta(chain.n))
    header = template("robot.h.in").substitute(common, kernels="\n".join(decls))
    source = template("robot.c.in").substitute(common, kernels="\n".join(defns), table=table,
                                               theta0=theta0_initializer(chain))
    return Emitted(header, source, ops)


def _base_columns_decl(chain: Chain, prefix: str) -> str:
    """Header lines: the base regressor's column count and indices (regressor_base)."""
    b = len(base_columns(chain))
    return (f"/* regressor_base: its {b} columns are these columns of the regressor (indices\n"
            f" * into theta[0, 13n)), the base parameters' independent set. */\n"
            f"#define {prefix.upper()}_NBASE {b}\n"
            f"extern const int {prefix}_base_columns[{b}];\n")


def _base_columns_defn(chain: Chain, prefix: str) -> str:
    cols = base_columns(chain)
    rows = [", ".join(str(c) for c in cols[i:i + 12]) for i in range(0, len(cols), 12)]
    body = ",\n".join(f"    {r}" for r in rows)
    return f"const int {prefix}_base_columns[{len(cols)}] = {{\n{body}\n}};\n"


def manifest(chain: Chain, out: Emitted, prefix: str, extra: dict | None = None) -> str:
    """The manifest: input hash, tool versions, operation count per kernel (JSON text)."""
    doc = {
        "robot": chain.name,
        "prefix": prefix,
        "n": chain.n,
        "source": Path(chain.source).name if chain.source else "",
        "chain_sha256": chain.content_hash(),
        "generator": {"irb140_fast.codegen": GENERATOR_VERSION, "sympy": sp.__version__},
        "kernels": {**out.ops, **(extra or {})},
    }
    return json.dumps(doc, indent=2, sort_keys=True) + "\n"


def write(chain: Chain, directory: Path, prefix: str | None = None) -> Path:
    """Generate and write ``<prefix>.c``, ``<prefix>.h``, ``manifest.json`` into directory."""
    prefix = prefix or c_prefix(chain.name)
    out = emit(chain, prefix)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / f"{prefix}.h").write_text(out.header)
    (directory / f"{prefix}.c").write_text(out.source)
    extra = write_ik(chain, directory, prefix)
    (directory / "manifest.json").write_text(manifest(chain, out, prefix, extra))
    return directory


def ik_declarations(header: str, prefix: str) -> str:
    """``header`` with its IK prototypes filled from the spec (:data:`spec.IK_FUNCTIONS`):
    ``templates/ik.h.in`` leaves a ``${decl_<name>}`` / ``${decl_<name>_batch}`` for each,
    so names, argument names and C types are typed once, in the spec (and the number of
    branch solutions, ``${ik_solutions}``)."""
    decls: dict[str, object] = {"ik_solutions": IK_SOLUTIONS}
    for f in IK_FUNCTIONS:
        decls[f"decl_{f.name}"] = f.declaration(prefix)
        if f.batch:
            decls[f"decl_{f.name}_batch"] = f.batch_declaration(prefix)
    return Template(header).substitute(decls)


def write_ik(chain: Chain, directory: Path, prefix: str) -> dict:
    """Write ``<prefix>_ik.c``/``.h`` if ``chain`` has a closed-form IK (:mod:`.ik_class`);
    otherwise remove stale ones. Returns the manifest entries (``{"ik": op counts}`` or {})."""
    header, source = directory / f"{prefix}_ik.h", directory / f"{prefix}_ik.c"
    out = ik_opw.emit_ik(chain, prefix) or ik_ur.emit_ik(chain, prefix)
    if out is None:
        header.unlink(missing_ok=True)
        source.unlink(missing_ok=True)
        return {}
    h, c, ops = out
    header.write_text(ik_declarations(h, prefix))
    source.write_text(c)
    return {"ik": ops}
