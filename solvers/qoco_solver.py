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
"""

from __future__ import annotations

import time
from functools import cache
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp

from formulations.cone import ConeData

from .base import Settings, Solution, dist_version
from .profiles import native_options
from .row_split import split_arrays

NAME = "qoco"
PROBLEM_CLASSES = frozenset({"LP", "SOCP", "QP"})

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


def solve(data: ConeData, settings: Settings) -> Solution:
    ext, codes = _ext()
    t0 = time.perf_counter()
    k = data.cones.zero
    A = data.A if data.A.has_sorted_indices else data.A.sorted_indices()
    m, n = A.shape[0] - k, A.shape[1]
    (Ad, Ai, Ap), (Gd, Gi, Gp) = split_arrays(A, k, np.int32)
    b = np.asarray(data.b, dtype=float)
    opts, notes = native_options(NAME, settings)
    st = ext.QOCOSettings()
    ext.set_default_settings(st)
    st.verbose = bool(settings.verbose)
    for key, value in opts.items():  # an unknown option raises AttributeError: an error record (guarded)
        if not hasattr(st, key):
            raise AttributeError(f"QOCO has no setting {key!r}")
        setattr(st, key, value)
    if data.P is not None:
        Pu = sp.triu(data.P, format="csc")
        P = _csc(ext, Pu.data.astype(float), Pu.indices.astype(np.int32), Pu.indptr.astype(np.int32), (n, n))
    else:
        P = ext.CSC(None)
    Am = _csc(ext, Ad, Ai, Ap, (k, n)) if k else ext.CSC(None)
    Gm = _csc(ext, Gd, Gi, Gp, (m, n)) if m else ext.CSC(None)
    q = np.asarray(data.cones.soc, dtype=np.int32)
    solver = ext.QOCOSolver(n, m, k, P, np.asarray(data.c, dtype=float), Am, b[:k].copy(), Gm,
                            b[k:].copy(), int(data.cones.nonneg), len(q), q, st)
    solver.solve()
    wall = time.perf_counter() - t0
    res = solver.solution
    # copy out while ``solver`` is alive: the solution's arrays view memory the solver owns
    x, y, z, s = (np.array(v, dtype=float) for v in (res.x, res.y, res.z, res.s))
    raw = codes[int(res.status)] if 0 <= int(res.status) < len(codes) else f"status {int(res.status)}"
    return Solution(NAME, _STATUS.get(raw, "error"), raw, x, float(res.obj) + data.offset, int(res.iters),
                    float(res.setup_time_sec), float(res.solve_time_sec), wall,
                    y=np.concatenate([y[:k], z]), s=np.concatenate([np.zeros(k), s]), message="; ".join(notes))
