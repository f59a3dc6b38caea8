"""Rigid-motion geometry shared by every formulation (docs/mathematics.md §1).

Conventions (docs/mathematics.md §1.2): quaternions are Hamilton, scalar first, ``q = [w, x, y, z]``; a vector rotates
as ``v' = q v q*``. Transforms are 4×4 homogeneous matrices ``P_T_Q`` mapping coordinates in frame Q to frame P.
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
    "matrix_from_unit_quat",
    "dq_from_rt",
    "dual_part",
    "rotation_error",
    "rt_from_dq",
    "project_so3",
    "make_transform",
    "invert_transform",
    "rotation_angle",
    "geodesic_deg",
]


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``[v]×`` with ``[v]× u = v × u``; ``v`` is (..., 3), result (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    S = np.zeros(v.shape[:-1] + (3, 3))
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    S[..., 0, 1] = -w
    S[..., 0, 2] = y
    S[..., 1, 0] = w
    S[..., 1, 2] = -x
    S[..., 2, 0] = -y
    S[..., 2, 1] = x
    return S


def cross3(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise ``u × v`` of (..., 3) arrays: the products and differences of ``np.cross`` (the same floats),
    written out like :func:`hamilton`, without ``np.cross``'s axis handling, which costs more than the
    arithmetic on a calibration's few rows."""
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    out[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    out[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    out[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return out


def hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p q`` of scalar-first quaternions (..., 4); broadcasts.

    Written out component by component: ``np.cross`` and ``concatenate`` cost more than the arithmetic on
    the small arrays of a single calibration, and this form is as fast on 10⁶ quaternions.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(np.broadcast_shapes(p.shape, q.shape))
    out[..., 0] = pw * qw - px * qx - py * qy - pz * qz
    out[..., 1] = pw * qx + qw * px + py * qz - pz * qy
    out[..., 2] = pw * qy + qw * py + pz * qx - px * qz
    out[..., 3] = pw * qz + qw * pz + px * qy - py * qx
    return out


def qconj(q: np.ndarray) -> np.ndarray:
    """Quaternion conjugate ``q* = [w, -x, -y, -z]``."""
    q = np.array(q, dtype=float)
    q[..., 1:] *= -1.0
    return q


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (scalar first, sign chosen with ``w ≥ 0``) of rotation matrices (..., 3, 3).

    Stacks whose matrices are all rotations to 1e-9 (max |R Rᵀ − I| ≤ 1e-9, det > 0) skip scipy's
    orthogonalisation where scipy offers that (``assume_valid``, scipy ≥ 1.17); anything else goes through
    scipy's full path, which orthogonalises first (on a scipy whose ``from_matrix`` does not, e.g. 1.14, the
    stack is projected onto SO(3) by :func:`project_so3` first: Markley's method alone is ~1e-7 off the nearest
    rotation for matrices 3e-7 off orthonormal).
    """
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    flat = R.reshape(-1, 3, 3)
    q = np.empty((len(flat), 4))
    for lo in range(0, len(flat), CHUNK):
        q[lo:lo + CHUNK] = _quat_block(flat[lo:lo + CHUNK])
    return q.reshape(*shape, 4)


def _quat_block(R: np.ndarray) -> np.ndarray:
    """:func:`quat_from_matrix` of one row block (M, 3, 3), M ≥ 1."""
    valid = rotation_error(R) <= VALID_ROTATION_TOL  # (NaN: scipy's full path)
    if not valid and not _SCIPY_ORTHOGONALISES:
        R = project_so3(R)
    q = Rotation.from_matrix(R, **(_ASSUME_VALID if valid else {})).as_quat()[:, _WXYZ]
    # the sign with w ≥ 0, in place (q is this function's own array): negating the rows with w < 0 gives the
    # bits of q * (±1)
    neg = q[:, 0] < 0.0
    q[neg] *= -1.0
    return q


def _assume_valid_keyword() -> dict[str, bool]:
    """``{"assume_valid": True}`` where this scipy's ``Rotation.from_matrix`` takes it (scipy ≥ 1.17), else
    ``{}`` (the orthogonalising path for every matrix): a feature test, not a version check."""
    try:
        Rotation.from_matrix(np.eye(3)[None], assume_valid=True)
    except TypeError:
        return {}
    return {"assume_valid": True}


_ASSUME_VALID = _assume_valid_keyword()


#: Largest deviation of R Rᵀ from I for a matrix to count as a rotation in :func:`quat_from_matrix`.
VALID_ROTATION_TOL = 1e-9
_EYE3 = np.eye(3)
#: scipy's scalar-last (x, y, z, w) → scalar first; a fancy index is 3× cheaper than as_quat(scalar_first).
_WXYZ = np.array([3, 0, 1, 2])


def rotation_error(R: np.ndarray) -> float:
    """max |R Rᵀ − I| over a stack (N, 3, 3), or ∞ when some det ≤ 0.

    Two paths, each measured to earn its lines (thread CPU, load ~2.5): below 2048 rows a batched matmul and
    ``det`` (20 rows: 40 µs, against 122 µs for the component rows, 2.7 % of a calibrate); above, the
    component rows (a block of 8192: 0.43 ms, against 6.3 ms for the batched form, whose 3×3 products and
    determinants numpy runs one matrix at a time)."""
    if len(R) < 2048:
        err = float(np.abs(R @ R.swapaxes(1, 2) - _EYE3).max())
        return err if float(np.linalg.det(R).min()) > 0 else float("inf")
    a = np.ascontiguousarray(R.reshape(-1, 9).T)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = a
    err = max(float(np.max(np.abs(r00 * r00 + r01 * r01 + r02 * r02 - 1.0))),
              float(np.max(np.abs(r10 * r10 + r11 * r11 + r12 * r12 - 1.0))),
              float(np.max(np.abs(r20 * r20 + r21 * r21 + r22 * r22 - 1.0))),
              float(np.max(np.abs(r00 * r10 + r01 * r11 + r02 * r12))),
              float(np.max(np.abs(r00 * r20 + r01 * r21 + r02 * r22))),
              float(np.max(np.abs(r10 * r20 + r11 * r21 + r12 * r22))))
    d = r20 * (r01 * r12 - r02 * r11) + r21 * (r02 * r10 - r00 * r12) + r22 * (r00 * r11 - r01 * r10)
    return err if float(np.min(d)) > 0 else float("inf")


def matrix_from_unit_quat(q: np.ndarray) -> np.ndarray:
    """R(q) of unit scalar-first quaternions (..., 4), written out (docs/mathematics.md §1.2)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    R[..., 0, 0] = 1.0 - 2.0 * (yy + zz)
    R[..., 0, 1] = 2.0 * (xy - wz)
    R[..., 0, 2] = 2.0 * (xz + wy)
    R[..., 1, 0] = 2.0 * (xy + wz)
    R[..., 1, 1] = 1.0 - 2.0 * (xx + zz)
    R[..., 1, 2] = 2.0 * (yz - wx)
    R[..., 2, 0] = 2.0 * (xz - wy)
    R[..., 2, 1] = 2.0 * (yz + wx)
    R[..., 2, 2] = 1.0 - 2.0 * (xx + yy)
    return R


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of (not necessarily unit) scalar-first quaternions (..., 4), normalised first.

    A zero-norm quaternion raises ValueError (as scipy's ``Rotation.from_quat`` does).
    """
    q = np.asarray(q, dtype=float)
    n = np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    if not np.all(n > 0):
        raise ValueError("found zero norm quaternions in `quat`")
    return matrix_from_unit_quat(q / n)


#: Row-block size for the element-wise kernels on large stacks: temporaries of this many rows stay in cache
#: (on 10⁶ motions this is 3–4× faster than whole-array numpy, whose temporaries go to fresh memory).
CHUNK = 8192


def dq_from_rt(R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit dual quaternion ``q + ε q'`` of (R, t) (..., 3, 3), (..., 3): ``q = quat(R)`` (w ≥ 0),
    ``q' = ½ (0, t) q`` (docs/mathematics.md §1.3), each (..., 4).

    In row blocks of :data:`CHUNK` (one block for a calibration's few motions; on 10⁶ motions the
    temporaries stay in cache). q' of a stack of ≤ 256 rows is one product with the bilinear tensor
    :func:`dual_part`, of a larger stack written out element-wise (3× faster there: 208 against 624 µs per
    8192 rows). The small-block product stays although it saves only ~35 µs of a 2.9 ms calibrate (N = 10,
    paired, load 2.7): its floats differ in the last bits from the element-wise ones, and that moved X by up
    to 1.6e-5 relative (ill-conditioned L∞ problems of 4 motions) on the x_harness motions grid.
    """
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    shape = R.shape[:-2]
    if t.shape != shape + (3,):
        raise ValueError(f"dq_from_rt: R {R.shape} and t {t.shape} do not pair up")
    R, t = R.reshape(-1, 3, 3), t.reshape(-1, 3)
    q, qd = np.empty((len(R), 4)), np.empty((len(R), 4))
    small = len(R) <= 256  # (then one block)
    for lo in range(0, len(R), CHUNK):
        sl = slice(lo, lo + CHUNK)
        qb = q[sl] = _quat_block(R[sl])
        tb = t[sl]
        if small:
            qd[sl] = dual_part(qb, tb)
            continue
        tx, ty, tz = tb[:, 0], tb[:, 1], tb[:, 2]
        qw, qx, qy, qz = qb[:, 0], qb[:, 1], qb[:, 2], qb[:, 3]
        qdb = np.empty_like(qb)  # the block's columns in cache, then one contiguous copy (10⁶ rows: −21 ms)
        qdb[:, 0] = -0.5 * (tx * qx + ty * qy + tz * qz)
        qdb[:, 1] = 0.5 * (qw * tx + ty * qz - tz * qy)
        qdb[:, 2] = 0.5 * (qw * ty + tz * qx - tx * qz)
        qdb[:, 3] = 0.5 * (qw * tz + tx * qy - ty * qx)
        qd[sl] = qdb
    return q.reshape(*shape, 4), qd.reshape(*shape, 4)


def _half_t_q_tensor() -> np.ndarray:
    """(12, 4): row 4j + k is ½ (0, e_j) e_k, so that ``vec(t ⊗ q) @ it = ½ (0, t) q``."""
    E = np.eye(4)
    return np.stack([0.5 * hamilton(E[1 + j], E[k]) for j in range(3) for k in range(4)])


_HALF_T_Q = _half_t_q_tensor()


def dual_part(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """q' = ½ (0, t) q of rows q (M, 4) and t (M, 3), as one product with the fixed bilinear tensor (the form
    :func:`dq_from_rt` uses for small stacks, and the data doctor for its pose dual quaternions)."""
    return (t[:, :, None] * q[:, None, :]).reshape(len(q), 12) @ _HALF_T_Q


def t_from_dq(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """The translation of a dual quaternion, ``t = vec(2 q' q*) / |q|²`` (exact for unit q), without R."""
    q = np.asarray(q, dtype=float)
    n2 = np.sum(q * q, axis=-1, keepdims=True)
    return 2.0 * hamilton(qd, qconj(q))[..., 1:] / n2


def rt_from_dq(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of a dual quaternion; ``t`` as :func:`t_from_dq`."""
    q = np.asarray(q, dtype=float)
    return matrix_from_quat(q), t_from_dq(q, qd)


def project_so3(M: np.ndarray) -> np.ndarray:
    """Nearest rotation (Frobenius) to each 3×3 matrix: ``U diag(1, 1, sign det(U Vᵀ)) Vᵀ`` (docs/mathematics.md §2.3).

    The det fix matters: the polar factor alone can return a reflection.
    """
    M = np.asarray(M, dtype=float)
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    D = np.ones(M.shape[:-2] + (3,))
    D[..., 2] = d
    return (U * D[..., None, :]) @ Vt


def _scipy_orthogonalises() -> bool:
    """Whether this scipy's ``Rotation.from_matrix`` returns the nearest rotation of a matrix that is not one
    (scipy ≥ 1.17 orthogonalises first; older ones apply Markley's method to the raw matrix): a feature test."""
    M = np.array([[1.0, 0.02, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    return bool(np.abs(Rotation.from_matrix(M).as_matrix() - project_so3(M)).max() < 1e-12)


_SCIPY_ORTHOGONALISES = _scipy_orthogonalises()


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
    Rt = T[..., :3, :3].swapaxes(-1, -2)
    out = np.empty(T.shape[:-2] + (4, 4))
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, :] = _LAST_ROW
    return out


_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Rotation angle in radians, in [0, π], of rotation matrices (..., 3, 3)."""
    q = quat_from_matrix(R)
    return 2.0 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), np.abs(q[..., 0]))


def geodesic_deg(R1: np.ndarray, R2: np.ndarray) -> np.ndarray:
    """Geodesic distance in degrees between rotations: the angle of ``R1ᵀ R2``."""
    return np.degrees(rotation_angle(np.swapaxes(R1, -1, -2) @ R2))
