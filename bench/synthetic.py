"""Seeded synthetic data following the paper's simulation protocol (Sec. IV-A; docs/mathematics.md §8).

Noise model [choice, docs/mathematics.md §8]: every noisy rotation is perturbed as ``R ← R exp([ω]×)`` with
``ω ~ N(0, σ_r² I)`` (radians, in the moving frame), every noisy translation as ``t ← t + N(0, σ_t² I)``
(metres). The paper puts noise of the same σ on the robot's "angle reading" and on the camera motions and
does not state the translation unit; here σ_t is declared separately.

Geometry (metres, radians): X has a uniformly random rotation and a translation of norm 0.1 m in a random
direction; hand motions have uniformly random axes, angles uniform in [0.3, 2.5] rad, and translations
with N(0, 0.3² I) m entries. All draws come from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from handeye_bench.formulations.geometry import invert_transform, make_transform
from handeye_bench.formulations.motions import Motions, motions_from_poses
from scipy.spatial.transform import Rotation

T_X_NORM = 0.1  # m
T_B_SCALE = 0.3  # m
ANGLE_RANGE = (0.3, 2.5)  # rad


@dataclass(frozen=True, eq=False)
class SyntheticMotions:
    """Noisy motions and the true X = C_T_E (A X = X B convention of :mod:`formulations.motions`)."""

    motions: Motions
    R_X: np.ndarray
    t_X: np.ndarray
    seed: int
    outliers: tuple[int, ...] = ()  # indices of the motions made gross outliers (:func:`with_outliers`)


def _random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    return Rotation.random(n, random_state=rng).as_matrix()


def _random_motion_rotations(rng: np.random.Generator, n: int, angle_range: tuple[float, float] = ANGLE_RANGE
                             ) -> np.ndarray:
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(*angle_range, size=n)
    return Rotation.from_rotvec(axes * angles[:, None]).as_matrix()


def perturb(rng: np.random.Generator, R: np.ndarray, t: np.ndarray, sigma_r: float, sigma_t: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """Apply the noise model above to rotations (N, 3, 3) and translations (N, 3)."""
    n = len(R)
    omega = rng.normal(scale=sigma_r, size=(n, 3))
    dt = rng.normal(scale=sigma_t, size=(n, 3))
    return R @ Rotation.from_rotvec(omega).as_matrix(), t + dt


#: Where the noise is applied [choice]: ``motion`` = on the relative motions A_i, B_i (the paper's
#: simulation); ``pose`` = on the absolute robot and camera poses the motions are formed from (real data).
NOISE_MODELS = ("motion", "pose")
#: Length units the solvers may see the data in [choice]; the data are drawn in metres and converted.
UNITS = {"m": 1.0, "mm": 1000.0}


def _protocol_draws(rng: np.random.Generator, n_motions: int, angle_range: tuple[float, float] = ANGLE_RANGE,
                    t_scale: float = T_B_SCALE):
    R_X = _random_rotations(rng, 1)[0]
    d = rng.normal(size=3)
    t_X = T_X_NORM * d / np.linalg.norm(d)
    RB = _random_motion_rotations(rng, n_motions, angle_range)
    tB = rng.normal(scale=t_scale, size=(n_motions, 3))
    return R_X, t_X, RB, tB


def synthetic_motions(n_motions: int = 10, sigma_r: float = 0.0, sigma_t: float = 0.0, seed: int = 0,
                      noise: str = "motion", angle_range: tuple[float, float] = ANGLE_RANGE,
                      t_scale: float = T_B_SCALE) -> SyntheticMotions:
    """Paper protocol: draw X and hand motions B_i, set A_i = X B_i X⁻¹, add noise to both sets.

    Motion geometry (the benchmark's geometry study): hand-motion angles uniform in ``angle_range`` (rad) and
    translation entries N(0, ``t_scale``²) m; the defaults are the paper's (module docstring), and any other
    range draws the same random numbers, so a trial's axes and noise stay those of the default geometry.

    ``noise="pose"``: the same X and B_i (the same draws), chained into absolute poses of an eye-in-hand
    session (hand_{i+1} = hand_i B_i⁻¹ from a random hand_0; eye_i = X hand_i⁻¹ W for a random target pose
    W), noise of the same model on every absolute pose, consecutive motions re-formed from the noisy poses
    (:func:`formulations.motions.motions_from_poses`): motion noise is then about √2 σ and consecutive
    motions share a pose's noise, as with real recordings.
    """
    if sigma_r < 0 or sigma_t < 0:
        raise ValueError("noise levels must be >= 0")
    if noise not in NOISE_MODELS:
        raise ValueError(f"unknown noise model {noise!r} (use {', '.join(NOISE_MODELS)})")
    if not (0 <= angle_range[0] <= angle_range[1] <= np.pi) or t_scale < 0:
        raise ValueError(f"motion angles must satisfy 0 <= lo <= hi <= π and t_scale >= 0, got {angle_range}, "
                         f"{t_scale}")
    rng = np.random.default_rng(seed)
    R_X, t_X, RB, tB = _protocol_draws(rng, n_motions, angle_range, t_scale)
    X = make_transform(R_X, t_X)
    if noise == "pose":
        hand = np.empty((n_motions + 1, 4, 4))
        hand[0] = make_transform(_random_rotations(rng, 1)[0], rng.normal(scale=T_B_SCALE, size=3))
        Binv = invert_transform(make_transform(RB, tB))
        for i in range(n_motions):
            hand[i + 1] = hand[i] @ Binv[i]
        W = make_transform(_random_rotations(rng, 1)[0], rng.normal(scale=T_B_SCALE, size=3))
        eye = X @ invert_transform(hand) @ W
        hR, ht = perturb(rng, hand[:, :3, :3], hand[:, :3, 3], sigma_r, sigma_t)
        eR, et = perturb(rng, eye[:, :3, :3], eye[:, :3, 3], sigma_r, sigma_t)
        m = motions_from_poses(make_transform(hR, ht), make_transform(eR, et), "eye-in-hand")
        return SyntheticMotions(Motions(m.RA, m.tA, m.RB, m.tB), R_X, t_X, seed)
    A = X @ make_transform(RB, tB) @ invert_transform(X)
    RA, tA = A[:, :3, :3], A[:, :3, 3]
    RB, tB = perturb(rng, RB, tB, sigma_r, sigma_t)
    RA, tA = perturb(rng, RA, tA, sigma_r, sigma_t)
    return SyntheticMotions(Motions(RA, tA, RB, tB), R_X, t_X, seed)


@dataclass(frozen=True, eq=False)
class SyntheticPoses:
    """Absolute poses in OpenCV's meaning and the true user-facing answer.

    ``hand`` = gripper2base, ``eye`` = target2cam (both (N, 4, 4)); ``X_true`` = cam2gripper (eye-in-hand)
    or the camera pose in the base (eye-to-hand); ``target_in_hand`` (eye-to-hand only).
    """

    hand: np.ndarray
    eye: np.ndarray
    X_true: np.ndarray
    setup: str
    target_in_hand: np.ndarray | None
    seed: int


def synthetic_poses(n_poses: int = 11, sigma_r: float = 0.0, sigma_t: float = 0.0, seed: int = 0,
                    setup: str = "eye-in-hand") -> SyntheticPoses:
    """Absolute robot and camera poses of a calibration session, noise on each absolute pose."""
    rng = np.random.default_rng(seed)
    hand_R = _random_rotations(rng, n_poses)
    hand_t = rng.normal(scale=T_B_SCALE, size=(n_poses, 3)) + np.array([0.5, 0.0, 0.4])
    hand = make_transform(hand_R, hand_t)
    d = rng.normal(size=3)
    Y = make_transform(_random_rotations(rng, 1)[0], T_X_NORM * d / np.linalg.norm(d))
    if setup == "eye-in-hand":
        # Y = ee_T_cam, W = base_T_target fixed: eye_i = cam_T_target = Y⁻¹ hand_i⁻¹ W.
        W = make_transform(_random_rotations(rng, 1)[0], np.array([0.6, 0.1, 0.0]))
        eye = invert_transform(Y) @ invert_transform(hand) @ W
        X_true, tih = Y, None
    elif setup == "eye-to-hand":
        # Z = base_T_cam fixed, Y = ee_T_target: eye_i = Z⁻¹ hand_i Y.
        Z = make_transform(_random_rotations(rng, 1)[0], np.array([0.7, -0.3, 0.9]))
        eye = invert_transform(Z) @ hand @ Y
        X_true, tih = Z, Y
    else:
        raise ValueError(f"unknown setup {setup!r}")
    hR, ht = perturb(rng, hand[:, :3, :3], hand[:, :3, 3], sigma_r, sigma_t)
    eR, et = perturb(rng, eye[:, :3, :3], eye[:, :3, 3], sigma_r, sigma_t)
    return SyntheticPoses(make_transform(hR, ht), make_transform(eR, et), X_true, setup, tih, seed)


def with_outliers(s: SyntheticMotions, k: int, rot: float, trans: float) -> SyntheticMotions:
    """``s`` with ``k`` of its camera motions made gross outliers: A_i ← A_i · E_i, E_i a rotation by ``rot``
    rad about a uniformly random axis and a translation of norm ``trans`` (metres) in a random direction.

    The indices and the E_i come from their own generator, seeded by (seed, "outliers"), so the trial's
    inlier motions and noise are those of the same trial without outliers (common random numbers)."""
    n = s.motions.n
    if not 0 <= k < n - 1:
        raise ValueError(f"outliers: need 0 <= k < {n - 1} (n motions = {n}), got {k}")
    if k == 0:
        return s
    rng = np.random.default_rng([int(s.seed) & (2**64 - 1), 0x0B7])  # (seed, "outliers")
    idx = np.sort(rng.choice(n, size=k, replace=False))
    axes = rng.normal(size=(k, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    dirs = rng.normal(size=(k, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    E = make_transform(Rotation.from_rotvec(axes * rot).as_matrix(), trans * dirs)
    m = s.motions
    A = make_transform(m.RA, m.tA)
    A[idx] = A[idx] @ E
    return SyntheticMotions(Motions(A[:, :3, :3].copy(), A[:, :3, 3].copy(), m.RB, m.tB), s.R_X, s.t_X, s.seed,
                            tuple(int(i) for i in idx))
