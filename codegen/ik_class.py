"""Which chains have a closed-form IK, and the numbers that IK needs (no sympy).

Two classes. UR-type arms (:func:`ur_geometry`, below) have axes 2, 3, 4 parallel. The
first is the one of OPW-style industrial arms: six revolute joints; axis 1 ⟂ axis 2,
axes 2 ∥ 3 (the arm moves its wrist centre in a plane); axes 4, 5, 6 meet in one point (the
wrist centre) with 4 ⟂ 5 ⟂ 6. Offsets are free: shoulder offset (axis 2 off axis 1), lateral
offset ``b`` (the arm plane off axis 1), elbow offset (wrist centre off the line of axis 3),
any tool transform.

Everything is read off the zero configuration (every joint angle θ = q + offset = 0) in the
product-of-exponentials form: joint ``i`` turns about the fixed base-frame line (o_i, z_i), so

    R_tool(θ) = Rot(z1, θ1) Rot(z2, θ2) Rot(z3, θ3) Rot(z4, θ4) Rot(z5, θ5) Rot(z6, θ6) R_tool⁰.

Arithmetic is plain Python floats (no BLAS), so the constants — and the generated C — are
the same bytes on every machine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

from irb140_fast.model import Chain

__all__ = ["NotInClassError", "OPWGeometry", "opw_geometry", "URGeometry", "ur_geometry",
           "ik_class", "ik_class_reason"]

TOL_ANGLE = 1e-9  # |cos| of an angle that must be 90°, |sin| of one that must be 0°
TOL_LENGTH = 1e-9  # m, relative to the arm's size

Vec = tuple[float, float, float]
Mat = tuple[Vec, Vec, Vec]


class NotInClassError(ValueError):
    """The chain is not a 6R arm with a spherical wrist of the OPW class (message says why)."""


@dataclass(frozen=True)
class OPWGeometry:
    """The constants of the closed-form IK, all at θ = 0.

    Arm basis E = (e_x, e_y, e_z), origin o1 on axis 1: e_z = axis 1, e_y = axis 2,
    e_x = e_y × e_z. The arm plane holds (u, v) = (e_z, e_x) coordinates; joint 2 turns it
    counter-clockwise by θ2 and joint 3 by s3·θ3.

    Attributes:
        E: arm basis, rows e_x, e_y, e_z in base coordinates.
        o1: (3,) point of axis 1, base frame, m.
        b: wrist-centre offset along e_y (constant), m.
        p2, p3, w0: (u, v) of axis 2, axis 3 and the wrist centre at θ = 0, m.
        s3: +1 if axis 3 points along axis 2, -1 if against.
        w_tool: (3,) wrist centre in the tool frame, m.
        KL, KR: constant rotations with C_wristᵀ X C_wrist Ry(β) = KL Ry(-φ) Rz(-θ1) Eᵀ R KR
            being Rz(θ4) Ry(θ5 + β) Rz(θ6) (a ZYZ Euler triple).
        beta: θ5 at which axes 4 and 6 are parallel is -beta.
        offsets, lower, upper: per joint (q = θ - offset), rad.
    """

    E: Mat
    o1: Vec
    b: float
    p2: tuple[float, float]
    p3: tuple[float, float]
    w0: tuple[float, float]
    s3: float
    w_tool: Vec
    KL: Mat
    KR: Mat
    beta: float
    offsets: tuple
    lower: tuple
    upper: tuple

    @property
    def l2(self) -> float:
        """Distance between axes 2 and 3, m."""
        return _norm2(_sub2(self.p3, self.p2))

    @property
    def l3(self) -> float:
        """Distance from axis 3 to the wrist centre, m."""
        return _norm2(_sub2(self.w0, self.p3))


def ik_class(chain: Chain) -> str | None:
    """``"opw"``, ``"ur"`` or None: which closed form ``chain`` has (OPW tried first)."""
    for name, extract in (("opw", opw_geometry), ("ur", ur_geometry)):
        try:
            extract(chain)
        except NotInClassError:
            continue
        return name
    return None


def ik_class_reason(chain: Chain) -> str | None:
    """None if ``chain`` has a closed-form IK here, else why not (one sentence per class)."""
    why = []
    for extract in (opw_geometry, ur_geometry):
        try:
            extract(chain)
        except NotInClassError as exc:
            why.append(str(exc))
            continue
        return None
    return "; ".join(why)


def opw_geometry(chain: Chain) -> OPWGeometry:
    """Detect the class and extract its constants; raise :class:`NotInClassError` otherwise."""
    if chain.n != 6:
        raise NotInClassError(f"robot {chain.name!r} has {chain.n} joints; closed-form IK "
                              "needs 6")
    kinds = [j.type for j in chain.joints]
    if any(k != "revolute" for k in kinds):
        raise NotInClassError(f"robot {chain.name!r}: joints are {kinds}; closed-form IK "
                              "needs 6R")
    origins, axes, tool_r, tool_p = _zero_configuration(chain)
    scale = max([1.0] + [_norm(o) for o in origins] + [_norm(tool_p)])
    tol_len = TOL_LENGTH * scale
    z1, z2, z3, z4, z5, z6 = axes
    _require(abs(_dot(z1, z2)) < TOL_ANGLE, "axis 1 is not perpendicular to axis 2")
    _require(_norm(_cross(z2, z3)) < TOL_ANGLE, "axes 2 and 3 are not parallel")
    _require(abs(_dot(z4, z5)) < TOL_ANGLE, "axis 4 is not perpendicular to axis 5")
    _require(abs(_dot(z5, z6)) < TOL_ANGLE, "axis 5 is not perpendicular to axis 6")
    w = _closest_point(origins[3], z4, origins[4], z5)
    for k in (3, 4, 5):
        d = _line_distance(w, origins[k], axes[k])
        _require(d < tol_len, f"axes 4, 5, 6 do not meet in one point (axis {k + 1} passes "
                              f"{d:.3g} m from the others' crossing): no spherical wrist")
    ez = _unit(z1)
    ey = _unit(_sub(z2, _scale(_dot(z2, ez), ez)))
    ex = _cross(ey, ez)
    o1 = origins[0]

    def plane(p: Vec) -> tuple[float, float]:
        d = _sub(p, o1)
        return (_dot(d, ez), _dot(d, ex))

    p2, p3, w0 = plane(origins[1]), plane(origins[2]), plane(w)
    _require(_norm2(_sub2(p3, p2)) > tol_len, "axes 2 and 3 coincide")
    _require(_norm2(_sub2(w0, p3)) > tol_len, "the wrist centre lies on axis 3")
    zc, yc = _unit(z4), _unit(z5)
    xc = _cross(yc, zc)
    beta = math.atan2(_dot(z6, xc), _dot(z6, zc))
    cw = _columns(xc, yc, zc)
    e = (ex, ey, ez)
    kl = _matmul(_transpose(cw), _transpose(e))
    kr = _matmul(_matmul(_transpose(tool_r), cw), _rot_y(beta))
    w_tool = _matvec(_transpose(tool_r), _sub(w, tool_p))
    js = chain.joints
    return OPWGeometry(
        E=e, o1=o1, b=_dot(_sub(w, o1), ey), p2=p2, p3=p3, w0=w0,
        s3=1.0 if _dot(z3, ey) > 0 else -1.0, w_tool=w_tool, KL=kl, KR=kr, beta=beta,
        offsets=tuple(float(j.offset) for j in js), lower=tuple(float(j.lower) for j in js),
        upper=tuple(float(j.upper) for j in js))


@dataclass(frozen=True)
class URGeometry:
    """The constants of the UR-type closed form, all at θ = 0, base-frame numbers.

    The class: six revolute joints; axes 2, 3, 4 parallel (direction e_y), axis 1 ⟂ e_y,
    axis 5 ⟂ e_y, axis 6 ⟂ axis 5, axes 5 and 6 crossing at the point P. Offsets are free
    (shoulder, elbow, wrist; the tool is a run-time input). Arm basis E = (e_x, e_y, e_z),
    e_z = axis 1, e_y = axis 2 (made ⟂ e_z), e_x = e_y × e_z, origin o1 on axis 1; the arm
    plane holds (u, v) = (e_z, e_x) coordinates, as in :class:`OPWGeometry`.

    With B6 = (x, z6 × x, z6) and B5 = (x, z5 × x, z5), x = z5 × z6 (B5ᵀ B6 = Rx(π/2)), and
    the flange rotation R_M at θ = 0:

    Attributes:
        E, o1: arm basis (rows, base coordinates) and its origin, m.
        d: e_y coordinate of P - o1 (constant under joints 2-6), m.
        p_flange: (3,) P in the flange frame, m.
        G: B6ᵀ R_M, so that E R Gᵀ (R the flange rotation) carries the pose in B6 columns.
        gamma: e_y = cos γ x + sin γ (z5 × x) (angle of e_y in the B5 basis), rad.
        b_x: (3,) B5ᵀ e_x.
        v4: (3,) B5ᵀ (o4 - P), o4 the point of axis 4 nearest axis 5, m.
        p2, p3, w0: (u, v) of axis 2, axis 3 and o4 at θ = 0, m.
        s3, s4: +1 if axis 3 (4) points along axis 2, -1 if against.
        offsets, lower, upper: per joint (q = θ - offset), rad.
    """

    E: Mat
    o1: Vec
    d: float
    p_flange: Vec
    G: Mat
    gamma: float
    b_x: Vec
    v4: Vec
    p2: tuple[float, float]
    p3: tuple[float, float]
    w0: tuple[float, float]
    s3: float
    s4: float
    offsets: tuple
    lower: tuple
    upper: tuple

    @property
    def l2(self) -> float:
        """Distance between axes 2 and 3, m."""
        return _norm2(_sub2(self.p3, self.p2))

    @property
    def l3(self) -> float:
        """Distance from axis 3 to axis 4, m."""
        return _norm2(_sub2(self.w0, self.p3))


def ur_geometry(chain: Chain) -> URGeometry:
    """Detect the UR-type class and extract its constants (of the chain WITH its tool; the
    generator passes the flange chain); raise :class:`NotInClassError` otherwise."""
    def need(ok: bool, why: str) -> None:
        if not ok:
            raise NotInClassError(f"not a UR-type 6R arm: {why}")

    need(chain.n == 6, f"{chain.n} joints")
    need(all(j.type == "revolute" for j in chain.joints), "not every joint is revolute")
    origins, axes, rm, pm = _zero_configuration(chain)
    scale = max([1.0] + [_norm(o) for o in origins] + [_norm(pm)])
    tol_len = TOL_LENGTH * scale
    z1, z2, z3, z4, z5, z6 = axes
    need(_norm(_cross(z2, z3)) < TOL_ANGLE and _norm(_cross(z2, z4)) < TOL_ANGLE,
         "axes 2, 3, 4 are not parallel")
    need(abs(_dot(z1, z2)) < TOL_ANGLE, "axis 1 is not perpendicular to axis 2")
    need(abs(_dot(z5, z2)) < TOL_ANGLE, "axis 5 is not perpendicular to axes 2, 3, 4")
    need(abs(_dot(z5, z6)) < TOL_ANGLE, "axis 6 is not perpendicular to axis 5")
    P = _closest_point(origins[4], z5, origins[5], z6)
    gap = _line_distance(P, origins[5], z6) + _line_distance(P, origins[4], z5)
    need(gap < tol_len, f"axes 5 and 6 do not cross ({gap:.3g} m apart)")
    ez = _unit(z1)
    ey = _unit(_sub(z2, _scale(_dot(z2, ez), ez)))
    ex = _cross(ey, ez)
    o1 = origins[0]

    def plane(q: Vec) -> tuple[float, float]:
        dq = _sub(q, o1)
        return (_dot(dq, ez), _dot(dq, ex))

    o4 = _foot(origins[3], z4, origins[4], z5)
    p2, p3, w0 = plane(origins[1]), plane(origins[2]), plane(o4)
    need(_norm2(_sub2(p3, p2)) > tol_len, "axes 2 and 3 coincide")
    need(_norm2(_sub2(w0, p3)) > tol_len, "axes 3 and 4 coincide")
    x = _unit(_cross(z5, z6))
    b6 = _columns(x, _cross(z6, x), z6)
    b5 = _columns(x, _cross(z5, x), z5)
    v4_raw = _matvec(_transpose(b5), _sub(o4, P))
    v4 = (_snap(v4_raw[0], tol_len), _snap(v4_raw[1], tol_len),
          _snap(v4_raw[2], tol_len))  # o4 on axis 5 (UR): exact
    js = chain.joints
    return URGeometry(
        E=(ex, ey, ez), o1=o1, d=_dot(_sub(P, o1), ey),
        p_flange=_matvec(_transpose(rm), _sub(P, pm)), G=_matmul(_transpose(b6), rm),
        gamma=math.atan2(_dot(ey, _cross(z5, x)), _dot(ey, x)),
        b_x=_matvec(_transpose(b5), ex), v4=v4, p2=p2, p3=p3, w0=w0,
        s3=1.0 if _dot(z3, ey) > 0 else -1.0, s4=1.0 if _dot(z4, ey) > 0 else -1.0,
        offsets=tuple(float(j.offset) for j in js), lower=tuple(float(j.lower) for j in js),
        upper=tuple(float(j.upper) for j in js))


def _foot(o_a: Vec, z_a: Vec, o_b: Vec, z_b: Vec) -> Vec:
    """The point of line a nearest line b (the lines not parallel)."""
    w = _sub(o_a, o_b)
    a, b, c = _dot(z_a, z_a), _dot(z_a, z_b), _dot(z_b, z_b)
    d, e = _dot(z_a, w), _dot(z_b, w)
    return _add(o_a, _scale((b * e - c * d) / (a * c - b * b), z_a))


def _require(ok: bool, why: str) -> None:
    if not ok:
        raise NotInClassError(f"not an OPW-class 6R arm with a spherical wrist: {why}")


def _zero_configuration(chain: Chain) -> tuple[list[Vec], list[Vec], Mat, Vec]:
    """Joint origins and unit axes (base frame) and the tool pose, every θ = 0."""
    r: Mat = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    p: Vec = (0.0, 0.0, 0.0)
    origins, axes = [], []
    for j in chain.joints:
        p = _add(p, _matvec(r, tuple(j.translation)))
        r = _matmul(r, cast(Mat, tuple(tuple(row) for row in j.rotation)))
        origins.append(p)
        axes.append(_unit(_matvec(r, tuple(j.axis))))
    tool_p = _add(p, _matvec(r, tuple(chain.tool_translation)))
    tool_r = _matmul(r, cast(Mat, tuple(tuple(row) for row in chain.tool_rotation)))
    return origins, axes, tool_r, tool_p


def _closest_point(o_a: Vec, z_a: Vec, o_b: Vec, z_b: Vec) -> Vec:
    """Midpoint of the common perpendicular of two non-parallel lines."""
    w = _sub(o_a, o_b)
    a, b, c = _dot(z_a, z_a), _dot(z_a, z_b), _dot(z_b, z_b)
    d, e = _dot(z_a, w), _dot(z_b, w)
    den = a * c - b * b
    s, t = (b * e - c * d) / den, (a * e - b * d) / den
    return _scale(0.5, _add(_add(o_a, _scale(s, z_a)), _add(o_b, _scale(t, z_b))))


def _line_distance(p: Vec, o: Vec, z: Vec) -> float:
    d = _sub(p, o)
    return _norm(_sub(d, _scale(_dot(d, z), z)))


# Plain-float 3-vector algebra (deterministic, no BLAS).

def _add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _scale(k: float, a: Vec) -> Vec:
    return (k * a[0], k * a[1], k * a[2])


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _norm(a: Vec) -> float:
    return math.sqrt(_dot(a, a))


def _unit(a: Vec) -> Vec:
    return _scale(1.0 / _norm(a), a)


def _sub2(a: tuple, b: tuple) -> tuple[float, float]:
    return (a[0] - b[0], a[1] - b[1])


def _norm2(a: tuple) -> float:
    return math.hypot(a[0], a[1])


def _matvec(m: Mat, v: Vec) -> Vec:
    return (_dot(m[0], v), _dot(m[1], v), _dot(m[2], v))


def _transpose(m: Mat) -> Mat:
    return ((m[0][0], m[1][0], m[2][0]), (m[0][1], m[1][1], m[2][1]),
            (m[0][2], m[1][2], m[2][2]))


def _matmul(a: Mat, b: Mat) -> Mat:
    bt = _transpose(b)
    return tuple(tuple(_dot(row, col) for col in bt) for row in a)  # type: ignore[return-value]


def _columns(x: Vec, y: Vec, z: Vec) -> Mat:
    return _transpose((x, y, z))


def _rot_y(a: float) -> Mat:
    c, s = math.cos(a), math.sin(a)
    return ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))


def _snap(c: float, tol: float) -> float:
    """0 for a length below ``tol`` (a geometric coincidence made exact), else ``c``."""
    return 0.0 if abs(c) < tol else c
