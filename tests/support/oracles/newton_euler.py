"""An independent plain-NumPy oracle: serial-chain kinematics and Newton–Euler dynamics.

Written without reference to ``codegen``: everything is in WORLD coordinates, each link's
pose is a 4x4 homogeneous transform, and the Newton–Euler equations are taken about each
link's centre of mass, with the backward pass accumulating moments about the world origin.
(The generator works in joint frames with inertia about the joint origin.)

A robot is given to :class:`SerialOracle` as a *placement* function ``q -> Placement``:
for every joint, the world pose of the link it moves (the frame its com / inertia are given
in), a point on the joint axis fixed in that link, and the world axis direction. Two front
ends build one: :func:`from_chain` (an ``irb140_fast.model.Chain``) and :func:`from_dh`
(a parsed DH TOML document, read directly from its a/alpha/d/theta, independently of the
package's DH parser).

Everything except friction is analytic in q, so complex-step differentiation of the mass
matrix gives dM/dq to machine precision; the Christoffel Coriolis matrix is built from it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

GRAVITY = np.array([0.0, 0.0, -9.81])


# Rigid-body helpers -------------------------------------------------------------------------

def axis_angle(axis: np.ndarray, angle: complex) -> np.ndarray:
    """Rotation by ``angle`` about the unit ``axis``: cos·I + sin·[a]x + (1 − cos)·a aᵀ."""
    a = np.asarray(axis, dtype=float)
    ax = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    c, s = np.cos(angle), np.sin(angle)
    return c * np.eye(3) + s * ax + (1.0 - c) * np.outer(a, a)


def hom(rotation: np.ndarray | None = None, translation: Sequence | None = None,
        dtype: type = float) -> np.ndarray:
    """(4, 4) homogeneous transform."""
    t = np.eye(4, dtype=dtype)
    if rotation is not None:
        t[:3, :3] = rotation
    if translation is not None:
        t[:3, 3] = translation
    return t


def rot_x(a: complex) -> np.ndarray:
    return axis_angle(np.array([1.0, 0.0, 0.0]), a)


def rot_z(a: complex) -> np.ndarray:
    return axis_angle(np.array([0.0, 0.0, 1.0]), a)


def trans(x: complex, y: complex, z: complex) -> np.ndarray:
    dtype = np.result_type(x, y, z, float)
    return hom(None, [x, y, z], dtype=dtype)


# The oracle --------------------------------------------------------------------------------

@dataclass
class Placement:
    """Geometry of the chain at one configuration (world coordinates)."""

    link_poses: list      # n (4, 4): frame of link i (where its com / inertia are given)
    axis_points: list     # n (3,): a point on joint i's axis, fixed in link i
    axes: list            # n (3,): unit direction of joint i's axis
    tool: np.ndarray      # (4, 4) tool frame


@dataclass
class SerialOracle:
    """Kinematics and dynamics of a serial chain from a placement function.

    ``inertias[i]`` is about link i's centre of mass, axes of link i's frame; ``coms[i]`` in
    that frame. Friction: viscous·qd + coulomb·sign(qd); armature·qdd adds to the torque.
    """

    types: list
    place: Callable[[np.ndarray], Placement]
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    gravity: np.ndarray
    armature: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray

    @property
    def n(self) -> int:
        return len(self.types)

    # Kinematics ----------------------------------------------------------------------------

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.place(np.asarray(q)).tool

    def fk_all(self, q: np.ndarray) -> np.ndarray:
        """Link frames (the frames com / inertia are given in) then the tool: (n+1, 4, 4)."""
        pl = self.place(np.asarray(q))
        return np.array(pl.link_poses + [pl.tool])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian of the tool origin, world axes, rows (linear; angular)."""
        pl = self.place(np.asarray(q))
        tip = pl.tool[:3, 3]
        cols = []
        for kind, z, p in zip(self.types, pl.axes, pl.axis_points, strict=True):
            if kind == "revolute":
                cols.append(np.concatenate([np.cross(z, tip - p), z]))
            else:
                cols.append(np.concatenate([z, np.zeros(3)]))
        return np.array(cols).T

    # Newton–Euler ----------------------------------------------------------------------------

    def _link_motion(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, g: np.ndarray):
        """Per link: world com, angular velocity, angular acceleration, com acceleration.

        ``qd`` and ``qdd`` may carry leading batch axes (..., n) sharing the one ``q``; the
        vectors then have shape (..., 3). The base "accelerates" at −g so gravity needs no
        separate term. Also returns the placement and the last axis point's motion.
        """
        pl = self.place(q)
        dtype = np.result_type(q, qd, qdd, float)
        lead = np.broadcast_shapes(np.shape(qd)[:-1], np.shape(qdd)[:-1])
        w = np.zeros(lead + (3,), dtype=dtype)
        dw = np.zeros(lead + (3,), dtype=dtype)
        acc = np.broadcast_to(-np.asarray(g, dtype=dtype), lead + (3,))  # previous axis point
        prev = np.zeros(3, dtype=dtype)       # previous axis point (base: world origin)
        out = []
        for i, kind in enumerate(self.types):
            z, p = pl.axes[i], pl.axis_points[i]
            zqd, zqdd = z * qd[..., i, None], z * qdd[..., i, None]
            r = p - prev
            # point of link i-1 coinciding with p
            acc = acc + np.cross(dw, r) + np.cross(w, np.cross(w, r))
            if kind == "revolute":
                dw = dw + zqdd + np.cross(w, zqd)
                w = w + zqd
            else:  # p slides along z relative to link i-1: Coriolis and relative terms
                acc = acc + 2.0 * np.cross(w, zqd) + zqdd
            pose = pl.link_poses[i]
            c = pose[:3, :3] @ self.coms[i] + pose[:3, 3]
            rc = c - p
            acc_c = acc + np.cross(dw, rc) + np.cross(w, np.cross(w, rc))
            out.append((c, w, dw, acc_c))
            prev = p
        return pl, out, (acc, w, dw, prev)

    def rnea(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, gravity: bool = True,
             friction: bool = True) -> np.ndarray:
        """Joint torques (forces) for the motion; armature always included.

        q (n,); qd, qdd (..., n) → (..., n).
        """
        q, qd, qdd = (np.asarray(x) for x in (q, qd, qdd))
        g = self.gravity if gravity else np.zeros(3)
        pl, motion, _ = self._link_motion(q, qd, qdd, g)
        dtype = np.result_type(q, qd, qdd, float)
        lead = np.broadcast_shapes(qd.shape[:-1], qdd.shape[:-1])
        f = np.zeros(lead + (3,), dtype=dtype)
        moment = np.zeros(lead + (3,), dtype=dtype)     # about the world origin
        tau = np.zeros(lead + (self.n,), dtype=dtype)
        for i in reversed(range(self.n)):
            c, w, dw, acc_c = motion[i]
            rot = pl.link_poses[i][:3, :3]
            inertia = rot @ self.inertias[i] @ rot.T
            force = self.masses[i] * acc_c
            torque_c = dw @ inertia.T + np.cross(w, w @ inertia.T)
            f = f + force
            moment = moment + torque_c + np.cross(c, force)
            z, p = pl.axes[i], pl.axis_points[i]
            if self.types[i] == "revolute":
                tau[..., i] = (moment - np.cross(p, f)) @ z
            else:
                tau[..., i] = f @ z
        tau = tau + self.armature * qdd
        if friction:
            tau = tau + self.viscous * qd + self.coulomb * np.sign(qd)
        return tau

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) column by column: RNEA with unit accelerations, no velocity, gravity, friction."""
        n = self.n
        cols = self.rnea(q, np.zeros((n, n)), np.eye(n), gravity=False, friction=False)
        return cols.T  # row j of cols is column j of M

    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        zero = np.zeros(self.n)
        return self.rnea(q, zero, zero, gravity=True, friction=False)

    def nle(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + G(q), friction excluded."""
        return self.rnea(q, qd, np.zeros(self.n), gravity=True, friction=False)

    def friction(self, qd: np.ndarray) -> np.ndarray:
        qd = np.asarray(qd)
        return self.viscous * qd + self.coulomb * np.sign(qd)

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        rhs = np.asarray(tau) - self.rnea(q, qd, np.zeros(self.n), friction=True)
        return np.linalg.solve(self.mass_matrix(q), rhs)

    def jdot_qdot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Tool origin classical acceleration and angular acceleration at qdd = 0, g = 0."""
        q, qd = np.asarray(q), np.asarray(qd)
        pl, _, (acc, w, dw, p) = self._link_motion(q, qd, np.zeros(self.n), np.zeros(3))
        r = pl.tool[:3, 3] - p
        lin = acc + np.cross(dw, r) + np.cross(w, np.cross(w, r))
        return np.concatenate([lin, dw])

    # Derivatives and energy ------------------------------------------------------------------

    def mass_matrix_derivatives(self, q: np.ndarray, h: float = 1e-30) -> np.ndarray:
        """dM/dq_k for every k by complex step: (n, n, n), index [k, i, j]."""
        q = np.asarray(q, dtype=float)
        out = []
        for k in range(self.n):
            qc = q.astype(complex)
            qc[k] += 1j * h
            out.append(self.mass_matrix(qc).imag / h)
        return np.array(out)

    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Christoffel Coriolis matrix C_ij = Σ_k ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk) qd_k."""
        dm = self.mass_matrix_derivatives(q)            # dm[k, i, j] = ∂_k M_ij
        gamma = 0.5 * (np.einsum("kij->ijk", dm) + np.einsum("jik->ijk", dm)
                       - np.einsum("ijk->ijk", dm))       # gamma[i, j, k]
        return gamma @ np.asarray(qd, dtype=float)

    def mass_matrix_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dM/dt = Σ_k ∂_k M · qd_k (complex step, exact to rounding)."""
        return np.tensordot(np.asarray(qd, dtype=float), self.mass_matrix_derivatives(q), 1)

    def energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Kinetic (links + rotors) plus potential energy, from link velocities, J."""
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        pl = self.place(q)
        w, v, prev = np.zeros(3), np.zeros(3), np.zeros(3)
        kinetic = 0.5 * float(self.armature @ qd**2)
        potential = 0.0
        for i, kind in enumerate(self.types):
            z, p = pl.axes[i], pl.axis_points[i]
            v = v + np.cross(w, p - prev)
            if kind == "revolute":
                w = w + z * qd[i]
            else:
                v = v + z * qd[i]
            pose = pl.link_poses[i]
            c = pose[:3, :3] @ self.coms[i] + pose[:3, 3]
            vc = v + np.cross(w, c - p)
            inertia = pose[:3, :3] @ self.inertias[i] @ pose[:3, :3].T
            kinetic += 0.5 * (self.masses[i] * vc @ vc + w @ inertia @ w)
            potential -= self.masses[i] * self.gravity @ c
            prev = p
        return kinetic + potential


