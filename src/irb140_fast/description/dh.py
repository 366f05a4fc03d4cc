"""DH table in TOML → :class:`~irb140_fast.model.Chain` (standard or modified convention).

Each link's transform is split as ``pre · motion(q) · post``; the chain's fixed transform
for joint i is ``post[i-1] · pre[i]`` and the link's inertia, given in its DH frame, is moved
into the joint frame through ``post[i]``. The tool frame is the last link's DH frame.

Schema (per ``[[link]]``): joint, a, alpha, d (revolute) or theta (prismatic), offset, qlim,
mass, com, inertia = [Ixx, Iyy, Izz, Ixy, Iyz, Ixz], and optional armature, viscous, coulomb,
velocity_limit, effort_limit.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from ..model import Chain, ModelError, make_joint, validate_chain
from .frames import move_body, rot_x, rot_z, rotation, translation

REQUIRED = ("joint", "a", "alpha", "qlim", "mass", "com", "inertia")
KNOWN = set(REQUIRED) | {"d", "theta", "offset", "armature", "viscous", "coulomb",
                         "velocity_limit", "effort_limit", "name"}


def load_dh(source: str | Path, strict: bool = False) -> Chain:
    """Read a DH TOML file (or TOML text) into a validated chain."""
    text, origin = _read(source)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{origin}: malformed TOML: {exc}") from None
    return validate_chain(dh_chain(doc, origin), strict=strict)


def _read(source: str | Path) -> tuple[str, str]:
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source
                                    and source.endswith(".toml")):
        try:
            return Path(source).read_text(), str(source)
        except (OSError, ValueError) as exc:  # ValueError: NUL in the name, not UTF-8
            raise ModelError(f"cannot read DH table {str(source)!r}: {exc}") from None
    return str(source), "<toml string>"


def dh_chain(doc: dict, origin: str = "<dh>") -> Chain:
    """Build a chain from a parsed DH document (the TOML schema as a dict)."""
    convention = doc.get("convention")
    if convention not in ("standard", "modified"):
        raise ModelError(f"{origin}: 'convention' must be 'standard' or 'modified', "
                         f"got {convention!r}")
    rows = doc.get("link")
    if not isinstance(rows, list) or not rows:
        raise ModelError(f"{origin}: needs at least one [[link]] table")
    name = _name(doc.get("name", "dh_robot"), f"{origin}: name")
    gravity = _vector(doc.get("gravity", [0.0, 0.0, -9.81]), 3, f"{origin}: gravity")
    parts = [_split(row, k, convention, origin) for k, row in enumerate(rows)]
    joints, post_prev = [], np.eye(4)
    for k, (row, pre, post) in enumerate(parts):
        fixed = post_prev @ pre
        joints.append(_joint(row, k, fixed, post, origin))
        post_prev = post
    return Chain(name=name, joints=tuple(joints), tool_rotation=_t(post_prev[:3, :3]),
                 tool_translation=_t(post_prev[:3, 3]), gravity=tuple(gravity),
                 tool_name=f"link{len(rows)}", source=origin)


def _split(row: object, k: int, convention: str, origin: str) -> tuple[dict, np.ndarray,
                                                                        np.ndarray]:
    where = f"{origin}: link {k + 1}"
    if not isinstance(row, dict):
        raise ModelError(f"{where}: expected a table")
    missing = [key for key in REQUIRED if key not in row]
    if missing:
        raise ModelError(f"{where}: missing key(s) {missing}")
    unknown = sorted(set(row) - KNOWN)
    if unknown:
        raise ModelError(f"{where}: unknown key(s) {unknown}")
    jtype = row["joint"]
    if jtype not in ("revolute", "prismatic"):
        raise ModelError(f"{where}: unknown joint type {jtype!r}; expected revolute or "
                         "prismatic")
    a, alpha = _scalar(row["a"], f"{where}: a"), _scalar(row["alpha"], f"{where}: alpha")
    if jtype == "revolute":
        if "theta" in row:
            raise ModelError(f"{where}: a revolute joint's theta is q + offset; use 'offset'")
        d, theta = _scalar(row.get("d", 0.0), f"{where}: d"), None
    else:
        if "d" in row:
            raise ModelError(f"{where}: a prismatic joint's d is q + offset; use 'offset'")
        theta, d = _scalar(row.get("theta", 0.0), f"{where}: theta"), None
    tail = translation(a, 0, 0) @ rotation(rot_x(alpha))
    head = rotation(rot_x(alpha)) @ translation(a, 0, 0)
    if convention == "standard":
        pre = np.eye(4) if theta is None else rotation(rot_z(theta))
        post = (translation(0, 0, d) @ tail) if d is not None else tail
    else:
        pre = head if theta is None else head @ rotation(rot_z(theta))
        post = translation(0, 0, d) if d is not None else np.eye(4)
    return row, pre, post


def _joint(row: dict, k: int, fixed: np.ndarray, post: np.ndarray, origin: str):
    where = f"{origin}: link {k + 1}"
    qlim = _vector(row["qlim"], 2, f"{where}: qlim")
    inertia = _vector(row["inertia"], 6, f"{where}: inertia")
    ixx, iyy, izz, ixy, iyz, ixz = inertia
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    com, tensor = move_body(post, _vector(row["com"], 3, f"{where}: com"), tensor)
    return make_joint(
        name=_name(row.get("name", f"joint{k + 1}"), f"{where}: name"), link=f"link{k + 1}",
        type=row["joint"],
        rotation=fixed[:3, :3], translation=fixed[:3, 3], axis=(0.0, 0.0, 1.0),
        offset=_scalar(row.get("offset", 0.0), f"{where}: offset"),
        lower=qlim[0], upper=qlim[1],
        velocity_limit=_scalar(row.get("velocity_limit", math.inf), f"{where}: velocity_limit",
                               finite=False),
        effort_limit=_scalar(row.get("effort_limit", math.inf), f"{where}: effort_limit",
                             finite=False),
        mass=_scalar(row["mass"], f"{where}: mass"), com=com, inertia=tensor,
        armature=_scalar(row.get("armature", 0.0), f"{where}: armature"),
        viscous=_scalar(row.get("viscous", 0.0), f"{where}: viscous"),
        coulomb=_scalar(row.get("coulomb", 0.0), f"{where}: coulomb"))


def _scalar(x: object, what: str, finite: bool = True) -> float:
    """A TOML number as a float; NaN always, inf unless ``finite`` is False, is an error."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ModelError(f"{what}: expected a number, got {x!r}")
    try:
        value = float(x)
    except OverflowError:  # TOML integers are unbounded in tomllib
        raise ModelError(f"{what}: an integer of {len(str(x))} digits is out of the "
                         "floating-point range") from None
    if math.isnan(value):
        raise ModelError(f"{what}: is NaN")
    if finite and math.isinf(value):
        raise ModelError(f"{what}: is infinite")
    return value


def _name(x: object, what: str) -> str:
    if not isinstance(x, str) or not x:
        raise ModelError(f"{what}: expected a non-empty string, got {x!r}")
    return x


def _vector(x: object, n: int, what: str) -> np.ndarray:
    if not isinstance(x, (list, tuple)) or len(x) != n:
        raise ModelError(f"{what}: expected a list of {n} numbers, got {x!r}")
    values = np.array([_scalar(v, what) for v in x])
    if not np.all(np.isfinite(values)):
        raise ModelError(f"{what}: contains inf: {x!r}")
    return values


def _t(a: np.ndarray) -> tuple:
    if a.ndim == 2:
        return tuple(tuple(float(x) for x in r) for r in a)
    return tuple(float(x) for x in a)
