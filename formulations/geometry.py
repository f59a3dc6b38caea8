"""Rigid-motion geometry shared by every formulation (spec §1).

Conventions (spec §1.2): quaternions are Hamilton, scalar first, ``q = [w, x, y, z]``; a vector rotates as
``v' = q v q*``. Transforms are 4×4 homogeneous matrices ``P_T_Q`` mapping coordinates in frame Q to frame P.
Lengths are in whatever unit the caller's translations use (metres for the loaders and the generator).
Every function is vectorised over a leading batch axis; none loops per motion.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "skew",
    "hamilton",
    "qconj",
    "quat_from_matrix",
    "matrix_from_quat",
    "canonical_quat",
    "dq_from_rt",
    "rt_from_dq",
    "project_so3",
    "make_transform",
    "invert_transform",
    "screw_params",
    "rotation_angle",
    "geodesic_deg",
]


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``[v]×`` with ``[v]× u = v × u``; ``v`` is (..., 3), result (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p q`` of scalar-first quaternions (..., 4); broadcasts."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    p0, pv = p[..., :1], p[..., 1:]
    q0, qv = q[..., :1], q[..., 1:]
    w = p0 * q0 - np.sum(pv * qv, axis=-1, keepdims=True)
    v = p0 * qv + q0 * pv + np.cross(pv, qv)
    return np.concatenate([w, v], axis=-1)


def qconj(q: np.ndarray) -> np.ndarray:
    """Quaternion conjugate ``q* = [w, -x, -y, -z]``."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (scalar first, sign chosen with ``w ≥ 0``) of rotation matrices (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    return canonical_quat(q).reshape(*shape, 4)


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of (not necessarily unit) scalar-first quaternions (..., 4); scipy normalises."""
    q = np.asarray(q, dtype=float)
    shape = q.shape[:-1]
    return Rotation.from_quat(q.reshape(-1, 4), scalar_first=True).as_matrix().reshape(*shape, 3, 3)


def canonical_quat(q: np.ndarray) -> np.ndarray:
    """Flip quaternions so that the scalar part is ≥ 0 (rotation angle in [0, π])."""
    q = np.asarray(q, dtype=float)
    s = np.where(q[..., :1] < 0.0, -1.0, 1.0)
    return q * s


def dq_from_rt(R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit dual quaternion ``q + ε q'`` of (R, t): ``q = quat(R)`` (w ≥ 0), ``q' = ½ (0, t) q`` (spec §1.3)."""
    q = quat_from_matrix(R)
    t = np.asarray(t, dtype=float)
    tq = np.concatenate([np.zeros(t.shape[:-1] + (1,)), t], axis=-1)
    return q, 0.5 * hamilton(tq, q)


def rt_from_dq(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of a dual quaternion; ``t = vec(2 q' q*) / |q|²`` (exact for unit q)."""
    q = np.asarray(q, dtype=float)
    n2 = np.sum(q * q, axis=-1, keepdims=True)
    t = 2.0 * hamilton(qd, qconj(q))[..., 1:] / n2
    return matrix_from_quat(q), t


def project_so3(M: np.ndarray) -> np.ndarray:
    """Nearest rotation (Frobenius) to each 3×3 matrix: ``U diag(1, 1, sign det(U Vᵀ)) Vᵀ`` (spec §2.3).

    The det fix matters: the polar factor alone can return a reflection.
    """
    M = np.asarray(M, dtype=float)
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    D = np.ones(M.shape[:-2] + (3,))
    D[..., 2] = d
    return (U * D[..., None, :]) @ Vt


def make_transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Homogeneous 4×4 transforms from rotations (..., 3, 3) and translations (..., 3)."""
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4) using ``Rᵀ`` (no general matrix inverse)."""
    T = np.asarray(T, dtype=float)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return make_transform(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Rotation angle in radians, in [0, π], of rotation matrices (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).magnitude().reshape(shape)


def geodesic_deg(R1: np.ndarray, R2: np.ndarray) -> np.ndarray:
    """Geodesic distance in degrees between rotations: the angle of ``R1ᵀ R2``."""
    return np.degrees(rotation_angle(np.swapaxes(R1, -1, -2) @ R2))


def screw_params(R: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """Screw parameters of rigid motions (spec §4), vectorised.

    Returns a dict with ``theta`` (rad, in [0, π]), unit axis ``l``, pitch translation ``d = t·l`` (length
    unit of t), moment ``m = ½ (t×l + cot(θ/2) l×(t×l))`` (length unit), and the scalar-first unit
    quaternion ``q`` (w ≥ 0) the axis was read from. Undefined (NaN-free but meaningless) for θ → 0: callers
    drop such motions (spec §4, θ_min).
    """
    q = quat_from_matrix(R)
    t = np.asarray(t, dtype=float)
    s = np.linalg.norm(q[..., 1:], axis=-1)
    theta = 2.0 * np.arctan2(s, q[..., 0])
    safe = np.where(s > 0, s, 1.0)
    l = q[..., 1:] / safe[..., None]
    d = np.sum(t * l, axis=-1)
    txl = np.cross(t, l)
    cot = np.cos(theta / 2) / np.where(s > 0, np.sin(theta / 2), 1.0)
    m = 0.5 * (txl + cot[..., None] * np.cross(l, txl))
    return {"theta": theta, "l": l, "d": d, "m": m, "q": q}