# Front ends ----------------------------------------------------------------------------------

def from_chain(chain: object) -> SerialOracle:
    """Oracle for an ``irb140_fast.model.Chain`` (uses only its public dataclass fields)."""
    joints = list(chain.joints)
    fixed = [hom(np.array(j.rotation), np.array(j.translation)) for j in joints]
    axes = [np.array(j.axis, dtype=float) for j in joints]
    tool = hom(np.array(chain.tool_rotation), np.array(chain.tool_translation))

    def place(q: np.ndarray) -> Placement:
        dtype = np.result_type(q, float)
        t = np.eye(4, dtype=dtype)
        poses, points, dirs = [], [], []
        for j, f, a, qi in zip(joints, fixed, axes, q, strict=True):
            x = qi + j.offset
            if j.type == "revolute":
                motion = hom(axis_angle(a, x), None, dtype)
            else:
                motion = hom(None, a * x, dtype)
            t = t @ f @ motion
            poses.append(t)
            points.append(t[:3, 3])
            dirs.append(t[:3, :3] @ a)
        return Placement(poses, points, dirs, t @ tool)

    return SerialOracle(
        types=[j.type for j in joints], place=place,
        masses=np.array([j.mass for j in joints]),
        coms=np.array([j.com for j in joints], dtype=float),
        inertias=np.array([j.inertia for j in joints], dtype=float),
        gravity=np.array(chain.gravity, dtype=float),
        armature=np.array([j.armature for j in joints]),
        viscous=np.array([j.viscous for j in joints]),
        coulomb=np.array([j.coulomb for j in joints]))


