"""PIQP (proximal interior point, C++) on the canonical QP data through its own Python API; QP only.

PIQP solves ``min ½xᵀPx + cᵀx  s.t.  A x = b,  h_l ≤ G x ≤ h_u,  x_l ≤ x ≤ x_u``. The canonical
equalities are its ``A x = b``, the nonnegative rows its ``G x ≤ h_u`` with no lower side
(:mod:`solvers.qp_layout`); there are no variable bounds. PIQP's duals satisfy
``P x + c + Aᵀ y + Gᵀ (z_u − z_l) = 0`` with z_u ≥ 0 on active upper sides — so the canonical dual is
``[y; z_u − z_l]`` (z_l is 0 here, the lower sides being infinite). No warm start is used.

The sparse interface is used (its KKT solver is deterministic; the problems are tiny either way).
Options (:mod:`solvers.profiles`): ``eps_abs``, ``eps_rel``, ``max_iter``; at a tolerance profile the
duality gap is bounded too (``check_duality_gap`` with the same tolerances), so every profile limits the
three quantities :mod:`solvers.verify` checks. PIQP has no time limit (noted in the message). Times:
PIQP's ``setup_time`` and ``solve_time`` (s; ``compute_timings`` on).
"""

from __future__ import annotations

import time

import numpy as np
from handeye_bench.formulations.conic import ConicProblem

from .base import Settings, Solution, dist_version
from .declaration import Backend, OptionNames
from .profiles import native_options
from .qp_layout import qp_parts

NAME = "piqp"
# PIQP: eps_abs/eps_rel bound primal and dual residuals (the gap too, set by the backend); no time limit.
OPTIONS = OptionNames(("eps_abs",), ("eps_rel",), None, ("max_iter",))

_STATUS = {"PIQP_SOLVED": "optimal", "PIQP_MAX_ITER_REACHED": "max_iter",
           "PIQP_PRIMAL_INFEASIBLE": "infeasible", "PIQP_DUAL_INFEASIBLE": "infeasible",
           "PIQP_NUMERICS": "error", "PIQP_UNSOLVED": "error", "PIQP_INVALID_SETTINGS": "error"}


def version() -> str | None:
    return dist_version("piqp")


def solve(data: ConicProblem, settings: Settings) -> Solution:
    import piqp

    t0 = time.perf_counter()
    qp = qp_parts(data)
    solver = piqp.SparseSolver()
    opts, notes = native_options(NAME, OPTIONS, settings)
    s = solver.settings
    s.verbose = settings.verbose
    s.compute_timings = True
    if settings.tolerance is not None:
        s.check_duality_gap = True
        s.eps_duality_gap_abs = settings.tolerance.abs
        s.eps_duality_gap_rel = settings.tolerance.rel
    for key, value in opts.items():
        if not hasattr(s, key):
            raise ValueError(f"unknown PIQP setting {key!r}")
        setattr(s, key, value)
    solver.setup(qp.P, qp.c, qp.A_eq if qp.k_eq else None, qp.b_eq if qp.k_eq else None,
                 qp.G if qp.k_ineq else None, None, qp.h if qp.k_ineq else None)
    status = solver.solve()
    wall = time.perf_counter() - t0
    res = solver.result
    raw = str(status).split(".")[-1]
    x = np.array(res.x, dtype=float)
    y = np.concatenate([np.array(res.y, dtype=float).reshape(-1)[:qp.k_eq],
                        (np.array(res.z_u, dtype=float) - np.array(res.z_l, dtype=float)).reshape(-1)[:qp.k_ineq]])
    finite = np.all(np.isfinite(x))
    info = res.info
    return Solution(NAME, _STATUS.get(raw, "error"), raw, x if finite else None,
                    (qp.objective(x) if finite else float("nan")) + data.offset, int(info.iter),
                    float(info.setup_time), float(info.solve_time), wall,
                    y=y if np.all(np.isfinite(y)) else None, s=data.b - data.A @ x if finite else None,
                    message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"QP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=True, certifies_infeasibility=True, distribution="piqp",
    description="PIQP (proximal interior point, C++), QP")
