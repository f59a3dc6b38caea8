"""The conic problem a backend receives: ``min ½ zᵀPz + cᵀz + offset  s.t.  A z + s = b,  s ∈ K``.

K is a product of cones in a canonical order: ``zero`` rows (s = 0), then ``nonneg`` rows (s ≥ 0), then
second-order cones ``SOC(k) = {(s0, s̄) : ‖s̄‖₂ ≤ s0}`` of the given sizes, then positive-semidefinite
blocks ``PSD(n)`` of n(n+1)/2 rows each, in the scaled lower-triangle column-major vectorisation of
:mod:`formulations.psd` (√2 off the diagonal; SCS's order). This is Clarabel's and SCS's form; other
backends map it once (docs/mathematics.md §5).

:class:`ConicProblem` is validated when it is built (shapes, cone rows, a square symmetric P, finite
values) and immutable: its arrays are read-only (the caller's are copied unless they already are
read-only and own their memory), and its :attr:`~ConicProblem.structure` — the token backends key their
per-structure caches on (row splits, kept solvers, compiled models) — is *derived from A* when the
problem is built, never passed in. ``dataclasses.replace(problem, A=A2)`` therefore re-derives it from
``A2``: no stale token can reach a cache. The token is a digest of A's shape and CSC index arrays; for
index arrays vouched for by :func:`vouch` (the per-shape layout of :func:`formulations.cone.linf_socp`,
read-only and shared by every problem of that shape) it is looked up by identity instead of re-hashed.
It knows nothing of hand-eye calibration: :class:`formulations.cone.HandEyeProblem` adds the meaning.
"""

from __future__ import annotations

import copy
import hashlib
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Literal

import numpy as np
import scipy.sparse as sp

from .errors import HandEyeError

ProblemClass = Literal["LP", "SOCP", "QP", "SDP"]


