"""Closed-form IK of an OPW-class arm as C: the derivation, written as it is emitted.

Notation of :mod:`.ik_class`: θ = q + offset, the arm basis E (e_z = axis 1, e_y = axis
2), the arm plane (u, v) = (e_z, e_x) coordinates.

1. Wrist centre. W is fixed in the tool frame: W = p + R w_tool. In arm coordinates
   (wx, wy, wz) = E (W - o1).
2. Axis 1. Joints 2 and 3 move W in the plane y' = b of frame 1, so θ1 turns (x', b) onto
   (wx, wy): x' = ±sqrt(wx² + wy² - b²) (shoulder front / back), and
   cos θ1 = (wx x' + wy b) / r², sin θ1 = (wy x' - wx b) / r² (no trigonometry needed).
3. Arm triangle. With A = p3 - p2 (length L2), B = w0 - p3 (length L3) and D the target
   wrist centre (wz, x') - p2: |A + Rot(ψ) B| = |D| with ψ = s3 θ3, so
   cos(ψ + ∠B - ∠A) = κ = (|D|² - L2² - L3²) / (2 L2 L3) — two elbows ±sqrt(1 - κ²).
   θ2 turns A + Rot(ψ) B onto D (cos, sin from the dot and cross products).
4. Wrist. The product of exponentials gives Rot(z4,θ4) Rot(z5,θ5) Rot(z6,θ6) =
   [Rot(z1,θ1) Rot(z2,θ2) Rot(z3,θ3)]ᵀ R R_tool⁰ᵀ; in the wrist basis C = (z5 × z4, z5, z4)
   that is Rm = KL Ry(-φ) Rz(-θ1) Eᵀ R KR = Rz(θ4) Ry(θ5 + β) Rz(θ6), φ = θ2 + s3 θ3:
   θ5 + β = atan2(±sqrt(Rm02² + Rm12²), Rm22), θ4 = atan2(Rm12, Rm02) (sign-matched) and
   θ6 from the well-conditioned θ4 ± θ6 (atan2(Rm10 - Rm01, Rm00 + Rm11) when cos ≥ 0,
   else atan2(-(Rm10 + Rm01), Rm11 - Rm00)), so FK(IK) stays exact near q5 + β = 0.
   At sin(θ5 + β) = 0 only θ4 ± θ6 is defined: the rule keeps the seed's q4.

sympy multiplies the constant matrices into the pose (zeros and ones fold, the tool
rotation's 4.9e-12 entries stay exact); :class:`~.c_printer.CPrinter` (the one every kernel
uses, with atan2 named to the file's own) prints every line, and counts its operations times
the number of branches that run it; the files are filled from ``templates/ik.*.in``.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager

import sympy as sp

from irb140_fast.model import Chain

from .c_printer import CPrinter, number
from .ik_class import OPWGeometry, opw_geometry
from .program import Program, live_assignments
from .symbols import const, const_mat, const_vec
from .templates import provenance, template

WRIST_EPS = 1e-12  # |sin(q5 + beta)| below which q4 comes from the seed
ARM_EPS = 1e-12  # m: wrist centre this close to axis 1 (b = 0) keeps the seed's q1
KAPPA_TOL = 1e-12  # |cos| of the elbow angle up to 1 + this is clamped, not unreachable
LIMIT_TOL = 1e-12  # rad of slack (then clamped) at the joint limits


def _printer(prefix: str) -> CPrinter:
    """The shared printer, atan2 being the generated file's own (see ik.c.in)."""
    return CPrinter({sp.atan2: f"{prefix}_ik_atan2"})


