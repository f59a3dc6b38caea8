"""Abstract cone data ``min ½ zᵀPz + cᵀz  s.t.  A z + s = b,  s ∈ K`` derived from a formulation's blocks.

K is a product of cones in a canonical order: ``zero`` rows (s = 0), then ``nonneg`` rows (s ≥ 0), then
second-order cones ``SOC(k) = {(s0, s̄) : ‖s̄‖₂ ≤ s0}`` of the given sizes. This is Clarabel's and SCS's form;
other backends map it once (spec §5). ``A`` is CSC and built directly in CSC layout, column by column,
without a COO round trip and without the structural zeros of the blocks.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
import scipy.sparse as sp

from .blocks import Blocks

ProblemClass = Literal["LP", "SOCP", "QP"]


@dataclass(frozen=True)
class Cones:
    """Cone sizes in canonical order: zero, nonnegative, then one SOC per entry of ``soc``."""

    zero: int = 0
    nonneg: int = 0
    soc: tuple[int, ...] = ()

    @property
    def rows(self) -> int:
        return self.zero + self.nonneg + int(sum(self.soc))


@dataclass(frozen=True, eq=False)
class ConeData:
    """One conic problem; ``z = [x; extra]`` where x has ``n_x`` entries and extra is δ (L∞) or nothing.

    ``recover`` maps z to (R_X, t_X); ``residuals`` maps z to per-motion residuals; ``offset`` is the
    constant to add to the objective (Σ‖d_i‖² for L2) so that it equals the formulation's cost.
    """

    c: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    cones: Cones
    n_x: int
    recover: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    residuals: Callable[[np.ndarray], np.ndarray]
    P: sp.csc_matrix | None = None
    offset: float = 0.0
    label: str = ""
    #: An object shared by every ConeData whose A has this exact sparsity structure (the cached CSC layout
    #: of :func:`linf_socp`), or None: backends may key per-structure work on it instead of hashing A's
    #: index arrays. Never set it on data whose A was built or changed otherwise.
    structure: object | None = None

    @property
    def problem_class(self) -> ProblemClass:
        if self.P is not None:
            return "QP"
        return "SOCP" if self.cones.soc else "LP"

    @property
    def n(self) -> int:
        return len(self.c)

    @property
    def m(self) -> int:
        return len(self.b)


def _top_rows(blocks: Blocks) -> tuple[np.ndarray, np.ndarray]:
    """Equality rows as ``D x + s = f`` (s = 0) and inequalities ``D x ≥ f`` as ``−D x + s = −f``."""
    top = np.vstack([blocks.eq.D, -blocks.ineq.D])
    btop = np.concatenate([blocks.eq.f, -blocks.ineq.f])
    return top, btop


def linf_socp(blocks: Blocks) -> ConeData:
    """The L∞ problem ``min δ s.t. ‖C_i x − d_i‖ ≤ δ`` (paper eqs. 12 and 19) on z = [x; δ].

    Rows: equalities (zero cone), inequalities (nonnegative), then per motion SOC(1 + r) with
    ``s = (δ, d_i − C_i x)``. The CSC structure (row indices, column pointers and where each value comes
    from) depends only on N, the block pattern and the sparsity of the normalisation rows; it is computed
    once per shape (:func:`_linf_structure`) and each call only gathers the values.
    """
    N, r, n = blocks.C.shape
    top, btop = _top_rows(blocks)
    k = len(btop)
    st = _linf_structure(N, r, n, k, blocks.pattern.tobytes(), (top != 0).tobytes())
    vals = np.empty(st.nnz)
    vals[st.top_pos] = top.reshape(-1)[st.top_src]
    vals[st.c_pos] = blocks.C.reshape(-1)[st.c_src]
    vals[st.indptr[n]:] = -1.0
    # scipy's constructor re-validates the structure on every call (~10 µs at N = 10, several times that
    # amid a solve); the per-shape template was validated once, so a shallow copy takes the new values
    A = copy.copy(st.template)
    A.data, A.indices, A.indptr = vals, st.indices.copy(), st.indptr.copy()
    b = np.zeros(k + N * (r + 1))
    b[:k] = btop
    if blocks.d.any():
        b[k:].reshape(N, r + 1)[:, 1:] = blocks.d
    c = np.zeros(n + 1)
    c[n] = 1.0
    cones = Cones(blocks.eq.k, blocks.ineq.k, (r + 1,) * N)
    return ConeData(c, A, b, cones, n, blocks.recover, blocks.residuals, label=f"linf-{blocks.name}",
                    structure=st)


@dataclass(frozen=True, eq=False)
class _Structure:
    indices: np.ndarray
    indptr: np.ndarray
    top_pos: np.ndarray
    top_src: np.ndarray
    c_pos: np.ndarray
    c_src: np.ndarray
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
    template = sp.csc_matrix((np.zeros(len(indices)), indices.copy(), indptr.copy()), shape=(k + N * (r + 1), n + 1))
    template.has_sorted_indices = True
    st = _Structure(indices, indptr, np.concatenate(tpos), np.concatenate(tsrc), np.concatenate(cpos),
                    np.concatenate(csrc), template)
    for arr in (st.indices, st.indptr, st.top_pos, st.top_src, st.c_pos, st.c_src):
        arr.flags.writeable = False
    return st


def l2_qp(blocks: Blocks) -> ConeData:
    """The L2 analogue ``min Σ‖C_i x − d_i‖²`` under the same linear rows (spec §5), on z = x.

    ``P = 2 Σ C_iᵀC_i`` (full symmetric CSC; backends take the triangle they need), ``c = −2 Σ C_iᵀ d_i``,
    ``offset = Σ‖d_i‖²``.
    """
    C, d = blocks.C, blocks.d
    n = blocks.n_vars
    P = 2.0 * np.einsum("nji,njk->ik", C, C)
    c = -2.0 * np.einsum("nji,nj->i", C, d)
    top, btop = _top_rows(blocks)
    A = sp.csc_matrix(top) if len(btop) else sp.csc_matrix((0, n))
    cones = Cones(blocks.eq.k, blocks.ineq.k, ())
    return ConeData(c, A, btop, cones, n, blocks.recover, blocks.residuals, P=sp.csc_matrix(P),
                    offset=float(np.sum(d * d)), label=f"l2-{blocks.name}")


def _csc(cols_idx: list[np.ndarray], cols_val: list[np.ndarray], m: int) -> sp.csc_matrix:
    indptr = np.concatenate([[0], np.cumsum([len(i) for i in cols_idx])])
    A = sp.csc_matrix((np.concatenate(cols_val), np.concatenate(cols_idx), indptr),
                      shape=(m, len(cols_idx)))
    A.has_sorted_indices = True
    return A
