"""Regrouped inertial parameters: the customized Newton–Euler's base-parameter trick.

Joint forces depend on the 10n inertial parameters only through the base parameters
(Khalil & Kleinfinger 1987; Gautier 1990): with W the regressor's inertial columns stacked at
random states, the columns are split into independent ones (kept) and dependent ones, each
dependent column a fixed combination of kept columns, W_d = W_k B (B depends only on the
compiled-in geometry). So τ(θ) = τ(θ_r) for the regrouped vector θ_r = T θ whose dependent
entries are exactly 0 and whose kept entries carry θ_k + B θ_d. The dynamics kernels run on
θ_r: every structurally zero parameter removes whole products from the recursion (the first
link keeps its inertia about the axis only, each link loses its mass and its first moment
along the axis, ...). θ_r is theta's derived block, filled once per model vector by the
generated ``<prefix>_theta_derive`` (Robot construction and ``with_parameters`` call it;
:func:`irb140_fast.parameters.theta_from_chain` fills the description's own).

The split is greedy in a fixed preference order (kept first: inertia about the joint axis,
products of inertia, the other diagonal moments, first moments across the axis, along the
axis, mass last; links from the base outwards), which reproduces Khalil's rules on DH chains
(XXR = XX − YY, ZZR = ZZ + YY, M and MZ of link j into link j − 1) and handles any other
geometry numerically. B is computed from the numerical recursion below (long double, a float64
solve refined on its residual: accurate to float64 rounding), cleaned
(|b| < 1e-11 → 0, integers snapped) and checked on fresh states before it is used; a check
failure falls back to T = I (no regrouping), never to a wrong kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from irb140_fast.model import Chain

from .reframe import dynamics_chain, parameter_shift, slides

#: Entries of B below this are rounding noise of the least-squares solve.
CLEAN = 1e-11
#: Largest residual |W_d − W_k B| relative to the column's norm accepted as exact.
EXACT = 1e-11
_AXIS_I = {0: 4, 1: 6, 2: 9}        # the inertia entry about frame axis k (Ixx, Iyy, Izz)
_OFF_DIAG = (5, 7, 8)               # Ixy, Ixz, Iyz


@dataclass(frozen=True)
class Regrouping:
    """θ_r = T θ[:10n] (T: (10n, 10n)); ``kept[k]`` says whether θ_r[k] may be non-zero.
    θ_r holds link parameters in the joint frames of ``frames`` (the description's chain
    with frames slid along the joint axes, :mod:`.reframe`), which the dynamics kernels use;
    T includes the change of frames."""

    T: np.ndarray
    kept: np.ndarray
    frames: Chain

    def __call__(self, inertial: np.ndarray) -> np.ndarray:
        """The regrouped (10n,) vector of a (10n,) or (n, 10) standard one, summed term by
        term in :meth:`terms`' order: the same float64 operations, in the same order, as
        the generated ``<prefix>_theta_derive``, so the two agree bit for bit."""
        x = np.ravel(np.asarray(inertial, dtype=float))
        out = np.zeros(len(x))
        for k, row in enumerate(self.terms()):
            acc = 0.0
            for i, (j, c) in enumerate(row):
                t = x[j] if abs(c) == 1.0 else abs(c) * x[j]
                if i == 0:
                    acc = -t if c < 0 else t
                else:
                    acc = acc - t if c < 0 else acc + t
            out[k] = acc
        return out

    def terms(self) -> list[list[tuple[int, float]]]:
        """Per regrouped entry k, its (j, T[k, j]) for the non-zero T[k, j], j increasing."""
        return [[(int(j), float(row[j])) for j in np.flatnonzero(row)] for row in self.T]

    @property
    def count(self) -> int:
        """Number of base parameters (non-zero entries θ_r may have)."""
        return int(self.kept.sum())


def _local(chain: Chain, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per joint, (R (K,3,3), p (K,3)) parent-to-joint transforms at K configurations
    (in q's dtype)."""
    out = []
    dt = q.dtype
    for j, qi in zip(chain.joints, q.T):
        rf, pf, a = (np.asarray(x, dtype=float).astype(dt)
                     for x in (j.rotation, j.translation, j.axis))
        x = qi + dt.type(j.offset)
        if j.type == "revolute":
            k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], dtype=dt)
            rot = (np.eye(3, dtype=dt) + np.sin(x)[:, None, None] * k
                   + (1 - np.cos(x))[:, None, None] * (k @ k))
            out.append((rf @ rot, np.broadcast_to(pf, (len(x), 3))))
        else:
            out.append((np.broadcast_to(rf, (len(x), 3, 3)), pf + x[:, None] * (rf @ a)))
    return out


