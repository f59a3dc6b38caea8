"""The formulation side of a conic problem: :class:`HandEyeProblem` holds the :class:`~formulations.conic.
ConicProblem` a backend solves, plus what the solution means (``recover``, ``residuals``, sizes, label).

:func:`linf_socp` and :func:`l2_qp` derive both from a formulation's blocks. ``A`` is CSC and built
directly in CSC layout, column by column, without a COO round trip and without the structural zeros of the
blocks.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from .blocks import Blocks
from .conic import Cones, ConicProblem, ProblemClass, vouch

__all__ = ["Cones", "ConicProblem", "HandEyeProblem", "ProblemClass", "l2_qp", "linf_socp"]

@dataclass(frozen=True, eq=False)
class HandEyeProblem:
    """One hand-eye estimate as a conic problem; ``z = [x; extra]`` where x has ``n_x`` entries and extra
    is δ (L∞) or nothing (L2).

    ``conic`` is what a backend solves (``solvers.solve(problem.conic, ...)``); ``recover`` maps z to
    (R_X, t_X); ``residuals`` maps z to per-motion residuals; ``offset`` (``conic.offset``) is the constant
    added to the conic objective (Σ‖d_i‖² for L2) so that it equals the formulation's cost.
    """

    conic: ConicProblem
    n_x: int
    recover: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    residuals: Callable[[np.ndarray], np.ndarray]
    label: str = ""

    @property
    def offset(self) -> float:
        return self.conic.offset


def _top_rows(blocks: Blocks) -> tuple[np.ndarray, np.ndarray]:
    """Equality rows as ``D x + s = f`` (s = 0) and inequalities ``D x ≥ f`` as ``−D x + s = −f``."""
    top = np.vstack([blocks.eq.D, -blocks.ineq.D])
    btop = np.concatenate([blocks.eq.f, -blocks.ineq.f])
    return top, btop


def linf_socp(blocks: Blocks) -> HandEyeProblem:
    """The L∞ problem ``min δ s.t. ‖C_i x − d_i‖ ≤ δ`` (paper eqs. 12 and 19) on z = [x; δ].

    Rows: equalities (zero cone), inequalities (nonnegative), then per motion SOC(1 + r) with
    ``s = (δ, d_i − C_i x)``. The CSC structure (row indices, column pointers and where each value comes
    from) depends only on N, the block pattern and the sparsity of the normalisation rows; it is computed
    once per shape (:func:`_linf_structure`) and each call only gathers the values.
    """
    N, r, n = blocks.C.shape
    # without inequality rows the stack would be a copy of the equality rows; they are only read here
    top, btop = (blocks.eq.D, blocks.eq.f) if not blocks.ineq.k else _top_rows(blocks)
    k = len(btop)
    st = _linf_structure(N, r, n, k, blocks.pattern.tobytes(), (top != 0).tobytes())
    # every value of A in CSC order is an entry of top, of C or the δ column's −1: one gather
    vals = np.concatenate([top.reshape(-1), blocks.C.reshape(-1), _MINUS_ONE]).take(st.source)
    vals.flags.writeable = False  # owned here: the problem keeps it without a copy
    # a shallow copy (copy.copy) of the per-shape template, which scipy's constructor built and checked once,
    # takes the new values through A's documented ``data`` attribute: scipy's constructor would re-check the
    # structure on every call (~10× the cost of the copy). A shares the template's read-only index arrays, so
    # the problem keeps them without copying and its structure token is an identity look-up (vouched for)
    A = copy.copy(st.template)
    A.data = vals
    b = np.zeros(k + N * (r + 1))
    b[:k] = btop
    if blocks.d.any():
        b[k:].reshape(N, r + 1)[:, 1:] = blocks.d
    conic = ConicProblem(_delta_objective(n), A, _owned(b), _linf_cones(blocks.eq.k, blocks.ineq.k, r, N))
    return HandEyeProblem(conic, n, blocks.recover, blocks.residuals, label=f"linf-{blocks.name}")


_MINUS_ONE = np.array([-1.0])


@lru_cache(maxsize=32)
def _delta_objective(n: int) -> np.ndarray:
    """c = e_δ on z = [x; δ] (read-only; one per size, shared by the problems, which never change it)."""
    c = np.zeros(n + 1)
    c[n] = 1.0
    return _owned(c)


@lru_cache(maxsize=64)
def _linf_cones(zero: int, nonneg: int, r: int, N: int) -> Cones:
    return Cones(zero, nonneg, (r + 1,) * N)


def _owned(a: np.ndarray) -> np.ndarray:
    """Mark an array this module just made read-only, so the problem keeps it without a copy."""
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class _Structure:
    indices: np.ndarray
    indptr: np.ndarray
    source: np.ndarray  # A.data = concatenate([top.ravel(), C.ravel(), [-1]]).take(source)
    template: sp.csc_matrix  # A with this structure (values zero), built and checked by scipy once

    @property
    def nnz(self) -> int:
        return int(self.indptr[-1])


@lru_cache(maxsize=32)
def _linf_structure(N: int, r: int, n: int, k: int, pattern: bytes, top_mask: bytes) -> _Structure:
    """CSC layout of :func:`linf_socp`'s A for one shape: column j holds the non-zero normalisation rows,
    then for each motion i the rows ``base_i + 1 + ℓ`` of the pattern's non-zeros ℓ in column j; the last
    column (δ) holds −1 at each cone head ``base_i``. Values are gathered from ``top`` and ``C``."""
    pat = np.frombuffer(pattern, dtype=bool).reshape(r, n)
    tmask = np.frombuffer(top_mask, dtype=bool).reshape(k, n)
    base = k + np.arange(N, dtype=np.int64) * (r + 1)
    motion = np.arange(N, dtype=np.int64)[:, None]
    idx, tpos, tsrc, cpos, csrc = [], [], [], [], []
    ptr = [0]
    for j in range(n):
        tr = np.flatnonzero(tmask[:, j])
        lr = np.flatnonzero(pat[:, j])
        start = ptr[-1]
        idx += [tr, (base[:, None] + 1 + lr[None, :]).ravel()]
        tpos.append(start + np.arange(len(tr)))
        tsrc.append(tr * n + j)
        cpos.append(start + len(tr) + np.arange(N * len(lr)))
        csrc.append((motion * (r * n) + lr[None, :] * n + j).ravel())
        ptr.append(start + len(tr) + N * len(lr))
    idx.append(base)
    ptr.append(ptr[-1] + N)
    itype = np.int32 if max(ptr[-1], k + N * (r + 1)) < 2**31 - 1 else np.int64
    indices, indptr = np.concatenate(idx).astype(itype), np.asarray(ptr, dtype=itype)
    for arr in (indices, indptr):
        arr.flags.writeable = False
    shape = (k + N * (r + 1), n + 1)
    tpos, tsrc, cpos, csrc = (np.concatenate(a) for a in (tpos, tsrc, cpos, csrc))
    source = np.full(len(indices), k * n + N * r * n, dtype=np.intp)  # the δ column: the trailing −1
    source[tpos] = tsrc
    source[cpos] = k * n + csrc
    source.flags.writeable = False
    template = sp.csc_matrix((np.zeros(len(indices)), indices, indptr), shape=shape)
    template.indices, template.indptr = indices, indptr  # the constructor may have made views: the originals
    template.has_sorted_indices = True
    vouch(indptr, indices, shape)  # every A built on these index arrays gets its token by identity
    return _Structure(indices, indptr, source, template)


def l2_qp(blocks: Blocks) -> HandEyeProblem:
    """The L2 analogue ``min Σ‖C_i x − d_i‖²`` under the same linear rows (docs/mathematics.md §5), on z = x.

    ``P = 2 Σ C_iᵀC_i`` (full symmetric CSC; backends take the triangle they need), ``c = −2 Σ C_iᵀ d_i``,
    ``offset = Σ‖d_i‖²``. P and the rows' A are the CSC matrices scipy makes of the dense arrays (their
    non-zeros, column by column), with the layout cached per shape and non-zero mask (:func:`_dense_csc`).
    """
    C, d = blocks.C, blocks.d
    n = blocks.n_vars
    P = 2.0 * np.einsum("nji,njk->ik", C, C)
    c = -2.0 * np.einsum("nji,nj->i", C, d)
    top, btop = _top_rows(blocks)
    cones = Cones(blocks.eq.k, blocks.ineq.k, ())
    conic = ConicProblem(_owned(c), _dense_csc(top), _owned(btop), cones, P=_dense_csc(P),
                         offset=float(np.sum(d * d)))
    return HandEyeProblem(conic, n, blocks.recover, blocks.residuals, label=f"l2-{blocks.name}")


def _dense_csc(M: np.ndarray) -> sp.csc_matrix:
    """``sp.csc_matrix(M)`` of a dense (k, n) array — the same index arrays and the same values, M's
    non-zeros column by column — with the layout cached per shape and non-zero mask: one gather per call
    instead of scipy's conversion and checks (read-only arrays the problem keeps, like :func:`linf_socp`'s A)."""
    st = _dense_structure(M.shape, (M != 0).tobytes())
    A = copy.copy(st.template)
    vals = M.reshape(-1).take(st.source)
    vals.flags.writeable = False
    A.data = vals
    return A


@lru_cache(maxsize=64)
def _dense_structure(shape: tuple[int, int], mask: bytes) -> _Structure:
    """CSC layout of the non-zeros ``mask`` (row-major bytes of a (k, n) bool array): sorted row indices
    per column; ``source`` the row-major flat index of each entry."""
    k, n = shape
    cols, rows = np.nonzero(np.frombuffer(mask, dtype=bool).reshape(k, n).T)  # column-major order
    indices = rows.astype(np.int32)
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.bincount(cols, minlength=n), out=indptr[1:])
    source = rows * n + cols
    for arr in (indices, indptr, source):
        arr.flags.writeable = False
    template = sp.csc_matrix((np.zeros(len(indices)), indices, indptr), shape=shape)
    template.indices, template.indptr = indices, indptr
    template.has_sorted_indices = True
    vouch(indptr, indices, shape)  # every A built on these index arrays gets its token by identity
    return _Structure(indices, indptr, source, template)
