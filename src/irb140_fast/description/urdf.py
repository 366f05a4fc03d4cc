"""URDF → :class:`~irb140_fast.model.Chain` for fixed-base serial robots.

The standard library's ElementTree reads the XML: URDF's kinematic subset is small, and the
well-kept alternatives (yourdfpy, urchin) pull in trimesh and lxml for meshes we never use.
Fixed joints are merged into their parent body; the chain runs from the root link to the tool
link. Movable joints off that path (a gripper's fingers, a second arm, a head) are locked, as
are path joints named in ``locked``: a locked joint becomes a fixed joint at its locked value,
so its links are lumped rigidly into the body they hang from, as Pinocchio's
``buildReducedModel`` does.
"""

from __future__ import annotations

import difflib
import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..model import (
    Chain,
    ModelError,
    ModelWarning,
    immobile_joints,
    make_joint,
    naming,
    validate_chain,
)
from .frames import axis_rotation, combine_inertias, homogeneous, move_body, rpy_matrix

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
    mimic: tuple[str, float, float] | None = None  # (master joint, multiplier, offset)


def load_urdf(source: str | Path, tool: str | None = None,
              locked: Mapping[str, float] | None = None, strict: bool = False) -> Chain:
    """Read a URDF file (or a string holding URDF XML) into a validated chain.

    Args:
        source: a path, or the XML text itself.
        tool: name of the tool link (the chain runs from the root link to it). ``None``:
            the deepest link (most joints from the root; the first in the file on a tie).
            A name that is no link of the file is a :class:`ModelError` listing the links.
        locked: joint name → value (rad or m) to hold it at. Every movable joint off the
            root-to-tool path is locked anyway, at its value here, else (a ``<mimic>`` joint
            of a locked joint) multiplier · value + offset, else 0; a path joint named here
            leaves the chain. ``chain.locked`` records every lock.
        strict: turn physical-plausibility warnings into errors.

    Warns:
        ModelWarning: links that move no mass or inertia (URDF links without ``<inertial>``)
            make the mass matrix singular; an error under ``strict``.
    """
    text, origin = _read_source(source)
    with naming(origin):
        root = _parse_root(text, origin)
        links, massless = _parse_links(root, origin)
        joints = [_parse_joint(el, links) for el in root.findall("joint")]
        chain, bodies = _build_chain(root.get("name") or "robot", links, joints, tool,
                                     locked, origin)
        chain = validate_chain(chain, strict=strict)
        _check_moving_mass(chain, bodies, massless, strict)
    return chain


def _parse_root(text: str, origin: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{origin}: malformed URDF XML: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"{origin}: root element is <{root.tag}>, expected <robot>")
    return root


def _parse_links(root: ET.Element, origin: str) -> tuple[dict, set]:
    """Every link's (mass, com, inertia) in its own frame, and the links with no <inertial>."""
    links, massless = {}, set()
    for el in root.findall("link"):
        name = _attr(el, "name", "link")
        if name in links:
            raise ModelError(f"{origin}: duplicate link name {name!r}")
        links[name] = _parse_inertial(el, name)
        if el.find("inertial") is None:
            massless.add(name)
    return links, massless


def _check_moving_mass(chain: Chain, bodies: list[list[str]], massless: set,
                       strict: bool) -> None:
    """Warn about joints that move nothing: M is singular, forward dynamics impossible."""
    idle = immobile_joints(chain)
    if not idle:
        return
    names = [link for k in idle for link in bodies[k]]
    bare = [link for link in names if link in massless]
    if bare:
        why = "have no <inertial> element" + ("" if bare == names else f" ({bare})")
    else:
        why = "have zero mass and inertia"
    msg = (f"{chain.source}: robot {chain.name!r}: the links moved by joints "
           f"{[chain.joints[k].name for k in idle]} ({names}) {why}: the mass matrix is "
           "singular, so forward dynamics and simulation fail (kinematics and inverse "
           "dynamics still work); add <inertial> masses to the URDF")
    if strict:
        raise ModelError(msg + "; rejected because strict=True")
    warnings.warn(msg, ModelWarning, stacklevel=3)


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
        values = [float(x) for x in text.split()]
    except ValueError:
        raise ModelError(f"{what}: {text!r} is not a list of numbers") from None
    if len(values) != count:
        raise ModelError(f"{what}: expected {count} numbers, got {text!r}")
    if not all(math.isfinite(x) for x in values):  # plain floats: numpy's checks cost more
        raise ModelError(f"{what}: contains NaN or inf: {text!r}")
    return np.array(values)