def from_dh(doc: dict) -> SerialOracle:
    """Oracle straight from a DH TOML document (a dict, e.g. from ``tomllib``).

    Standard: T_i = T_{i-1} Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i); joint i turns about z_{i-1}.
    Modified (Craig; row i holds α_{i-1}, a_{i-1}): T_i = T_{i-1} Rx(α) Tx(a) Rz(θ_i) Tz(d_i);
    joint i turns about z_i. Revolute: θ = q + offset; prismatic: d = q + offset. Link i's
    com and inertia (about the com) are in frame i; the tool frame is frame n.
    """
    modified = doc["convention"] == "modified"
    rows = doc["link"]
    kinds = [r["joint"] for r in rows]

    def place(q: np.ndarray) -> Placement:
        dtype = np.result_type(q, float)
        t = np.eye(4, dtype=dtype)
        poses, points, dirs = [], [], []
        for r, kind, qi in zip(rows, kinds, q, strict=True):
            x = qi + r.get("offset", 0.0)
            theta, d = (x, r.get("d", 0.0)) if kind == "revolute" else (r.get("theta", 0.0), x)
            if modified:
                t = t @ rot4(rot_x(r["alpha"])) @ trans(r["a"], 0.0, 0.0)
                t = t @ rot4(rot_z(theta)) @ trans(0.0, 0.0, d)
                points.append(t[:3, 3])
                dirs.append(t[:3, 2])
            else:
                dirs.append(t[:3, 2])
                t = t @ rot4(rot_z(theta)) @ trans(0.0, 0.0, d)
                points.append(t[:3, 3])  # on the axis z_{i-1}, fixed in link i
                t = t @ trans(r["a"], 0.0, 0.0) @ rot4(rot_x(r["alpha"]))
            poses.append(t)
        return Placement(poses, points, dirs, t)

    def inertia(v: Sequence[float]) -> np.ndarray:
        ixx, iyy, izz, ixy, iyz, ixz = v
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)

    return SerialOracle(
        types=kinds, place=place,
        masses=np.array([r["mass"] for r in rows], dtype=float),
        coms=np.array([r["com"] for r in rows], dtype=float),
        inertias=np.array([inertia(r["inertia"]) for r in rows]),
        gravity=np.array(doc.get("gravity", GRAVITY), dtype=float),
        armature=np.array([r.get("armature", 0.0) for r in rows], dtype=float),
        viscous=np.array([r.get("viscous", 0.0) for r in rows], dtype=float),
        coulomb=np.array([r.get("coulomb", 0.0) for r in rows], dtype=float))


def rot4(r: np.ndarray) -> np.ndarray:
    return hom(r, None, r.dtype)
