"""Closed-form IK of a UR-type arm (axes 2, 3, 4 parallel) as C, written as it is emitted.

The standard analytic UR solution (Hawkins 2013, the ``ur_kinematics`` derivation) in the
chain's own frames, product-of-exponentials form (:class:`~.ik_class.URGeometry`, θ = q +
offset): R = Rz(θ1) Ry(φ) Rot(z5, θ5) Rot(z6, θ6) R_M in the arm basis E, φ = θ2 + s3 θ3 +
s4 θ4, since joints 2-4 turn about one direction e_y. T is the FLANGE pose here (the tool is
removed at run time, see ``templates/ik.c.in``).

1. Shoulder. P (axes 5 and 6 crossing) is fixed in the flange frame: P = p + R p_flange.
   Joints 2-6 keep its e_y coordinate d, so Rz(θ1) e_y = (-s1, c1) satisfies
   (-s1, c1)·(Px, Py) = d: (-s1, c1) = (d (Px, Py) ± m (-Py, Px)) / r², m = sqrt(r² - d²)
   (two shoulders; out of reach when r < |d|; θ1 from the seed when P is on axis 1).
2. Wrist. Ry(φ) fixes e_y, so k = Rot(z6,-θ6) Rot(z5,-θ5) e_y is known from the pose:
   k = G Rᵀ Rz(θ1) e_y, and in the B6 basis k = (c cos θ6, -c sin θ6, -s) with
   (c, s) = (cos, sin)(γ - θ5): s = -k2, c = ±sqrt(k0² + k1²) (two wrists),
   θ5 = γ - atan2(s, c), (cos, sin) θ6 = (k0, -k1) / c. At c = 0 axis 6 is parallel to axes
   2-4 and only θ6 + (θ2..θ4 combination) is determined: θ6 is kept from the seed.
3. Arm. φ from Ry(φ) e_x = Rz(-θ1) R Gᵀ Rz(-θ6) Rx(-π/2) Rz(-θ5) B5ᵀ e_x; the point o4 of
   axis 4 (on axis 5 for a UR) is at P + R Gᵀ Rz(-θ6) Rx(-π/2) Rz(-θ5) v4; turned back by
   θ1 its (u, v) plane coordinates are reached by the planar 2R arm of joints 2 and 3 exactly
   as in :mod:`.ik_opw` step 3 (two elbows), and θ4 = s4 (φ - θ2 - s3 θ3).

Branch k = 4·shoulder + 2·wrist + elbow. Every line goes through the shared
:class:`~.ik_common.Body` / :class:`~.c_printer.CPrinter` and ``templates/ik.*.in``.
"""

from __future__ import annotations

import math

import sympy as sp

from irb140_fast.model import Chain

from .ik_class import NotInClassError, URGeometry, ur_geometry
from .ik_common import Body, c_num, flange_chain, render, seeded, sym
from .symbols import const, const_mat, const_vec

WRIST_EPS = 1e-12  # |cos(γ - θ5)| below which θ6 comes from the seed
ARM_EPS = 1e-12  # m: P this close to axis 1 keeps the seed's θ1
KAPPA_TOL = 1e-12  # |cos| of the elbow angle up to 1 + this is clamped, not unreachable


def _dot(a: list, b: list) -> sp.Expr:
    return sum((x * y for x, y in zip(a, b)), sp.Integer(0))


def _turn(c5: sp.Expr, s5: sp.Expr, c6: sp.Expr, s6: sp.Expr, v: list) -> list[sp.Expr]:
    """Rz(-θ6) Rx(-π/2) Rz(-θ5) v."""
    t = [c5 * v[0] + s5 * v[1], -s5 * v[0] + c5 * v[1], v[2]]
    r = [t[0], t[2], -t[1]]
    return [c6 * r[0] + s6 * r[1], -s6 * r[0] + c6 * r[1], r[2]]


