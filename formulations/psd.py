"""Vectorisation of symmetric matrices for the positive-semidefinite cone (the one convention of the project).

A PSD block of size n in :class:`formulations.cone.Cones` takes ``n(n+1)/2`` rows holding the **scaled lower
triangle, column-major** of a symmetric n×n matrix S (SCS's convention):

    svec(S) = [S₀₀, √2 S₁₀, …, √2 S_{n−1,0}, S₁₁, √2 S₂₁, …, S_{n−1,n−1}]

i.e. for j = 0..n−1, for i = j..n−1: ``S_ij`` on the diagonal and ``√2 S_ij`` off it. The √2 makes the
Euclidean inner product of vectors equal the trace inner product of matrices, ``svec(S)·svec(Z) = tr(S Z)``,
so the PSD cone stays self-dual in this vector form and ``c·svec(Z) = tr(C Z)`` for ``c = svec(C)``.

Backends that use another order map it once (Clarabel's ``PSDTriangleConeT`` takes the scaled *upper*
triangle, column-major: :func:`upper_colmajor_order`). Nothing here imports a solver.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

SQRT2 = float(np.sqrt(2.0))


def tri_size(n: int) -> int:
    """Number of rows of an n×n PSD block: n(n+1)/2."""
    return n * (n + 1) // 2


def side(rows: int) -> int:
    """n with n(n+1)/2 = rows (ValueError when ``rows`` is not a triangular number)."""
    n = int(round((np.sqrt(8 * rows + 1) - 1) / 2))
    if tri_size(n) != rows:
        raise ValueError(f"{rows} is not a triangular number n(n+1)/2")
    return n


@lru_cache(maxsize=64)
def _lower(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows i, cols j, scale) of the canonical order: column-major lower triangle, √2 off the diagonal."""
    j, i = np.triu_indices(n)  # (j ≤ i) enumerated row by row of the upper triangle = columns of the lower
    scale = np.where(i == j, 1.0, SQRT2)
    for a in (i, j, scale):
        a.flags.writeable = False
    return i, j, scale


def svec(S: np.ndarray) -> np.ndarray:
    """Scaled lower triangle, column-major, of the symmetric matrix S (or of a stack (..., n, n))."""
    S = np.asarray(S, dtype=float)
    i, j, scale = _lower(S.shape[-1])
    return S[..., i, j] * scale


def smat(v: np.ndarray) -> np.ndarray:
    """Inverse of :func:`svec`: the symmetric n×n matrix (or a stack) of scaled-triangle vectors."""
    v = np.asarray(v, dtype=float)
    n = side(v.shape[-1])
    i, j, scale = _lower(n)
    S = np.zeros(v.shape[:-1] + (n, n))
    vals = v / scale
    S[..., i, j] = vals
    S[..., j, i] = vals
    return S


@lru_cache(maxsize=64)
def upper_colmajor_order(n: int) -> np.ndarray:
    """Permutation p with ``v_upper = v_canonical[p]``: the canonical index of each entry of the scaled
    upper triangle, column-major (Clarabel's PSDTriangleConeT order: for j, for i ≤ j, S_ij)."""
    i_low, j_low, _ = _lower(n)
    pos = np.empty((n, n), dtype=np.int64)
    pos[i_low, j_low] = np.arange(tri_size(n))
    pos[j_low, i_low] = np.arange(tri_size(n))
    jj, ii = np.tril_indices(n)  # for j, for i ≤ j  ⇔  rows of the lower triangle read as (j, i)
    p = pos[ii, jj]
    p.flags.writeable = False
    return p


@lru_cache(maxsize=64)
def full_rows(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The full-matrix form of one block, for solvers that take n² rows (the column-major n×n matrix:
    CVXOPT, SDPA, a CVXPY expression): (canonical row k, full row r, factor) triples such that
    ``full[r] = factor · canonical[k]`` fills both (i, j) and (j, i) with ``S_ij`` (÷√2 off the
    diagonal). The first occurrence of each k is its lower-triangle entry, the one to read back."""
    i, j, scale = _lower(n)
    k = np.arange(tri_size(n))
    off = i != j
    src = np.concatenate([k, k[off]])
    dst = np.concatenate([j * n + i, (i * n + j)[off]])
    fac = np.concatenate([1.0 / scale, 1.0 / scale[off]])
    for a in (src, dst, fac):
        a.flags.writeable = False
    return src, dst, fac


def full_form(start: int, psd_start: int, sizes: tuple[int, ...]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Row map from canonical rows ``start …`` to a full-matrix layout (each PSD block as n² rows): the
    rows ``start … psd_start − 1`` (not PSD) go to ``0 … psd_start − start − 1`` unchanged, then each PSD
    block (sizes ``sizes``) through :func:`full_rows`. Returns (canonical row, new row, factor, number of
    new rows): ``new[r] = factor · canonical[k]``; the first occurrence of each k is the one to read back."""
    lin = np.arange(start, psd_start)
    src, dst, fac = [lin], [lin - start], [np.ones(len(lin))]
    lo_c, lo_f = psd_start, psd_start - start
    for n in sizes:
        s, d, f = full_rows(n)
        src.append(lo_c + s)
        dst.append(lo_f + d)
        fac.append(f)
        lo_c += tri_size(n)
        lo_f += n * n
    return np.concatenate(src), np.concatenate(dst), np.concatenate(fac), lo_f


def psd_distance(v: np.ndarray) -> np.ndarray:
    """``v − Π_PSD(v)`` in svec form: the svec of the negative-eigenvalue part of smat(v)."""
    lam, U = np.linalg.eigh(smat(v))
    neg = np.minimum(lam, 0.0)
    return svec((U * neg) @ U.T)


def min_eigenvalue(v: np.ndarray) -> float:
    """Smallest eigenvalue of smat(v)."""
    return float(np.linalg.eigvalsh(smat(v))[0])


def row_order(rows: int, psd_start: int, sizes: tuple[int, ...], order=upper_colmajor_order) -> np.ndarray | None:
    """Permutation of all ``rows`` cone rows that reorders each PSD block (starting at ``psd_start``, of the
    given ``sizes``) by ``order(n)`` and leaves the other rows in place; None when there is no PSD block.
    A backend sends ``A[p], b[p]`` and maps its slack/dual back with ``y[p] = y_backend``."""
    if not sizes:
        return None
    p = np.arange(rows)
    lo = psd_start
    for n in sizes:
        p[lo:lo + tri_size(n)] = lo + order(n)
        lo += tri_size(n)
    return p
