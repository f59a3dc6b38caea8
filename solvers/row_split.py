"""Split canonical cone data's A at row k into its zero-cone rows and the rest, as two CSC matrices.

ECOS and QOCO take equalities ``A x = b`` and cone rows ``G x + s = h`` as separate matrices; the
canonical form (:mod:`formulations.cone`) stacks them. The split is one vectorised gather over CSC (no
densification, no re-sorting: filtering keeps each column's row order); its index structure is cached per
sparsity structure, so repeated solves of one shape only gather values.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.sparse as sp


@lru_cache(maxsize=32)
def _split_structure(shape: tuple[int, int], k: int, dtype: str, indptr: bytes, indices: bytes, out_dtype: str):
    """Row masks and the two CSC structures of a split, per sparsity structure and output index type
    (cached: repeated solves of one shape — trials, repeats — reuse it and only gather values). The index
    arrays are read-only: every solve of that shape shares them."""
    ip = np.frombuffer(indptr, dtype=dtype)
    ix = np.frombuffer(indices, dtype=dtype)
    n = shape[1]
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
    return tuple(out)


def split_plan(A: sp.csc_matrix, k: int, index_dtype: type = np.int64, structure: object | None = None
               ) -> tuple[tuple[np.ndarray, int], tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The cached split of A's structure at row k: ``((order, n_top), (indptr_top, indices_top),
    (indptr_rest, indices_rest))``, where ``A.data.take(order)`` lists the values of rows < k (the first
    ``n_top``) and then those of the other rows, each in CSC order. Index arrays are in ``index_dtype``
    (ECOS takes int64, QOCO int32) and read-only. ``structure`` (``ConeData.structure``) identifies A's
    sparsity without hashing its index arrays."""
    if structure is not None:
        return _split_of(structure, k, np.dtype(index_dtype).str, A)
    indptr, indices = A.indptr, A.indices.astype(A.indptr.dtype, copy=False)
    return _split_structure(A.shape, k, indptr.dtype.str, indptr.tobytes(), indices.tobytes(),
                            np.dtype(index_dtype).str)


def split_arrays(A: sp.csc_matrix, k: int, index_dtype: type = np.int64, structure: object | None = None
                 ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]:
    """CSC arrays (data, indices, indptr) of rows < k and of rows ≥ k, by one vectorised gather: no
    densification, no re-sorting (filtering keeps each column's row order), O(nnz); the index structure is
    cached per sparsity (:func:`split_plan`), so a repeated shape only gathers values."""
    (order, n_top), (ip_t, ix_t), (ip_b, ix_b) = split_plan(A, k, index_dtype, structure)
    vals = A.data.take(order)
    return (vals[:n_top], ix_t, ip_t), (vals[n_top:], ix_b, ip_b)


_BY_STRUCTURE: dict[tuple[object, int, str], tuple] = {}


def _split_of(structure: object, k: int, out_dtype: str, A: sp.csc_matrix) -> tuple:
    # the structure object hashes by identity, and the dict holds it, so a key cannot outlive its object
    key = (structure, k, out_dtype)
    hit = _BY_STRUCTURE.get(key)
    if hit is None:
        if len(_BY_STRUCTURE) >= 64:
            _BY_STRUCTURE.clear()
        indptr, indices = A.indptr, A.indices.astype(A.indptr.dtype, copy=False)
        hit = _BY_STRUCTURE[key] = _split_structure(A.shape, k, indptr.dtype.str, indptr.tobytes(),
                                                    indices.tobytes(), out_dtype)
    return hit
