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
from handeye_bench.formulations.motions import Motions
from handeye_bench.formulations.options import OptionSpec
from handeye_bench.formulations.result import Estimate, failed

from .closed_forms import solve_closed_form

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


def run(motions: Motions, options: Mapping[str, Any] | None = None) -> Estimate:
    """Estimate of ``ransac-park`` (module docstring); options: the declared :data:`PARAMS`."""
    o = {s.name: s.default for s in PARAMS} | {k: v for k, v in (options or {}).items()
                                               if k in {s.name for s in PARAMS} and v is not None}
    k, e = int(o["min_set"]), float(o["inlier_threshold"])
    t0 = time.perf_counter()
    n = motions.n
    if k > 3 or k >= n:
        return failed(NAME, "closed-form", "error", f"min_set must be 2 or 3 and below the {n} motions, got {k}")
    best: tuple[int, float, np.ndarray] | None = None
    for idx in _subsets(n, k, int(o["iterations"]), int(o["sample_seed"])):
        try:
            R, t = solve_closed_form("park", motions.subset(idx))
        except Exception:  # noqa: BLE001 — a degenerate minimal set is no hypothesis
            continue
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            continue
        r = residuals(motions, R, t)
        inl = r <= e
        score = (int(inl.sum()), -float(r[inl].sum()))
        if best is None or score > best[:2]:
            best = (*score, inl)
    if best is None or best[0] < 2:
        return failed(NAME, "closed-form", "error", f"no hypothesis with 2+ inliers at threshold {e:g}",
                      total_s=time.perf_counter() - t0)
    kept = np.flatnonzero(best[2])
    R, t = solve_closed_form("park", motions.subset(kept))
    dt = time.perf_counter() - t0
    return Estimate(R, t, NAME, "closed-form", "optimal", solve_s=dt, total_s=dt,
                    residuals=residuals(motions, R, t), kept=kept, removed=np.flatnonzero(~best[2]))
