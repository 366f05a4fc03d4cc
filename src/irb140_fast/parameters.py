"""The run-time model vector theta (ABI.md): layout, the description's own values, checks.

theta (23n + 15 float64) of a robot with n joints:
    [0, 10n)          inertial parameters of link i at 10i: m, m·cx, m·cy, m·cz,
                      Ixx, Ixy, Iyy, Ixz, Iyz, Izz (Pinocchio's toDynamicParameters order;
                      c and I in the joint frame, I about the joint-frame origin)
    [10n, 13n)        armature, then viscous, then Coulomb friction (n each)
    [13n, 13n + 3)    gravity acceleration in the base frame, m/s²
    [13n + 3, 13n+15) tool transform in the last joint's frame: R row-major (9), p (3)
    [13n+15, 23n+15)  derived: the regrouped inertial parameters θ_r = T θ[:10n]
                      (:mod:`irb140_fast.regroup`; same layout as [0, 10n), the
                      non-base entries exactly 0), the values the dynamics kernels read.
                      Never set by hand: ``<prefix>_theta_derive`` fills it (Robot does).
Geometry (joint placements, axes, types) is not in theta: it is folded into the C.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from .errors import ModelWarning
from .model import Chain
from .regroup import regrouping

# Index pairs (row, col) of the 6 inertia entries, in the order of a link's 10 parameters.
INERTIA_ORDER = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))
INERTIAL_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
FRICTION_NAMES = ("armature", "viscous", "coulomb")
_ROWS = np.array([r for r, _ in INERTIA_ORDER])
_COLS = np.array([c for _, c in INERTIA_ORDER])
_SYM = np.array([0, 1, 3, 1, 2, 4, 3, 4, 5])  # 3x3 row-major entry → index in the 6


def n_theta(n: int) -> int:
    """Length of theta for n joints: 23n + 15 (13n + 15 inputs, 10n derived)."""
    return 23 * n + 15


def n_theta_inputs(n: int) -> int:
    """Length of theta's input part (everything but the derived block): 13n + 15."""
    return 13 * n + 15


def derived_slice(n: int) -> slice:
    """The derived block: regrouped inertial parameters (10n), filled by theta_derive."""
    return slice(13 * n + 15, 23 * n + 15)


def gravity_slice(n: int) -> slice:
    return slice(13 * n, 13 * n + 3)


def tool_slice(n: int) -> slice:
    return slice(13 * n + 3, 13 * n + 15)


def link_parameters(mass: float, com: Sequence[float], inertia_com: np.ndarray) -> np.ndarray:
    """A link's 10 parameters from its mass (kg), centre of mass (3,) m and inertia about the
    centre of mass (3, 3) kg·m², all in the joint frame (parallel-axis shift to the origin)."""
    c = np.asarray(com, dtype=float)
    io = np.asarray(inertia_com, dtype=float) + mass * (c @ c * np.eye(3) - np.outer(c, c))
    return np.concatenate([[mass], mass * c, io[_ROWS, _COLS]])


def inertia_matrices(inertial: np.ndarray) -> np.ndarray:
    """(n, 3, 3) inertias about the joint origins from (n, 10) parameters."""
    p = np.asarray(inertial, dtype=float)
    return p[:, 4:][:, _SYM].reshape(-1, 3, 3)


def _pseudo_map() -> np.ndarray:
    """The linear map (10, 16) from a link's parameters to its pseudo-inertia (row-major)."""
    A = np.zeros((10, 4, 4))
    A[0, 3, 3] = 1.0
    for k in range(3):
        A[1 + k, k, 3] = A[1 + k, 3, k] = 1.0
    for k, (r, c) in enumerate(INERTIA_ORDER):
        if r == c:  # ½ tr(I) on every diagonal entry, minus I_rr on its own
            A[4 + k, [0, 1, 2], [0, 1, 2]] += 0.5
            A[4 + k, r, r] -= 1.0
        else:
            A[4 + k, r, c] = A[4 + k, c, r] = -1.0
    return A.reshape(10, 16)


_PSEUDO = _pseudo_map()


def pseudo_inertias(inertial: np.ndarray) -> np.ndarray:
    """(n, 4, 4) pseudo-inertia matrices J = [[½ tr(I) 1 − I, h], [hᵀ, m]] of (n, 10)
    parameters (I about the joint origin, h = m·c): J ⪰ 0 iff the link is physically
    realisable by a non-negative mass density (Wensing, Kim & Slotine 2017)."""
    return (np.asarray(inertial, dtype=float) @ _PSEUDO).reshape(-1, 4, 4)


def theta_from_chain(chain: Chain) -> np.ndarray:
    """The description's own theta (23n + 15,), as ``<prefix>_theta0`` in the generated C
    (its derived block filled)."""
    n = chain.n
    js = chain.joints
    inertial = [link_parameters(j.mass, j.com, np.asarray(j.inertia, dtype=float)) for j in js]
    friction = [[getattr(j, k) for j in js] for k in FRICTION_NAMES]
    tool = np.concatenate([np.asarray(chain.tool_rotation, dtype=float).ravel(),
                           np.asarray(chain.tool_translation, dtype=float)])
    theta = np.concatenate([np.ravel(inertial), np.ravel(friction),
                            np.asarray(chain.gravity, dtype=float), tool,
                            regrouping(chain)(np.ravel(inertial))])
    assert theta.shape == (n_theta(n),)
    return theta