class _Body:
    """C statements of a function body, with operation counts weighted by how often they run."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.lines: list[str] = []
        self.ops: Counter[str] = Counter()
        self.depth = 1
        self.mult: float = 1

    def line(self, text: str) -> None:
        self.lines.append("    " * self.depth + text)

    def expr(self, e: sp.Expr | float) -> str:
        pr = _printer(self.prefix)
        text = pr(sp.sympify(e))
        for key, count in pr.ops.items():
            self.ops[key] += count * self.mult  # type: ignore[assignment]  # weighted: float
        return text

    def let(self, name: str, e: sp.Expr | float) -> sp.Expr:
        """``const double name = e;`` unless e is a symbol or number (then e itself)."""
        e = sp.sympify(e)
        if e.is_Atom:
            return e
        self.line(f"const double {name} = {self.expr(e)};")
        return sp.Symbol(name, real=True)

    def assign(self, name: str, e: sp.Expr | float) -> None:
        self.line(f"{name} = {self.expr(e)};")

    def program(self, prog: Program, outputs: dict[str, sp.Expr]) -> dict[str, sp.Expr]:
        """Emit the live part of ``prog`` for the named outputs."""
        for sym, e in live_assignments(prog, list(outputs.values())):
            self.line(f"const double {sym.name} = {self.expr(e)};")
        return {k: self.let(k, e) for k, e in outputs.items()}

    @contextmanager
    def block(self, head: str, mult: float = 1) -> Iterator[None]:
        self.line(head + " {")
        self.depth += 1
        outer, self.mult = self.mult, self.mult * mult
        try:
            yield
        finally:
            self.mult = outer
            self.depth -= 1
            self.line("}")


def _sym(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def _seeded(j: int, offset: float) -> str:
    """C expression: the seed's θ_j (q_j + offset), 0 + offset without a seed."""
    base = f"(seed ? seed[{j}] : 0.0)"
    return f"{base} + {_c(offset)}" if offset else base


def _c(x: float) -> str:
    return number(sp.Float(x)) if math.isfinite(x) else ("INFINITY" if x > 0 else "-INFINITY")


