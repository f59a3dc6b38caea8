"""Relative motions (A_i, B_i) with A_i X = X B_i, built from absolute poses (docs/mathematics.md §1.1, §3.2, §9).

Frames: ``hand`` poses are the end-effector in the robot base (OpenCV gripper2base), ``eye`` poses are the
target in the camera (OpenCV target2cam). With ``A^abs = eye`` and ``B^abs = hand`` (eye-in-hand), or
``B^abs = hand⁻¹`` (eye-to-hand, where the robot base plays the end-effector's role),

    A_k = A^abs_j (A^abs_i)⁻¹,    B_k = (B^abs_j)⁻¹ B^abs_i,    A_k X = X B_k,

and X = C_T_E maps end-effector (eye-to-hand: base) coordinates to camera coordinates. The user-facing
answer is X⁻¹ (OpenCV's cam2gripper, or for eye-to-hand the camera pose in the base).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Literal

import numpy as np

from .errors import DegenerateMotionError, HandEyeError, warn_user
from .geometry import dq_from_rt, invert_transform, make_transform, project_so3, rotation_angle

Setup = Literal["eye-in-hand", "eye-to-hand"]
Pairs = Literal["consecutive", "all"]

#: κ_t below this refuses the data (docs/mathematics.md §9 [choice]); below WARN_KAPPA it warns.
DEFAULT_MIN_KAPPA = 0.05
WARN_KAPPA = 0.1
#: Motions whose rotation angle exceeds π − NEAR_PI_MARGIN get the robust sign rule and a warning.
NEAR_PI_MARGIN = 0.1
_EYE3 = np.eye(3)


@dataclass(frozen=True, eq=False)
class Motions:
    """N relative motions. ``RA, RB`` are (N, 3, 3), ``tA, tB`` (N, 3) in the data's length unit.

    ``pairs`` (N, 2) holds the pose indices (i, j) each motion was built from (−1 when synthetic).
    Dual quaternions are computed once, on first use, with consistent (a, b) sign pairing.
    """

    RA: np.ndarray
    tA: np.ndarray
    RB: np.ndarray
    tB: np.ndarray
    pairs: np.ndarray | None = None
    notes: tuple[str, ...] = field(default=())
    #: Absolute poses (A^abs, B^abs), each (P, 4, 4), when the motions were built from poses; see
    #: :func:`absolute_poses` for motions that were not.
    poses: tuple[np.ndarray, np.ndarray] | None = None
    def __post_init__(self) -> None:
        n = len(self.RA)
        arrays = (("RA", self.RA, (n, 3, 3)), ("tA", self.tA, (n, 3)), ("RB", self.RB, (n, 3, 3)),
                  ("tB", self.tB, (n, 3)))
        for name, arr, shape in arrays:
            if np.shape(arr) != shape:
                raise HandEyeError(f"motion array {name} has shape {np.shape(arr)}, expected {shape}")
        for name, arr, _ in arrays:
            if not np.isfinite(np.asarray(arr, dtype=float)).all():
                raise HandEyeError(f"motion array {name} contains NaN or Inf")

    @classmethod
    def _built(cls, RA: np.ndarray, tA: np.ndarray, RB: np.ndarray, tB: np.ndarray, pairs: np.ndarray | None,
               poses: tuple[np.ndarray, np.ndarray] | None) -> Motions:
        """Motions over arrays this module has just built and checked (float, the shapes of the fields, finite):
        the constructor without ``__post_init__``'s checks, which would test the same arrays again."""
        self = object.__new__(cls)
        for name, value in (("RA", RA), ("tA", tA), ("RB", RB), ("tB", tB), ("pairs", pairs), ("notes", ()),
                            ("poses", poses)):
            object.__setattr__(self, name, value)
        return self

    @property
    def n(self) -> int:
        return len(self.RA)

    @classmethod
    def from_transforms(cls, A: np.ndarray, B: np.ndarray, pairs: np.ndarray | None = None) -> Motions:
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        return cls(A[:, :3, :3], A[:, :3, 3], B[:, :3, :3], B[:, :3, 3], pairs)

    @property
    def A(self) -> np.ndarray:
        return make_transform(self.RA, self.tA)

    @property
    def B(self) -> np.ndarray:
        return make_transform(self.RB, self.tB)

    def subset(self, idx: np.ndarray) -> Motions:
        """The motions at ``idx`` (indices or boolean mask), keeping their pose pairs."""
        idx = np.asarray(idx)
        pairs = None if self.pairs is None else self.pairs[idx]
        return Motions(self.RA[idx], self.tA[idx], self.RB[idx], self.tB[idx], pairs, self.notes)

    def absolute_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """(A^abs, B^abs), each (P, 4, 4): the recorded poses, or for motions not built from poses a chain
        ``A^abs_0 = B^abs_0 = I``, ``A^abs_{k+1} = A_k A^abs_k``, ``B^abs_{k+1} = B^abs_k B_k⁻¹`` whose
        consecutive motions are exactly these motions (for tools such as OpenCV that take poses)."""
        if self.poses is not None:
            return self.poses
        A, Binv = self.A, invert_transform(self.B)
        A_abs = np.empty((self.n + 1, 4, 4))
        B_abs = np.empty((self.n + 1, 4, 4))
        A_abs[0] = B_abs[0] = np.eye(4)
        for k in range(self.n):  # a chain is sequential by nature; used only for external tools
            A_abs[k + 1] = A[k] @ A_abs[k]
            B_abs[k + 1] = B_abs[k] @ Binv[k]
        return A_abs, B_abs

    @cached_property
    def angles(self) -> tuple[np.ndarray, np.ndarray]:
        """Rotation angles (rad) of the A and B motions."""
        return rotation_angle(self.RA), rotation_angle(self.RB)

    @cached_property
    def dual_quaternions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(a, a', b, b') as (N, 4) arrays, signs paired consistently (docs/mathematics.md §3.2)."""
        n = self.n
        # two paths, each measured to earn its lines (thread CPU, paired, load 2–2.7): up to 1024 motions one
        # call over both sets (N = 10: a call per set costs +235 µs of a 2.9 ms calibrate); above, a call per
        # set (10⁶ motions: one call over both sets per block of 4096 costs +20 ms here, +59 ms of the ~1.1 s
        # exact L∞ active set, for the copies of the concatenated blocks)
        if n <= 1024:
            R, t = np.concatenate([self.RA, self.RB]), np.concatenate([self.tA, self.tB])
            q, qd = dq_from_rt(R, t)
            a, ad, b, bd = q[:n], qd[:n], q[n:], qd[n:]
            # one screen over both sets (the usual case: nothing to pair). These q are unit to rounding,
            # so w ≥ _W_CUT_UNIT rules out every angle may_be_near_pi would flag; where it does not, the
            # exact rule of pairing_signs decides (and pairs nothing when no angle is near π)
            if not n or float(q[:, 0].min()) >= _W_CUT_UNIT:
                return a, ad, b, bd
        else:
            a, ad = dq_from_rt(self.RA, self.tA)
            b, bd = dq_from_rt(self.RB, self.tB)
        s = pairing_signs(a, ad, b, bd)
        if np.all(s == 1.0):  # the usual case: no copies of 10⁶-row arrays
            return a, ad, b, bd
        return a, ad, b * s[:, None], bd * s[:, None]

    @cached_property
    def kappa(self) -> float:
        """min(κ_t(A), κ_t(B)) of docs/mathematics.md §9: 0 iff all axes are parallel or all rotations vanish."""
        # two paths, each measured to earn its lines: above 1024 motions kappa_t's 9×9 Gram per set (10⁶
        # motions: 71 ms, against 130 ms for the stacked products below); up to 1024, one batched product
        # over both sets (N = 10: 62 µs less of a 2.7 ms calibrate than kappa_t per set, paired, load 2.4)
        if self.n > 1024:
            return float(min(kappa_t(self.RA), kappa_t(self.RB)))
        # (concatenating and reshaping lays the values out as np.stack does, for less)
        M = (_EYE3 - np.concatenate([self.RA, self.RB])).reshape(2, -1, 3)
        lam = np.linalg.eigvalsh(M.swapaxes(1, 2) @ M)  # both Gram matrices at once
        # the rest on two (λ_min, λ_max) pairs as Python floats (the same IEEE operations as np.clip,
        # np.where and np.sqrt, without six array calls)
        (lo_a, _, hi_a), (lo_b, _, hi_b) = lam.tolist()
        return min(_sigma_ratio(lo_a, hi_a), _sigma_ratio(lo_b, hi_b))

    def refuse_degenerate(self, min_kappa: float = DEFAULT_MIN_KAPPA, min_motions: int = 2) -> None:
        """Refuse data that cannot determine X (docs/mathematics.md §9); warn when close to degenerate."""
        if self.n < min_motions:
            raise DegenerateMotionError(
                f"only {self.n} motion(s): at least {min_motions} with non-parallel rotation axes are needed",
                n_motions=self.n)
        k = self.kappa
        if k < min_kappa:
            raise DegenerateMotionError(
                f"degenerate motions: kappa_t = {k:.3g} < {min_kappa:g} (rotation axes (nearly) parallel or "
                f"rotations too small; the translation along the axis is unobservable) over {self.n} motions",
                kappa=k, n_motions=self.n)
        if k < WARN_KAPPA:
            warn_user(f"nearly degenerate motions: kappa_t = {k:.3g} < {WARN_KAPPA:g}")


def _sigma_ratio(lo: float, hi: float) -> float:
    """√(λ_min / λ_max) with negative eigenvalues (rounding) clipped to 0, and 0 when λ_max ≤ 0."""
    lo, hi = (lo if lo > 0.0 else 0.0), (hi if hi > 0.0 else 0.0)
    return math.sqrt(lo / hi) if hi > 0.0 else 0.0


def kappa_t(R: np.ndarray) -> float:
    """κ_t = σ3/σ1 of the stacked (3N × 3) matrix of ``I − R_i`` (docs/mathematics.md §9), via its 3×3 Gram matrix."""
    R = np.asarray(R, dtype=float).reshape(-1, 9)
    # Σ_i (I − R_i)ᵀ(I − R_i) is the sum of the three diagonal 3×3 blocks of the 9×9 Gram of the rows
    # vec(I − R_i): one (9 × c)(c × 9) product per row block, which OpenBLAS runs ~2× faster than the
    # (3 × 3c)(3c × 3) of the stacked matrix; I − R as −R + 1 on the diagonal (no broadcast over 3×3)
    H = np.zeros((9, 9))
    for lo in range(0, len(R), 8192):  # row blocks: each call below OpenBLAS's threading threshold
        M = np.negative(R[lo:lo + 8192])
        M[:, 0] += 1.0
        M[:, 4] += 1.0
        M[:, 8] += 1.0
        H += M.T @ M
    G = H[0:3, 0:3] + H[3:6, 3:6] + H[6:9, 6:9]
    lam = np.clip(np.linalg.eigvalsh(G), 0.0, None)
    if lam[-1] <= 0:
        return 0.0
    return float(np.sqrt(lam[0] / lam[-1]))


def pairing_signs(a: np.ndarray, ad: np.ndarray, b: np.ndarray, bd: np.ndarray) -> np.ndarray:
    """Sign s_i ∈ {±1} to multiply (b_i, b'_i) with so that (a_i, b_i) describe the same screw
    (docs/mathematics.md §3.2).

    Inputs have scalar parts ≥ 0 (angles in [0, π]); that default pairing fails only near θ = π, where
    noise can push one of the two angles past π. For those motions the sign comes from a rotation prior R̂
    (Kabsch fit of the rotation vectors of the other motions): ``s = sign(a⃗·R̂ b⃗ + a0 b0)``, or, without
    enough other motions, from pitch congruence ``s = sign(a0 b0 + a'0 b'0)``.
    """
    n = len(a)
    s = np.ones(n)
    if not (may_be_near_pi(a) or may_be_near_pi(b)):
        return s
    theta_a = 2.0 * np.arctan2(np.linalg.norm(a[:, 1:], axis=1), a[:, 0])
    theta_b = 2.0 * np.arctan2(np.linalg.norm(b[:, 1:], axis=1), b[:, 0])
    near = np.maximum(theta_a, theta_b) > np.pi - NEAR_PI_MARGIN
    if not near.any():
        return s
    far = ~near
    alpha = theta_a[:, None] * _unit(a[:, 1:])
    beta = theta_b[:, None] * _unit(b[:, 1:])
    if far.sum() >= 2 and kappa_t_of_vectors(beta[far]) > 1e-3:
        R_hat = project_so3(alpha[far].T @ beta[far])
        score = np.einsum("ni,ij,nj->n", a[near, 1:], R_hat, b[near, 1:]) + a[near, 0] * b[near, 0]
    else:
        score = a[near, 0] * b[near, 0] + ad[near, 0] * bd[near, 0]
    s[near] = np.where(score < 0, -1.0, 1.0)
    idx = np.flatnonzero(near)
    warn_user(
        f"{len(idx)} motion(s) rotate by more than pi - {NEAR_PI_MARGIN} rad (indices {idx.tolist()[:10]}): "
        "quaternion sign pairing used the robust near-pi rule")
    return s


#: cos((π − margin)/2) with slack: see :func:`may_be_near_pi`.
_W_CUT = float(np.cos((np.pi - NEAR_PI_MARGIN) / 2) * (1 + 1e-9))
#: The screen of :func:`may_be_near_pi` for quaternions of norm ≤ 1 + 1e-9 (what quat_from_matrix returns):
#: w < _W_CUT·|q| implies w < _W_CUT_UNIT.
_W_CUT_UNIT = _W_CUT * (1 + 1e-9)


def may_be_near_pi(q: np.ndarray) -> bool:
    """Whether some quaternion of q (N, 4), scalar part ≥ 0, may rotate by more than π − NEAR_PI_MARGIN:
    θ = 2 atan2(|v|, w) > π − margin ⟺ w < cos((π − margin)/2)·|q|, a cheap screen with slack; the exact
    test of :func:`pairing_signs` runs only where it says yes."""
    if not len(q):
        return False
    w = q[:, 0]
    # screen first: |q_i| ≤ 2 max_jk |q_jk|, so w_i ≥ cut · 2 max|q| (with slack for rounding) clears every
    # row at the cost of three reductions; the exact test below runs only when the screen does not clear
    # them all (e.g. some angle above ~168° for unit quaternions), and it alone decides
    amax = max(float(q.max()), -float(q.min()))
    if float(w.min()) >= _W_CUT * 2.0 * amax * (1.0 + 1e-12):
        return False
    return bool(np.any(w < _W_CUT * np.sqrt(np.einsum("ij,ij->i", q, q))))


def kappa_t_of_vectors(v: np.ndarray) -> float:
    """σ2/σ1 of stacked rotation vectors: how far their axes are from all being parallel."""
    sv = np.linalg.svd(np.asarray(v), compute_uv=False)
    return float(sv[1] / sv[0]) if len(sv) > 1 and sv[0] > 0 else 0.0


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def pose_pairs(n_poses: int, pairs: Pairs = "consecutive") -> np.ndarray:
    """Pose index pairs (i, j): consecutive (i, i+1), or every i < j."""
    return _pose_pairs(n_poses, pairs)[0].copy()


@lru_cache(maxsize=16)
def _pose_pairs(n_poses: int, pairs: Pairs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pairs, left, right), read-only: :func:`pose_pairs`, and where :func:`motions_from_poses` takes the
    two factors of each product from its stack ``[A^abs; B^abs; (A^abs)⁻¹; (B^abs)⁻¹]`` of 4P poses
    (motions of A first, then of B)."""
    ij = _pairs(n_poses, pairs)
    i, j = ij[:, 0], ij[:, 1]
    P = n_poses
    left = np.concatenate([j, 3 * P + j])  # A_k = A^abs_j · (A^abs_i)⁻¹;  B_k = (B^abs_j)⁻¹ · B^abs_i
    right = np.concatenate([2 * P + i, P + i])
    for a in (ij, left, right):
        a.flags.writeable = False
    return ij, left, right


def _pairs(n_poses: int, pairs: Pairs) -> np.ndarray:
    if pairs == "consecutive":
        i = np.arange(n_poses - 1)
        return np.stack([i, i + 1], axis=1)
    if pairs == "all":
        i, j = np.triu_indices(n_poses, k=1)
        return np.stack([i, j], axis=1)
    raise HandEyeError(f"unknown pairing {pairs!r}: use 'consecutive' or 'all'")


def motions_from_poses(hand: np.ndarray, eye: np.ndarray, setup: Setup = "eye-in-hand",
                       pairs: Pairs = "consecutive") -> Motions:
    """Relative motions from absolute poses (hand = gripper2base, eye = target2cam), vectorised."""
    hand = np.asarray(hand, dtype=float)
    eye = np.asarray(eye, dtype=float)
    if hand.shape != eye.shape or hand.ndim != 3 or hand.shape[1:] != (4, 4):
        raise HandEyeError(f"hand and eye poses must both be (N, 4, 4); got {hand.shape} and {eye.shape}")
    if setup == "eye-in-hand":
        b_abs = hand
    elif setup == "eye-to-hand":
        b_abs = invert_transform(hand)
    else:
        raise HandEyeError(f"unknown setup {setup!r}: use 'eye-in-hand' or 'eye-to-hand'")
    ij, left, right = _pose_pairs(len(hand), pairs)
    # every product of both sets in one batched matmul: each 4×4 product is computed as on its own (the
    # same kernel per matrix, and the inverse of each pose is the same whatever stack it is in)
    S = np.concatenate([eye, b_abs])
    pool = np.concatenate([S, invert_transform(S)])
    AB = pool[left] @ pool[right]
    n = len(ij)
    arrays = (AB[:n, :3, :3], AB[:n, :3, 3], AB[n:, :3, :3], AB[n:, :3, 3])
    if not np.isfinite(AB).all():  # the constructor's checks name the array that is not finite
        return Motions(*arrays, ij, poses=(eye, b_abs))
    return Motions._built(*arrays, ij, (eye, b_abs))
