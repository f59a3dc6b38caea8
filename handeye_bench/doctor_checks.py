"""The vectorised statistics behind the data doctor (:mod:`handeye_bench.doctor`).

Everything here works on the absolute poses' unit dual quaternions ``q + ε q'`` (scalar first; ``q' = ½ (0, t) q``)
and on every pair of samples (i, j) at once.

Pairs: every pair of samples in short sessions, and for long ones each sample with its :data:`PARTNERS`
nearest in recording order (:func:`partners`), so that the cost grows linearly.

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

from handeye_bench.formulations.geometry import dq_from_rt, hamilton, qconj

#: The two chains: 0 = ``hand X eye = const`` (eye-in-hand), 1 = ``hand⁻¹ X eye = const`` (eye-to-hand).
CHAINS = ("eye-in-hand", "eye-to-hand")
#: Pairs whose rotation angle is below this (rad) carry no usable pitch (the axis is noise).
MIN_PITCH_ANGLE = 0.1


def pose_dq(T: np.ndarray, valid: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(q, q') of (P, 4, 4) poses: (P, 4) each, scalar first, w ≥ 0; ``valid``: every rotation is known to be
    orthonormal to 1e-9 (see :func:`~handeye_bench.formulations.geometry.quat_from_matrix`)."""
    return dq_from_rt(T[:, :3, :3], T[:, :3, 3], valid)


def both_sides(i: np.ndarray, j: np.ndarray, P: int) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (i, j) of the hand (rows 0..P−1) and of the eye (rows P..2P−1) of a stack [hand; eye]: one call
    of the pair functions below serves both sides."""
    return np.concatenate([i, i + P]), np.concatenate([j, j + P])


@lru_cache(maxsize=64)
def pairs_of_both(P: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`both_sides` of :func:`partners` (P) (cached: shared by every call, read-only)."""
    i, j = both_sides(*partners(P), P)
    i.flags.writeable = j.flags.writeable = False
    return i, j


#: Each sample is compared with this many others (all of them in sessions of up to PARTNERS + 1 samples): the
#: nearest in recording order, so that the cost grows linearly with the number of samples.
PARTNERS = 16


