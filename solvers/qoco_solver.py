"""QOCO (primal-dual interior point for SOCPs with a quadratic objective, C) on the canonical cone data.

QOCO's form is ``min ½xᵀPx + cᵀx  s.t.  A x = b,  G x + s = h,  s ∈ K`` with K = nonneg × SOCs, as in
ECOS: the zero-cone rows become ``A x = b`` and the nonnegative and SOC rows (already in QOCO's order,
``l`` then ``q``) become ``G x + s = h``. Its duals satisfy ``P x + c + Aᵀy + Gᵀz = 0`` with z ∈ K (the
canonical convention), so ``y = [y_eq; z]`` in canonical row order. QOCO takes LPs, SOCPs and QPs; it has
no time limit and no infeasibility certificate (a problem without solution ends at the iteration cap or
with a numerical error, both failure records).

The Python package's ``QOCO.setup`` converts every matrix with ``astype`` and rebuilds the upper triangle
of P (about 0.1 ms at N = 10, a third of the solve); this module hands QOCO's extension the CSC arrays
directly, with the row split's index structure cached per shape (:mod:`solvers.row_split`).

Reuse (``Settings.reuse``, on by default, LP and SOCP): QOCO can take new matrix values and vectors on a
fixed structure (``update_matrix_data`` / ``update_vector_data``). With its default ``ruiz_iters = 0`` it
keeps no data-dependent scaling between solves and starts every solve from its own initial point, so a
solver object updated to new data returns the same bits (answer, duals, iterations) as a fresh one
(tested over random orders in ``tests/test_backends.py``). No solver is reused with Ruiz equilibration
on (option ``ruiz_iters > 0``: the first data's scaling would persist and the answers move), nor for
problems with a P (the L2 QPs: an updated solver's iteration count could differ from a fresh one's, same
answer, different record). Each thread keeps its last 8 solvers (:data:`CACHE`, see
:mod:`solvers.reuse`), keyed by sparsity structure, dimensions and options; a failed solve drops its
solver, and problems above :data:`solvers.reuse.MAX_NNZ` non-zeros are not kept. A reused solve runs no
setup, so it reports ``setup_s = 0``.
"""

from __future__ import annotations

import time
from functools import cache
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.cone import ConeData

from .base import Settings, Solution, dist_version
from .profiles import native_options
from .reuse import MAX_NNZ, SolverCache, structure_key
from .row_split import split_plan

NAME = "qoco"
PROBLEM_CLASSES = frozenset({"LP", "SOCP", "QP"})
SETUP_REPORTED = True  # setup_s is QOCO solution.setup_time_sec

# QOCO's exit codes (qoco_status in the C sources, listed by the Python interface's ``solvecodes``).
_STATUS = {"QOCO_SOLVED": "optimal", "QOCO_SOLVED_INACCURATE": "inaccurate", "QOCO_MAX_ITER": "max_iter",
           "QOCO_NUMERICAL_ERROR": "error", "QOCO_UNSOLVED": "error"}


def version() -> str | None:
    return dist_version("qoco")


@cache
def _ext():
    """QOCO's compiled extension (the builtin linear algebra) and its exit-code names."""
    import qoco

    return qoco.QOCO().ext, tuple(qoco.QOCO().solvecodes)


def _csc(ext, data: np.ndarray, indices: np.ndarray, indptr: np.ndarray, shape: tuple[int, int]):
    # QOCO's CSC reads shape, nnz and the three arrays (int32 indices) off any object that has them
    return ext.CSC(SimpleNamespace(shape=shape, nnz=len(data), data=data, indices=indices, indptr=indptr))


#: Solvers kept per thread for reuse (one per sparsity structure × options).
CACHE = SolverCache(8)


def clear_cache() -> None:
    """Drop this thread's cached QOCO solvers."""
    CACHE.clear()


