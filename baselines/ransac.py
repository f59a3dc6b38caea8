"""RANSAC around Park–Martin (``ransac-park``), the outlier-robust baseline peers use beside Algorithm 1.

Hypotheses: Park–Martin (:func:`baselines.closed_forms.park`, robot orientation) on minimal sets of
``min_set`` motions (2 or 3; two motions with non-parallel axes determine X). Every subset is tried when
there are at most ``iterations`` of them (deterministic), else ``iterations`` subsets are drawn with
``numpy.random.default_rng(sample_seed)``. A motion is an inlier of a hypothesis X when its residual in formulation
Q's units (``‖C_i x‖ / ‖q‖`` at x = X's unit dual quaternion, :mod:`formulations.dualquat`; the units of
Algorithm 1's threshold for OUR2) is at most ``inlier_threshold``. The largest consensus set wins (ties: the
smaller sum of inlier residuals); X is Park–Martin re-fitted on it. ``removed`` = the motions outside it.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from handeye_bench.formulations import dualquat
from handeye_bench.formulations.geometry import dq_from_rt, project_so3
from handeye_bench.formulations.motions import Motions
from handeye_bench.formulations.options import OptionSpec
from handeye_bench.formulations.result import Estimate, failed
from scipy.spatial.transform import Rotation

from .closed_forms import solve_closed_form, translation_ls

NAME = "ransac-park"
PARAMS = (
    OptionSpec("inlier_threshold", "float", 0.02, "largest inlier residual (formulation Q's residual units)",
               lo=0.0),
    OptionSpec("iterations", "int", 200, "subsets tried (all of them when there are fewer)", lo=1),
    OptionSpec("min_set", "int", 2, "motions per hypothesis (2 or 3)", lo=2),
    OptionSpec("sample_seed", "int", 0, "seed of the subset draws (64-bit integer)", lo=0),
)


def _subsets(n: int, k: int, iterations: int, seed: int) -> list[np.ndarray]:
    if math.comb(n, k) <= iterations:
        return [np.array(c) for c in itertools.combinations(range(n), k)]
    rng = np.random.default_rng(seed)
    return [np.sort(rng.choice(n, size=k, replace=False)) for _ in range(iterations)]


def residuals(motions: Motions, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Per-motion residuals of X = (R, t) in formulation Q's units (the shared dq blocks)."""
    return dualquat.build(motions).residuals(dualquat.encode(R, t))


def _park_hypothesis(alpha: np.ndarray, beta: np.ndarray, motions: Motions, idx: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Park–Martin in the robot orientation on the motions ``idx`` (what
    ``solve_closed_form("park", motions.subset(idx))`` computes), from the log maps of every motion
    computed once: α = log R_B, β = log R_A."""
    Rz = project_so3(alpha[idx].T @ beta[idx])
    tz = translation_ls(motions.RB[idx], motions.tB[idx], motions.tA[idx], Rz)
    return Rz.T, -Rz.T @ tz


def run(motions: Motions, options: Mapping[str, Any] | None = None) -> Estimate:
    """Estimate of ``ransac-park`` (module docstring); options: the declared :data:`PARAMS`."""
    o = {s.name: s.default for s in PARAMS} | {k: v for k, v in (options or {}).items()
                                               if k in {s.name for s in PARAMS} and v is not None}
    k, e = int(o["min_set"]), float(o["inlier_threshold"])
    t0 = time.perf_counter()
    n = motions.n
    if k > 3 or k >= n:
        return failed(NAME, "closed-form", "error", f"min_set must be 2 or 3 and below the {n} motions, got {k}")
    blocks = dualquat.build(motions)  # once: every hypothesis is scored on the same blocks
    alpha = Rotation.from_matrix(motions.RB).as_rotvec()
    beta = Rotation.from_matrix(motions.RA).as_rotvec()
    hyps = []
    for idx in _subsets(n, k, int(o["iterations"]), int(o["sample_seed"])):
        try:
            hyps.append(_park_hypothesis(alpha, beta, motions, idx))
        except (np.linalg.LinAlgError, ValueError):  # a degenerate minimal set is no hypothesis
            continue
    best: tuple[int, float, np.ndarray] | None = None
    if hyps:
        Rs, ts = np.array([h[0] for h in hyps]), np.array([h[1] for h in hyps])
        finite = np.isfinite(Rs).all(axis=(1, 2)) & np.isfinite(ts).all(axis=1)
        q, qd = dq_from_rt(Rs[finite], ts[finite])  # unit dual quaternions: scale(x) = 1
        x = np.concatenate([q, qd], axis=1)
        r = np.linalg.norm(np.einsum("nij,hj->hni", blocks.C, x) - blocks.d, axis=2)  # (H, N)
        inl = r <= e
        counts, sums = inl.sum(axis=1), np.where(inl, r, 0.0).sum(axis=1)
        h = int(np.lexsort((sums, -counts))[0])  # most inliers, then the smaller residual sum
        best = (int(counts[h]), -float(sums[h]), inl[h])
    if best is None or best[0] < 2:
        return failed(NAME, "closed-form", "error", f"no hypothesis with 2+ inliers at threshold {e:g}",
                      total_s=time.perf_counter() - t0)
    kept = np.flatnonzero(best[2])
    R, t = solve_closed_form("park", motions.subset(kept))
    dt = time.perf_counter() - t0
    return Estimate(R, t, NAME, "closed-form", "optimal", solve_s=dt, total_s=dt,
                    residuals=residuals(motions, R, t), kept=kept, removed=np.flatnonzero(~best[2]))
