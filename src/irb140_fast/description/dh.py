"""DH table in TOML → :class:`~irb140_fast.model.Chain` (standard or modified convention).

Each link's transform is split as ``pre · motion(q) · post``; the chain's fixed transform
for joint i is ``post[i-1] · pre[i]`` and the link's inertia, given in its DH frame, is moved
into the joint frame through ``post[i]``. The tool frame is the last link's DH frame, moved
by the optional ``tool`` transform.

Schema, top level: convention = "standard" | "modified", [[link]] tables, and optional name,
gravity = [x, y, z] (m/s², base frame), tool = {xyz = [x, y, z], rpy = [r, p, y], name = ...}
(m and rad, URDF's fixed-axis roll-pitch-yaw, in the last link's DH frame). Per ``[[link]]``:
joint, a, alpha, d (revolute) or theta (prismatic), offset, qlim, mass, com, inertia = [Ixx,
Iyy, Izz, Ixy, Iyz, Ixz], and optional name, armature, viscous, coulomb, velocity_limit,
effort_limit. Unknown keys are errors (a typo must not silently become a default).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from ..model import Chain, ModelError, make_joint, naming, validate_chain
from .frames import homogeneous, move_body, rot_x, rot_z, rotation, rpy_matrix, translation

REQUIRED = ("joint", "a", "alpha", "qlim", "mass", "com", "inertia")
KNOWN = set(REQUIRED) | {"d", "theta", "offset", "armature", "viscous", "coulomb",
                         "velocity_limit", "effort_limit", "name"}
TOP_LEVEL = {"convention", "link", "name", "gravity", "tool"}
TOOL_KEYS = {"xyz", "rpy", "name"}


def load_dh(source: str | Path, strict: bool = False) -> Chain:
    """Read a DH table into a validated chain.

    Args:
        source: a path (a :class:`~pathlib.Path`, or a one-line string that is no TOML
            document, whatever its suffix), or the TOML text itself.
        strict: turn physical-plausibility warnings into errors.

    Every error names the file (``<toml string>`` for text).
    """
    text, origin = _read(source)
    with naming(origin):
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ModelError(f"{origin}: malformed TOML: {exc}") from None
        return validate_chain(dh_chain(doc, origin), strict=strict)


def _read(source: str | Path) -> tuple[str, str]:
    if isinstance(source, str) and _is_toml_text(source):
        return source, "<toml string>"
    if not isinstance(source, (str, Path)):
        raise ModelError(f"DH table: expected a path or TOML text, got {type(source).__name__}")
    try:
        return Path(source).read_text(), str(source)
    except (OSError, ValueError) as exc:  # ValueError: NUL in the name, not UTF-8
        raise ModelError(f"cannot read DH table {str(source)!r}: {exc}") from None


def _is_toml_text(source: str) -> bool:
    """Text if it has a line break, or is one line of valid TOML that names no file (a path
    like ``robot.dh`` or ``a=b.toml`` is no TOML document: ``dh``, ``b.toml`` are no values)."""
    if "\n" in source:
        return True
    try:
        if Path(source).is_file():
            return False
    except (OSError, ValueError):
        pass
    try:
        tomllib.loads(source)
    except tomllib.TOMLDecodeError:
        return False
    return "=" in source  # "" and "  " parse as empty TOML but are no robot either way


def dh_chain(doc: dict, origin: str = "<dh>") -> Chain:
    """Build a chain from a parsed DH document (the TOML schema as a dict)."""
    unknown = sorted(set(doc) - TOP_LEVEL)
    if unknown:
        raise ModelError(f"{origin}: unknown top-level key(s) {unknown}; expected "
                         f"{sorted(TOP_LEVEL)}")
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
    tool, tool_name = _tool(doc.get("tool"), f"link{len(rows)}", origin)
    tip = post_prev @ tool
    return Chain(name=name, joints=tuple(joints), tool_rotation=_t(tip[:3, :3]),
                 tool_translation=_t(tip[:3, 3]), gravity=tuple(gravity),
                 tool_name=tool_name, source=origin)


def _tool(table: object, last: str, origin: str) -> tuple[np.ndarray, str]:
    """The tool transform in the last link's DH frame, and the tool frame's name."""
    if table is None:
        return np.eye(4), last
    where = f"{origin}: tool"
    if not isinstance(table, dict):
        raise ModelError(f"{where}: expected a table {{xyz = [x, y, z], rpy = [r, p, y]}}, "
                         f"got {table!r}")
    unknown = sorted(set(table) - TOOL_KEYS)
    if unknown:
        raise ModelError(f"{where}: unknown key(s) {unknown}; expected {sorted(TOOL_KEYS)}")
    xyz = _vector(table.get("xyz", [0.0, 0.0, 0.0]), 3, f"{where}: xyz")
    rpy = _vector(table.get("rpy", [0.0, 0.0, 0.0]), 3, f"{where}: rpy")
    return homogeneous(rpy_matrix(*rpy), xyz), _name(table.get("name", "tool"), f"{where}: name")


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