class _IK:
    """Emits the IK body (and the reach body) for one geometry."""

    def __init__(self, g: URGeometry, prefix: str) -> None:
        self.g = g
        self.prefix, self.P = prefix, prefix.upper()
        self.T = [sym(f"T[{i}]") for i in range(16)]

    def pose(self, b: Body) -> dict:
        """P in arm coordinates (Px, Py, Pz), r², and EN = E R Gᵀ (3 x 3)."""
        g, T = self.g, self.T
        R = [[T[0], T[1], T[2]], [T[4], T[5], T[6]], [T[8], T[9], T[10]]]
        p = [T[3], T[7], T[11]]
        pf, o1, E, G = const_vec(g.p_flange), const_vec(g.o1), const_mat(g.E), const_mat(g.G)
        wd = [b.let(f"pd{i}", p[i] + _dot(R[i], pf) - o1[i]) for i in range(3)]
        P = [b.let(n, _dot(E[i], wd)) for i, n in enumerate(("px", "py", "pz"))]
        rg = [[b.let(f"rg{i}{j}", _dot(R[i], G[j])) for j in range(3)] for i in range(3)]
        en = [[b.let(f"en{i}{j}", sum((E[i][k] * rg[k][j] for k in range(3)), sp.Integer(0)))
               for j in range(3)] for i in range(3)]
        r2 = b.let("r2", P[0] ** 2 + P[1] ** 2)
        rad = b.let("rad", r2 - const(g.d) ** 2)
        return dict(P=P, EN=en, r2=r2, rad=rad)

    def body(self, reach: bool = False) -> Body:
        g, b = self.g, Body(self.prefix)
        if reach:
            b.line("const double* seed = NULL;  /* the singular rules' defaults */")
        w = self.pose(b)
        rad = b.expr(w["rad"])
        if reach:
            b.line("double best = INFINITY;")
            cyl = b.expr(const(abs(g.d)) - sp.sqrt(w["r2"]))
            with b.block(f"if ({rad} < 0.0)"):
                b.line(f"*excess = {cyl};")
                b.line("return;")
        else:
            b.line("for (int k = 0; k < 48; ++k) q[k] = NAN;")
            b.line(f"for (int k = 0; k < 8; ++k) status[k] = {self.P}_IK_UNREACHABLE;")
            b.line(f"if ({rad} < {c_num(-2.0 * abs(g.d) * ARM_EPS)}) return;  "
                   "/* P closer than |d| to axis 1 */")
        b.line(f"const double m0 = {rad} > 0.0 ? sqrt({rad}) : 0.0;")
        with b.block("for (int sh = 0; sh < 2; ++sh)", 2):
            b.line("const double m = sh ? -m0 : m0;")
            self.shoulder(b, w, reach)
        if reach:
            b.line("*excess = best;")
        return b

    def shoulder(self, b: Body, w: dict, reach: bool) -> None:
        g, P = self.g, self.P
        px, py = w["P"][0], w["P"][1]
        m, d = sym("m"), const(g.d)
        b.line("double c1, s1;")
        if not reach:
            b.line("int flags = 0;")
        with b.block(f"if ({b.expr(w['r2'])} > {c_num(ARM_EPS ** 2)})"):
            ir2 = b.let("ir2", 1 / w["r2"])
            b.assign("s1", -(d * px - m * py) * ir2)
            b.assign("c1", (d * py + m * px) * ir2)
        with b.block("else", 0):
            b.line(f"const double a1 = {seeded(0, g.offsets[0])};")
            b.line("c1 = cos(a1);")
            b.line("s1 = sin(a1);")
            if not reach:
                b.line(f"flags = {P}_IK_ARM_SINGULAR;")
        c1, s1 = sym("c1"), sym("s1")
        th1 = None if reach else b.let("th1", sp.atan2(s1, c1))
        en = w["EN"]
        k = [b.let(f"k{i}", -s1 * en[0][i] + c1 * en[1][i]) for i in range(3)]
        cabs = b.let("cabs", sp.sqrt(k[0] ** 2 + k[1] ** 2))
        with b.block("for (int wr = 0; wr < 2; ++wr)", 2):
            b.line(f"const double cw = wr ? -{cabs} : {cabs};")
            self.wrist(b, w, k, (th1, c1, s1), reach)

    def wrist(self, b: Body, w: dict, k: list, sh: tuple, reach: bool) -> None:
        g, P = self.g, self.P
        th1, c1, s1 = sh
        cw, sw = sym("cw"), sym("sw")
        b.line("double c6, s6;")
        if not reach:
            b.line("int fw = flags;")
        with b.block(f"if ({b.expr(sym('cabs'))} > {c_num(WRIST_EPS)})"):
            icw = b.let("icw", 1 / cw)
            b.assign("c6", k[0] * icw)
            b.assign("s6", -k[1] * icw)
        with b.block("else", 0):
            b.line(f"const double a6 = {seeded(5, g.offsets[5])};")
            b.line("c6 = cos(a6);")
            b.line("s6 = sin(a6);")
            if not reach:
                b.line(f"fw |= {P}_IK_WRIST_SINGULAR;")
        c6, s6 = sym("c6"), sym("s6")
        cg, sg = const(math.cos(g.gamma)), const(math.sin(g.gamma))
        c5, s5 = sym("c5"), sym("s5")
        en, P3 = w["EN"], w["P"]
        ue = _turn(c5, s5, c6, s6, const_vec(g.v4))
        b.line(f"const double sw = {b.expr(-k[2])};")
        b.let("c5", cg * cw + sg * sw)
        b.let("s5", sg * cw - cg * sw)
        u = [b.let(f"u{i}", e) for i, e in enumerate(ue)]
        x = [b.let(f"x{i}", P3[i] + _dot(en[i], u)) for i in range(3)]
        du = b.let("du", x[2] - const(g.p2[0]))
        dv = b.let("dv", c1 * x[0] + s1 * x[1] - const(g.p2[1]))
        d2 = b.let("d2", du ** 2 + dv ** 2)
        l2, l3 = g.l2, g.l3
        if reach:
            dist = b.let("dist", sp.sqrt(d2))
            b.line(f"best = fmin(best, fmax(fmax({b.expr(dist - const(l2 + l3))}, "
                   f"{b.expr(const(abs(l2 - l3)) - dist)}), 0.0));")
            return
        kappa = b.let("kappa", (d2 - const(l2 * l2 + l3 * l3)) * const(1 / (2 * l2 * l3)))
        b.line(f"if ({b.expr(kappa)} > {c_num(1 + KAPPA_TOL)} || {b.expr(kappa)} < "
               f"{c_num(-1 - KAPPA_TOL)}) continue;")
        th5 = b.let("th5", const(g.gamma) - sp.atan2(sw, cw))
        th6 = b.let("th6", sp.atan2(s6, c6))
        v = [b.let(f"v{i}", e) for i, e in enumerate(_turn(c5, s5, c6, s6, const_vec(g.b_x)))]
        cphi = b.let("cphi", c1 * _dot(en[0], v) + s1 * _dot(en[1], v))
        sphi = b.let("sphi", -_dot(en[2], v))
        phi = b.let("phi", sp.atan2(sphi, cphi))
        b.line("const double kc = kappa < -1.0 ? -1.0 : (kappa > 1.0 ? 1.0 : kappa);")
        sgk = b.let("sg", sp.sqrt(1 - sym("kc") ** 2))
        gam = b.let("gam", sp.atan2(sgk, sym("kc")))
        with b.block("for (int el = 0; el < 2; ++el)", 2):
            b.line(f"const double sr = el ? -{sgk} : {sgk};")
            b.line(f"const double rho = el ? -{gam} : {gam};")
            self.elbow(b, du, dv, (th1, th5, th6, phi))

    def elbow(self, b: Body, du: sp.Expr, dv: sp.Expr, th: tuple) -> None:
        g, P = self.g, self.P
        th1, th5, th6, phi = th
        a_u, a_v = g.p3[0] - g.p2[0], g.p3[1] - g.p2[1]
        b_u, b_v = g.w0[0] - g.p3[0], g.w0[1] - g.p3[1]
        ang = math.atan2(a_v, a_u) - math.atan2(b_v, b_u)
        cab, sab = const(math.cos(ang)), const(math.sin(ang))
        kc, sr = sym("kc"), sym("sr")
        cpsi = b.let("cpsi", kc * cab - sr * sab)
        spsi = b.let("spsi", sr * cab + kc * sab)
        psi = b.let("psi", sym("rho") + const(ang))
        eu = b.let("eu", const(a_u) + cpsi * const(b_u) - spsi * const(b_v))
        ev = b.let("ev", const(a_v) + spsi * const(b_u) + cpsi * const(b_v))
        c2r = b.let("c2r", eu * du + ev * dv)
        s2r = b.let("s2r", eu * dv - ev * du)
        b.line("double th2;")
        b.line("int fl = fw;")
        n2 = b.let("n2", c2r ** 2 + s2r ** 2)
        with b.block(f"if ({n2} > 1e-40)"):
            b.assign("th2", sp.atan2(s2r, c2r))
        with b.block("else", 0):
            b.line(f"th2 = {seeded(1, g.offsets[1])};")
            b.line(f"fl |= {P}_IK_ARM_SINGULAR;")
        th2 = sym("th2")
        th3 = const(g.s3) * psi
        th4 = const(g.s4) * (phi - th2 - psi)
        vals = ", ".join(b.expr(t) for t in (th1, th2, th3, th4, th5, th6))
        b.line(f"const double th[6] = {{{vals}}};")
        b.line("const int k = 4*sh + 2*wr + el;")
        b.line(f"{self.prefix}_ik_store(q + 6*k, status + k, th, fl);")


