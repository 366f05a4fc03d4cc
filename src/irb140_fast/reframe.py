"""Dynamics frames: each joint frame slid along its own axis so that joint offsets vanish.

A translation along a revolute joint's axis commutes with the rotation about it, so joint
frame i may be moved by any d_i = λ_i a_i (a_i its axis) without changing the motion of any
body: the parent-to-joint translations become p_i − d_(i−1) + λ_i R_i a_i, and each link's
inertial parameters are re-expressed about the new origin (a fixed linear map of the
standard ones, the parallel-axis rule for first and second moments). Joint forces are
unchanged; what changes is how many translation components are non-zero, and every one of
them costs products in the recursions (U p in the forward pass, p × f in the backward pass,
the composite-inertia shift of CRBA). This is the freedom DH frames use (d along z); here it
is applied to whatever frames the description has, chosen per chain to leave the fewest
non-zero offset components (the first joint's offset is free: the base does not move).

On the IRB 140 URDF the offsets (0.07, 0, 0.352), (0, −0.065, 0.36), (0.239, 0.065, 0),
(0.141, 0, 0), (0.065, 0, 0) of joints 2–6 become (0.07, 0, 0), (0, 0, 0.36), 0,
(0.38, 0, 0), 0. Only the dynamics kernels (those reading theta's derived block) use these
frames; kinematics, the regressor and every user-facing parameter stay in the
description's frames (:mod:`.regroup` folds the map into the derived block).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .model import Chain

#: An offset component below this (m) is exactly zero after a slide.
ZERO = 1e-12


def _unit_axis(v: np.ndarray) -> int | None:
    """k when ``v`` is ±e_k (to 1e-15), else None."""
    k = int(np.argmax(np.abs(v)))
    rest = np.delete(v, k)
    return k if abs(abs(v[k]) - 1.0) < 1e-15 and np.all(np.abs(rest) < 1e-15) else None


def _slidable(chain: Chain) -> list[bool]:
    """Revolute joints whose axis is a frame axis in both its own and its parent's frame."""
    out = []
    for j in chain.joints:
        a = np.asarray(j.axis, dtype=float)
        u = np.asarray(j.rotation, dtype=float) @ a
        out.append(j.type == "revolute" and _unit_axis(a) is not None
                   and _unit_axis(u) is not None)
    return out


def _offset(p: np.ndarray, lam: float, direction: np.ndarray) -> np.ndarray:
    """p + λ R_i a_i, p the translation with the parent's slide taken off (tiny → 0)."""
    out = p + lam * direction
    out[np.abs(out) < ZERO] = 0.0
    return out


def _offsets(chain: Chain, lam: np.ndarray) -> list[np.ndarray]:
    """The slid translations p_i − λ_(i−1) a_(i−1) + λ_i R_i a_i."""
    out = []
    for i, j in enumerate(chain.joints):
        p = np.asarray(j.translation, dtype=float)
        if i > 0:
            p = p - lam[i - 1] * np.asarray(chain.joints[i - 1].axis, dtype=float)
        out.append(_offset(p, lam[i], np.asarray(j.rotation, dtype=float)
                           @ np.asarray(j.axis, dtype=float)))
    return out


def slides(chain: Chain) -> np.ndarray:
    """λ (n,), m: the slide of each joint frame along its axis leaving the fewest non-zero
    offset components on joints 2…n (ties: the smallest Σ|λ|, so frames move least).

    Dynamic programming over the chain: λ_i affects only the offsets of joints i and i + 1,
    and its useful values are 0 or those zeroing a component of either."""
    n = chain.n
    ok = _slidable(chain)
    axes = [np.asarray(j.axis, dtype=float) for j in chain.joints]
    dirs = [np.asarray(j.rotation, dtype=float) @ a for j, a in zip(chain.joints, axes)]
    trans = [np.asarray(j.translation, dtype=float) for j in chain.joints]
    # state: λ_i -> (cost so far, Σ|λ|, λ_0..λ_i)
    states: dict[float, tuple[int, float, tuple]] = {}
    for i in range(n):
        new: dict[float, tuple[int, float, tuple]] = {}
        previous = states.items() if i else [(0.0, (0, 0.0, ()))]
        for lam_prev, (cost, size, path) in previous:
            p = trans[i] - (lam_prev * axes[i - 1] if i else 0.0)
            cands = {0.0}
            if ok[i]:
                k = int(np.argmax(np.abs(dirs[i])))
                cands.add(-p[k] / dirs[i][k])  # zero this joint's offset along its axis
                if i + 1 < n:
                    k = int(np.argmax(np.abs(axes[i])))
                    cands.add(trans[i + 1][k] / axes[i][k])  # the next joint's along it
            for lam in cands:
                c = cost + (int(np.count_nonzero(_offset(p, lam, dirs[i]))) if i else 0)
                key = (c, size + abs(lam), path + (lam,))
                best = new.get(lam)
                if best is None or key[:2] < best[:2]:
                    new[lam] = key
        states = new
    best = min(states.values(), key=lambda v: (v[0], v[1], v[2]))
    return np.array(best[2], dtype=float)


def dynamics_chain(chain: Chain, lam: np.ndarray) -> Chain:
    """``chain`` with joint frames slid by ``lam`` (n,) along their axes (translations
    changed; axes, rotations, limits and everything else the same)."""
    joints = tuple(replace(j, translation=tuple(float(x) for x in p))
                   for j, p in zip(chain.joints, _offsets(chain, lam)))
    return replace(chain, joints=joints)


def _link_shift(d: np.ndarray) -> np.ndarray:
    """(10, 10) map of one link's (m, h, Ixx Ixy Iyy Ixz Iyz Izz) about origin O to the same
    about O + d (d (3,) in the link frame): h' = h − m d,
    I' = I − 2 (h·d) E + h dᵀ + d hᵀ + m (d·d E − d dᵀ)."""
    A = np.zeros((10, 10))
    A[0, 0] = 1.0
    for k in range(3):
        A[1 + k, 1 + k] = 1.0
        A[1 + k, 0] = -d[k]
    at = {(0, 0): 4, (0, 1): 5, (1, 1): 6, (0, 2): 7, (1, 2): 8, (2, 2): 9}
    for (r, c), row in at.items():
        A[row, row] = 1.0
        eye = 1.0 if r == c else 0.0
        A[row, 0] = float(d @ d) * eye - d[r] * d[c]
        for k in range(3):
            A[row, 1 + k] = -2.0 * d[k] * eye + (d[c] if k == r else 0.0) \
                + (d[r] if k == c else 0.0)
    return A


def parameter_shift(chain: Chain, lam: np.ndarray) -> np.ndarray:
    """S (10n, 10n): the standard inertial parameters in the description's frames to the
    same in the slid frames of :func:`dynamics_chain` (block diagonal)."""
    n = chain.n
    S = np.zeros((10 * n, 10 * n))
    for i, (j, x) in enumerate(zip(chain.joints, lam)):
        S[10 * i:10 * i + 10, 10 * i:10 * i + 10] = _link_shift(
            x * np.asarray(j.axis, dtype=float))
    return S
