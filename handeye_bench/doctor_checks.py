"""The vectorised statistics behind the data doctor (:mod:`handeye_bench.doctor`).

Everything here works on the absolute poses' unit dual quaternions ``q + ε q'`` (scalar first; ``q' = ½ (0, t) q``)
and on every pair of samples (i, j) at once.

Pairs: every pair of samples in short sessions, and for long ones each sample with its :data:`PARTNERS`
nearest in recording order (:func:`partners`), so that the cost grows linearly. Every value of a pair is
computed once (:func:`unordered_partners`) and laid out by sample only where a per-sample statistic needs it;
all of them come from Gram matrices of the poses' dual quaternions (:func:`pair_values`), not from a product
per pair.

*Screw-congruence invariants.* For any X, ``A = X B X⁻¹`` has the rotation angle θ and the pitch d (translation
along the rotation axis) of B. The relative motion of two poses T_i, T_j has the same (θ, d) whichever way it is
formed (``T_j T_i⁻¹``, ``T_j⁻¹ T_i`` or their inverses: conjugates and inverses share them), so the invariants of
a pair are those of the unit dual quaternion ``Q_j Q_i*``, whose scalar part is
``⟨q_j, q_i⟩ + ε (⟨q'_j, q_i⟩ + ⟨q_j, q'_i⟩) = cos(θ/2) − ε (d/2) sin(θ/2)``: three dot products per pair give
θ and d. They do not depend on the setup nor on inverted poses (which they therefore cannot
detect), and d scales with the length unit.

*Chain fit.* Setup and inverted poses change which product a motion is: the data follow
``F(hand) X G(eye) = const`` with F, G the identity or the inverse. Of the four chains only two can be told apart
by any data: ``hand X eye = C`` also reads ``hand⁻¹ C eye⁻¹ = X`` (both sides inverted), and ``hand⁻¹ X eye = C``
(eye-to-hand, or eye-in-hand with the hand poses inverted) also reads ``hand C eye⁻¹ = X`` (eye-in-hand with the
eye poses inverted). Only the consistency of the rotation axes across motions tells the two chains apart: under
the right one, the vector parts of the motion quaternions satisfy ``v_A = R_X v_B`` for one rotation R_X,
fitted here by Kabsch (one 3×3 SVD per chain) and judged by the median residual over the pairs.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.linalg.lapack import dgesdd

from handeye_bench.formulations.geometry import (
    VALID_ROTATION_TOL,
    dq_from_rt,
    dual_part,
    hamilton,
    qconj,
    rotation_error,
)

#: The two chains: 0 = ``hand X eye = const`` (eye-in-hand), 1 = ``hand⁻¹ X eye = const`` (eye-to-hand).
CHAINS = ("eye-in-hand", "eye-to-hand")
#: Pairs whose rotation angle is below this (rad) carry no usable pitch (the axis is noise).
MIN_PITCH_ANGLE = 0.1


def pose_dq(T: np.ndarray, valid: bool = False) -> np.ndarray:
    """(q, q') of (P, 4, 4) poses side by side (P, 8): q scalar first with w ≥ 0, q' = ½ (0, t) q.

    Rotations orthonormal to :data:`~handeye_bench.formulations.geometry.VALID_ROTATION_TOL` (``valid``: the
    caller measured it; else it is measured here, as ``quat_from_matrix`` does) take :func:`pose_dq_stacked`;
    any other goes through scipy's orthogonalising path (``dq_from_rt``)."""
    R = T[:, :3, :3]
    if valid or rotation_error(R) <= VALID_ROTATION_TOL:
        return pose_dq_stacked(T)
    return np.concatenate(dq_from_rt(R, T[:, :3, 3]), axis=1)


def pose_dq_stacked(T: np.ndarray) -> np.ndarray:
    """(q, q') of (P, 4, 4) poses whose rotations are known to be orthonormal to 1e-9, side by side (P, 8):
    q scalar first with w ≥ 0, q' = ½ (0, t) q.

    q is Shepperd's formula as scipy's ``Rotation.from_matrix`` evaluates it for matrices it may take as valid
    (``assume_valid``): of the four expressions of 4 q_k q (k = w, x, y, z), each linear in R, the one whose
    |q_k| is largest (judged by the diagonal and the trace), normalised. The four are one matmul here, which
    spares the Rotation object of a few dozen poses (the same quaternions to the last few bits)."""
    n = len(T)
    flat = T[:, :3, :3].reshape(n, 9)
    A = flat @ _SHEPPERD + _SHEPPERD_CONST  # (n, 20): the decision (m00, m11, m22, trace), then the four cases
    k = np.argmax(A[:, :4], axis=1)
    q = A[:, 4:].reshape(n, 4, 4)[np.arange(n), k]
    # normalised, with w ≥ 0 (−|q| as the divisor where w < 0: the same floats as dividing, then negating)
    q /= (np.sqrt(np.add.reduce(q * q, axis=1)) * np.where(q[:, 0] < 0.0, -1.0, 1.0))[:, None]
    return with_dual(q, T[:, :3, 3])


def with_dual(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(q, q') side by side (P, 8) of rotation quaternions q (P, 4) and translations t (P, 3): q' = ½ (0, t) q as
    :func:`~handeye_bench.formulations.geometry.dual_part` (as dq_from_rt forms it)."""
    return np.concatenate([q, dual_part(q, t)], axis=1)


def _shepperd_tensor() -> tuple[np.ndarray, np.ndarray]:
    """(9, 20) and (20,): ``vec(R) @ L + c`` holds (m00, m11, m22, m00 + m11 + m22) and, for the largest of them
    being m00, m11, m22 or the trace in turn, the unnormalised (w, x, y, z)."""
    L, c = np.zeros((3, 3, 20)), np.zeros(20)
    for a in range(3):
        L[a, a, a] = L[a, a, 3] = 1.0
    def put(col, terms, const=0.0):  # noqa: E306
        for sign, (r, k) in terms:
            L[r, k, col] += sign
        c[col] = const
    # the largest diagonal entry m_aa (a = 0, 1, 2): with b, e the next two axes, 4 q_a q = (m_eb − m_be,
    # 1 + m_aa − m_bb − m_ee at a, m_ba + m_ab at b, m_ea + m_ae at e) in (w, x, y, z) order
    for a in range(3):
        b, e = (a + 1) % 3, (a + 2) % 3
        base = 4 + 4 * a
        put(base, [(1, (e, b)), (-1, (b, e))])
        put(base + 1 + a, [(1, (a, a)), (-1, (b, b)), (-1, (e, e))], 1.0)
        put(base + 1 + b, [(1, (b, a)), (1, (a, b))])
        put(base + 1 + e, [(1, (e, a)), (1, (a, e))])
    # the trace: 4 q_w q = (1 + tr, m21 − m12, m02 − m20, m10 − m01)
    put(16, [(1, (0, 0)), (1, (1, 1)), (1, (2, 2))], 1.0)
    put(17, [(1, (2, 1)), (-1, (1, 2))])
    put(18, [(1, (0, 2)), (-1, (2, 0))])
    put(19, [(1, (1, 0)), (-1, (0, 1))])
    return L.reshape(9, 20), c


_SHEPPERD, _SHEPPERD_CONST = _shepperd_tensor()


@lru_cache(maxsize=64)
def pairs_of_both(P: int) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of :func:`unordered_partners` (P) of the hand (rows 0..P−1) and of the eye (rows P..2P−1) of a
    stack [hand; eye] (one :func:`pair_values` call serves both sides; cached: shared by every call, read-only)."""
    iu, ju, _ = unordered_partners(P)
    i, j = np.concatenate([iu, iu + P]), np.concatenate([ju, ju + P])
    i.flags.writeable = j.flags.writeable = False
    return i, j


@lru_cache(maxsize=64)
def unordered_partners(P: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs of :func:`partners` (P) once each: (i, j) with i < j, (M,) each, and ``full`` (P·W,), the index
    of each pair of the :func:`partners` layout among them (``v[full]`` lays per-pair values out by sample).

    :func:`partners` holds every pair twice, as (i, j) and (j, i) (all pairs, or offsets ±1..±W/2 with
    P > W + 1, whose sums cannot wrap round to 0), and a pair's invariants and chain residual do not depend on
    its order (a relative motion and its inverse share θ, d and, up to sign, the axis). So a median over the
    pairs of that layout (a multiset in which every value is doubled) equals the median over these: of 2M
    doubled values sorted, entries M and M + 1 are the middle entries of the M values (M odd: both the middle
    one; M even: the two middle ones) — the same floats, so the same result."""
    i, j = partners(P)
    key = np.minimum(i, j) * P + np.maximum(i, j)
    keys, full, counts = np.unique(key, return_inverse=True, return_counts=True)
    if not (counts == 2).all():  # (partners() is symmetric by construction; the medians above rest on it)
        raise AssertionError(f"partners({P}) does not hold every pair twice")
    iu, ju = keys // P, keys % P
    for a in (iu, ju, full):
        a.flags.writeable = False  # (cached: shared by every call)
    return iu, ju, full


#: Each sample is compared with this many others (all of them in sessions of up to PARTNERS + 1 samples): the
#: nearest in recording order, so that the cost grows linearly with the number of samples.
PARTNERS = 16


def median(x: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """np.median along ``axis`` by one sort (no NaN expected): the same value, without np.median's Python-level
    overhead (~20 µs a call, and the doctor makes ~30 calls on a few hundred values)."""
    x = x.copy()
    x.sort(axis=axis)
    if axis not in (-1, x.ndim - 1):
        x = np.moveaxis(x, axis, -1)
    n = x.shape[-1]
    m = 0.5 * (x[..., (n - 1) // 2] + x[..., n // 2])
    return float(m) if m.ndim == 0 else m


def nan_median_rows(rows: np.ndarray) -> np.ndarray:
    """Median of each row of (P, W), NaN ignored (NaN for a row of NaN): one sort, NaN sorting last."""
    x = np.sort(rows, axis=1)
    n = np.isfinite(x).sum(axis=1)
    lo = np.take_along_axis(x, np.maximum((n - 1) // 2, 0)[:, None], axis=1)[:, 0]
    hi = np.take_along_axis(x, np.minimum(n // 2, x.shape[1] - 1)[:, None], axis=1)[:, 0]
    return np.where(n > 0, 0.5 * (lo + hi), np.nan)


@lru_cache(maxsize=64)
def partners(P: int, width: int = PARTNERS) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (i, j) the doctor compares, as two (P·W,) index arrays, row k holding sample k's W partners
    (``i.reshape(P, W)`` is k on row k): every other sample when P ≤ width + 1, else the width/2 samples before
    and after k (cyclically)."""
    W = min(P - 1, width)
    if W == P - 1:
        off = np.arange(1, P)
    else:
        off = np.concatenate([np.arange(1, W // 2 + 1), -np.arange(1, W - W // 2 + 1)])
    i = np.repeat(np.arange(P), len(off))
    j = ((i.reshape(P, -1) + off[None, :]) % P).ravel()
    i.flags.writeable = j.flags.writeable = False  # (cached: shared by every call)
    return i, j


def reorder(q: np.ndarray, shift: int) -> np.ndarray:
    """Quaternions read with their components rotated: ``shift=1`` turns (x, y, z, w) read as (w, x, y, z) back
    into (w, x, y, z) (a CSV written scalar last); ``shift=-1`` undoes (w, x, y, z) read as (x, y, z, w)."""
    r = np.roll(q, shift, axis=1)
    return r * np.where(r[:, :1] < 0.0, -1.0, 1.0)


def _product_tensor() -> np.ndarray:
    """(16, 8): row 4a + c maps e_a ⊗ e_c to (e_a e_c*, e_a* e_c), so that ``vec(q_j ⊗ q_i) @ it`` gives both
    ``q_j q_i*`` and ``q_j* q_i`` (one matmul for every pair)."""
    E = np.eye(4)
    return np.stack([np.concatenate([hamilton(E[a], qconj(E[c])), hamilton(qconj(E[a]), E[c])])
                     for a in range(4) for c in range(4)])


_PRODUCTS = _product_tensor()


def kabsch(M: np.ndarray) -> np.ndarray:
    """The rotations R maximising tr(Rᵀ M) of a stack (c, 3, 3): U diag(1, 1, ±1) Vᵀ (formulations'
    project_so3, for the doctor's two 3×3 fits: LAPACK's gesdd per matrix through scipy.linalg.lapack, which
    costs half of np.linalg.svd's call on a stack this small; the sign from det R = ±1 in Python floats)."""
    R = np.empty(M.shape)
    for k, m in enumerate(M):
        U, _, Vt, info = dgesdd(m)
        if info != 0:  # (no convergence: np.linalg.svd raises its LinAlgError)
            U, _, Vt = np.linalg.svd(m)
        np.matmul(U, Vt, out=R[k])
        if _det3(R[k].tolist()) < 0.0:
            U[:, 2] *= -1.0
            np.matmul(U, Vt, out=R[k])
    return R


def _det3(r: list[list[float]]) -> float:
    """det of a 3×3 matrix given as rows (for an orthogonal one, ±1 to rounding: its sign is unambiguous)."""
    (a, b, c), (d, e, f), (g, h, i) = r
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def pair_values(x: np.ndarray, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Everything the doctor needs of the pairs (i, j) of poses ``x`` = (q, q') side by side (P, 8) (the one place
    the pairs' values are computed): (θ, d, V) with θ (n,) the rotation angle (rad, in [0, π]) and d (n,) the pitch
    (length unit; NaN where θ < :data:`MIN_PITCH_ANGLE`) of each pair's relative motion, and V (7, n) =
    (w, right, left) component by component: w the scalar part of ``q_j q_i*``, made ≥ 0; left its vector part
    (the motion ``T_j T_i⁻¹``, axis in the frame the poses are expressed in) and right that of ``q_j* q_i``
    (``T_j⁻¹ T_i``, axis in the poses' own frame), with the same sign (both products share the scalar part).

    Each of these, and the dual part ⟨q'_i, q_j⟩ + ⟨q_i, q'_j⟩ that gives d, is a bilinear form x_jᵀ B_k x_i of
    the two poses, so all of them for every two poses are the Gram matrices X B_k Xᵀ (two small matmuls over the
    P poses, not a product per pair), read at (j, i)."""
    P = len(x)
    G = (x @ _PAIR_FORMS).reshape(P, 8, 8).transpose(1, 0, 2) @ x.T  # G[k, p, r] = x_pᵀ B_k x_r
    out = G[:, j, i]
    out *= np.where(out[0] < 0.0, -1.0, 1.0)  # the sign of Q_j Q_i* that gives cos(θ/2) ≥ 0 (and d its sign)
    c = np.minimum(out[0], 1.0)
    theta = 2.0 * np.arccos(c)
    # d = −2 ⟨..⟩ / sin(θ/2) where θ carries a pitch (there sin(θ/2) > 0: no division by zero), NaN elsewhere
    d = np.empty(len(i))
    d.fill(np.nan)
    np.divide(-2.0 * out[7], np.sqrt(1.0 - c * c), out=d, where=theta >= MIN_PITCH_ANGLE)
    return theta, d, out[:7]


def _pair_forms() -> np.ndarray:
    """(8, 64): the bilinear forms B_k (8 × 8, k = 0..7) giving ⟨q_j, q_i⟩, vec(q_j* q_i), vec(q_j q_i*) and
    ⟨q'_i, q_j⟩ + ⟨q_i, q'_j⟩ of x_j = (q_j, q'_j), x_i = (q_i, q'_i), laid out so that
    ``(X @ it).reshape(P, 8, 8)[p, k] @ x_r`` is x_pᵀ B_k x_r."""
    B = np.zeros((8, 8, 8))  # B[a, c, k]: the coefficient of x_j[a] x_i[c] in form k
    for a in range(4):
        for c in range(4):
            row = _PRODUCTS[4 * a + c]  # (scalar, vec(q_j q_i*), scalar, vec(q_j* q_i))
            B[a, c, 0], B[a, c, 1:4], B[a, c, 4:7] = row[0], row[5:8], row[1:4]
        B[a, 4 + a, 7] = B[4 + a, a, 7] = 1.0
    return np.ascontiguousarray(B.transpose(0, 2, 1).reshape(8, 64))  # [a, 8k + c]


_PAIR_FORMS = _pair_forms()


def vectors_by_chain(V: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(v_B (2, 3, m) per chain, w_hand (m,), v_A (3, m), w_eye (m,)) of the hand pairs (columns :m) and the
    eye pairs (columns m:) of :func:`pair_values`' V, as views: eye-in-hand compares v_A = vec(eye_j eye_i⁻¹)
    with v_B = vec(hand_j⁻¹ hand_i) (right), eye-to-hand with vec(hand_j hand_i⁻¹) (left)."""
    return V[1:7, :m].reshape(2, 3, m), V[0, :m], V[4:7, m:], V[0, m:]


def fit_chains(vB: np.ndarray, w_hand: np.ndarray, eye_left: np.ndarray, w_eye: np.ndarray,
               weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Kabsch fits of R_X under each of the two :data:`CHAINS`, from the pairs' relative vector parts and scalar
    parts (:func:`pair_values`' V), component by component as :func:`vectors_by_chain` gives them: ``vB``
    (2, 3, n) the hand's per chain, ``eye_left`` (3, n).

    Returns (score (2,), residuals (2, n)): ``residuals[c, k] = |v_A − R_c v_B|`` of pair k (units of a
    quaternion's vector part, sin(θ/2), of the nearer sign); ``score`` its median over the pairs of nonzero weight,
    after one refit on the pairs within 3× the first median when some pair is beyond 6× (so that a few bad
    samples do not steer R_c)."""
    # eye-in-hand: A = eye_j eye_i⁻¹ (left), B = hand_j⁻¹ hand_i (right); eye-to-hand: B = hand_j hand_i⁻¹
    use = None if weights is None else weights > 0
    # Near θ = π (scalar part near 0) noise may flip the sign of either vector part: those pairs stay out of
    # the fit, and every residual is that of the nearer sign
    fit = np.minimum(w_eye, w_hand) > NEAR_PI_W  # (both above it)
    if use is not None:
        fit &= use
    vBt = vB.transpose(0, 2, 1)
    R = kabsch((eye_left * fit) @ vBt)  # Σ_k v_A v_Bᵀ as one matmul per chain
    res = _signless_residuals(eye_left, vB, R)
    med, top = _median_and_max(res if use is None else res[:, use])
    # refit without the gross outliers (pairs of a mis-paired sample: 10–100× the median) when there are any;
    # noise alone rarely puts a pair beyond 6× the median, and dropping pairs of ordinary noise would not move R
    if any(t > 6.0 * m + 1e-12 for t, m in zip(top, med, strict=True)):
        med = np.array(med)
        keep = (res <= 3.0 * med[:, None] + 1e-12) & fit[None, :]
        R = kabsch((eye_left[None] * keep[:, None, :]) @ vBt)
        res = _signless_residuals(eye_left, vB, R)
        med, _ = _median_and_max(res if use is None else res[:, use])
    return np.array(med), res


def _median_and_max(x: np.ndarray) -> tuple[list[float], list[float]]:
    """The median and the maximum of each row of (c, n) (no NaN), as Python floats, from one sort (the median
    as :func:`median` forms it: Python floats are IEEE doubles, so ½ (a + b) is the same float)."""
    x = x.copy()
    x.sort(axis=1)
    n = x.shape[1]
    rows = x[:, [(n - 1) // 2, n // 2, n - 1]].tolist()
    return [0.5 * (lo + hi) for lo, hi, _ in rows], [top for _, _, top in rows]


#: Pairs whose relative rotation's quaternion has a scalar part below this (θ > 163°) stay out of the Kabsch sums.
NEAR_PI_W = 0.15


def _signless_residuals(vA: np.ndarray, vB: np.ndarray, R: np.ndarray) -> np.ndarray:
    """min(|v_A − R v_B|, |v_A + R v_B|) per chain and pair (c, n), of v_A (3, n) and v_B (c, 3, n)."""
    # v_A ∓ R v_B for both signs at once (v_A − (−R v_B) is the float v_A + R v_B), then np.linalg.norm's own
    # arithmetic (the square root of the sum of squares; the root of the smaller sum is the smaller root)
    d = vA - _SIGNS * (R @ vB)  # (sign, chain, component, pair)
    return np.sqrt(np.minimum.reduce(np.add.reduce(d * d, axis=2), axis=0))


_SIGNS = np.array([1.0, -1.0])[:, None, None, None]


def pitch_ratio(d_eye: np.ndarray, d_hand: np.ndarray) -> float:
    """The scale s of ``d_eye ≈ s · d_hand``: the median of d_eye / d_hand over the pairs whose |d_hand| is at least
    its median (the better-conditioned half; robust to a few bad pairs), or NaN when no pair has a pitch on both
    sides."""
    ok = np.isfinite(d_eye) & np.isfinite(d_hand)
    return finite_pitch_ratio(d_eye[ok], d_hand[ok])


def finite_pitch_ratio(d_eye: np.ndarray, d_hand: np.ndarray, abs_hand: np.ndarray | None = None,
                       abs_hand_median: float | None = None) -> float:
    """:func:`pitch_ratio` of pitches that are all finite already (the caller filtered them); ``abs_hand`` and
    ``abs_hand_median``: |d_hand| and its median when the caller has them."""
    if len(d_eye) < 3:
        return float("nan")
    if abs_hand is None:
        abs_hand = np.abs(d_hand)
        abs_hand_median = median(abs_hand)
    big = abs_hand >= abs_hand_median
    b = d_hand[big]
    if not np.count_nonzero(b):
        return float("nan")
    return float(median(d_eye[big] / b))


def unit_axes_gram(R: np.ndarray) -> np.ndarray:
    """``Σ (I − R_k)ᵀ (I − R_k)`` (3, 3): the normal matrix of the translation of X (its eigenvalues give κ_t)."""
    M = np.eye(3) - R
    return np.einsum("nki,nkj->ij", M, M)


def best_next_axis(G: np.ndarray, angle: float = np.pi / 2, n: int = 200) -> tuple[np.ndarray, float]:
    """The rotation axis u (unit, in the frame of G) whose motion by ``angle`` most raises
    κ_t = √(λ_min / λ_max) of ``G + 2 (1 − cos angle) (I − u uᵀ)``, over a Fibonacci half-sphere of n axes
    (an axis and its opposite add the same), and the κ_t it gives."""
    k = np.arange(n) + 0.5
    z = k / n  # z ∈ (0, 1): a half-sphere
    phi = np.pi * (1.0 + 5.0 ** 0.5) * k
    r = np.sqrt(1.0 - z * z)
    U = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    G2 = G[None] + 2.0 * (1.0 - np.cos(angle)) * (np.eye(3)[None] - U[:, :, None] * U[:, None, :])
    lam = np.clip(np.linalg.eigvalsh(G2), 0.0, None)
    kap = np.sqrt(lam[:, 0] / np.where(lam[:, 2] > 0, lam[:, 2], 1.0))
    best = int(np.argmax(kap))
    return U[best], float(kap[best])