BRANCHES = """\
 * Solution k of 8 is branch k = 4*shoulder + 2*wrist + elbow:
 *   shoulder 0 / 1: the two solutions of q1 placing the axis-5/6 crossing P at its fixed
 *     offset d from the plane of axes 2-4 (the + / - root);
 *   wrist 0: cos(gamma - q5) >= 0, 1: < 0 (the two signs of q5 about the parallel pose);
 *   elbow 0 / 1: the two signs of the elbow angle (sin > 0 / < 0 at the arm triangle).
"""


def emit_ik(chain: Chain, prefix: str) -> tuple[str, str, dict] | None:
    """(header, source, op counts) of the IK of ``chain``'s flange, or None outside the class."""
    try:
        g = ur_geometry(flange_chain(chain))
    except NotInClassError:
        return None
    ik = _IK(g, prefix)
    docs = dict(
        kind="6R, axes 2, 3, 4 parallel, UR type", derivation="irb140_fast.codegen.ik_ur",
        geometry=(f" *   shoulder offset d = {c_num(g.d)} m, arm triangle L2 = {c_num(g.l2)} m, "
                  f"L3 = {c_num(g.l3)} m, gamma = {c_num(g.gamma)} rad."),
        branches=BRANCHES.rstrip("\n"),
        wrist=(f"axis 6 parallel to axes 2-4 (|cos(gamma - q5)| < {c_num(WRIST_EPS)}); q6 is "
               "the seed's\n * (0 without a seed). Both wrist branches are then the same "
               "solution."),
        arm=("the axis-5/6 crossing is on axis 1 (q1 kept from the seed) or axis 4 is on "
             "axis 2 (q2 kept)."),
        reach_doc="the distance of axis 4 outside the arm annulus, or of P inside the "
                  "cylinder |d| about axis 1", helpers="")
    return render(chain, prefix, ik.body(), ik.body(reach=True).prune(), g.offsets, g.lower,
                  g.upper, docs)
