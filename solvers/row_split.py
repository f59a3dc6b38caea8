"""Split a conic problem's A at row k into its zero-cone rows and the rest, as two CSC matrices.

ECOS and QOCO take equalities ``A x = b`` and cone rows ``G x + s = h`` as separate matrices; the
canonical form (:mod:`formulations.conic`) stacks them. The split is one vectorised gather over CSC (no
densification, no re-sorting: filtering keeps each column's row order); its index structure is cached per
sparsity structure — keyed on the problem's structure token, which is derived from A itself, so a plan
can never be reused for another pattern — and repeated solves of one shape only gather values.
"""

from __future__ import annotations

import numpy as np
from handeye_bench.formulations.conic import ConicProblem

from .cache import BoundedCache

_PLANS: BoundedCache[tuple, tuple] = BoundedCache("row_split")


def _plan(problem: ConicProblem, k: int, out_dtype: str) -> tuple:
    A = problem.A
    ip, ix = A.indptr, A.indices
    n = A.shape[1]
    col = np.repeat(np.arange(n), np.diff(ip))
    top = ix < k
    # one gather of the values in (top rows, other rows) order, then two slices: np.take by position is
    # several times cheaper than two boolean gathers
    out = [(np.concatenate([np.flatnonzero(top), np.flatnonzero(~top)]), int(np.count_nonzero(top)))]
    for mask, shift in ((top, 0), (~top, k)):
        counts = np.bincount(col[mask], minlength=n)
        ptr, idx = np.concatenate([[0], np.cumsum(counts)]).astype(out_dtype), (ix[mask] - shift).astype(out_dtype)
        ptr.flags.writeable = idx.flags.writeable = False
        out.append((ptr, idx))
    out[0][0].flags.writeable = False
    return tuple(out)


def split_plan(problem: ConicProblem, k: int, index_dtype: type = np.int64
               ) -> tuple[tuple[np.ndarray, int], tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The cached split of A's structure at row k: ``((order, n_top), (indptr_top, indices_top),
    (indptr_rest, indices_rest))``, where ``A.data.take(order)`` lists the values of rows < k (the first
    ``n_top``) and then those of the other rows, each in CSC order. Index arrays are in ``index_dtype``
    (ECOS takes int64, QOCO int32) and read-only."""
    dtype = np.dtype(index_dtype).str
    return _PLANS.get_or_build((problem.structure, k, dtype), lambda: _plan(problem, k, dtype))


def split_arrays(problem: ConicProblem, k: int, index_dtype: type = np.int64
                 ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]:
    """CSC arrays (data, indices, indptr) of rows < k and of rows ≥ k (:func:`split_plan`)."""
    (order, n_top), (ip_t, ix_t), (ip_b, ix_b) = split_plan(problem, k, index_dtype)
    vals = problem.A.data.take(order)
    return (vals[:n_top], ix_t, ip_t), (vals[n_top:], ix_b, ip_b)