def _settings(ext, opts: dict[str, object], verbose: bool):
    st = ext.QOCOSettings()
    ext.set_default_settings(st)
    st.verbose = bool(verbose)
    for key, value in opts.items():  # an unknown option raises AttributeError: an error record (guarded)
        if not hasattr(st, key):
            raise AttributeError(f"QOCO has no setting {key!r}")
        setattr(st, key, value)
    return st


def solve(data: ConeData, settings: Settings) -> Solution:
    ext, codes = _ext()
    t0 = time.perf_counter()
    k = data.cones.zero
    A = data.A if data.A.has_sorted_indices else data.A.sorted_indices()
    m, n = A.shape[0] - k, A.shape[1]
    c = np.ascontiguousarray(data.c, dtype=float)
    b = np.ascontiguousarray(data.b, dtype=float)
    opts, notes = native_options(NAME, settings)
    Pu = sp.triu(data.P, format="csc") if data.P is not None else None
    # Ruiz equilibration (ruiz_iters > 0) would keep the first data's scaling across updates and move the
    # answer (by up to 4e-5 in x, measured): no reuse then.
    skey = settings.cache_key
    # QPs are not reused: an updated QOCO solver reported 1 iteration where a fresh one reported 0 on 42
    # of 96 L2 problems at ``high`` (same x and duals, but a different record), measured.
    reuse = (settings.reuse and skey is not None and not opts.get("ruiz_iters") and data.P is None
             and len(A.indices) <= MAX_NNZ)
    key = (structure_key(data, A, Pu), skey) if reuse else None
    entry = CACHE.get(key) if reuse else None
    reused = entry is not None
    vectors = c.tobytes() + b.tobytes()
    if reused:  # the hot path: the kept solver takes the new values
        solver, (order, n_top) = entry[0], entry[1]
        vals = A.data.take(order)
        solver.update_matrix_data(None if Pu is None else Pu.data.astype(float), vals[:n_top] if k else None,
                                  vals[n_top:] if m else None)
        if vectors != entry[2]:  # c and b are often the same from one problem to the next (L∞: always)
            solver.update_vector_data(c, b[:k].copy() if k else None, b[k:].copy() if m else None)
    else:
        plan, (Ap, Ai), (Gp, Gi) = split_plan(A, k, np.int32, data.structure)
        vals = A.data.take(plan[0])
        st = _settings(ext, opts, settings.verbose)
        if Pu is not None:
            P = _csc(ext, Pu.data.astype(float), Pu.indices.astype(np.int32), Pu.indptr.astype(np.int32), (n, n))
        else:
            P = ext.CSC(None)
        Am = _csc(ext, vals[:plan[1]], Ai, Ap, (k, n)) if k else ext.CSC(None)
        Gm = _csc(ext, vals[plan[1]:], Gi, Gp, (m, n)) if m else ext.CSC(None)
        q = np.asarray(data.cones.soc, dtype=np.int32)
        solver = ext.QOCOSolver(n, m, k, P, c, Am, b[:k].copy(), Gm, b[k:].copy(), int(data.cones.nonneg), len(q),
                                q, st)
        entry = [solver, plan, vectors]
    solver.solve()
    wall = time.perf_counter() - t0
    res = solver.solution
    # copy out before the solver is reused or freed: the solution's arrays view memory the solver owns
    x = np.array(res.x, dtype=float)
    y = np.concatenate((res.y[:k], res.z)).astype(float, copy=False)
    s = np.concatenate((np.zeros(k), res.s))
    code = int(res.status)
    raw = codes[code] if 0 <= code < len(codes) else f"status {code}"
    status = _STATUS.get(raw, "error")
    if reuse:
        if status != "optimal":
            CACHE.drop(key)  # a failed solve is not kept
        elif reused:
            entry[2] = vectors
        else:
            CACHE.keep(key, entry)
    return Solution(NAME, status, raw, x, float(res.obj) + data.offset, int(res.iters),
                    0.0 if reused else float(res.setup_time_sec), float(res.solve_time_sec), wall, y=y, s=s,
                    message="; ".join(notes + (["reused solver"] if reused else [])))
