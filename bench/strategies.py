"""Solve strategies for the L∞ methods besides the monolithic SOCP: ``--strategy active-set``.

:func:`run_active_set` wires :func:`formulations.active_set.solve` (solver-agnostic constraint generation)
to a backend of :mod:`solvers` and returns an :class:`~formulations.result.Estimate` whose ``info`` carries
the optimality certificate: ``lower_bound`` ≤ optimum ≤ ``upper_bound`` (SOCP objective units, the same as
the monolithic ``objective``), ``rounds``, ``working_set_size``, ``converged`` and the per-round history.

Method extras (``MethodOptions.extra``): ``initial`` (size of the initial working set, default 16),
``batch`` (motions added per round, default 16), ``tol`` (relative gap, default 1e-6, or the settings
profile's relative tolerance when that is looser), ``atol`` (absolute gap, default 1e-9).
"""

from __future__ import annotations

import time

import numpy as np
from handeye_bench.formulations import active_set, fast_residuals, linf_socp
from handeye_bench.formulations.blocks import Blocks
from handeye_bench.formulations.result import Estimate, failed

from handeye_bench import solvers

#: ``info["kept"]`` and ``info["working_set"]`` are listed up to this many motions (None beyond: a list of
#: 10⁶ indices costs more than the whole active-set solve).
MAX_LISTED = 100_000


def active_set_options(opts) -> dict:
    """initial / batch / tol / atol from the method extras (see the module docstring)."""
    extra = dict(opts.extra)
    tol_profile = opts.settings.tolerance
    tol = active_set.DEFAULT_TOL if tol_profile is None else max(active_set.DEFAULT_TOL, tol_profile.rel)
    return {"initial": int(extra.get("initial", active_set.DEFAULT_INITIAL)),
            "batch": int(extra.get("batch", active_set.DEFAULT_BATCH)),
            "tol": float(extra.get("tol", tol)),
            "atol": float(extra.get("atol", active_set.DEFAULT_ATOL))}


def solve_callable(solver: str, settings):
    """The ``solve`` callable of :func:`formulations.active_set.solve` for one backend."""

    def solve_fn(blocks: Blocks) -> active_set.WorkingSolve:
        t0 = time.perf_counter()
        data = linf_socp(blocks)
        t1 = time.perf_counter()
        sol = solvers.solve(data.conic, solver, settings)
        solve_s = sol.solver_time_s
        if not sol.ok:
            return active_set.WorkingSolve(False, None, float("nan"), sol.status, solve_s, t1 - t0,
                                           sol.iterations, sol.message or sol.raw_status)
        return active_set.WorkingSolve(True, sol.z, float(sol.z[data.n_x]), sol.status, solve_s, t1 - t0,
                                       sol.iterations)

    return solve_fn


def run_active_set(motions, formulation: str, opts, method: str) -> Estimate:
    """``--strategy active-set`` for the L∞ method ``method`` on formulation ``formulation``."""
    solver = opts.solver or solvers.default_solver("SOCP")
    t0 = time.perf_counter()
    model = fast_residuals.model(formulation, motions, **dict(opts.formulation))
    t_model = time.perf_counter() - t0
    res = active_set.solve(model, solve_callable(solver, opts.settings), **active_set_options(opts))
    if res.z is None:
        return failed(method, solver, res.status, res.message, build_s=t_model + res.build_s,
                      solve_s=res.solve_s, total_s=time.perf_counter() - t0)
    R, t = model.recover(res.z)
    scale = model.scale(res.z[: model.n_vars])
    residuals = res.raw_residuals / scale
    total = time.perf_counter() - t0
    W = np.sort(model.kept[res.working_set])
    info = {
        "strategy": "active-set",
        "kept": model.kept.tolist() if model.n <= MAX_LISTED else None,
        "lower_bound": res.lower,
        "upper_bound": res.upper,
        "gap_rel": (res.upper - res.lower) / res.lower if res.lower > 0 else float("inf"),
        "converged": res.converged,
        "rounds": res.rounds,
        "working_set_size": int(len(W)),
        "working_set": W.tolist() if len(W) <= MAX_LISTED else None,
        "n_kept": int(model.n),
        "history": res.history,
        "max_residual": float(residuals.max()),
        "model_s": t_model,
        "message": res.message,
    }
    status = res.status if res.converged or res.status != "optimal" else "inaccurate"
    return Estimate(R, t, method, solver, status, objective=res.upper, iterations=res.iterations,
                    build_s=t_model + res.build_s, solve_s=res.solve_s, total_s=total, residuals=residuals,
                    info=info)
