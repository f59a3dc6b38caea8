"""In-process timing of one method on seeded synthetic data (``handeye-bench time``, the scaling study).

What is timed: **data → X**, i.e. :func:`bench.methods.estimate` on ready :class:`Motions` (the degeneracy
check, dual quaternions, cone-data assembly, the solve and the recovery). Data generation is excluded:
the synthetic motions are drawn once, and every repeat gets a *fresh* ``Motions`` object over the same
arrays, so that nothing cached on the motions (dual quaternions, κ_t) carries over from one repeat to the
next. ``warmup`` untimed runs come first (imports, solver first-call costs, cached CSC structures).

Alongside the wall time, the solver's own reported time (``Estimate.solve_s``) and the assembly time
(``Estimate.build_s``) are summarised. Peak memory is measured in a separate, untimed run under
:mod:`tracemalloc` (Python and numpy allocations; memory a native solver allocates itself is not seen).

Benchmark hygiene: the machine may set ``OPENBLAS_CORETYPE`` / ``OPENBLAS_L2_SIZE`` (see the environment
notes); the record carries both variables and threadpoolctl's view of the BLAS so that a reader knows
which kernel ran. Unset both in the shell of a timing command (not in tests or CI) to time a current BLAS.
"""

from __future__ import annotations

import gc
import os
import time
import tracemalloc
from collections.abc import Mapping
from typing import Any

import numpy as np

from bench.methods import MethodOptions, estimate, get_method
from bench.synthetic import synthetic_motions
from formulations.motions import Motions
from solvers.base import Settings

DEFAULT_SIGMA_R = 0.01  # rad
DEFAULT_SIGMA_T = 0.01  # m


def fresh(m: Motions) -> Motions:
    """A new Motions over the same arrays (no cached dual quaternions or κ_t)."""
    return Motions(m.RA, m.tA, m.RB, m.tB)


def blas_record() -> dict[str, Any]:
    """OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE as set, and the BLAS kernel threadpoolctl sees."""
    out: dict[str, Any] = {k.lower(): os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    try:
        from threadpoolctl import threadpool_info

        blas = [d for d in threadpool_info() if d.get("user_api") == "blas"]
        if blas:
            out.update(blas_version=blas[0].get("version"), blas_architecture=blas[0].get("architecture"),
                       blas_threads=blas[0].get("num_threads"), blas=blas[0].get("internal_api"))
    except Exception:  # noqa: BLE001 — the record is informative only
        pass
    return out


def _pct(a: list[float], p: float) -> float:
    return float(np.percentile(np.asarray(a, dtype=float), p)) if a else float("nan")


def time_method(method: str, *, solver: str | None = None, strategy: str = "monolithic", motions: int = 10,
                repeats: int = 20, seed: int = 0, sigma_r: float = DEFAULT_SIGMA_R,
                sigma_t: float = DEFAULT_SIGMA_T, warmup: int = 1, settings: Settings | None = None,
                extra: Mapping[str, Any] | None = None, memory: bool = False,
                data: Motions | None = None) -> dict[str, Any]:
    """Time ``method`` ``repeats`` times on one seeded synthetic data set; returns the JSON record of
    ``handeye-bench time --json`` (keys ``wall_median_s``, ``wall_p10_s``, ``wall_p90_s``,
    ``solver_median_s``, ``build_median_s``, ``repeats``, ``method``, ``solver``, ``motions``, …)."""
    if repeats < 1:
        raise ValueError("repeats must be >= 1")
    m = get_method(method)
    base = data if data is not None else synthetic_motions(motions, sigma_r, sigma_t, seed).motions
    ex = dict(extra or {})
    if m.family == "linf":
        ex["strategy"] = strategy
    elif strategy != "monolithic":
        from formulations.errors import HandEyeError

        raise HandEyeError(f"--strategy {strategy} applies to the L-infinity methods only, not {method!r}")
    opts = MethodOptions(solver=solver, settings=settings or Settings(), extra=ex)
    last = None
    for _ in range(max(warmup, 0)):
        last = estimate(fresh(base), method, opts)
    wall, solve, build = [], [], []
    gc_was = gc.isenabled()
    gc.collect()
    gc.disable()  # a collection inside one repeat would be charged to that repeat
    try:
        for _ in range(repeats):
            mo = fresh(base)
            t0 = time.perf_counter()
            last = estimate(mo, method, opts)
            wall.append(time.perf_counter() - t0)
            solve.append(last.solve_s)
            build.append(last.build_s)
    finally:
        if gc_was:
            gc.enable()
    rec: dict[str, Any] = {
        "method": method,
        "solver": last.solver if last is not None else (solver or m.default_solver),
        "strategy": strategy if m.family == "linf" else None,
        "motions": int(base.n),
        "repeats": repeats,
        "warmup": warmup,
        "seed": seed,
        "sigma_r": sigma_r,
        "sigma_t": sigma_t,
        "status": last.status,
        "wall_median_s": float(np.median(wall)),
        "wall_p10_s": _pct(wall, 10),
        "wall_p90_s": _pct(wall, 90),
        "wall_min_s": float(np.min(wall)),
        "solver_median_s": float(np.median(solve)),
        "solver_p10_s": _pct(solve, 10),
        "solver_p90_s": _pct(solve, 90),
        "build_median_s": float(np.median(build)),
        "wall_over_solver": float(np.median(wall) / np.median(solve)) if np.median(solve) > 0 else None,
    }
    info = last.info or {}
    for key in ("rounds", "working_set_size", "lower_bound", "upper_bound", "converged"):
        if key in info:
            rec[key] = info[key]
    if memory:
        rec["peak_mem_mib"] = peak_memory_mib(base, method, opts)
    rec.update(blas_record())
    return rec


def peak_memory_mib(base: Motions, method: str, opts: MethodOptions) -> float:
    """Peak traced allocation (MiB) of one data → X run above what was allocated before it."""
    mo = fresh(base)
    gc.collect()
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        estimate(mo, method, opts)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return (peak - before) / 2**20
