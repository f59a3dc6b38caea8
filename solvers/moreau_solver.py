"""Moreau (batched, differentiable conic interior point in Rust, built on Clarabel.rs; optional extra
``[moreau]``, package ``moreau`` with its CPU build ``moreau-cpu``) on the conic problem; LP, SOCP, QP.

Moreau's form is Clarabel's: ``min ½xᵀPx + qᵀx  s.t.  A x + s = b,  s ∈ K`` with K = zero × nonnegative ×
second-order cones in that order — the canonical layout, passed unchanged (P as its full symmetric
matrix, which Moreau requires). Its duals ``z`` follow the canonical sign convention and are returned as
they are. One problem per call through ``moreau.Solver`` (the batched ``CompiledSolver`` pays off for many
problems of one structure at a time, which the benchmark's one-task-per-solve runner does not give it);
warm start is supported by Moreau but not used (every solve is fresh).

Options (native names; :mod:`solvers.profiles`): ``tol_feas``, ``tol_gap_abs`` (the profile's absolute
tolerance) and ``tol_gap_rel`` (relative), ``tol_ktratio`` at ``high`` (as for Clarabel), all in Moreau's
``IPMSettings``; ``max_iter``, ``time_limit`` (s), ``device`` and ``solver`` in its ``Settings``.
``solver = "ipm"`` and ``device = "cpu"`` are fixed unless overridden: Moreau's ``auto`` picks a DAQP-
derived active-set method for small QPs, which ignores the IPM tolerances the profiles set.
Times: Moreau's own ``setup_time`` + ``construction_time`` and ``solve_time`` (s).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import ConicProblem

from .base import Settings, Solution, dist_version
from .clarabel_solver import _STATUS as CLARABEL_STATUS
from .declaration import Accuracy, Backend, OptionNames
from .profiles import native_options

NAME = "moreau"
#: ``min_rel``: Moreau refuses a relative gap tolerance of 0 (the ``high`` profile's), so it gets 1e-16:
#: below double precision, i.e. the absolute tolerance alone decides, as the profile means.
OPTIONS = OptionNames(("tol_feas", "tol_gap_abs"), ("tol_gap_rel",), "time_limit", ("max_iter",),
                      extra_high=(("tol_ktratio", 1e-9),), min_rel=1e-16)
#: Options of Moreau's top-level ``Settings``; every other option goes to its ``IPMSettings``.
TOP_LEVEL = frozenset({"solver", "device", "device_id", "max_iter", "time_limit", "verbose", "auto_tune"})
_FIXED = {"solver": "ipm", "device": "cpu"}

#: Moreau reports Clarabel's statuses (it is built on Clarabel.rs), plus two of its own.
_STATUS = {**CLARABEL_STATUS, "Unsolved": "error", "CallbackTerminated": "error"}


def version() -> str | None:
    # both distributions must be there: `moreau` (the Python API) imports `moreau_cpu` (the solver)
    cpu = dist_version("moreau-cpu")
    return dist_version("moreau") if cpu is not None else None


def solve(problem: ConicProblem, settings: Settings) -> Solution:
    import moreau

    t0 = time.perf_counter()
    opts, notes = native_options(NAME, OPTIONS, settings)
    opts = {**_FIXED, "verbose": settings.verbose, **opts}
    top = {k: v for k, v in opts.items() if k in TOP_LEVEL}
    ipm = {k: v for k, v in opts.items() if k not in TOP_LEVEL}
    unknown = sorted(set(ipm) - set(moreau.IPMSettings.model_fields))  # pydantic drops unknown names: refuse them
    if unknown:
        raise ValueError(f"Moreau has no setting {unknown[0]!r}")
    cfg = moreau.Settings(**top, ipm_settings=moreau.IPMSettings(**ipm))
    cones = moreau.Cones(num_zero_cones=problem.cones.zero, num_nonneg_cones=problem.cones.nonneg,
                         so_cone_dims=list(problem.cones.soc))
    P = problem.P.tocsr() if problem.P is not None else None
    if P is None:
        P = sp.csr_matrix((problem.n, problem.n))
    solver = moreau.Solver(P, problem.c, problem.A.tocsr(), problem.b, cones=cones, settings=cfg)
    t1 = time.perf_counter()
    sol = solver.solve()
    wall = time.perf_counter() - t0
    info = solver.info
    raw = str(info.status)
    x = np.asarray(sol.x, dtype=float)
    finite = x.size == problem.n and bool(np.all(np.isfinite(x)))
    setup = float(getattr(info, "setup_time", 0.0) or 0.0) + float(getattr(info, "construction_time", 0.0) or 0.0)
    return Solution(NAME, _STATUS.get(raw, "error"), raw, x if finite else None,
                    float(info.obj_val) + problem.offset if finite else float("nan"), int(info.iterations),
                    setup if setup > 0 else t1 - t0, float(info.solve_time), wall,
                    y=np.asarray(sol.z, dtype=float), s=np.asarray(sol.s, dtype=float), message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"LP", "SOCP", "QP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=True, certifies_infeasibility=True, distribution="moreau",
    description="Moreau batched conic interior point (Rust, on Clarabel.rs; CPU build), LP/SOCP/QP",
    accuracy=Accuracy(tight_options={"tol_feas": 1e-11, "tol_gap_abs": 1e-11, "tol_gap_rel": 1e-16,
                                     "tol_ktratio": 1e-11}))