class _IK:
    """Emits the IK body for one geometry."""

    def __init__(self, g: OPWGeometry, prefix: str) -> None:
        self.g = g
        self.prefix, self.P = prefix, prefix.upper()
        self.T = [_sym(f"T[{i}]") for i in range(16)]

    def wrist_centre(self, b: _Body) -> dict[str, sp.Expr]:
        """Step 1: wx, wy, wz, r2, rad (= r² - b²)."""
        g, T = self.g, self.T
        R = [[T[0], T[1], T[2]], [T[4], T[5], T[6]], [T[8], T[9], T[10]]]
        p = [T[3], T[7], T[11]]
        wt, o1, E = const_vec(g.w_tool), const_vec(g.o1), const_mat(g.E)
        wd = [p[i] + sum((R[i][k] * wt[k] for k in range(3)), sp.Integer(0)) - o1[i]
              for i in range(3)]
        if E != const_mat(((1, 0, 0), (0, 1, 0), (0, 0, 1))):
            wd = [b.let(f"wd{i}", wd[i]) for i in range(3)]
        w = [b.let(n, sum((E[i][k] * wd[k] for k in range(3)), sp.Integer(0)))
             for i, n in enumerate(("wx", "wy", "wz"))]
        r2 = b.let("r2", w[0] ** 2 + w[1] ** 2)
        rad = b.let("rad", r2 - const(g.b) ** 2)
        return dict(wx=w[0], wy=w[1], wz=w[2], r2=r2, rad=rad)

    def wrist_frame(self, b: _Body) -> list[list[sp.Expr]]:
        """N = Eᵀ R KR (the pose's rotation in the constant frames of step 4)."""
        T = self.T
        R = [[T[0], T[1], T[2]], [T[4], T[5], T[6]], [T[8], T[9], T[10]]]
        KR, E = const_mat(self.g.KR), const_mat(self.g.E)
        rk = [[b.let(f"rk{i}{j}", sum((R[i][k] * KR[k][j] for k in range(3)), sp.Integer(0)))
               for j in range(3)] for i in range(3)]
        return [[b.let(f"n{i}{j}", sum((E[i][k] * rk[k][j] for k in range(3)), sp.Integer(0)))
                 for j in range(3)] for i in range(3)]

    def plane(self, b: _Body, w: dict, xp: sp.Expr) -> dict[str, sp.Expr]:
        """Step 3, first half: D and κ for one shoulder."""
        g = self.g
        du = b.let("du", w["wz"] - const(g.p2[0]))
        dv = b.let("dv", xp - const(g.p2[1]))
        d2 = b.let("d2", du ** 2 + dv ** 2)
        return dict(du=du, dv=dv, d2=d2)

    def body(self) -> _Body:
        g, P, b = self.g, self.P, _Body(self.prefix)
        w = self.wrist_centre(b)
        N = self.wrist_frame(b)
        b.line("for (int k = 0; k < 48; ++k) q[k] = NAN;")
        b.line(f"for (int k = 0; k < 8; ++k) status[k] = {P}_IK_UNREACHABLE;")
        tol = _c(-2.0 * abs(g.b) * ARM_EPS)
        rad = b.expr(w["rad"])
        if g.b:
            b.line(f"if ({rad} < {tol}) return;  /* closer than |b| to axis 1 */")
        b.line(f"const double xp0 = {rad} > 0.0 ? sqrt({rad}) : 0.0;")
        with b.block("for (int sh = 0; sh < 2; ++sh)", 2):
            b.line("const double xp = sh ? -xp0 : xp0;")
            self.shoulder(b, w, N)
        return b

    def shoulder(self, b: _Body, w: dict, N: list) -> None:
        g, P = self.g, self.P
        xp, c1, s1 = _sym("xp"), _sym("c1"), _sym("s1")
        b.line("double c1, s1;")
        b.line("int flags = 0;")
        with b.block(f"if ({b.expr(w['r2'])} > {_c(ARM_EPS ** 2)})"):
            ir2 = b.let("ir2", 1 / w["r2"])
            b.assign("c1", (w["wx"] * xp + const(g.b) * w["wy"]) * ir2)
            b.assign("s1", (w["wy"] * xp - const(g.b) * w["wx"]) * ir2)
        with b.block("else", 0):
            b.line(f"const double a1 = {_seeded(0, g.offsets[0])};")
            b.line("c1 = cos(a1);")
            b.line("s1 = sin(a1);")
            b.line(f"flags = {P}_IK_ARM_SINGULAR;")
        th1 = b.let("th1", sp.atan2(s1, c1))
        d = self.plane(b, w, xp)
        l2, l3 = g.l2, g.l3
        kappa = b.let("kappa", (d["d2"] - const(l2 * l2 + l3 * l3)) * const(1 / (2 * l2 * l3)))
        b.line(f"if ({b.expr(kappa)} > {_c(1 + KAPPA_TOL)} || {b.expr(kappa)} < "
               f"{_c(-1 - KAPPA_TOL)}) continue;")
        b.line("const double kc = kappa < -1.0 ? -1.0 : (kappa > 1.0 ? 1.0 : kappa);")
        sg = b.let("sg", sp.sqrt(1 - _sym("kc") ** 2))
        gam = b.let("gam", sp.atan2(sg, _sym("kc")))
        with b.block("for (int el = 0; el < 2; ++el)", 2):
            b.line(f"const double sr = el ? -{sg} : {sg};")
            b.line(f"const double rho = el ? -{gam} : {gam};")
            self.elbow(b, d, N, th1, c1, s1)

    def elbow(self, b: _Body, d: dict, N: list, th1: sp.Expr, c1: sp.Expr,
              s1: sp.Expr) -> None:
        g, P = self.g, self.P
        a_u, a_v = g.p3[0] - g.p2[0], g.p3[1] - g.p2[1]
        b_u, b_v = g.w0[0] - g.p3[0], g.w0[1] - g.p3[1]
        ang = math.atan2(a_v, a_u) - math.atan2(b_v, b_u)
        cab, sab = const(math.cos(ang)), const(math.sin(ang))
        kc, sr = _sym("kc"), _sym("sr")
        cpsi = b.let("cpsi", kc * cab - sr * sab)
        spsi = b.let("spsi", sr * cab + kc * sab)
        th3 = b.let("th3", const(g.s3) * (_sym("rho") + const(ang)))
        eu = b.let("eu", const(a_u) + cpsi * const(b_u) - spsi * const(b_v))
        ev = b.let("ev", const(a_v) + spsi * const(b_u) + cpsi * const(b_v))
        c2r = b.let("c2r", eu * d["du"] + ev * d["dv"])
        s2r = b.let("s2r", eu * d["dv"] - ev * d["du"])
        b.line("double c2, s2;")
        b.line("int fl = flags;")
        n2 = b.let("n2", c2r ** 2 + s2r ** 2)
        with b.block(f"if ({n2} > 1e-40)"):
            inv = b.let("in2", 1 / sp.sqrt(n2))
            b.assign("c2", c2r * inv)
            b.assign("s2", s2r * inv)
        with b.block("else", 0):
            b.line(f"const double a2 = {_seeded(1, g.offsets[1])};")
            b.line("c2 = cos(a2);")
            b.line("s2 = sin(a2);")
            b.line(f"fl |= {P}_IK_ARM_SINGULAR;")
        c2, s2 = _sym("c2"), _sym("s2")
        th2 = b.let("th2", sp.atan2(s2, c2))
        cf = b.let("cf", c2 * cpsi - s2 * spsi)
        sf = b.let("sf", s2 * cpsi + c2 * spsi)
        rm = self.rotation(b, N, c1, s1, cf, sf)
        self.wrist(b, rm, (th1, th2, th3))

    def rotation(self, b: _Body, N: list, c1: sp.Expr, s1: sp.Expr, cf: sp.Expr,
                 sf: sp.Expr) -> dict[str, sp.Expr]:
        """Rm = KL Ry(-φ) Rz(-θ1) N, the entries the wrist needs."""
        prog = Program("rt")
        m1 = [prog.vec(c1 * N[0][j] + s1 * N[1][j] for j in range(3)),
              prog.vec(c1 * N[1][j] - s1 * N[0][j] for j in range(3)), list(N[2])]
        m2 = [prog.vec(cf * m1[0][j] - sf * m1[2][j] for j in range(3)), m1[1],
              prog.vec(sf * m1[0][j] + cf * m1[2][j] for j in range(3))]
        KL = const_mat(self.g.KL)
        rm = {f"r{i}{j}": prog.let(sum((KL[i][k] * m2[k][j] for k in range(3)), sp.Integer(0)))
              for i, j in ((0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2), (2, 2))}
        return b.program(prog, rm)

    def wrist(self, b: _Body, r: dict, th: tuple) -> None:
        g, P = self.g, self.P
        sb = b.let("sb", sp.sqrt(r["r02"] ** 2 + r["r12"] ** 2))
        b.line("double a, bb;")
        b.line("int wf = fl;")
        with b.block(f"if ({sb} > {_c(WRIST_EPS)})"):
            b.assign("a", sp.atan2(r["r12"], r["r02"]))
            b.assign("bb", sp.atan2(sb, r["r22"]))
        with b.block("else", 0):
            b.line(f"a = {_seeded(3, g.offsets[3])};")
            b.line(f"bb = {b.expr(r['r22'])} >= 0.0 ? 0.0 : IK_PI;")
            b.line(f"wf |= {P}_IK_WRIST_SINGULAR;")
        a = _sym("a")
        plus = b.expr(sp.atan2(r["r10"] - r["r01"], r["r00"] + r["r11"]) - a)
        minus = _printer(self.prefix)(a - sp.atan2(-(r["r10"] + r["r01"]), r["r11"] - r["r00"]))
        b.line(f"const double c = {b.expr(r['r22'])} >= 0.0 ? {plus} : {minus};")
        b.line("const int k = 4*sh + 2*el;")
        beta = _c(g.beta) if g.beta else None
        q5 = f"bb - {beta}" if beta else "bb"
        b.line(f"double th[6] = {{{', '.join(str(t) for t in th)}, a, {q5}, c}};")
        b.line(f"{self.prefix}_ik_store(q + 6*k, status + k, th, wf);")
        with b.block(f"if (!(wf & {P}_IK_WRIST_SINGULAR))"):
            b.line(f"th[3] = {self.prefix}_ik_flip(a);")
            b.line(f"th[4] = -bb{' - ' + beta if beta else ''};")
            b.line(f"th[5] = {self.prefix}_ik_flip(c);")
        b.line(f"{self.prefix}_ik_store(q + 6*k + 6, status + k + 1, th, wf);")

    def reach(self) -> _Body:
        """``*excess``: distance of the wrist centre outside the reach of both shoulders."""
        g, b = self.g, _Body(self.prefix)
        w = self.wrist_centre(b)
        lmax, lmin = g.l2 + g.l3, abs(g.l2 - g.l3)
        b.line("double best = INFINITY;")
        rad = b.expr(w["rad"])
        b.line(f"const double xp0 = {rad} > 0.0 ? sqrt({rad}) : 0.0;")
        with b.block("for (int sh = 0; sh < 2; ++sh)", 2):
            b.line("const double xp = sh ? -xp0 : xp0;")
            d = self.plane(b, w, _sym("xp"))
            dist = b.let("dist", sp.sqrt(d["d2"]))
            b.line(f"best = fmin(best, fmax(fmax({b.expr(dist - const(lmax))}, "
                   f"{b.expr(const(lmin) - dist)}), 0.0));")
        cyl = b.expr(const(abs(g.b)) - sp.sqrt(w["r2"])) if g.b else "0.0"
        b.line(f"*excess = {b.expr(w['rad'])} < 0.0 ? fmax(best, {cyl}) : best;")
        return b


