"""URDF → :class:`~irb140_fast.model.Chain` for fixed-base serial robots.

The standard library's ElementTree reads the XML: URDF's kinematic subset is small, and the
well-kept alternatives (yourdfpy, urchin) pull in trimesh and lxml for meshes we never use.
Fixed joints are merged into their parent body; the chain runs from the root link to the tool
link, and any movable joint off that path means the robot is not a serial chain.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from ..model import Chain, ModelError, make_joint, validate_chain
from .frames import combine_inertias, homogeneous, move_body, rpy_matrix

MOVABLE = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}
UNSUPPORTED = ("floating", "planar")


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4) parent link frame -> joint (child link) frame
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float
    effort: float
    damping: float
    friction: float


def load_urdf(source: str | Path, tool: str | None = "tool0", strict: bool = False) -> Chain:
    """Read a URDF file (or a string holding URDF XML) into a validated chain.

    Args:
        source: a path, or the XML text itself.
        tool: name of the tool link; if absent from the file, the last link of the chain.
        strict: turn physical-plausibility warnings into errors.
    """
    text, origin = _read_source(source)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{origin}: malformed URDF XML: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"{origin}: root element is <{root.tag}>, expected <robot>")
    links = {}
    for el in root.findall("link"):
        name = _attr(el, "name", "link")
        if name in links:
            raise ModelError(f"{origin}: duplicate link name {name!r}")
        links[name] = _parse_inertial(el, name)
    joints = [_parse_joint(el, links) for el in root.findall("joint")]
    chain = _build_chain(root.get("name") or "robot", links, joints, tool, origin)
    return validate_chain(chain, strict=strict)


def _read_source(source: str | Path) -> tuple[str, str]:
    if isinstance(source, Path) or (isinstance(source, str) and "<" not in source):
        path = Path(source)
        try:
            return path.read_text(), str(path)
        except (OSError, ValueError) as exc:  # ValueError: NUL in the name, not UTF-8
            raise ModelError(f"cannot read URDF {str(path)!r}: {exc}") from None
    return str(source), "<urdf string>"


def _attr(el: ET.Element, key: str, what: str) -> str:
    value = el.get(key)
    if value is None or value == "":
        raise ModelError(f"<{what}> element without a {key!r} attribute")
    return value


def _floats(text: str | None, count: int, what: str, default: tuple | None = None) -> np.ndarray:
    if text is None:
        if default is None:
            raise ModelError(f"{what}: missing")
        return np.array(default, dtype=float)
    try:
        values = np.array([float(x) for x in text.split()], dtype=float)
    except ValueError:
        raise ModelError(f"{what}: {text!r} is not a list of numbers") from None
    if values.shape != (count,):
        raise ModelError(f"{what}: expected {count} numbers, got {text!r}")
    if not np.all(np.isfinite(values)):
        raise ModelError(f"{what}: contains NaN or inf: {text!r}")
    return values


def _number(el: ET.Element | None, key: str, what: str, default: float) -> float:
    if el is None or el.get(key) is None:
        return default
    try:
        value = float(cast(str, el.get(key)))  # not None: checked above
    except ValueError:
        raise ModelError(f"{what}: {key}={el.get(key)!r} is not a number") from None
    if math.isnan(value):
        raise ModelError(f"{what}: {key} is NaN")
    return value


def _origin(el: ET.Element | None, what: str) -> np.ndarray:
    if el is None:
        return np.eye(4)
    xyz = _floats(el.get("xyz"), 3, f"{what} origin xyz", (0.0, 0.0, 0.0))
    rpy = _floats(el.get("rpy"), 3, f"{what} origin rpy", (0.0, 0.0, 0.0))
    return homogeneous(rpy_matrix(*rpy), xyz)


def _parse_inertial(el: ET.Element, name: str) -> tuple[float, np.ndarray, np.ndarray]:
    inertial = el.find("inertial")
    what = f"link {name!r}"
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    frame = _origin(inertial.find("origin"), what)
    mass = _number(inertial.find("mass"), "value", f"{what} mass", 0.0)
    if not math.isfinite(mass):
        raise ModelError(f"{what}: mass is infinite")
    if mass < 0:
        raise ModelError(f"link {name!r}: negative mass {mass} kg")
    i = inertial.find("inertia")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    v = {k: _number(i, k, f"{what} inertia", 0.0) for k in keys}
    if not all(math.isfinite(x) for x in v.values()):
        raise ModelError(f"{what}: inertia contains inf")
    tensor = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                       [v["ixy"], v["iyy"], v["iyz"]],
                       [v["ixz"], v["iyz"], v["izz"]]])
    com, tensor = move_body(frame, np.zeros(3), tensor)
    return mass, com, tensor


def _parse_joint(el: ET.Element, links: dict) -> _Joint:
    name = _attr(el, "name", "joint")
    what = f"joint {name!r}"
    jtype = el.get("type")
    if jtype in UNSUPPORTED:
        raise ModelError(f"{what}: joint type {jtype!r} is not supported (fixed-base serial "
                         "chains of revolute, continuous, prismatic and fixed joints only)")
    if jtype not in MOVABLE and jtype != "fixed":
        raise ModelError(f"{what}: unknown joint type {jtype!r}")
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None:
        raise ModelError(f"{what}: needs <parent link=...> and <child link=...>")
    p, c = _attr(parent, "link", "parent"), _attr(child, "link", "child")
    for link in (p, c):
        if link not in links:
            raise ModelError(f"{what}: refers to unknown link {link!r}")
    axis = _floats(el.find("axis").get("xyz")  # type: ignore[union-attr]  # checked
                   if el.find("axis") is not None else None,
                   3, f"{what} axis", (1.0, 0.0, 0.0))
    if jtype in MOVABLE:
        norm = np.linalg.norm(axis)
        if norm < 1e-12:
            raise ModelError(f"{what}: axis is the zero vector")
        axis = axis / norm
    limit, dyn = el.find("limit"), el.find("dynamics")
    if jtype in ("revolute", "prismatic") and limit is None:
        raise ModelError(f"{what}: a {jtype} joint needs a <limit> element")
    bounded = jtype != "continuous"
    return _Joint(
        name=name, type=jtype, parent=p, child=c, origin=_origin(el.find("origin"), what),
        axis=axis,
        lower=_number(limit, "lower", what, 0.0) if bounded else -math.inf,
        upper=_number(limit, "upper", what, 0.0) if bounded else math.inf,
        velocity=_number(limit, "velocity", what, math.inf) or math.inf,
        effort=_number(limit, "effort", what, math.inf) or math.inf,
        damping=_number(dyn, "damping", what, 0.0),
        friction=_number(dyn, "friction", what, 0.0),
    )


def _build_chain(name: str, links: dict, joints: list[_Joint], tool: str | None,
                 origin: str) -> Chain:
    by_child: dict[str, _Joint] = {}
    for j in joints:
        if j.child in by_child:
            raise ModelError(f"{origin}: link {j.child!r} has two parent joints "
                             f"({by_child[j.child].name!r}, {j.name!r}): not a tree")
        by_child[j.child] = j
    names = [j.name for j in joints]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ModelError(f"{origin}: duplicate joint names {dup}")
    if not links:
        raise ModelError(f"{origin}: no <link> elements")
    roots = [link for link in links if link not in by_child]
    if len(roots) != 1:
        raise ModelError(f"{origin}: expected one root link, found {roots or 'none (a loop)'}")
    depth = _depths(by_child, links, origin)
    tool_link = tool if tool is not None and tool in links else max(links, key=depth.get)  # type: ignore[arg-type]
    path = _path_to(tool_link, by_child, origin)
    _check_serial(joints, path, by_child, origin)
    return _lump(name, links, joints, path, origin)


def _depths(by_child: dict, links: dict, origin: str) -> dict:
    """Number of joints from the root to every link; a link that never reaches the root is
    on a kinematic loop (with a single root, every other link must hang from it)."""
    depth: dict = {}
    for link in links:
        walk, cur = [], link
        while cur not in depth and cur in by_child:
            if cur in walk:
                raise ModelError(f"{origin}: kinematic loop through link {cur!r}")
            walk.append(cur)
            cur = by_child[cur].parent
        base = depth.get(cur, 0)
        for k, item in enumerate(reversed(walk)):
            depth[item] = base + k + 1
        depth.setdefault(cur, base)
    return depth


def _path_to(tool: str, by_child: dict, origin: str) -> list[_Joint]:
    path, cur, seen = [], tool, set()
    while cur in by_child:
        if cur in seen:
            raise ModelError(f"{origin}: kinematic loop through link {cur!r}")
        seen.add(cur)
        path.append(by_child[cur])
        cur = by_child[cur].parent
    return path[::-1]


def _check_serial(joints: list[_Joint], path: list[_Joint], by_child: dict, origin: str) -> None:
    on_path = {j.name for j in path}
    for j in joints:
        if j.type in MOVABLE and j.name not in on_path:
            raise ModelError(f"{origin}: joint {j.name!r} branches off the chain at link "
                             f"{j.parent!r}: not a serial chain (only fixed joints may branch)")


def _attached_links(link: str, joints: list[_Joint], path_names: set) -> list[tuple]:
    """Links hanging off ``link`` through fixed joints not on the path, with transforms."""
    out, stack = [], [(link, np.eye(4))]
    while stack:  # iterative: a long fixed side branch must not hit the recursion limit
        cur, t = stack.pop()
        out.append((cur, t))
        children = [(j.child, t @ j.origin) for j in joints
                    if j.parent == cur and j.type == "fixed" and j.name not in path_names]
        stack.extend(reversed(children))  # depth first, in file order
    return out


def _lump(name: str, links: dict, joints: list[_Joint], path: list[_Joint],
          origin: str) -> Chain:
    movable = [k for k, j in enumerate(path) if j.type in MOVABLE]
    if not movable:
        raise ModelError(f"{origin}: no movable joint between the root and the tool link")
    path_names = {j.name for j in path}
    out, fixed = [], np.eye(4)
    for k, j in enumerate(path):
        if j.type == "fixed":
            fixed = fixed @ j.origin
            continue
        pre = fixed @ j.origin
        body = _body_of(k, path, links, joints, path_names)
        mass, com, inertia = combine_inertias(body)
        out.append(make_joint(
            name=j.name, link=j.child, type=MOVABLE[j.type], rotation=pre[:3, :3],
            translation=pre[:3, 3], axis=j.axis, lower=j.lower, upper=j.upper,
            velocity_limit=j.velocity, effort_limit=j.effort, mass=mass, com=com,
            inertia=inertia, viscous=j.damping, coulomb=j.friction))
        fixed = np.eye(4)
    tool_link = path[-1].child
    return Chain(name=name, joints=tuple(out), tool_rotation=_tuple(fixed[:3, :3]),
                 tool_translation=_tuple(fixed[:3, 3]), tool_name=tool_link, source=origin)


def _body_of(k: int, path: list[_Joint], links: dict, joints: list[_Joint],
             path_names: set) -> list[tuple]:
    """Inertial parts moved by path joint k, in its joint frame (up to the next movable)."""
    parts, t = [], np.eye(4)
    for m in range(k, len(path)):
        if m > k:
            if path[m].type != "fixed":
                break
            t = t @ path[m].origin
        for link, t_link in _attached_links(path[m].child, joints, path_names):
            mass, com, inertia = links[link]
            c, i = move_body(t @ t_link, com, inertia)
            parts.append((mass, c, i))
    return parts


def _tuple(a: np.ndarray) -> tuple:
    if a.ndim == 2:
        return tuple(tuple(float(x) for x in r) for r in a)
    return tuple(float(x) for x in a)
