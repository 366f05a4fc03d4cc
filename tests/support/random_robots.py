"""Random physically valid serial robots for the compiler tests: DH documents and URDF text.

Inertias are built from random principal second moments s (so the principal moments
s2+s3, s1+s3, s1+s2 satisfy the triangle inequality strictly) turned by a random rotation.
"""

from __future__ import annotations

import math

import numpy as np

SPECIAL_ANGLES = (0.0, math.pi / 2, -math.pi / 2, math.pi)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniform random rotation from a normalised Gaussian quaternion."""
    w, x, y, z = _unit(rng.normal(size=4))
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def random_body(rng: np.random.Generator) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass kg, com (3,) m, inertia about the com (3, 3)) of a plausible link."""
    mass = float(rng.uniform(0.3, 12.0))
    com = rng.uniform(-0.2, 0.2, 3)
    s = mass * rng.uniform(0.0005, 0.02, 3)          # principal second moments, kg·m²
    principal = np.diag([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
    r = random_rotation(rng)
    return mass, com, r @ principal @ r.T


def _angle(rng: np.random.Generator) -> float:
    if rng.random() < 0.5:
        return float(rng.choice(SPECIAL_ANGLES))
    return float(rng.uniform(-math.pi, math.pi))


def random_dh_doc(rng: np.random.Generator, n: int, convention: str, *,
                  gravity: tuple = (0.0, 0.0, -9.81), friction: bool = False,
                  prismatic: float = 0.3, name: str = "random_dh") -> dict:
    """A DH TOML document (as a dict) with random geometry and physical inertias."""
    links = []
    for i in range(n):
        kind = "prismatic" if rng.random() < prismatic else "revolute"
        row: dict = {"name": f"{name}_j{i + 1}", "joint": kind,
                     "a": float(rng.uniform(-0.4, 0.4)), "alpha": _angle(rng)}
        if kind == "revolute":
            row.update(d=float(rng.uniform(-0.4, 0.4)), offset=float(rng.uniform(-3, 3)),
                       qlim=[-math.pi, math.pi])
        else:
            row.update(theta=_angle(rng), offset=float(rng.uniform(-0.3, 0.3)),
                       qlim=[-0.4, 0.4])
        mass, com, inertia = random_body(rng)
        row.update(mass=mass, com=com.tolist(), inertia=inertia6(inertia))
        if friction:
            row.update(armature=float(rng.uniform(0.0, 0.5)),
                       viscous=float(rng.uniform(0.0, 2.0)),
                       coulomb=float(rng.uniform(0.0, 1.0)))
        links.append(row)
    return {"name": name, "convention": convention, "gravity": list(gravity), "link": links}


def inertia6(i: np.ndarray) -> list[float]:
    """[Ixx, Iyy, Izz, Ixy, Iyz, Ixz] of a (3, 3) tensor (the DH TOML order)."""
    return [float(i[0, 0]), float(i[1, 1]), float(i[2, 2]), float(i[0, 1]), float(i[1, 2]),
            float(i[0, 2])]


def to_toml(doc: dict) -> str:
    """Serialise a DH document (floats, strings, lists, one array of link tables)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if k != "link"]
    for row in doc["link"]:
        lines += ["", "[[link]]"] + [f"{k} = {_toml_value(v)}" for k, v in row.items()]
    return "\n".join(lines) + "\n"


def _toml_value(v: object) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    x = float(v)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


# URDF ------------------------------------------------------------------------------------

def _rpy(rng: np.random.Generator) -> list[float]:
    return [float(x) for x in rng.uniform(-math.pi, math.pi, 3)]


def _axis(rng: np.random.Generator) -> np.ndarray:
    if rng.random() < 0.4:
        axis = np.zeros(3)
        axis[rng.integers(3)] = rng.choice([-1.0, 1.0])
        return axis
    return _unit(rng.normal(size=3))


def _fmt(v: object) -> str:
    return " ".join(repr(float(x)) for x in v)


def _inertial(rng: np.random.Generator) -> str:
    mass, com, inertia = random_body(rng)
    i = inertia.tolist()
    return (f'<inertial><origin xyz="{_fmt(com)}" rpy="{_fmt(_rpy(rng))}"/>'
            f'<mass value="{mass!r}"/>'
            f'<inertia ixx="{i[0][0]!r}" ixy="{i[0][1]!r}" ixz="{i[0][2]!r}" '
            f'iyy="{i[1][1]!r}" iyz="{i[1][2]!r}" izz="{i[2][2]!r}"/></inertial>')


def random_urdf(rng: np.random.Generator, n: int, *, continuous: bool = True,
                name: str = "random_urdf") -> str:
    """URDF text: n movable joints with random origins and axes, fixed joints in between,
    fixed side branches (lumped into their parent) and a ``tool0`` link at the end."""
    links = [f'<link name="base_link">{_inertial(rng)}</link>']
    joints = []
    parent = "base_link"
    kinds = ["revolute", "prismatic"] + (["continuous"] if continuous else [])
    for i in range(n):
        if rng.random() < 0.4:  # a fixed joint in the chain: merged into the parent body
            mid = f"fixed_{i}"
            links.append(f'<link name="{mid}">{_inertial(rng)}</link>')
            joints.append(_joint(f"to_{mid}", "fixed", parent, mid, rng))
            parent = mid
        kind = str(rng.choice(kinds))
        child = f"link_{i + 1}"
        # some massless links, but never the last: a joint moving nothing makes M singular
        body = _inertial(rng) if rng.random() < 0.9 or i == n - 1 else ""
        links.append(f'<link name="{child}">{body}</link>')
        joints.append(_joint(f"joint_{i + 1}", kind, parent, child, rng))
        if rng.random() < 0.3:  # a side branch on fixed joints only
            side = f"sensor_{i + 1}"
            links.append(f'<link name="{side}">{_inertial(rng)}</link>')
            joints.append(_joint(f"to_{side}", "fixed", child, side, rng))
        parent = child
    links.append('<link name="tool0"/>')
    joints.append(_joint("to_tool0", "fixed", parent, "tool0", rng))
    return (f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(links + joints)
            + "\n</robot>\n")


def _joint(name: str, kind: str, parent: str, child: str, rng: np.random.Generator) -> str:
    origin = f'<origin xyz="{_fmt(rng.uniform(-0.3, 0.3, 3))}" rpy="{_fmt(_rpy(rng))}"/>'
    body = f'<parent link="{parent}"/><child link="{child}"/>{origin}'
    if kind != "fixed":
        body += f'<axis xyz="{_fmt(_axis(rng))}"/>'
    if kind == "revolute":
        body += '<limit lower="-3.0" upper="3.0" effort="100" velocity="3"/>'
    elif kind == "prismatic":
        body += '<limit lower="-0.4" upper="0.4" effort="100" velocity="1"/>'
    return f'<joint name="{name}" type="{kind}">{body}</joint>'