def _turns(g: OPWGeometry, prefix: str) -> tuple[str, str]:
    """Per-joint whole-turn choice in the nearest search (joints with a range over 2π)."""
    wide = [j for j in range(6) if g.upper[j] - g.lower[j] > 2 * math.pi]
    if not wide:
        return "", ""
    helper = (
        "/* The whole turn of x nearest s inside [lo, hi] (x itself is inside). */\n"
        f"static double {prefix}_ik_turn(double x, double s, double lo, double hi)\n"
        "{\n"
        "    double k = nearbyint((s - x) / IK_2PI);\n"
        f"    k = fmin(k, floor((hi + {_c(LIMIT_TOL)} - x) / IK_2PI));\n"
        f"    k = fmax(k, ceil((lo - {_c(LIMIT_TOL)} - x) / IK_2PI));\n"
        "    return x + IK_2PI * k;\n"
        "}\n\n")
    lines = [f"        x[{j}] = {prefix}_ik_turn(x[{j}], seed[{j}], {_c(g.lower[j])}, "
             f"{_c(g.upper[j])});" for j in wide]
    return helper, "\n".join(lines)


def emit_ik(chain: Chain, prefix: str) -> tuple[str, str, dict] | None:
    """(header, source, op counts) of the IK of ``chain``, or None outside the class."""
    try:
        g = opw_geometry(chain)
    except ValueError:  # NotInClassError, or geometry no closed form can use
        return None
    ik = _IK(g, prefix)
    body, reach = ik.body(), ik.reach()
    ops = {k: int(v) for k, v in sorted(body.ops.items()) if v}
    ops["total"] = sum(ops.values())
    helper, turns = _turns(g, prefix)
    fill = dict(
        provenance(chain, prefix), ops=ops["total"],
        wrist_eps=_c(WRIST_EPS), limit_tol=_c(LIMIT_TOL), b=_c(g.b), l2=_c(g.l2),
        l3=_c(g.l3), beta=_c(g.beta), offsets=", ".join(_c(x) for x in g.offsets),
        lower=", ".join(_c(x) for x in g.lower), upper=", ".join(_c(x) for x in g.upper),
        body="\n".join(body.lines), reach="\n".join(reach.lines), turn_helper=helper,
        turns=turns)
    header = template("ik.h.in").substitute(fill)
    source = template("ik.c.in").substitute(fill)
    return header, source, ops
