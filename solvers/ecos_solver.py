"""ECOS (interior point, C) on the canonical cone data: ``min cᵀx  s.t.  A x = b,  G x + s = h,  s ∈ K``.

The zero-cone rows become ECOS's equalities ``A x = b``; the nonnegative and SOC rows, already in ECOS's
order (``l`` then ``q``), become ``G x + s = h``. ECOS's duals (y for the equalities, z for the cone rows)
satisfy ``c + Aᵀy + Gᵀz = 0`` with z ∈ K, i.e. the canonical convention, so ``y = [y_eq; z]`` in canonical
row order. ECOS takes no quadratic objective (LP/SOCP only) and has no time limit.
"""

from __future__ import annotations

import time
from functools import lru_cache

import numpy as np
from handeye_bench.formulations.cone import ConeData, Cones

from .base import Settings, Solution, dist_version
from .profiles import native_options
from .row_split import split_arrays

NAME = "ecos"
PROBLEM_CLASSES = frozenset({"LP", "SOCP"})
SETUP_REPORTED = True  # setup_s is ECOS info["timing"]["tsetup"]

# ECOS exit flags (ecos.h): 0 optimal, 1 primal infeasible, 2 dual infeasible, +10 "close to" those,
# -1 max iterations, -2 numerical problems, -3 outside cone, -4 interrupted, -7 fatal.
_STATUS = {0: "optimal", 10: "inaccurate", 1: "infeasible", 2: "infeasible", 11: "infeasible",
           12: "infeasible", -1: "max_iter", -2: "error", -3: "error", -4: "error", -7: "error"}


def version() -> str | None:
    return dist_version("ecos")


@lru_cache(maxsize=64)
def dims_of(cones: Cones) -> dict[str, object]:
    """ECOS's cone dictionary (cached per cone structure)."""
    return {"l": int(cones.nonneg), "q": [int(k) for k in cones.soc], "e": 0}


def solve(data: ConeData, settings: Settings) -> Solution:
    # ``ecos.solve`` only checks its scipy inputs and unpacks them into ``_ecos.csolve``; calling the
    # extension with the split arrays directly skips four scipy constructions per solve (~0.1 ms at N = 10).
    import _ecos  # the extension module that ecos.solve wraps

    t0 = time.perf_counter()
    k = data.cones.zero
    A = data.A if data.A.has_sorted_indices else data.A.sorted_indices()
    (Ad, Ai, Ap), (Gd, Gi, Gp) = split_arrays(A, k, np.int64, data.structure)
    b = np.asarray(data.b, dtype=float)
    opts, notes = native_options(NAME, settings)
    opts.setdefault("verbose", settings.verbose)
    m, n = A.shape[0] - k, A.shape[1]
    c = np.asarray(data.c, dtype=float)
    dims = dims_of(data.cones)
    if k:
        res = _ecos.csolve((m, n, k), c, Gd, Gi, Gp, b[k:], dims, Ad, Ai, Ap, b[:k], **opts)
    else:
        res = _ecos.csolve((m, n, 0), c, Gd, Gi, Gp, b[k:], dims, **opts)
    wall = time.perf_counter() - t0
    info = res["info"]
    flag = int(info["exitFlag"])
    timing = info.get("timing", {})
    y = np.concatenate([np.asarray(res["y"], dtype=float).reshape(-1)[:k], np.asarray(res["z"], dtype=float)])
    s = np.concatenate([np.zeros(k), np.asarray(res["s"], dtype=float)])
    return Solution(NAME, _STATUS.get(flag, "error"), f"{flag}: {info.get('infostring', '')}",
                    np.asarray(res["x"], dtype=float), float(info["pcost"]) + data.offset, int(info["iter"]),
                    timing.get("tsetup"), timing.get("tsolve"), wall, y=y, s=s, message="; ".join(notes))