def _number(el: ET.Element | None, key: str, what: str, default: float) -> float:
    raw = None if el is None else el.get(key)
    if raw is None:
        return default
    try:
        value = float(raw)
    except ValueError:
        raise ModelError(f"{what}: {key}={raw!r} is not a number") from None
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
        mimic=_parse_mimic(el.find("mimic"), what),
    )


def _parse_mimic(el: ET.Element | None, what: str) -> tuple[str, float, float] | None:
    if el is None:
        return None
    master = _attr(el, "joint", "mimic")
    multiplier = _number(el, "multiplier", f"{what} mimic", 1.0)
    offset = _number(el, "offset", f"{what} mimic", 0.0)
    if not (math.isfinite(multiplier) and math.isfinite(offset)):
        raise ModelError(f"{what} mimic: multiplier and offset must be finite")
    return master, multiplier, offset


def _build_chain(name: str, links: dict, joints: list[_Joint], tool: str | None,
                 locked: Mapping[str, float] | None, origin: str
                 ) -> tuple[Chain, list[list[str]]]:
    by_child = _by_child(joints, origin)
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
    tool_link = _tool_link(tool, links, depth, origin)
    on_path = {j.name for j in _path_to(tool_link, by_child, origin)}
    values = _lock_values(joints, on_path, locked, origin)
    joints = [_locked(j, values[j.name]) if j.name in values else j for j in joints]
    path = _path_to(tool_link, _by_child(joints, origin), origin)
    chain, bodies = _lump(name, links, joints, path, origin)
    return replace(chain, locked=tuple(values.items())), bodies


def _by_child(joints: list[_Joint], origin: str) -> dict:
    by_child: dict[str, _Joint] = {}
    for j in joints:
        if j.child in by_child:
            raise ModelError(f"{origin}: link {j.child!r} has two parent joints "
                             f"({by_child[j.child].name!r}, {j.name!r}): not a tree")
        by_child[j.child] = j
    return by_child


def _tool_link(tool: object, links: dict, depth: dict, origin: str) -> str:
    if tool is None:
        return max(links, key=depth.get)  # type: ignore[arg-type]
    if isinstance(tool, str) and tool in links:
        return tool
    close = difflib.get_close_matches(str(tool), list(links), n=1)
    hint = f"did you mean {close[0]!r}? " if close else ""
    raise ModelError(f"{origin}: tool {tool!r} names no link; {hint}"
                     f"the links are {list(links)}")


def _lock_values(joints: list[_Joint], on_path: set, locked: Mapping[str, float] | None,
                 origin: str) -> dict[str, float]:
    """Value of every joint to lock, in file order: those off the path and those asked."""
    given = _given_locks(joints, locked, origin)
    movable = {j.name: j for j in joints if j.type in MOVABLE}
    values: dict[str, float] = {}

    def value(j: _Joint, seen: tuple = ()) -> float:
        if j.name in given:
            return given[j.name]
        if j.mimic and j.mimic[0] in movable and j.mimic[0] not in seen:
            master = movable[j.mimic[0]]
            if master.name in given or master.name not in on_path:  # the master is locked
                return j.mimic[1] * value(master, (*seen, j.name)) + j.mimic[2]
        return 0.0

    for j in movable.values():
        if j.name in given or j.name not in on_path:
            values[j.name] = _within_limits(j, value(j), j.name in given, origin)
    return values


