"""Clarabel (interior point, Rust) on the conic problem, which is Clarabel's own form.

Reuse (``Settings.reuse``) is opt-in here: Clarabel can update P, q, A and b on a fixed structure, but the
update keeps the equilibration computed from the first data, so an updated solver's answer depends on
which data it saw first (by up to 3.4e-6, measured). With the option ``equilibrate_enable = False`` the
updated solve is bit-identical to a fresh one (tested), and only then is a solver kept and reused
(:data:`REUSE`, through :func:`solvers.cache.borrow`).

PSD blocks (SDPs): Clarabel's ``PSDTriangleConeT`` takes the scaled *upper* triangle, column-major; the
canonical rows (scaled lower triangle, :mod:`formulations.psd`) are permuted to it and the slack and dual
mapped back. SDPs are never reused (the relaxations are few and small).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import Cones, ConicProblem
from handeye_bench.formulations.psd import row_order

from .base import Settings, Solution, dist_version
from .cache import BoundedCache, borrow, memo
from .declaration import Accuracy, Backend, OptionNames, ReusePolicy
from .profiles import native_options

NAME = "clarabel"
OPTIONS = OptionNames(("tol_feas", "tol_gap_abs"), ("tol_gap_rel",), "time_limit", ("max_iter",),
                      extra_high=(("tol_ktratio", 1e-9),))
#: Clarabel's update keeps the equilibration it computed from the first data, which moved answers by up
#: to 3.4e-6 depending on the order of the data (measured); with ``equilibrate_enable = False`` an updated
#: solver gives the bits of a fresh one (tested). Reuse is therefore opt-in through that option.
REUSE = ReusePolicy(frozenset({"LP", "SOCP", "QP"}), lambda opts: opts.get("equilibrate_enable", True) is False,
                    "bit-identical to a fresh solve only with equilibrate_enable = False")

_STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "inaccurate",
    "PrimalInfeasible": "infeasible",
    "DualInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible",
    "AlmostDualInfeasible": "infeasible",
    "MaxIterations": "max_iter",
    "MaxTime": "time_limit",
    "NumericalError": "error",
    "InsufficientProgress": "inaccurate",
}


def version() -> str | None:
    return dist_version("clarabel")


def make_settings(settings: Settings):
    """Clarabel settings for a profile (names from :data:`OPTIONS`; options override them), built afresh on
    each solve (~4 µs)."""
    import clarabel

    s = clarabel.DefaultSettings()
    s.verbose = settings.verbose
    opts, _ = native_options(NAME, OPTIONS, settings)
    for key, value in opts.items():
        if not hasattr(s, key):
            raise ValueError(f"unknown Clarabel setting {key!r}")
        setattr(s, key, value)
    return s


def cones_of(problem: ConicProblem) -> list:
    return _cones(problem.cones)


@memo("cones")
def _cones(cones: Cones) -> list:
    import clarabel

    out = []
    if cones.zero:
        out.append(clarabel.ZeroConeT(cones.zero))
    if cones.nonneg:
        out.append(clarabel.NonnegativeConeT(cones.nonneg))
    out.extend(clarabel.SecondOrderConeT(k) for k in cones.soc)
    # PSD blocks: rows reordered from the canonical lower triangle in :func:`_solve_psd`
    out.extend(clarabel.PSDTriangleConeT(n) for n in cones.psd)
    return out


def p_upper(problem: ConicProblem) -> sp.csc_matrix:
    if problem.P is None:
        return _empty(problem.n)
    return sp.triu(problem.P, format="csc")


@memo("empty_p")
def _empty(n: int) -> sp.csc_matrix:
    return sp.csc_matrix((n, n))


#: Solvers kept per thread for ``Settings.reuse`` (only with equilibration off; see :data:`REUSE`).
CACHE: BoundedCache[tuple, object] = BoundedCache("solvers", per_thread=True)


def solve(problem: ConicProblem, settings: Settings) -> Solution:
    import clarabel

    t0 = time.perf_counter()
    if problem.cones.psd:  # SDP: reorder the PSD rows (never reused: REUSE lists no SDP)
        return _solve_psd(problem, settings, t0)
    P, c, b, A = p_upper(problem), problem.c, problem.b, problem.A
    key = REUSE.key(problem, settings, settings.options, P)
    with borrow(CACHE, key) as loan:
        if loan.reused:
            solver = loan.solver
            solver.update(P=P, q=c, A=A, b=b) if problem.P is not None else solver.update(q=c, A=A, b=b)
        else:
            solver = clarabel.DefaultSolver(P, c, A, b, cones_of(problem), make_settings(settings))
        t1 = time.perf_counter()
        sol = solver.solve()
        wall = time.perf_counter() - t0
        raw = str(sol.status)
        status = _STATUS.get(raw, "error")
        info = solver.get_info() if hasattr(solver, "get_info") else None
        setup = getattr(info, "setup_time", None) if info is not None else None
        out = Solution(
            NAME, status, raw, np.array(sol.x), float(sol.obj_val) + problem.offset, int(sol.iterations),
            float(setup) if setup is not None else t1 - t0, float(sol.solve_time), wall,
            y=np.array(sol.z), s=np.array(sol.s), message="reused solver" if loan.reused else "")
        loan.status = status
        loan.solver = solver if solver.is_data_update_allowed() else None
    return out


def _solve_psd(problem: ConicProblem, settings: Settings, t0: float) -> Solution:
    """A problem with PSD blocks: rows permuted to Clarabel's triangle order, slack and dual mapped back."""
    import clarabel

    c = problem.cones
    order = row_order(problem.m, c.psd_start, c.psd)
    solver = clarabel.DefaultSolver(p_upper(problem), problem.c, problem.A[order].tocsc(), problem.b[order],
                                    cones_of(problem), make_settings(settings))
    t1 = time.perf_counter()
    sol = solver.solve()
    wall = time.perf_counter() - t0
    raw = str(sol.status)
    y, s = np.empty(problem.m), np.empty(problem.m)
    y[order], s[order] = np.array(sol.z), np.array(sol.s)
    return Solution(NAME, _STATUS.get(raw, "error"), raw, np.array(sol.x), float(sol.obj_val) + problem.offset,
                    int(sol.iterations), t1 - t0, float(sol.solve_time), wall, y=y, s=s)


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"LP", "SOCP", "QP", "SDP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=False,  # no setup time in its info: setup_s is the measured constructor wall
    reuse=REUSE, distribution="clarabel", description="Clarabel interior point (Rust), LP/SOCP/QP/SDP",
    # tightest: gap ≈ 1e-13 on the battery's SOCPs (the default SOCP backend: the battery's reference point)
    accuracy=Accuracy(tight_options={"tol_feas": 1e-11, "tol_gap_abs": 1e-11, "tol_gap_rel": 0.0,
                                     "tol_ktratio": 1e-11}))
