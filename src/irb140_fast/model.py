"""The numeric robot model every description becomes: a serial chain of joints.

A :class:`Chain` is the single input of the code generator. Each :class:`Joint` carries the
fixed transform from its parent's frame to the joint frame at q = 0, its axis in the joint
frame, and the inertia of the link it moves, expressed in that (moving) joint frame. A
description parser builds one and :func:`validate_chain` checks it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import warnings
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .errors import ModelError, ModelWarning  # re-exported: their old home

__all__ = ["Joint", "Chain", "ModelError", "ModelWarning", "validate_chain", "immobile_joints",
           "naming"]

JOINT_TYPES = ("revolute", "prismatic")
_EYE = np.eye(3)


@dataclass(frozen=True)
class Joint:
    """One joint and the link it carries.

    Attributes:
        name: joint name (unique in the chain).
        link: name of the child link it moves.
        type: ``"revolute"`` or ``"prismatic"``.
        rotation: (3, 3) rotation from the parent joint frame to this joint frame at q = 0.
        translation: (3,) origin of this joint frame in the parent joint frame, m.
        axis: (3,) unit joint axis in this joint frame.
        offset: added to q before the joint transform (rad or m).
        lower, upper: position limits (rad or m).
        velocity_limit: rad/s or m/s; ``inf`` when unknown.
        effort_limit: N·m or N; ``inf`` when unknown.
        mass: link mass, kg.
        com: (3,) link centre of mass in this joint frame, m.
        inertia: (3, 3) inertia about the centre of mass, joint-frame axes, kg·m².
        armature: reflected rotor inertia added to M's diagonal, kg·m².
        viscous: viscous friction coefficient, N·m·s/rad.
        coulomb: Coulomb friction torque, N·m.
    """

    name: str
    link: str
    type: str
    rotation: tuple
    translation: tuple
    axis: tuple
    offset: float = 0.0
    lower: float = -np.inf
    upper: float = np.inf
    velocity_limit: float = np.inf
    effort_limit: float = np.inf
    mass: float = 0.0
    com: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    armature: float = 0.0
    viscous: float = 0.0
    coulomb: float = 0.0


@dataclass(frozen=True)
class Chain:
    """A serial robot: base frame, joints from base to tip, and a fixed tool transform.

    Attributes:
        name: robot name; also the C prefix (sanitised).
        joints: the joints, base to tip.
        tool_rotation: (3, 3) rotation from the last joint frame to the tool frame.
        tool_translation: (3,) tool origin in the last joint frame, m.
        gravity: (3,) gravity acceleration in the base frame, m/s².
        tool_name: name of the tool frame.
        source: where the description came from (for the manifest).
        locked: ``(joint name, value)`` of every description joint held fixed (rad or m),
            in file order: grippers and side branches off the base-to-tool path, and path
            joints the user locked. Their links are lumped rigidly into the bodies they hang
            from at that value, as Pinocchio's ``buildReducedModel`` does.
    """

    name: str
    joints: tuple
    tool_rotation: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    tool_translation: tuple = (0.0, 0.0, 0.0)
    gravity: tuple = (0.0, 0.0, -9.81)
    tool_name: str = "tool"
    source: str = ""
    locked: tuple = ()
    meta: dict = field(default_factory=dict, compare=False, hash=False)

    @property
    def n(self) -> int:
        """Number of joints (degrees of freedom)."""
        return len(self.joints)

    def content_hash(self) -> str:
        """SHA-256 of every number and name that the generated code depends on."""
        payload = {
            "name": self.name,
            "joints": [asdict(j) for j in self.joints],
            "tool_rotation": self.tool_rotation,
            "tool_translation": self.tool_translation,
            "gravity": self.gravity,
        }
        if self.locked:  # absent when empty, so chains without locks keep their hash
            payload["locked"] = [[name, float(value)] for name, value in self.locked]
        text = json.dumps(payload, sort_keys=True, default=_json_float)
        return hashlib.sha256(text.encode()).hexdigest()


def _json_float(x: Any) -> float:
    return float(x)  # numpy scalars; repr of float is exact round trip


def _as_tuple(a: np.ndarray) -> tuple:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        return tuple(float(x) for x in a)
    return tuple(_as_tuple(r) for r in a)


def make_joint(**kw: Any) -> Joint:
    """Build a :class:`Joint` from array-like fields (converted to plain float tuples)."""
    for key in ("rotation", "translation", "axis", "com", "inertia"):
        if key in kw:
            kw[key] = _as_tuple(np.asarray(kw[key], dtype=float))
    for key in ("offset", "lower", "upper", "velocity_limit", "effort_limit", "mass",
                "armature", "viscous", "coulomb"):
        if key in kw:
            kw[key] = float(kw[key])
    return Joint(**kw)


def validate_chain(chain: Chain, strict: bool = False) -> Chain:
    """Check a chain; raise :class:`ModelError` naming the joint or link at fault.

    Implausible but usable links (an inertia violating the triangle inequality, a massless
    link with rotational inertia) give a :class:`ModelWarning`, or an error if ``strict``.
    """
    if chain.n == 0:
        raise ModelError(f"robot {chain.name!r}: no movable joints")
    names = [j.name for j in chain.joints]
    dup = {x for x in names if names.count(x) > 1}
    if dup:
        raise ModelError(f"robot {chain.name!r}: duplicate joint names {sorted(dup)}")
    with naming(chain.source):
        _check_finite(chain.gravity, f"robot {chain.name!r}: gravity", (3,))
        _check_frame(chain.tool_rotation, chain.tool_translation,
                     f"tool frame {chain.tool_name!r}")
        for j in chain.joints:
            _validate_joint(j, strict, f"{chain.source}: " if chain.source else "")
    return chain


@contextlib.contextmanager
def naming(origin: str) -> Iterator[None]:
    """Prefix every :class:`ModelError` raised inside with ``origin`` (the file it is about),
    unless the message names it already."""
    try:
        yield
    except ModelError as exc:
        if not origin or origin in str(exc):
            raise
        raise ModelError(f"{origin}: {exc}") from None


def immobile_joints(chain: Chain) -> list[int]:
    """Indices of joints that move no mass, no inertia and no armature.

    Such a joint's column of the mass matrix is zero at every q, so M is singular and
    forward dynamics cannot be solved (kinematics and inverse dynamics are unaffected).
    """
    out, carried = [], False  # carried: some body beyond this joint has mass or inertia
    for k in range(chain.n - 1, -1, -1):
        j = chain.joints[k]
        carried = carried or j.mass != 0 or any(x != 0 for row in j.inertia for x in row)
        if not carried and j.armature == 0:
            out.append(k)
    return out[::-1]


def _check_finite(value: object, what: str, shape: tuple) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise ModelError(f"{what}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{what}: contains NaN or inf: {a.tolist()}")
    return a


def _check_frame(rotation: object, translation: object, what: str) -> None:
    r = _check_finite(rotation, f"{what}: rotation", (3, 3))
    _check_finite(translation, f"{what}: translation", (3,))
    # np.allclose's rule (|a - b| <= atol + rtol |b|, rtol = 1e-5), without its overhead
    if np.any(np.abs(r @ r.T - _EYE) > 1e-9 + 1e-5 * _EYE) or np.linalg.det(r) < 0:
        raise ModelError(f"{what}: rotation is not a proper rotation matrix")


def _validate_joint(j: Joint, strict: bool, origin: str) -> None:
    where = f"joint {j.name!r} (link {j.link!r})"
    if j.type not in JOINT_TYPES:
        raise ModelError(f"{where}: unknown joint type {j.type!r}; expected one of {JOINT_TYPES}")
    _check_frame(j.rotation, j.translation, where)
    axis = _check_finite(j.axis, f"{where}: axis", (3,))
    if abs(np.linalg.norm(axis) - 1.0) > 1e-9:
        raise ModelError(f"{where}: axis {axis.tolist()} is not a unit vector")
    for key in ("offset", "armature", "viscous", "coulomb", "mass"):
        if not np.isfinite(getattr(j, key)):
            raise ModelError(f"{where}: {key} is NaN or inf")
    if any(np.isnan(x) for x in (j.lower, j.upper, j.velocity_limit, j.effort_limit)):
        raise ModelError(f"{where}: a limit is NaN")
    if j.lower > j.upper:
        raise ModelError(f"{where}: lower limit {j.lower} > upper limit {j.upper}")
    for key in ("armature", "viscous", "coulomb"):
        if getattr(j, key) < 0:
            raise ModelError(f"{where}: {key} = {getattr(j, key)} is negative")
    _check_finite(j.com, f"{where}: centre of mass", (3,))
    _validate_inertia(j, strict, origin)


def _validate_inertia(j: Joint, strict: bool, origin: str) -> None:
    where = f"joint {j.name!r} (link {j.link!r})"
    inertia = _check_finite(j.inertia, f"{where}: inertia", (3, 3))
    if j.mass < 0:
        raise ModelError(f"link {j.link!r}: negative mass {j.mass} kg")
    if np.abs(inertia - inertia.T).max() > 1e-12 * max(1.0, np.abs(inertia).max()):
        raise ModelError(f"link {j.link!r}: inertia tensor is not symmetric: {inertia.tolist()}")
    eig = np.linalg.eigvalsh(inertia)
    scale = max(1e-300, np.abs(eig).max())
    if eig.min() < -1e-12 * scale:
        raise ModelError(
            f"link {j.link!r}: inertia tensor is not positive semi-definite "
            f"(eigenvalues {eig.tolist()})")
    problems = []
    if j.mass == 0 and eig.max() > 0:
        problems.append("massless link with rotational inertia")
    a, b, c = (float(x) for x in sorted(eig))
    if c > a + b + 1e-12 * scale:
        problems.append(f"principal moments {[a, b, c]} violate the triangle inequality")
    for p in problems:
        msg = f"{origin}link {j.link!r}: {p} (physically implausible)"
        if strict:
            raise ModelError(msg + "; rejected because strict=True")
        warnings.warn(msg, ModelWarning, stacklevel=4)
