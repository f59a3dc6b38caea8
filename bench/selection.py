"""Glue for ``--select batch|support --threshold e``: Algorithm 1 (:mod:`formulations.selection`) around
the L∞ SOCP of a formulation on a conic backend, returning one :class:`Estimate`.

``opts.extra``: ``select`` ("batch" or "support"), ``threshold`` (float, required; the units of the
formulation's residuals, see :mod:`formulations.selection`), optional ``min_kappa``. ``Estimate.info``
gets ``kept`` / ``removed`` (indices into the input motions), ``dropped`` (left out by the formulation),
``rounds`` (one dict per solve: motions, delta, removed) and ``select`` / ``threshold``. Timings sum over
rounds: ``build_s`` = block + cone assembly, ``solve_s`` = the backend's own solve times.
"""

from __future__ import annotations

import time

import numpy as np
from handeye_bench.formulations import FORMULATIONS, linf_socp
from handeye_bench.formulations.blocks import Blocks
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.motions import DEFAULT_MIN_KAPPA, Motions
from handeye_bench.formulations.result import Estimate, failed
from handeye_bench.formulations.selection import MODES, select_motions

from handeye_bench import solvers


class _SolveFailed(Exception):
    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status = status


def run_selected(motions: Motions, formulation: str, opts, method: str) -> Estimate:
    """Algorithm 1 with ``opts`` (a :class:`bench.methods.MethodOptions`) on formulation ``formulation``."""
    mode = opts.extra.get("select")
    if mode not in MODES:
        raise HandEyeError(f"unknown --select {mode!r}: use 'batch' or 'support'")
    threshold = opts.extra.get("threshold")
    if threshold is None:
        raise HandEyeError(f"--select {mode} needs --threshold e (the largest acceptable motion residual)")
    try:
        threshold = float(threshold)
    except (TypeError, ValueError):
        raise HandEyeError(f"--threshold must be a number, got {threshold!r}") from None
    solver = opts.solver or solvers.default_solver("SOCP")
    t_start = time.perf_counter()
    times: dict = {"build_s": 0.0, "solve_s": 0.0, "iterations": 0, "status": "optimal"}

    def build(m: Motions) -> Blocks:
        t0 = time.perf_counter()
        blocks = FORMULATIONS[formulation](m, **dict(opts.formulation))
        times["build_s"] += time.perf_counter() - t0
        return blocks

    def solve(blocks: Blocks) -> np.ndarray:
        t0 = time.perf_counter()
        data = linf_socp(blocks)
        times["build_s"] += time.perf_counter() - t0
        sol = solvers.solve(data.conic, solver, opts.settings)
        times["solve_s"] += sol.solver_time_s
        times["iterations"] += sol.iterations or 0
        times["status"] = sol.status  # the final round's status is the estimate's
        if not sol.ok:
            raise _SolveFailed(sol.status, sol.message or sol.raw_status)
        return sol.z

    try:
        res = select_motions(motions, build, solve, threshold, mode,
                             float(opts.extra.get("min_kappa", DEFAULT_MIN_KAPPA)))
    except _SolveFailed as exc:
        return failed(method, solver, exc.status, f"solver failed during motion selection: {exc}",
                      build_s=times["build_s"], solve_s=times["solve_s"],
                      total_s=time.perf_counter() - t_start)
    R, t = res.blocks.recover(res.x)
    rounds = [{"motions": r.n_motions, "delta": r.delta, "removed": list(r.removed)} for r in res.rounds]
    info = {"select": mode, "threshold": threshold, "kept": res.kept.tolist(),
            "removed": res.removed.tolist(), "dropped": res.dropped.tolist(), "rounds": rounds}
    return Estimate(R, t, method, solver, times["status"], objective=res.delta,
                    iterations=times["iterations"], build_s=times["build_s"], solve_s=times["solve_s"],
                    total_s=time.perf_counter() - t_start, residuals=res.blocks.residuals(res.x), info=info)
