"""ECOS (interior point, C) on the conic problem: ``min cᵀx  s.t.  A x = b,  G x + s = h,  s ∈ K``.

The zero-cone rows become ECOS's equalities ``A x = b``; the nonnegative and SOC rows, already in ECOS's
order (``l`` then ``q``), become ``G x + s = h``. ECOS's duals (y for the equalities, z for the cone rows)
satisfy ``c + Aᵀy + Gᵀz = 0`` with z ∈ K, i.e. the canonical convention, so ``y = [y_eq; z]`` in canonical
row order. ECOS takes no quadratic objective (LP/SOCP only) and has no time limit.

Fast path: ``ecos.solve`` only checks its scipy inputs and unpacks them into the extension's
``_ecos.csolve``; where :func:`solvers.fast_paths.enabled` says so (a validated ECOS, not switched off) the
split arrays go to ``csolve`` directly (:func:`solvers.fast_paths.ecos_csolve`), which skips four scipy
constructions per solve. Otherwise ``ecos.solve``.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import Cones, ConicProblem

from . import fast_paths
from .base import Settings, Solution, dist_version
from .cache import memo
from .declaration import Accuracy, Backend, OptionNames
from .profiles import native_options
from .row_split import split_arrays

NAME = "ecos"
#: ECOS: feastol is a (scaled) residual bound, abstol/reltol the gap bounds; no time limit; reltol = 0 is
#: sent as 1e-14 (negligible against abs = 1e-9).
OPTIONS = OptionNames(("feastol", "abstol"), ("reltol",), None, ("max_iters",), min_rel=1e-14)

# ECOS exit flags (ecos.h): 0 optimal, 1 primal infeasible, 2 dual infeasible, +10 "close to" those,
# -1 max iterations, -2 numerical problems, -3 outside cone, -4 interrupted, -7 fatal.
_STATUS = {0: "optimal", 10: "inaccurate", 1: "infeasible", 2: "infeasible", 11: "infeasible",
           12: "infeasible", -1: "max_iter", -2: "error", -3: "error", -4: "error", -7: "error"}


def version() -> str | None:
    return dist_version("ecos")


@memo("dims")
def dims_of(cones: Cones) -> dict[str, object]:
    """ECOS's cone dictionary (cached per cone structure)."""
    return {"l": int(cones.nonneg), "q": [int(k) for k in cones.soc], "e": 0}


def solve(problem: ConicProblem, settings: Settings, fast: bool | None = None) -> Solution:
    """``fast`` None: the private fast path where :func:`solvers.fast_paths.enabled` says so; True/False force
    one path (tests)."""
    t0 = time.perf_counter()
    k = problem.cones.zero
    (Ad, Ai, Ap), (Gd, Gi, Gp) = split_arrays(problem, k, np.int64)
    b, c = problem.b, problem.c
    opts, notes = native_options(NAME, OPTIONS, settings)
    opts.setdefault("verbose", settings.verbose)
    m, n = problem.m - k, problem.n
    dims = dims_of(problem.cones)
    h, A = b[k:], ((Ad, Ai, Ap) if k else None)
    if fast_paths.enabled("ecos") if fast is None else fast:
        res = fast_paths.ecos_csolve(c, (Gd, Gi, Gp), h, dims, A, b[:k] if k else None, opts)
    else:
        import ecos  # optional dependency: imported on use

        G = sp.csc_matrix((Gd, Gi, Gp), shape=(m, n))
        A = sp.csc_matrix((Ad, Ai, Ap), shape=(k, n)) if k else None
        res = ecos.solve(c, G, h, dims, A, b[:k] if k else None, **opts)
    wall = time.perf_counter() - t0
    info = res["info"]
    flag = int(info["exitFlag"])
    timing = info.get("timing", {})
    y = np.concatenate([np.asarray(res["y"], dtype=float).reshape(-1)[:k], np.asarray(res["z"], dtype=float)])
    s = np.concatenate([np.zeros(k), np.asarray(res["s"], dtype=float)])
    return Solution(NAME, _STATUS.get(flag, "error"), f"{flag}: {info.get('infostring', '')}",
                    np.asarray(res["x"], dtype=float), float(info["pcost"]) + problem.offset, int(info["iter"]),
                    timing.get("tsetup"), timing.get("tsolve"), wall, y=y, s=s, message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"LP", "SOCP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=True,  # setup_s is ECOS info["timing"]["tsetup"]
    distribution="ecos", description="ECOS interior point (C), LP/SOCP",
    accuracy=Accuracy(tight_options={"feastol": 1e-12, "abstol": 1e-12, "reltol": 1e-14, "max_iters": 300}))
