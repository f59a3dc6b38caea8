"""Clarabel (interior point, Rust) on the canonical cone data, which is Clarabel's own form."""

from __future__ import annotations

import time
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version

import numpy as np
import scipy.sparse as sp

from formulations.cone import ConeData

from .base import Settings, Solution
from .profiles import native_options

NAME = "clarabel"
PROBLEM_CLASSES = frozenset({"LP", "SOCP", "QP"})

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
    try:
        return _dist_version("clarabel")
    except PackageNotFoundError:
        return None


def make_settings(settings: Settings):
    """Clarabel settings for a profile (names from :mod:`solvers.profiles`; options override them)."""
    import clarabel

    s = clarabel.DefaultSettings()
    s.verbose = settings.verbose
    opts, _ = native_options(NAME, settings)
    for key, value in opts.items():
        if not hasattr(s, key):
            raise ValueError(f"unknown Clarabel setting {key!r}")
        setattr(s, key, value)
    return s


def cones_of(data: ConeData) -> list:
    import clarabel

    cones = []
    if data.cones.zero:
        cones.append(clarabel.ZeroConeT(data.cones.zero))
    if data.cones.nonneg:
        cones.append(clarabel.NonnegativeConeT(data.cones.nonneg))
    cones.extend(clarabel.SecondOrderConeT(k) for k in data.cones.soc)
    return cones


def p_upper(data: ConeData) -> sp.csc_matrix:
    if data.P is None:
        return sp.csc_matrix((data.n, data.n))
    return sp.triu(data.P, format="csc")


def solve(data: ConeData, settings: Settings) -> Solution:
    import clarabel

    t0 = time.perf_counter()
    solver = clarabel.DefaultSolver(p_upper(data), np.asarray(data.c, dtype=float), data.A,
                                    np.asarray(data.b, dtype=float), cones_of(data), make_settings(settings))
    t1 = time.perf_counter()
    sol = solver.solve()
    wall = time.perf_counter() - t0
    raw = str(sol.status)
    status = _STATUS.get(raw, "error")
    info = solver.get_info() if hasattr(solver, "get_info") else None
    setup = getattr(info, "setup_time", None) if info is not None else None
    return Solution(
        NAME, status, raw, np.array(sol.x), float(sol.obj_val) + data.offset, int(sol.iterations),
        float(setup) if setup is not None else t1 - t0, float(sol.solve_time), wall,
        y=np.array(sol.z), s=np.array(sol.s))
