"""Clarabel (interior point, Rust) on the canonical cone data, which is Clarabel's own form.

Reuse (``Settings.reuse``) is opt-in here: Clarabel can update P, q, A and b on a fixed structure, but the
update keeps the equilibration computed from the first data, so an updated solver's answer depends on
which data it saw first (by up to 3.4e-6, measured). With the option ``equilibrate_enable = False`` the
updated solve is bit-identical to a fresh one (tested), and only then is a solver kept and reused.
"""

from __future__ import annotations

import time
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.cone import ConeData

from .base import Settings, Solution, dist_version
from .profiles import native_options
from .reuse import MAX_NNZ, SolverCache, structure_key

NAME = "clarabel"
PROBLEM_CLASSES = frozenset({"LP", "SOCP", "QP"})
SETUP_REPORTED = False  # no setup time in its info: setup_s is the measured constructor wall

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
    """Clarabel settings for a profile (names from :mod:`solvers.profiles`; options override them).

    Cached per distinct ``Settings`` (Clarabel copies them into each solver), since building the settings
    object costs about as much as a small solve's setup.
    """
    key = settings.cache_key
    if key is None:  # unhashable option values: build afresh
        return _build_settings(settings)
    if key not in _SETTINGS:
        if len(_SETTINGS) > 32:
            _SETTINGS.clear()
        _SETTINGS[key] = _build_settings(settings)
    return _SETTINGS[key]


_SETTINGS: dict[tuple, object] = {}


def _build_settings(settings: Settings):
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
    return _cones(data.cones)


@lru_cache(maxsize=64)
def _cones(data_cones) -> list:
    import clarabel

    cones = []
    if data_cones.zero:
        cones.append(clarabel.ZeroConeT(data_cones.zero))
    if data_cones.nonneg:
        cones.append(clarabel.NonnegativeConeT(data_cones.nonneg))
    cones.extend(clarabel.SecondOrderConeT(k) for k in data_cones.soc)
    return cones


def p_upper(data: ConeData) -> sp.csc_matrix:
    if data.P is None:
        return _empty(data.n)
    return sp.triu(data.P, format="csc")


@lru_cache(maxsize=16)
def _empty(n: int) -> sp.csc_matrix:
    return sp.csc_matrix((n, n))


#: Solvers kept per thread for ``Settings.reuse`` (only with equilibration off; see :func:`solve`).
CACHE = SolverCache(8)


def _reusable(settings: Settings) -> bool:
    # Clarabel's update keeps the equilibration it computed from the first data, which moved answers by
    # up to 3.4e-6 depending on the order of the data (measured); with ``equilibrate_enable = False`` an
    # updated solver gives the bits of a fresh one (tested). Reuse is therefore opt-in through that option.
    return (settings.reuse and settings.options.get("equilibrate_enable", True) is False
            and settings.cache_key is not None)


def solve(data: ConeData, settings: Settings) -> Solution:
    import clarabel

    t0 = time.perf_counter()
    P, c, b = p_upper(data), np.asarray(data.c, dtype=float), np.asarray(data.b, dtype=float)
    reuse = _reusable(settings) and len(data.A.indices) <= MAX_NNZ
    key = (structure_key(data, data.A, P), settings.cache_key) if reuse else None
    solver = CACHE.get(key) if reuse else None
    reused = solver is not None
    if reused:
        solver.update(P=P, q=c, A=data.A, b=b) if data.P is not None else solver.update(q=c, A=data.A, b=b)
    else:
        solver = clarabel.DefaultSolver(P, c, data.A, b, cones_of(data), make_settings(settings))
    t1 = time.perf_counter()
    sol = solver.solve()
    wall = time.perf_counter() - t0
    raw = str(sol.status)
    status = _STATUS.get(raw, "error")
    info = solver.get_info() if hasattr(solver, "get_info") else None
    setup = getattr(info, "setup_time", None) if info is not None else None
    out = Solution(
        NAME, status, raw, np.array(sol.x), float(sol.obj_val) + data.offset, int(sol.iterations),
        float(setup) if setup is not None else t1 - t0, float(sol.solve_time), wall,
        y=np.array(sol.z), s=np.array(sol.s), message="reused solver" if reused else "")
    if reuse:
        if status != "optimal" or not solver.is_data_update_allowed():
            CACHE.drop(key)  # a failed solve is not kept
        elif not reused:
            CACHE.keep(key, solver)
    return out
