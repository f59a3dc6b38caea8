"""The motions of one test-set problem, from its spec (a plain dict stored in the task's inputs).

Every random draw comes from the spec's own ``seed`` (63-bit, derived by :mod:`bench.testsets` from the
test set's seed, the group and the trial, so every noise level of a trial shares its geometry). Kinds:

- ``synthetic``: the paper protocol (:func:`bench.synthetic.synthetic_motions`), N motions at (σ, σ_t);
  with ``outlier_share`` > 0 a seeded choice of ``round(share·N)`` motions become gross outliers: the
  camera rotation of each is turned by an angle uniform in ``outlier_rad`` about a random axis and
  ``outlier_t`` metres (Gaussian per axis) are added to its translation.
- ``near-degenerate``: hand rotation axes drawn within ``axis_spread`` rad of one random axis (angles
  uniform in [0.3, 2.5] rad as in the paper protocol), redrawn from seeded sub-streams until the motions'
  κ_t (docs/mathematics.md §9, :attr:`formulations.motions.Motions.kappa`, after the noise) lies in ``kappa_range``.
- ``kinhec``: one sequence of a KinHEC folder (:mod:`bench.testsets.kinhec`: its keyframe motions, truth
  X from the index);
- ``dataset``: the recording's poses; ``window_start``/``window`` take that many consecutive poses
  (consecutive motions), ``pairs = "all"`` takes every pose pair (i < j) of the recording.

Units: radians and metres. Frames: A X = X B with X = C_T_E, as in :mod:`formulations.motions`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from handeye_bench.bench.synthetic import ANGLE_RANGE, T_B_SCALE, T_X_NORM, perturb, synthetic_motions
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.geometry import invert_transform, make_transform
from handeye_bench.formulations.motions import Motions, motions_from_poses
from scipy.spatial.transform import Rotation

from handeye_bench.pose_files import load_poses

from .kinhec import motions

#: Redraws allowed to hit a near-degenerate problem's κ_t range before giving up (a spec error).
MAX_DRAWS = 200


def motions_of(spec: dict, path: str | None = None) -> tuple[Motions, np.ndarray | None, np.ndarray | None]:
    """(motions, R_X, t_X) of a problem spec; the truth is None for recorded data."""
    kind = spec["source"]
    if kind == "synthetic":
        s = synthetic_motions(spec["n_motions"], spec["sigma"], spec["sigma_t"], spec["seed"])
        m = s.motions
        if spec.get("outlier_share", 0.0) > 0:
            m = with_outliers(m, spec["outlier_share"], tuple(spec["outlier_rad"]), spec["outlier_t"],
                              spec["seed"])
        return m, s.R_X, s.t_X
    if kind == "near-degenerate":
        return near_degenerate(spec["n_motions"], spec["sigma"], spec["sigma_t"], spec["axis_spread"],
                               tuple(spec["kappa_range"]), spec["seed"])
    if kind == "dataset":
        if path is None:
            raise HandEyeError(f"test-set problem {spec.get('group')!r}: no pose file path")
        ps = _poses(path, spec["format"])
        hand, eye = ps.hand, ps.eye
        if spec.get("pairs") == "all":
            return motions_from_poses(hand, eye, spec["setup"], "all"), None, None
        lo, w = spec["window_start"], spec["window"]
        return motions_from_poses(hand[lo:lo + w], eye[lo:lo + w], spec["setup"], "consecutive"), None, None
    if kind == "kinhec":
        if path is None:
            raise HandEyeError(f"test-set problem {spec.get('group')!r}: no KinHEC index path")
        return motions(path, spec["sequence_id"])
    raise HandEyeError(f"unknown test-set problem source {kind!r}")


@lru_cache(maxsize=8)
def _poses(path: str, fmt: str):
    return load_poses(path, fmt)


def with_outliers(m: Motions, share: float, angle_rad: tuple[float, float], t_sigma: float, seed: int
                  ) -> Motions:
    """``m`` with ``round(share·N)`` camera motions (seeded choice) made gross outliers (module doc)."""
    rng = np.random.default_rng([seed, 1])  # a stream apart from the one that drew the motions
    k = int(round(share * m.n))
    idx = np.sort(rng.choice(m.n, size=k, replace=False))
    if not k:  # nothing to corrupt (scipy < 1.15 cannot build an empty Rotation)
        return Motions(m.RA.copy(), m.tA.copy(), m.RB.copy(), m.tB.copy())
    axes = rng.normal(size=(k, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    turn = Rotation.from_rotvec(axes * rng.uniform(*angle_rad, size=k)[:, None]).as_matrix()
    RA, tA = m.RA.copy(), m.tA.copy()
    RA[idx] = RA[idx] @ turn
    tA[idx] = tA[idx] + rng.normal(scale=t_sigma, size=(k, 3))
    return Motions(RA, tA, m.RB.copy(), m.tB.copy())


def outlier_indices(n: int, share: float, seed: int) -> np.ndarray:
    """The motions :func:`with_outliers` corrupts (the same seeded choice)."""
    rng = np.random.default_rng([seed, 1])
    return np.sort(rng.choice(n, size=int(round(share * n)), replace=False))


def near_degenerate(n: int, sigma: float, sigma_t: float, spread: float, kappa_range: tuple[float, float],
                    seed: int) -> tuple[Motions, np.ndarray, np.ndarray]:
    """Motions whose hand rotation axes lie within ``spread`` rad of one axis, with κ_t in ``kappa_range``
    (redrawn from sub-streams ``[seed, k]``, k = 0, 1, ...; raises HandEyeError after MAX_DRAWS)."""
    lo, hi = kappa_range
    for k in range(MAX_DRAWS):
        rng = np.random.default_rng([seed, 100 + k])
        R_X = Rotation.random(random_state=rng).as_matrix()
        d = rng.normal(size=3)
        t_X = T_X_NORM * d / np.linalg.norm(d)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        # axes at a uniform angle in [0, spread] from `axis`, in a uniformly random direction around it
        ortho = np.cross(axis, rng.normal(size=(n, 3)))
        ortho /= np.linalg.norm(ortho, axis=1, keepdims=True)
        tilt = rng.uniform(0.0, spread, size=n)
        axes = np.cos(tilt)[:, None] * axis + np.sin(tilt)[:, None] * ortho
        RB = Rotation.from_rotvec(axes * rng.uniform(*ANGLE_RANGE, size=n)[:, None]).as_matrix()
        tB = rng.normal(scale=T_B_SCALE, size=(n, 3))
        X = make_transform(R_X, t_X)
        A = X @ make_transform(RB, tB) @ invert_transform(X)
        RBn, tBn = perturb(rng, RB, tB, sigma, sigma_t)
        RAn, tAn = perturb(rng, A[:, :3, :3], A[:, :3, 3], sigma, sigma_t)
        m = Motions(RAn, tAn, RBn, tBn)
        if lo <= m.kappa <= hi:
            return m, R_X, t_X
    raise HandEyeError(f"near-degenerate problem (seed {seed}): no draw of {MAX_DRAWS} has kappa_t in "
                       f"[{lo:g}, {hi:g}] with axis_spread {spread:g} rad; widen the spread or the range")