@dataclass(frozen=True)
class Cones:
    """Cone sizes in canonical order: zero, nonnegative, one SOC per entry of ``soc``, then one PSD block
    per entry of ``psd`` (the side n of an n×n block; it takes n(n+1)/2 rows, :mod:`formulations.psd`)."""

    zero: int = 0
    nonneg: int = 0
    soc: tuple[int, ...] = ()
    psd: tuple[int, ...] = ()

    @property
    def psd_start(self) -> int:
        """First row of the PSD blocks (after the zero, nonnegative and SOC rows)."""
        return self.zero + self.nonneg + int(sum(self.soc))

    @property
    def psd_rows(self) -> int:
        return int(sum(n * (n + 1) // 2 for n in self.psd))

    @property
    def rows(self) -> int:
        return self.psd_start + self.psd_rows


@dataclass(frozen=True)
class Structure:
    """A's sparsity pattern: its shape and a 128-bit BLAKE2b digest of its CSC index arrays (indptr, then
    indices, as int64). Equal tokens ⇔ equal patterns (up to a digest collision, ~2⁻¹²⁸)."""

    shape: tuple[int, int]
    digest: bytes


def digest_structure(A: sp.csc_matrix) -> Structure:
    """The :class:`Structure` of ``A``, hashed from its index arrays (O(nnz), ~1 GB/s)."""
    h = hashlib.blake2b(digest_size=16)
    for arr in (A.indptr, A.indices):
        h.update(np.ascontiguousarray(arr, dtype=np.int64).data if arr.dtype != np.int64
                 else np.ascontiguousarray(arr).data)
    return Structure((int(A.shape[0]), int(A.shape[1])), h.digest())


#: Index arrays whose structure was hashed once and that nobody can change (read-only, own their memory):
#: id(indptr) → (indptr, indices, token). Holding the arrays keeps their ids unique while listed. Bounded:
#: one entry per L∞ shape in use (trials of one N share one), 64 covers the N grid and working-set sizes of
#: a run; an evicted entry only costs one re-hash.
_VOUCHED: OrderedDict[int, tuple[np.ndarray, np.ndarray, Structure]] = OrderedDict()
_VOUCHED_SIZE = 64
_VOUCHED_LOCK = threading.Lock()


def _frozen(arr: np.ndarray) -> bool:
    return not arr.flags.writeable and arr.base is None


def vouch(indptr: np.ndarray, indices: np.ndarray, shape: tuple[int, int]) -> Structure:
    """Hash the structure of read-only, self-owned CSC index arrays once, so that every problem built on
    these very arrays gets its token by an identity look-up (~0.2 µs instead of a hash)."""
    if not (_frozen(indptr) and _frozen(indices)):
        raise ValueError("only read-only arrays that own their memory can be vouched for")
    A = sp.csc_matrix((np.zeros(len(indices)), indices, indptr), shape=shape)
    token = digest_structure(A)
    with _VOUCHED_LOCK:
        _VOUCHED[id(indptr)] = (indptr, indices, token)
        _VOUCHED.move_to_end(id(indptr))
        while len(_VOUCHED) > _VOUCHED_SIZE:
            _VOUCHED.popitem(last=False)
    return token


def structure_of(A: sp.csc_matrix) -> Structure:
    """A's :class:`Structure`: by identity for vouched index arrays of the same shape, else hashed."""
    hit = _VOUCHED.get(id(A.indptr))
    if hit is not None and hit[0] is A.indptr and hit[1] is A.indices and hit[2].shape == A.shape:
        return hit[2]
    return digest_structure(A)


def _readonly(arr: np.ndarray, dtype=None) -> np.ndarray:
    """``arr`` itself when it is already read-only and owns its memory, else a read-only copy."""
    a = np.asarray(arr, dtype=dtype)
    if not _frozen(a):
        a = a.copy()
        a.flags.writeable = False
    return a


def _readonly_csc(M, rows: int, cols: int, what: str) -> sp.csc_matrix:
    if type(M) is not sp.csc_matrix and not sp.issparse(M):  # (issparse's ABC check costs ~1 µs)
        raise HandEyeError(f"conic problem: {what} must be a scipy sparse matrix, got {type(M).__name__}")
    if M.shape != (rows, cols):
        raise HandEyeError(f"conic problem: {what} has shape {M.shape}, expected {(rows, cols)}")
    if M.format != "csc":
        M = sp.csc_matrix(M)
    if _frozen(M.data) and _frozen(M.indices) and _frozen(M.indptr) and M.has_sorted_indices:
        return copy.copy(M)  # shares the read-only arrays; the caller's object may be rebound, not ours
    out = copy.copy(M)  # a new object over copied arrays (scipy's constructor would re-check them: ~20 µs)
    out.data, out.indices, out.indptr = M.data.astype(float, copy=True), M.indices.copy(), M.indptr.copy()
    if not out.has_canonical_format:
        out.sum_duplicates()  # canonical: sorted row indices, no duplicates (every backend assumes it)
    for a in (out.data, out.indices, out.indptr):
        a.flags.writeable = False
    return out


@lru_cache(maxsize=64)  # one entry per cone structure in use (as the per-shape layouts)
def _cone_rows(cones: Cones) -> int:
    """The rows of valid cone sizes (checked once per cone structure)."""
    if min(cones.zero, cones.nonneg, *cones.soc, 0) < 0 or any(k < 1 for k in (*cones.soc, *cones.psd)):
        raise HandEyeError(f"conic problem: cone sizes must be non-negative (SOC and PSD sizes ≥ 1): {cones}")
    return cones.rows


def _finite(arr: np.ndarray, what: str) -> None:
    if not np.isfinite(arr).all():
        raise HandEyeError(f"conic problem: {what} has non-finite entries (NaN or inf)")


@dataclass(frozen=True, eq=False)
class ConicProblem:
    """One conic problem (module docstring), validated and read-only; what every backend receives.

    ``c`` (n), ``A`` (m × n, CSC), ``b`` (m), ``cones`` (``cones.rows == m``), ``P`` (n × n symmetric, CSC,
    or None for LP/SOCP), ``offset`` (a constant added to the objective, so that it equals the cost of
    the problem the caller had in mind). ``structure`` is derived from A (see the module docstring).
    Raises :class:`~formulations.errors.HandEyeError` naming the first inconsistent field.
    """

    c: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    cones: Cones
    P: sp.csc_matrix | None = None
    offset: float = 0.0
    structure: Structure = field(init=False, repr=False)

    def __post_init__(self) -> None:
        put = object.__setattr__
        c, b = _readonly(self.c, float), _readonly(self.b, float)
        if c.ndim != 1 or b.ndim != 1:
            raise HandEyeError(f"conic problem: c and b must be vectors, got shapes {c.shape} and {b.shape}")
        n, m = len(c), len(b)
        cones = self.cones
        if not isinstance(cones, Cones):
            raise HandEyeError(f"conic problem: cones must be a Cones, got {type(cones).__name__}")
        rows = _cone_rows(cones)
        if rows != m:
            raise HandEyeError(f"conic problem: the cones cover {rows} rows, b has {m}")
        A = _readonly_csc(self.A, m, n, "A")
        _finite(c, "c")
        _finite(b, "b")
        _finite(A.data, "A")
        if not math.isfinite(self.offset):
            raise HandEyeError("conic problem: offset is not finite")
        P = self.P
        if P is not None:
            P = _readonly_csc(P, n, n, "P")
            _finite(P.data, "P")
            # two paths, measured (thread CPU, load ~2.5): dense up to 64 columns (26–30 µs per check, against
            # 360–650 µs for the sparse P − Pᵀ at n = 9–64), sparse above (memory O(nnz), not O(n²))
            D = P.toarray() if n <= 64 else P
            asym = abs(D - D.T).max() if n else 0.0
            if asym > 1e-12 * max(1.0, float(abs(P.data).max(initial=0.0))):
                raise HandEyeError(f"conic problem: P is not symmetric (max |P − Pᵀ| = {asym:.3g})")
        put(self, "c", c)
        put(self, "b", b)
        put(self, "A", A)
        put(self, "P", P)
        put(self, "offset", float(self.offset))
        put(self, "structure", structure_of(A))

    @cached_property
    def b_norm_inf(self) -> float:
        """‖b‖∞ (0 for an empty b; NaN-propagating), computed once: b is read-only (the check's primal scale)."""
        return float(np.abs(self.b).max(initial=0.0))

    @cached_property
    def c_norm_inf(self) -> float:
        """‖c‖∞, as :attr:`b_norm_inf` (the check's dual scale)."""
        return float(np.abs(self.c).max(initial=0.0))

    @property
    def problem_class(self) -> ProblemClass:
        if self.cones.psd:
            return "SDP"
        if self.P is not None:
            return "QP"
        return "SOCP" if self.cones.soc else "LP"

    @property
    def n(self) -> int:
        return len(self.c)

    @property
    def m(self) -> int:
        return len(self.b)

    @property
    def nnz(self) -> int:
        return int(self.A.indptr[-1])