def check_inertial(inertial: object, names: Sequence[str], strict: bool = True) -> np.ndarray:
    """``inertial`` as a (n, 10) float64 array of physically consistent links, or ValueError
    naming the joint: wrong shape, NaN/inf, negative mass, pseudo-inertia not PSD. With
    ``strict=False`` (an identified, unconstrained estimate) the last two only warn
    (:class:`ModelWarning` naming every such joint); shape and finiteness still raise."""
    n = len(names)
    p = _finite_array(inertial, "inertial", (n, 10), "(m, m·c, I about the joint origin)")
    problems = [f"joint {names[int(i)]!r}: negative mass {p[i, 0]!r} kg"
                for i in np.flatnonzero(p[:, 0] < 0)]
    if problems and strict:
        raise ValueError(f"inertial: {problems[0]}")
    J = pseudo_inertias(p)
    doubtful = np.flatnonzero(~_positive_definite(J))
    if doubtful.size:
        eig = np.linalg.eigvalsh(J[doubtful])
        # relative to the link's largest eigenvalue: round-off of a valid rank-deficient link
        bad = eig[:, 0] < -1e-12 * np.maximum(np.abs(eig[:, 3]), 1e-300)
        problems += [f"joint {names[doubtful[k]]!r}: pseudo-inertia is not positive "
                     f"semi-definite (eigenvalues {eig[k].tolist()}): no mass distribution "
                     "has these parameters" for k in np.flatnonzero(bad)]
    _refuse("inertial", problems, strict)
    return p


def _refuse(name: str, problems: list[str], strict: bool) -> None:
    """ValueError on the first problem, or (not ``strict``) one ModelWarning naming all."""
    if not problems:
        return
    if strict:
        raise ValueError(f"{name}: {problems[0]}")
    warnings.warn(f"{name}: accepted unvalidated (validate=False): " + "; ".join(problems),
                  ModelWarning, stacklevel=4)


def _positive_definite(J: np.ndarray) -> np.ndarray:
    """Per link, Sylvester's criterion (every leading minor > 0): the cheap test that
    accepts the usual, strictly realisable links; the others go to the eigenvalue test."""
    m2 = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] ** 2
    return ((J[:, 0, 0] > 0) & (m2 > 0) & (np.linalg.det(J[:, :3, :3]) > 0)
            & (np.linalg.det(J) > 0))


def check_friction(friction: object, names: Sequence[str], strict: bool = True) -> np.ndarray:
    """``friction`` as a (n, 3) array (armature, viscous, Coulomb) of non-negative finite
    values, or ValueError naming the joint (``strict=False``: negative values only warn)."""
    f = _finite_array(friction, "friction", (len(names), 3), "(armature, viscous, coulomb)")
    _refuse("friction", [f"joint {names[i]!r}: {FRICTION_NAMES[k]} = {f[i, k]!r} is negative"
                         for i, k in np.argwhere(f < 0)], strict)
    return f


def _finite_array(x: object, name: str, shape: tuple[int, int], cols: str) -> np.ndarray:
    try:
        a = np.array(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a {shape} array of numbers {cols} ({exc})") from None
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape} {cols}, got {a.shape}")
    if not np.isfinite(a).all():
        i, k = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{name}: row {i} column {k} is {a[i, k]!r} (NaN or inf)")
    return a


def rigid_transform(T: object, name: str = "T") -> np.ndarray:
    """``T`` as a (4, 4) rigid homogeneous transform (proper rotation to 1e-9, last row
    0 0 0 1), or ValueError saying what is wrong."""
    a = np.array(T, dtype=float)
    if a.shape != (4, 4):
        raise ValueError(f"{name}: expected a 4x4 homogeneous transform, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or inf")
    if not np.array_equal(a[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{name}: last row must be [0, 0, 0, 1], got {a[3].tolist()}")
    r = a[:3, :3]
    if np.abs(r @ r.T - np.eye(3)).max() > 1e-9 or np.linalg.det(r) < 0:
        raise ValueError(f"{name}: rotation part is not a proper rotation (rigid transforms "
                         "only: no scaling, shear or reflection)")
    return a


def payload_parameters(mass: float, com: object, inertia: object,
                       tool: np.ndarray) -> np.ndarray:
    """The 10 parameters, in the last joint's frame, of a rigid payload at the tool frame:
    mass (kg), com (3,) m in tool axes, inertia (3, 3) kg·m² about the com in tool axes;
    ``tool`` (4, 4) is the tool frame in the last joint's frame."""
    m = float(mass)
    if not np.isfinite(m) or m < 0:
        raise ValueError(f"mass: expected a finite payload mass >= 0 kg, got {mass!r}")
    c = np.array(com, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"com: expected 3 finite numbers (m, tool axes), got {com!r}")
    ic = np.zeros((3, 3)) if inertia is None else np.array(inertia, dtype=float)
    if ic.shape != (3, 3) or not np.all(np.isfinite(ic)):
        raise ValueError(f"inertia: expected a finite 3x3 matrix (kg m², about the com, tool "
                         f"axes), got shape {ic.shape}")
    if np.abs(ic - ic.T).max() > 1e-12 * max(1.0, np.abs(ic).max()):
        raise ValueError("inertia: not symmetric")
    r, p = tool[:3, :3], tool[:3, 3]
    params = link_parameters(m, r @ c + p, r @ ic @ r.T)
    check_inertial(params[None], ["payload"])
    return params
