"""OSQP (operator splitting, ADMM, C) on the canonical QP data through its own Python API; QP only.

OSQP solves ``min ½xᵀPx + qᵀx  s.t.  l ≤ A x ≤ u`` with P upper triangular. The canonical equalities
become rows with ``l = u = b_eq``, the nonnegative rows ``−∞ ≤ G x ≤ h`` (:mod:`solvers.qp_layout`).
OSQP's duals satisfy ``P x + q + Aᵀ y = 0`` with y ≥ 0 where an upper bound is active — the canonical
convention, so its ``y`` is returned unchanged, rows in canonical order. Warm start is supported by OSQP
but not used (every solve is fresh, so answers do not depend on the order of the problems).

Options (native names, :mod:`solvers.profiles`): ``eps_abs``, ``eps_rel`` (profile tolerances),
``time_limit`` (s; 0 = none), ``max_iter``, ``polishing`` (on at ``high`` when there are inequality rows:
a first-order method alone rarely reaches 1e-9 on them; equality-only QPs reach it without).
Times: OSQP's own ``setup_time`` and ``solve_time`` (s).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import ConicProblem

from .base import Settings, Solution, dist_version
from .declaration import Backend, OptionNames
from .profiles import native_options
from .qp_layout import qp_parts

NAME = "osqp"
OPTIONS = OptionNames(("eps_abs",), ("eps_rel",), "time_limit", ("max_iter",), extra_high=(("polishing", True),))

_STATUS = {"OSQP_SOLVED": "optimal", "OSQP_SOLVED_INACCURATE": "inaccurate",
           "OSQP_PRIMAL_INFEASIBLE": "infeasible", "OSQP_PRIMAL_INFEASIBLE_INACCURATE": "infeasible",
           "OSQP_DUAL_INFEASIBLE": "infeasible", "OSQP_DUAL_INFEASIBLE_INACCURATE": "infeasible",
           "OSQP_MAX_ITER_REACHED": "max_iter", "OSQP_TIME_LIMIT_REACHED": "time_limit",
           "OSQP_NON_CVX": "error", "OSQP_SIGINT": "error", "OSQP_UNSOLVED": "error"}


def version() -> str | None:
    return dist_version("osqp")


def solve(data: ConicProblem, settings: Settings) -> Solution:
    import osqp

    t0 = time.perf_counter()
    qp = qp_parts(data)
    A, lower, upper = qp.stacked()
    opts, notes = native_options(NAME, OPTIONS, settings)
    opts.setdefault("verbose", settings.verbose)
    if not qp.k_ineq and "polishing" not in settings.options:
        # polishing refines the active inequalities; with none it only prints "Polishing not needed"
        # to stdout (OSQP 1.1 prints it even with verbose off, which would corrupt --json output)
        opts.pop("polishing", None)
    solver = osqp.OSQP()
    solver.setup(sp.triu(qp.P, format="csc"), qp.c, A, lower, upper, **opts)
    res = solver.solve(raise_error=False)
    wall = time.perf_counter() - t0
    info = res.info
    raw = osqp.SolverStatus(int(info.status_val)).name
    x = np.array(res.x, dtype=float)
    y = np.array(res.y, dtype=float)
    finite = np.all(np.isfinite(x))
    obj = qp.objective(x) if finite else float("nan")
    return Solution(NAME, _STATUS.get(raw, "error"), raw, x if finite else None, obj + data.offset,
                    int(info.iter), float(info.setup_time), float(info.solve_time), wall,
                    y=y if np.all(np.isfinite(y)) else None, s=data.b - data.A @ x if finite else None,
                    message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"QP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=True, certifies_infeasibility=True, distribution="osqp",
    description="OSQP (operator splitting, ADMM, C), QP")
