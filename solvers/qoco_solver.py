"""QOCO (primal-dual interior point for SOCPs with a quadratic objective, C) on the canonical cone data.

QOCO's form is ``min ½xᵀPx + cᵀx  s.t.  A x = b,  G x + s = h,  s ∈ K`` with K = nonneg × SOCs, as in
ECOS: the zero-cone rows become ``A x = b`` and the nonnegative and SOC rows (already in QOCO's order,
``l`` then ``q``) become ``G x + s = h``. Its duals satisfy ``P x + c + Aᵀy + Gᵀz = 0`` with z ∈ K (the
canonical convention), so ``y = [y_eq; z]`` in canonical row order. QOCO takes LPs, SOCPs and QPs; it has
no time limit and no infeasibility certificate (a problem without solution ends at the iteration cap or
with a numerical error, both failure records).

The Python package's ``QOCO.setup`` converts every matrix with ``astype`` and rebuilds the upper triangle
of P; where :func:`solvers.fast_paths.enabled` says so (a validated QOCO, not switched off) this module hands
QOCO's extension the CSC arrays of the cached row split directly (:func:`solvers.fast_paths.qoco_solve`);
otherwise it goes through ``qoco.QOCO.setup`` / ``solve``. Nothing is kept between solves (no shared buffers,
so nothing to lock).

No solver reuse (``Settings.reuse`` is ignored here, :data:`REUSE`): QOCO can take new matrix values and
vectors on a fixed structure (``update_matrix_data`` / ``update_vector_data``), but an updated solver does not
always return the bits of a fresh one, even with ``ruiz_iters = 0`` (no data-dependent scaling): some solves
leave state in the solver that the next solve starts from. Measured on QOCO 0.3.2 over the 28 camodocal
windows of the ``real`` test set (linf-kron, profile ``high``): solving window Q and then window P on the
updated solver differed from a fresh solve of P in 51 of 702 ordered pairs (x by up to 4.1e-6, the objective
by up to 1.7e-10, the iteration count by up to 8), and re-solving the *same* window on its own updated solver
differed in 3 of 28; every difference came after one of three windows (20, 25, 27), whose solve leaves a state
the Python interface does not expose (the same sweep at ``default`` and ``low``, and for linf-dq at every
profile, found no difference: the state is rare, but not predictable), so no rule on the inputs can tell a
safe update from an unsafe one. QPs differed too (an updated solver reported 1 iteration where a fresh one
reported 0, on 42 of 96 L2 problems at ``high``; LPs were not measured apart, and are not reused either).
Every solve therefore builds its solver (about 45 µs more per solve at N = 10 than an update); the results do
not depend on the order of the problems (tested in ``tests/solvers/test_reuse.py``).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import ConicProblem

from . import fast_paths
from .base import Settings, Solution, dist_version
from .cache import memo
from .declaration import Accuracy, Backend, OptionNames, ReusePolicy
from .profiles import native_options
from .row_split import split_plan

NAME = "qoco"
#: QOCO: abstol/reltol bound the residuals and the gap (its defaults 1e-7); no time limit.
OPTIONS = OptionNames(("abstol",), ("reltol",), None, ("max_iters",))
#: Never reused: an updated solver's answer depends on what it solved before (module docstring).
REUSE = ReusePolicy(why="not bit-identical: an updated QOCO 0.3.2 solver differed from a fresh one on 51 of 702 "
                        "ordered pairs of camodocal windows (linf-kron, high; x by up to 4.1e-6, iterations by "
                        "up to 8) without Ruiz equilibration; on L2 QPs an updated solver reported 1 iteration where a "
                        "fresh one reported 0 (42 of 96 problems at high)")

# QOCO's exit codes (qoco_status in the C sources, listed by the Python interface's ``solvecodes``).
_STATUS = {"QOCO_SOLVED": "optimal", "QOCO_SOLVED_INACCURATE": "inaccurate", "QOCO_MAX_ITER": "max_iter",
           "QOCO_NUMERICAL_ERROR": "error", "QOCO_UNSOLVED": "error"}


def version() -> str | None:
    return dist_version("qoco")


@memo("backends")
def _codes() -> tuple[str, ...]:
    """QOCO's exit-code names, indexed by code (the public interface's list)."""
    import qoco  # optional dependency: imported on use

    return tuple(qoco.QOCO().solvecodes)


def solve(problem: ConicProblem, settings: Settings, fast: bool | None = None) -> Solution:
    """``fast`` None: the extension fast path where :func:`solvers.fast_paths.enabled` says so; True/False
    force one path (tests)."""
    t0 = time.perf_counter()
    fast = fast_paths.enabled("qoco") if fast is None else fast
    k = problem.cones.zero
    m, n = problem.m - k, problem.n
    c, b = problem.c, problem.b
    opts, notes = native_options(NAME, OPTIONS, settings)
    Pu = sp.triu(problem.P, format="csc") if problem.P is not None else None
    q = np.asarray(problem.cones.soc, dtype=np.int32)  # the SOC sizes, as QOCO takes them
    (order, n_top), (Ap, Ai), (Gp, Gi) = split_plan(problem, k, np.int32)
    vals = problem.A.data.take(order)
    nonneg = int(problem.cones.nonneg)
    if fast:
        P = None if Pu is None else (Pu.data.astype(float), Pu.indices.astype(np.int32), Pu.indptr.astype(np.int32))
        A = (vals[:n_top], Ai, Ap) if k else None
        G = (vals[n_top:], Gi, Gp) if m else None
        res = fast_paths.qoco_solve(n, m, k, P, c, A, b[:k], G, b[k:], nonneg, q, opts, settings.verbose)
        raw = _codes()[res.status] if 0 <= res.status < len(_codes()) else f"status {res.status}"
    else:
        import qoco  # optional dependency: imported on use

        Am = sp.csc_matrix((vals[:n_top], Ai, Ap), shape=(k, n)) if k else None
        Gm = sp.csc_matrix((vals[n_top:], Gi, Gp), shape=(m, n)) if m else None
        solver = qoco.QOCO()
        solver.setup(n, m, k, Pu, c.copy(), Am, b[:k].copy(), Gm, b[k:].copy(), nonneg, len(q), q,
                     verbose=bool(settings.verbose), **opts)
        unknown = [key for key in opts if not hasattr(solver.settings, key)]  # setup ignores them: refuse
        if unknown:
            raise AttributeError(f"QOCO has no setting {unknown[0]!r}")
        res = solver.solve()
        raw = res.status
    wall = time.perf_counter() - t0
    x = np.array(res.x, dtype=float)
    y = np.concatenate((res.y[:k], res.z)).astype(float, copy=False)
    s = np.concatenate((np.zeros(k), res.s))
    return Solution(NAME, _STATUS.get(raw, "error"), raw, x, float(res.obj) + problem.offset, int(res.iters),
                    float(res.setup_time_sec), float(res.solve_time_sec), wall, y=y, s=s,
                    message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"LP", "SOCP", "QP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=True,  # setup_s is QOCO solution.setup_time_sec
    reuse=REUSE,
    certifies_infeasibility=False,  # a problem without solution ends at the iteration cap or an error
    distribution="qoco", description="QOCO interior point for SOCPs with a quadratic objective (C), LP/SOCP/QP",
    accuracy=Accuracy(tight_options={"abstol": 1e-12, "reltol": 0.0, "max_iters": 300}))
