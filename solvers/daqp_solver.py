"""DAQP (dual active-set, C) on the canonical QP data through its own Python API; QP only.

DAQP solves ``min ½xᵀHx + fᵀx  s.t.  b_l ≤ A x ≤ b_u`` with dense H and A. The canonical equalities are
rows with ``sense = 5`` (equality) and ``b_l = b_u = b_eq``, the nonnegative rows inequalities with
``b_l = −∞, b_u = h`` (:mod:`solvers.qp_layout`). DAQP's multipliers ``λ`` satisfy
``H x + f + Aᵀ λ = 0`` with λ ≥ 0 on active upper bounds — the canonical convention, returned unchanged.

DAQP needs a positive definite H for its plain active-set iteration; the L2 problems' Hessians are only
semidefinite when the data is noise-free (rank-deficient), where DAQP's automatic proximal
regularisation (its default ``eps_prox < 0``) takes over. Options (:mod:`solvers.profiles`): the
profile's absolute tolerance goes to ``primal_tol`` and ``dual_tol`` (DAQP has no relative ones),
``time_limit`` (s; DAQP checks it between iterations, so an answer that overran it is recorded as
``time_limit``) and ``iter_limit``. Times: DAQP's ``setup_time`` and ``solve_time`` (s). Warm start
(``primal_start``/``dual_start``) is supported by DAQP but not used.
"""

from __future__ import annotations

import time

import numpy as np
from handeye_bench.formulations.conic import ConicProblem

from .base import Settings, Solution, dist_version
from .declaration import Backend, OptionNames
from .profiles import native_options
from .qp_layout import qp_parts

NAME = "daqp"
# DAQP (active set): primal_tol / dual_tol are absolute; it has no relative tolerance.
OPTIONS = OptionNames(("primal_tol", "dual_tol"), (), "time_limit", ("iter_limit",))

#: DAQP exit flags (daqp/include/constants.h): 1 optimal, 2 soft optimal, -1 infeasible, -2 cycling,
#: -3 unbounded, -4 iteration limit, -5 non-convex, -6 overdetermined initial active set, -7 time limit.
_STATUS = {1: "optimal", 2: "optimal", -1: "infeasible", -2: "error", -3: "infeasible", -4: "max_iter",
           -5: "error", -6: "error", -7: "time_limit"}
_EQUALITY = 5  # sense flag: active + immutable


def version() -> str | None:
    return dist_version("daqp")


def solve(data: ConicProblem, settings: Settings) -> Solution:
    import daqp

    t0 = time.perf_counter()
    qp = qp_parts(data)
    A, lower, upper = qp.stacked()
    sense = np.zeros(len(upper), dtype=np.int32)
    sense[:qp.k_eq] = _EQUALITY
    opts, notes = native_options(NAME, OPTIONS, settings)
    x, fval, flag, info = daqp.solve(qp.P.toarray(), qp.c, A.toarray(), upper, lower, sense, **opts)
    wall = time.perf_counter() - t0
    status = _STATUS.get(int(flag), "error")
    setup_s, solve_s = float(info.get("setup_time", 0.0)), float(info.get("solve_time", 0.0))
    if status == "optimal" and settings.time_limit is not None and setup_s + solve_s > settings.time_limit:
        # DAQP checks its limit between iterations, so a one-step solve can overrun it and still say
        # "optimal"; recorded as time_limit like a solver that stopped, so a limit means the same everywhere
        status = "time_limit"
        notes.append(f"DAQP took {setup_s + solve_s:.3g} s > time_limit {settings.time_limit:g} s")
    x = np.asarray(x, dtype=float)
    finite = np.all(np.isfinite(x))
    lam = np.asarray(info.get("lam", np.full(len(upper), np.nan)), dtype=float).reshape(-1)
    return Solution(NAME, status, str(int(flag)), x if finite else None,
                    (qp.objective(x) if finite else float("nan")) + data.offset,
                    int(info.get("iterations", 0)), setup_s, solve_s, wall,
                    y=lam if len(lam) == len(upper) and np.all(np.isfinite(lam)) else None,
                    s=data.b - data.A @ x if finite else None, message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"QP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=True, certifies_infeasibility=False, distribution="daqp",
    description="DAQP (dual active set, C), QP")