def _rotT(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("kji,kj->ki", R, v)


def _rot(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("kij,kj->ki", R, v)


def numeric_rnea(chain: Chain, bodies: np.ndarray, q: np.ndarray, qd: np.ndarray,
                 qdd: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Joint forces (K, n) of the rigid bodies ``bodies`` (n, 10) at K states, in q's dtype
    (the same recursion as :mod:`.rnea`, used here at generation time only)."""
    loc = _local(chain, q)
    K, dt = len(q), q.dtype
    w, wd, vd = np.zeros((K, 3), dtype=dt), np.zeros((K, 3), dtype=dt), -g
    forces = []
    for i, (j, (R, p)) in enumerate(zip(chain.joints, loc)):
        a = np.asarray(j.axis, dtype=float).astype(dt)
        vd = _rotT(R, vd + np.cross(wd, p) + np.cross(w, np.cross(w, p)))
        w_in, wd_in = _rotT(R, w), _rotT(R, wd)
        if j.type == "revolute":
            w = w_in + qd[:, i, None] * a
            wd = wd_in + qdd[:, i, None] * a + np.cross(w_in, qd[:, i, None] * a)
        else:
            w, wd = w_in, wd_in
            vd = vd + 2 * qd[:, i, None] * np.cross(w, a) + qdd[:, i, None] * a
        m, h, b = bodies[i, 0], bodies[i, 1:4], bodies[i, 4:]
        I = np.array([[b[0], b[1], b[3]], [b[1], b[2], b[4]], [b[3], b[4], b[5]]], dtype=dt)
        f = m * vd + np.cross(wd, h) + np.cross(w, np.cross(w, h))
        nn = wd @ I.T + np.cross(w, w @ I.T) + np.cross(h, vd)
        forces.append((f, nn))
    tau = np.zeros((K, chain.n), dtype=dt)
    f_up = n_up = None
    for i in reversed(range(chain.n)):
        f, nn = forces[i]
        if f_up is not None and n_up is not None:
            R, p = loc[i + 1]
            rf = _rot(R, f_up)
            f = f + rf
            nn = nn + _rot(R, n_up) + np.cross(p, rf)
        a = np.asarray(chain.joints[i].axis, dtype=float).astype(dt)
        tau[:, i] = (nn if chain.joints[i].type == "revolute" else f) @ a
        f_up, n_up = f, nn
    return tau


def inertial_regressor(chain: Chain, samples: int, seed: int,
                       dtype: type = np.longdouble) -> np.ndarray:
    """The inertial columns of the regressor stacked at random states: (samples·n, 10n),
    in ``dtype`` (long double by default: B is refined against it, see
    :func:`compute_regrouping`)."""
    rng = np.random.default_rng(seed)
    n = chain.n
    q: np.ndarray = rng.uniform(-np.pi, np.pi, (samples, n)).astype(dtype)
    qd: np.ndarray = rng.normal(size=(samples, n)).astype(dtype)
    qdd: np.ndarray = rng.normal(size=(samples, n)).astype(dtype)
    # any base acceleration: gravity is run-time
    g: np.ndarray = (rng.normal(size=(samples, 3)) * 10.0).astype(dtype)
    cols = []
    for k in range(10 * n):
        e: np.ndarray = np.zeros(10 * n, dtype=dtype)
        e[k] = 1.0
        cols.append(numeric_rnea(chain, e.reshape(n, 10), q, qd, qdd, g).ravel())
    return np.stack(cols, axis=1)


def preference(chain: Chain) -> list[int]:
    """Column indices in the order they are offered as base parameters (see module doc)."""
    order = []
    for i, j in enumerate(chain.joints):
        a = np.abs(np.asarray(j.axis, dtype=float))
        k = int(np.argmax(a)) if j.type == "revolute" else 2
        diag = [_AXIS_I[k]] + [_AXIS_I[x] for x in range(3) if x != k]
        first = [1 + x for x in range(3) if x != k] + [1 + k]
        local = [diag[0], *_OFF_DIAG, *diag[1:], *first, 0]
        order += [10 * i + c for c in local]
    return order


_CACHE: dict[str, Regrouping] = {}


def regrouping(chain: Chain) -> Regrouping:
    """The regrouping of ``chain`` (geometry only; computed once per chain and cached)."""
    key = chain.content_hash()
    hit = _CACHE.get(key)
    if hit is None:
        hit = _CACHE[key] = compute_regrouping(chain)
    return hit


def compute_regrouping(chain: Chain, samples: int = 40, seed: int = 0) -> Regrouping:
    """The regrouping of ``chain`` in its dynamics frames (:mod:`.reframe`), checked exact
    on fresh states, else the identity in the description's own frames."""
    n = 10 * chain.n
    lam = slides(chain)
    frames = dynamics_chain(chain, lam)
    W_ext = inertial_regressor(frames, samples, seed)
    W = W_ext.astype(float)
    norms = np.linalg.norm(W, axis=0)
    scale = norms.max()
    kept: list[int] = []
    basis = np.zeros((W.shape[0], 0))
    for c in preference(frames):
        if norms[c] <= 1e-12 * scale:
            continue  # a column of zeros: the parameter does not act at all
        v = W[:, c] / norms[c]
        r = v - basis @ (basis.T @ v)
        rn = np.linalg.norm(r)
        if rn > 1e-8:
            kept.append(c)
            basis = np.column_stack([basis, r / rn])
    kept.sort()
    dep = [c for c in range(n) if c not in kept]
    B = _solve(W_ext[:, kept], W_ext[:, dep])
    B[np.abs(B) < CLEAN] = 0.0
    snap = np.abs(B - np.round(B)) < CLEAN
    B[snap] = np.round(B[snap])
    T = np.zeros((n, n))
    T[kept, kept] = 1.0
    T[np.ix_(kept, dep)] = B
    T = T @ parameter_shift(chain, lam)
    T[np.abs(T) < CLEAN] = 0.0
    mask = np.zeros(n, dtype=bool)
    mask[kept] = True
    if not _exact(chain, frames, T, samples, seed + 1):
        return Regrouping(np.eye(n), np.ones(n, dtype=bool), chain)
    return Regrouping(T, mask, frames)


def _solve(A: np.ndarray, Y: np.ndarray, steps: int = 3) -> np.ndarray:
    """float64 B with A B = Y (A, Y in long double): a float64 least-squares solve, then
    refinement on the long-double residual, so that B is accurate to float64's rounding
    rather than to cond(A)·eps (the regrouped parameters sum these products)."""
    A64 = A.astype(float)
    B = np.linalg.lstsq(A64, Y.astype(float), rcond=None)[0].astype(A.dtype)
    for _ in range(steps):
        R = Y - A @ B
        B = B + np.linalg.lstsq(A64, R.astype(float), rcond=None)[0].astype(A.dtype)
    return B.astype(float)


def _exact(chain: Chain, frames: Chain, T: np.ndarray, samples: int, seed: int) -> bool:
    """Does W_frames T reproduce W_chain on fresh states (every column, relative to its
    norm)?"""
    W = inertial_regressor(chain, samples, seed)
    err = np.linalg.norm(inertial_regressor(frames, samples, seed) @ T.astype(W.dtype) - W,
                         axis=0)
    norms = np.linalg.norm(W, axis=0)
    return bool(np.all(err <= EXACT * np.maximum(norms, 1e-9 * norms.max())))