def _given_locks(joints: list[_Joint], locked: Mapping[str, float] | None,
                 origin: str) -> dict[str, float]:
    if locked is None:
        return {}
    if not isinstance(locked, Mapping):
        raise ModelError(f"{origin}: locked must map joint names to values, got "
                         f"{type(locked).__name__}")
    kinds = {j.name: j.type for j in joints}
    movable = [j.name for j in joints if j.type in MOVABLE]
    out = {}
    for key, value in locked.items():
        if kinds.get(key) == "fixed":
            raise ModelError(f"{origin}: locked joint {key!r} is a fixed joint: nothing to lock")
        if key not in kinds:
            raise ModelError(f"{origin}: locked joint {key!r} names no joint; the movable "
                             f"joints are {movable}")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
                or not math.isfinite(value):
            raise ModelError(f"{origin}: locked joint {key!r}: value must be a finite number "
                             f"(rad or m), got {value!r}")
        out[key] = float(value)
    return out


def _within_limits(j: _Joint, value: float, given: bool, origin: str) -> float:
    if j.lower <= value <= j.upper:
        return value
    how = "" if given else (" (the default lock value; pass "
                            f"locked={{{j.name!r}: value}} to choose another)")
    raise ModelError(f"{origin}: joint {j.name!r} cannot be locked at {value}{how}: outside "
                     f"its limits [{j.lower}, {j.upper}]")


def _locked(j: _Joint, value: float) -> _Joint:
    """The joint as a fixed joint at ``value``: its origin times its motion at that value."""
    motion = np.eye(4)
    if MOVABLE[j.type] == "revolute":
        motion[:3, :3] = axis_rotation(j.axis, value)
    else:
        motion[:3, 3] = j.axis * value
    return replace(j, type="fixed", origin=j.origin @ motion)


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
          origin: str) -> tuple[Chain, list[list[str]]]:
    """The chain, and for each of its joints the links lumped into the body it moves."""
    movable = [k for k, j in enumerate(path) if j.type in MOVABLE]
    if not movable:
        raise ModelError(f"{origin}: no movable joint between the root and the tool link")
    path_names = {j.name for j in path}
    out, bodies, fixed = [], [], np.eye(4)
    for k, j in enumerate(path):
        if j.type == "fixed":
            fixed = fixed @ j.origin
            continue
        pre = fixed @ j.origin
        body_links, body = _body_of(k, path, links, joints, path_names)
        bodies.append(body_links)
        mass, com, inertia = combine_inertias(body)
        out.append(make_joint(
            name=j.name, link=j.child, type=MOVABLE[j.type], rotation=pre[:3, :3],
            translation=pre[:3, 3], axis=j.axis, lower=j.lower, upper=j.upper,
            velocity_limit=j.velocity, effort_limit=j.effort, mass=mass, com=com,
            inertia=inertia, viscous=j.damping, coulomb=j.friction))
        fixed = np.eye(4)
    tool_link = path[-1].child
    chain = Chain(name=name, joints=tuple(out), tool_rotation=_tuple(fixed[:3, :3]),
                  tool_translation=_tuple(fixed[:3, 3]), tool_name=tool_link, source=origin)
    return chain, bodies


def _body_of(k: int, path: list[_Joint], links: dict, joints: list[_Joint],
             path_names: set) -> tuple[list[str], list[tuple]]:
    """Links moved by path joint k (up to the next movable) and their inertial parts in its
    joint frame."""
    names, parts, t = [], [], np.eye(4)
    for m in range(k, len(path)):
        if m > k:
            if path[m].type != "fixed":
                break
            t = t @ path[m].origin
        for link, t_link in _attached_links(path[m].child, joints, path_names):
            mass, com, inertia = links[link]
            c, i = move_body(t @ t_link, com, inertia)
            names.append(link)
            parts.append((mass, c, i))
    return names, parts


def _tuple(a: np.ndarray) -> tuple:
    if a.ndim == 2:
        return tuple(tuple(float(x) for x in r) for r in a)
    return tuple(float(x) for x in a)