def median(x: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """np.median along ``axis`` by one sort (no NaN expected): the same value, without np.median's Python-level
    overhead (~20 µs a call, and the doctor makes ~30 calls on a few hundred values)."""
    x = np.sort(x, axis=axis)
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


def pair_invariants(q: np.ndarray, qd: np.ndarray, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(θ, d) of the relative motion of each pair (i, j): rotation angle (rad, in [0, π]) and pitch (length unit);
    d is NaN where θ < :data:`MIN_PITCH_ANGLE`."""
    c = np.einsum("ni,ni->n", q[i], q[j])
    cd = np.einsum("ni,ni->n", qd[i], q[j]) + np.einsum("ni,ni->n", q[i], qd[j])
    s = np.where(c < 0.0, -1.0, 1.0)  # the sign of Q_j Q_i* that gives cos(θ/2) ≥ 0
    c = np.minimum(np.abs(c), 1.0)
    theta = 2.0 * np.arccos(c)
    sin_half = np.sqrt(1.0 - c * c)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(theta >= MIN_PITCH_ANGLE, -2.0 * cd * s / sin_half, np.nan)
    return theta, d


def angles(q: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """θ of each pair (i, j) from the rotation quaternions alone (the cheap half of :func:`pair_invariants`)."""
    return 2.0 * np.arccos(np.minimum(np.abs(np.einsum("ni,ni->n", q[i], q[j])), 1.0))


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


def relative_vectors(q: np.ndarray, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vector parts (n, 3), scalar part made ≥ 0, of ``q_j q_i*`` (the motion ``T_j T_i⁻¹``, axis in the frame
    the poses are expressed in) and of ``q_j* q_i`` (``T_j⁻¹ T_i``, axis in the poses' own frame), and that
    scalar part (n,) (both products share it, so one sign serves both)."""
    n = len(i)
    out = (q[j][:, :, None] * q[i][:, None, :]).reshape(n, 16) @ _PRODUCTS
    out *= np.where(out[:, :1] < 0.0, -1.0, 1.0)
    return out[:, 1:4], out[:, 5:8], out[:, 0]


def kabsch(M: np.ndarray) -> np.ndarray:
    """The rotations R maximising tr(Rᵀ M) of a stack (c, 3, 3): U diag(1, 1, ±1) Vᵀ (formulations'
    project_so3, in fewer array calls for the doctor's two 3×3 fits)."""
    U, _, Vt = np.linalg.svd(M)
    R = U @ Vt
    neg = np.linalg.det(R) < 0.0
    if neg.any():
        U[neg, :, 2] *= -1.0
        R = U @ Vt
    return R


def pair_values(q: np.ndarray, qd: np.ndarray, i: np.ndarray, j: np.ndarray):
    """Everything the doctor needs of the pairs (i, j), in one pass: (θ, d, left, right, w) as in
    :func:`pair_invariants` and :func:`relative_vectors` (the scalar part of ``q_j q_i*`` is ⟨q_j, q_i⟩ = cos(θ/2)
    up to sign, so the angles come with the products)."""
    n = len(i)
    qi, qj = q[i], q[j]
    out = (qj[:, :, None] * qi[:, None, :]).reshape(n, 16) @ _PRODUCTS
    s = np.where(out[:, 0] < 0.0, -1.0, 1.0)
    out *= s[:, None]
    cd = np.einsum("ni,ni->n", qd[i], qj) + np.einsum("ni,ni->n", qi, qd[j])
    c = np.minimum(out[:, 0], 1.0)
    theta = 2.0 * np.arccos(c)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(theta >= MIN_PITCH_ANGLE, -2.0 * cd * s / np.sqrt(1.0 - c * c), np.nan)
    return theta, d, out[:, 1:4], out[:, 5:8], out[:, 0]


def chain_fits(q_hand: np.ndarray, q_eye: np.ndarray, i: np.ndarray, j: np.ndarray,
               weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Kabsch fits of R_X under each of the two :data:`CHAINS` over the pairs (i, j) (see :func:`fit_chains`)."""
    n = len(i)
    left, right, w = relative_vectors(np.concatenate([q_hand, q_eye]), *both_sides(i, j, len(q_hand)))
    return fit_chains(left[:n], right[:n], w[:n], left[n:], w[n:], weights)


def fit_chains(hand_left: np.ndarray, hand_right: np.ndarray, w_hand: np.ndarray, eye_left: np.ndarray,
               w_eye: np.ndarray, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Kabsch fits of R_X under each of the two :data:`CHAINS`, from the pairs' relative vector parts and scalar
    parts (:func:`relative_vectors`).

    Returns (score (2,), residuals (2, n)): ``residuals[c, k] = |v_A − R_c v_B|`` of pair k (units of a
    quaternion's vector part, sin(θ/2), of the nearer sign); ``score`` its median over the pairs of nonzero weight,
    after one refit on the pairs within 3× the first median when some pair is beyond 6× (so that a few bad
    samples do not steer R_c)."""
    # eye-in-hand: A = eye_j eye_i⁻¹ (left), B = hand_j⁻¹ hand_i (right); eye-to-hand: B = hand_j hand_i⁻¹
    vB = np.stack([hand_right, hand_left])
    use = None if weights is None else weights > 0
    # Near θ = π (scalar part near 0) noise may flip the sign of either vector part: those pairs stay out of
    # the fit, and every residual is that of the nearer sign
    fit = (w_eye > NEAR_PI_W) & (w_hand > NEAR_PI_W)
    if use is not None:
        fit &= use
    R = kabsch((eye_left.T[None] * fit[None, None, :]) @ vB)  # Σ_k v_A v_Bᵀ as one matmul per chain
    res = _signless_residuals(eye_left, vB, R)
    med = median(res if use is None else res[:, use], axis=1)
    # refit without the gross outliers (pairs of a mis-paired sample: 10–100× the median) when there are any;
    # noise alone rarely puts a pair beyond 6× the median, and dropping pairs of ordinary noise would not move R
    if np.any((res if use is None else res[:, use]) > 6.0 * med[:, None] + 1e-12):
        keep = (res <= 3.0 * med[:, None] + 1e-12) & fit[None, :]
        R = kabsch((eye_left.T[None] * keep[:, None, :]) @ vB)
        res = _signless_residuals(eye_left, vB, R)
        med = median(res if use is None else res[:, use], axis=1)
    return med, res


#: Pairs whose relative rotation's quaternion has a scalar part below this (θ > 163°) stay out of the Kabsch sums.
NEAR_PI_W = 0.15


def _signless_residuals(vA: np.ndarray, vB: np.ndarray, R: np.ndarray) -> np.ndarray:
    """min(|v_A − R v_B|, |v_A + R v_B|) per chain and pair (c, n)."""
    RvB = vB @ R.transpose(0, 2, 1)
    return np.minimum(np.linalg.norm(vA[None] - RvB, axis=2), np.linalg.norm(vA[None] + RvB, axis=2))


def pitch_ratio(d_eye: np.ndarray, d_hand: np.ndarray) -> float:
    """The scale s of ``d_eye ≈ s · d_hand``: the median of d_eye / d_hand over the pairs whose |d_hand| is at least
    its median (the better-conditioned half; robust to a few bad pairs), or NaN when no pair has a pitch on both
    sides."""
    ok = np.isfinite(d_eye) & np.isfinite(d_hand)
    return finite_pitch_ratio(d_eye[ok], d_hand[ok])


def finite_pitch_ratio(d_eye: np.ndarray, d_hand: np.ndarray) -> float:
    """:func:`pitch_ratio` of pitches that are all finite already (the caller filtered them)."""
    if len(d_eye) < 3:
        return float("nan")
    big = np.abs(d_hand)
    big = big >= median(big)
    b = d_hand[big]
    if not np.any(b):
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
