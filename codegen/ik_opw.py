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

import sympy as sp

from irb140_fast.model import Chain

from .ik_class import OPWGeometry, opw_geometry
from .ik_common import Body, c_num, flange_chain, printer, render, seeded, sym
from .program import Program
from .symbols import const, const_mat, const_vec

WRIST_EPS = 1e-12  # |sin(q5 + beta)| below which q4 comes from the seed
ARM_EPS = 1e-12  # m: wrist centre this close to axis 1 (b = 0) keeps the seed's q1
KAPPA_TOL = 1e-12  # |cos| of the elbow angle up to 1 + this is clamped, not unreachable


class _IK:
    """Emits the IK body for one geometry."""

    def __init__(self, g: OPWGeometry, prefix: str) -> None:
        self.g = g
        self.prefix, self.P = prefix, prefix.upper()
        self.T = [sym(f"T[{i}]") for i in range(16)]

    def wrist_centre(self, b: Body) -> dict[str, sp.Expr]:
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

    def wrist_frame(self, b: Body) -> list[list[sp.Expr]]:
        """N = Eᵀ R KR (the pose's rotation in the constant frames of step 4)."""
        T = self.T
        R = [[T[0], T[1], T[2]], [T[4], T[5], T[6]], [T[8], T[9], T[10]]]
        KR, E = const_mat(self.g.KR), const_mat(self.g.E)
        rk = [[b.let(f"rk{i}{j}", sum((R[i][k] * KR[k][j] for k in range(3)), sp.Integer(0)))
               for j in range(3)] for i in range(3)]
        return [[b.let(f"n{i}{j}", sum((E[i][k] * rk[k][j] for k in range(3)), sp.Integer(0)))
                 for j in range(3)] for i in range(3)]

    def plane(self, b: Body, w: dict, xp: sp.Expr) -> dict[str, sp.Expr]:
        """Step 3, first half: D and κ for one shoulder."""
        g = self.g
        du = b.let("du", w["wz"] - const(g.p2[0]))
        dv = b.let("dv", xp - const(g.p2[1]))
        d2 = b.let("d2", du ** 2 + dv ** 2)
        return dict(du=du, dv=dv, d2=d2)

    def body(self) -> Body:
        g, P, b = self.g, self.P, Body(self.prefix)
        w = self.wrist_centre(b)
        N = self.wrist_frame(b)
        b.line("for (int k = 0; k < 48; ++k) q[k] = NAN;")
        b.line(f"for (int k = 0; k < 8; ++k) status[k] = {P}_IK_UNREACHABLE;")
        tol = c_num(-2.0 * abs(g.b) * ARM_EPS)
        rad = b.expr(w["rad"])
        if g.b:
            b.line(f"if ({rad} < {tol}) return;  /* closer than |b| to axis 1 */")
        b.line(f"const double xp0 = {rad} > 0.0 ? sqrt({rad}) : 0.0;")
        with b.block("for (int sh = 0; sh < 2; ++sh)", 2):
            b.line("const double xp = sh ? -xp0 : xp0;")
            self.shoulder(b, w, N)
        return b

    def shoulder(self, b: Body, w: dict, N: list) -> None:
        g, P = self.g, self.P
        xp, c1, s1 = sym("xp"), sym("c1"), sym("s1")
        b.line("double c1, s1;")
        b.line("int flags = 0;")
        with b.block(f"if ({b.expr(w['r2'])} > {c_num(ARM_EPS ** 2)})"):
            ir2 = b.let("ir2", 1 / w["r2"])
            b.assign("c1", (w["wx"] * xp + const(g.b) * w["wy"]) * ir2)
            b.assign("s1", (w["wy"] * xp - const(g.b) * w["wx"]) * ir2)
        with b.block("else", 0):
            b.line(f"const double a1 = {seeded(0, g.offsets[0])};")
            b.line("c1 = cos(a1);")
            b.line("s1 = sin(a1);")
            b.line(f"flags = {P}_IK_ARM_SINGULAR;")
        th1 = b.let("th1", sp.atan2(s1, c1))
        d = self.plane(b, w, xp)
        l2, l3 = g.l2, g.l3
        kappa = b.let("kappa", (d["d2"] - const(l2 * l2 + l3 * l3)) * const(1 / (2 * l2 * l3)))
        b.line(f"if ({b.expr(kappa)} > {c_num(1 + KAPPA_TOL)} || {b.expr(kappa)} < "
               f"{c_num(-1 - KAPPA_TOL)}) continue;")
        b.line("const double kc = kappa < -1.0 ? -1.0 : (kappa > 1.0 ? 1.0 : kappa);")
        sg = b.let("sg", sp.sqrt(1 - sym("kc") ** 2))
        gam = b.let("gam", sp.atan2(sg, sym("kc")))
        with b.block("for (int el = 0; el < 2; ++el)", 2):
            b.line(f"const double sr = el ? -{sg} : {sg};")
            b.line(f"const double rho = el ? -{gam} : {gam};")
            self.elbow(b, d, N, th1, c1, s1)

    def elbow(self, b: Body, d: dict, N: list, th1: sp.Expr, c1: sp.Expr,
              s1: sp.Expr) -> None:
        g, P = self.g, self.P
        a_u, a_v = g.p3[0] - g.p2[0], g.p3[1] - g.p2[1]
        b_u, b_v = g.w0[0] - g.p3[0], g.w0[1] - g.p3[1]
        ang = math.atan2(a_v, a_u) - math.atan2(b_v, b_u)
        cab, sab = const(math.cos(ang)), const(math.sin(ang))
        kc, sr = sym("kc"), sym("sr")
        cpsi = b.let("cpsi", kc * cab - sr * sab)
        spsi = b.let("spsi", sr * cab + kc * sab)
        th3 = b.let("th3", const(g.s3) * (sym("rho") + const(ang)))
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
            b.line(f"const double a2 = {seeded(1, g.offsets[1])};")
            b.line("c2 = cos(a2);")
            b.line("s2 = sin(a2);")
            b.line(f"fl |= {P}_IK_ARM_SINGULAR;")
        c2, s2 = sym("c2"), sym("s2")
        th2 = b.let("th2", sp.atan2(s2, c2))
        cf = b.let("cf", c2 * cpsi - s2 * spsi)
        sf = b.let("sf", s2 * cpsi + c2 * spsi)
        rm = self.rotation(b, N, c1, s1, cf, sf)
        self.wrist(b, rm, (th1, th2, th3))

    def rotation(self, b: Body, N: list, c1: sp.Expr, s1: sp.Expr, cf: sp.Expr,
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

    def wrist(self, b: Body, r: dict, th: tuple) -> None:
        g, P = self.g, self.P
        sb = b.let("sb", sp.sqrt(r["r02"] ** 2 + r["r12"] ** 2))
        b.line("double a, bb;")
        b.line("int wf = fl;")
        with b.block(f"if ({sb} > {c_num(WRIST_EPS)})"):
            b.assign("a", sp.atan2(r["r12"], r["r02"]))
            b.assign("bb", sp.atan2(sb, r["r22"]))
        with b.block("else", 0):
            b.line(f"a = {seeded(3, g.offsets[3])};")
            b.line(f"bb = {b.expr(r['r22'])} >= 0.0 ? 0.0 : IK_PI;")
            b.line(f"wf |= {P}_IK_WRIST_SINGULAR;")
        a = sym("a")
        plus = b.expr(sp.atan2(r["r10"] - r["r01"], r["r00"] + r["r11"]) - a)
        minus = printer(self.prefix)(a - sp.atan2(-(r["r10"] + r["r01"]), r["r11"] - r["r00"]))
        b.line(f"const double c = {b.expr(r['r22'])} >= 0.0 ? {plus} : {minus};")
        b.line("const int k = 4*sh + 2*el;")
        beta = c_num(g.beta) if g.beta else None
        q5 = f"bb - {beta}" if beta else "bb"
        b.line(f"double th[6] = {{{', '.join(str(t) for t in th)}, a, {q5}, c}};")
        b.line(f"{self.prefix}_ik_store(q + 6*k, status + k, th, wf);")
        with b.block(f"if (!(wf & {P}_IK_WRIST_SINGULAR))"):
            b.line(f"th[3] = {self.prefix}_ik_flip(a);")
            b.line(f"th[4] = -bb{' - ' + beta if beta else ''};")
            b.line(f"th[5] = {self.prefix}_ik_flip(c);")
        b.line(f"{self.prefix}_ik_store(q + 6*k + 6, status + k + 1, th, wf);")

    def reach(self) -> Body:
        """``*excess``: distance of the wrist centre outside the reach of both shoulders."""
        g, b = self.g, Body(self.prefix)
        w = self.wrist_centre(b)
        lmax, lmin = g.l2 + g.l3, abs(g.l2 - g.l3)
        b.line("double best = INFINITY;")
        rad = b.expr(w["rad"])
        b.line(f"const double xp0 = {rad} > 0.0 ? sqrt({rad}) : 0.0;")
        with b.block("for (int sh = 0; sh < 2; ++sh)", 2):
            b.line("const double xp = sh ? -xp0 : xp0;")
            d = self.plane(b, w, sym("xp"))
            dist = b.let("dist", sp.sqrt(d["d2"]))
            b.line(f"best = fmin(best, fmax(fmax({b.expr(dist - const(lmax))}, "
                   f"{b.expr(const(lmin) - dist)}), 0.0));")
        cyl = b.expr(const(abs(g.b)) - sp.sqrt(w["r2"])) if g.b else "0.0"
        b.line(f"*excess = {b.expr(w['rad'])} < 0.0 ? fmax(best, {cyl}) : best;")
        return b


def emit_ik(chain: Chain, prefix: str) -> tuple[str, str, dict] | None:
    """(header, source, op counts) of the IK of ``chain``'s flange, or None outside the class
    (the tool is a run-time input: see :mod:`.ik_common`)."""
    try:
        g = opw_geometry(flange_chain(chain))
    except ValueError:  # NotInClassError, or geometry no closed form can use
        return None
    ik = _IK(g, prefix)
    docs = dict(
        kind="6R, spherical wrist, OPW class", derivation="irb140_fast.codegen.ik_opw",
        geometry=(f" *   lateral offset b = {c_num(g.b)} m, arm triangle L2 = {c_num(g.l2)} m, "
                  f"L3 = {c_num(g.l3)} m, beta = {c_num(g.beta)} rad."),
        branches=BRANCHES.rstrip("\n"),
        wrist=(f"q5 + beta = 0 or pi (|sin| < {c_num(WRIST_EPS)}); only q4 +/- q6 is "
               "determined, and\n * q4 is the seed's (0 without a seed). Both wrist branches "
               "are then the same solution."),
        arm="the wrist centre is on axis 1 (q1 kept from the seed) or on axis 2 (q2 kept).",
        reach_doc="the distance of the wrist centre outside both shoulders' annuli",
        helpers=FLIP.replace("$prefix", prefix))
    return render(chain, prefix, ik.body(), ik.reach(), g.offsets, g.lower, g.upper, docs)


FLIP = """\
/* a + pi wrapped to [-pi, pi] (the flipped wrist). */
static double $prefix_ik_flip(double a)
{
    return a > 0.0 ? a - IK_PI : a + IK_PI;
}

"""

BRANCHES = """\
 * Solution k of 8 is branch k = 4*shoulder + 2*elbow + wrist:
 *   shoulder 0: wrist centre in front of axis 1 (x' = +sqrt(r^2 - b^2)), 1: behind it;
 *   elbow 0 / 1: the two signs of the elbow angle (sin > 0 / < 0 at the arm triangle);
 *   wrist 0: sin(q5 + beta) >= 0, 1: the flipped wrist (q4 + pi, -q5, q6 + pi).
"""
