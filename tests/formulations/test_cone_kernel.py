"""The cone-data kernel (formulations.cone) against a reference construction written out motion by motion.

For each formulation (kron, dq, screw) and form (L∞ SOCP, L2 QP): the arrays a backend receives equal those of
a plain dense loop over the motions (the L∞ matrix bit for bit, the L2 sums to 1e-12 relative: einsum sums in
its own order); the CSC structure is the per-shape cached one, shared by problems of the same shape whatever
their values, and it holds exactly the pattern's non-zeros; the fallback of the solvers' private entry points
(``HANDEYE_BENCH_FAST_PATHS=0``) gives the same X from ``calibrate``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import formulation, l2_qp, linf_socp
from handeye_bench.formulations.cone import _dense_csc
from handeye_bench.solvers import fast_paths

import handeye_bench

FORMULATIONS = ("kron", "dq", "screw")
#: build options per case: the defaults, and the dq variants whose normalisation rows differ
OPTIONS = {"kron": ({},), "dq": ({}, {"gauge": False}, {"normalisation": "halfspace"}), "screw": ({},)}
CASES = [(name, opts) for name in FORMULATIONS for opts in OPTIONS[name]]


def blocks_of(name: str, seed: int, n: int = 10, **opts):
    return formulation(name).build(synthetic_motions(n, 0.01, 0.01, seed).motions, **opts)


def reference_linf(blocks) -> tuple[np.ndarray, np.ndarray]:
    """Dense (A, b) of ``min δ s.t. ‖C_i x − d_i‖ ≤ δ`` in the row order of formulations.cone: equalities
    ``D x = f``, inequalities as ``−D x + s = −f``, then per motion the cone head (−δ) and ``C_i x``."""
    N, r, n = blocks.C.shape
    rows, rhs = [], []
    for D, f, sign in ((blocks.eq.D, blocks.eq.f, 1.0), (blocks.ineq.D, blocks.ineq.f, -1.0)):
        for k in range(len(f)):
            rows.append(np.append(sign * D[k], 0.0))
            rhs.append(sign * f[k])
    for i in range(N):
        head = np.zeros(n + 1)
        head[n] = -1.0
        rows.append(head)
        rhs.append(0.0)
        for j in range(r):
            rows.append(np.append(blocks.C[i, j], 0.0))
            rhs.append(blocks.d[i, j])
    return np.array(rows), np.array(rhs)


@pytest.mark.parametrize(("name", "opts"), CASES)
def test_linf_arrays_equal_the_reference_bit_for_bit(name: str, opts: dict) -> None:
    blocks = blocks_of(name, 3, **opts)
    conic = linf_socp(blocks).conic
    A_ref, b_ref = reference_linf(blocks)
    np.testing.assert_array_equal(conic.A.toarray(), A_ref)
    np.testing.assert_array_equal(conic.b, b_ref)
    n = blocks.n_vars
    np.testing.assert_array_equal(conic.c, np.eye(n + 1)[n])
    N, r = blocks.C.shape[:2]
    assert conic.cones.zero == blocks.eq.k and conic.cones.nonneg == blocks.ineq.k
    assert conic.cones.soc == (r + 1,) * N
    # the structure holds the pattern's non-zeros (and the normalisation rows' non-zeros, and δ's −1s) only
    expected_nnz = int(np.count_nonzero(blocks.eq.D) + np.count_nonzero(blocks.ineq.D)
                       + N * blocks.pattern.sum() + N)
    assert conic.A.nnz == expected_nnz
    assert conic.A.has_canonical_format


@pytest.mark.parametrize(("name", "opts"), CASES)
def test_linf_structure_is_cached_per_shape_and_reused_for_other_values(name: str, opts: dict) -> None:
    first, second = blocks_of(name, 1, **opts), blocks_of(name, 2, **opts)
    if first.C.shape != second.C.shape:  # (screw may drop a different number of motions)
        pytest.skip("the two seeds keep different numbers of motions")
    p, q = linf_socp(first).conic, linf_socp(second).conic
    assert p.A.indices is q.A.indices and p.A.indptr is q.A.indptr  # one cached pattern
    assert not np.array_equal(p.A.data, q.A.data)  # ... with each problem's own values
    for blocks, conic in ((first, p), (second, q)):
        A_ref, b_ref = reference_linf(blocks)
        np.testing.assert_array_equal(conic.A.toarray(), A_ref)
        np.testing.assert_array_equal(conic.b, b_ref)
    other = blocks_of(name, 1, n=12, **opts)  # another N: another structure
    assert linf_socp(other).conic.A.indptr is not p.A.indptr


@pytest.mark.parametrize(("name", "opts"), CASES)
def test_l2_arrays_equal_the_reference_sums(name: str, opts: dict) -> None:
    blocks = blocks_of(name, 4, **opts)
    conic = l2_qp(blocks).conic
    C, d = blocks.C, blocks.d
    P_ref = sum(2.0 * Ci.T @ Ci for Ci in C)
    c_ref = sum(-2.0 * Ci.T @ di for Ci, di in zip(C, d, strict=True))
    scale = np.abs(P_ref).max()
    np.testing.assert_allclose(conic.P.toarray(), P_ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(conic.c, c_ref, rtol=0, atol=1e-12 * max(np.abs(c_ref).max(), 1.0))
    assert conic.offset == pytest.approx(float(sum(di @ di for di in d)), rel=1e-12)
    top = np.vstack([blocks.eq.D, -blocks.ineq.D])
    np.testing.assert_array_equal(conic.A.toarray(), top)
    np.testing.assert_array_equal(conic.b, np.concatenate([blocks.eq.f, -blocks.ineq.f]))


@pytest.mark.parametrize(("name", "opts"), CASES)
def test_l2_matrices_are_scipys_conversion_with_the_layout_cached_per_shape(name: str, opts: dict) -> None:
    first, second = blocks_of(name, 1, **opts), blocks_of(name, 2, **opts)
    p, q = l2_qp(first).conic, l2_qp(second).conic
    for blocks, conic in ((first, p), (second, q)):
        P = 2.0 * np.einsum("nji,njk->ik", blocks.C, blocks.C)
        for got, dense in ((conic.P, P), (conic.A, np.vstack([blocks.eq.D, -blocks.ineq.D]))):
            ref = sp.csc_matrix(dense)  # what the problem held before the layout was cached: the same arrays
            assert got.shape == ref.shape and got.indices.dtype == ref.indices.dtype
            np.testing.assert_array_equal(got.indices, ref.indices)
            np.testing.assert_array_equal(got.indptr, ref.indptr)
            np.testing.assert_array_equal(got.data, ref.data)
    assert p.P.indices is q.P.indices and p.P.indptr is q.P.indptr  # one cached layout ...
    assert not np.array_equal(p.P.data, q.P.data)  # ... with each problem's own values
    # an exact zero where the pattern allows a value leaves that entry out, as scipy's conversion does
    zeroed = np.array(2.0 * np.einsum("nji,njk->ik", first.C, first.C))
    zeroed[0, 1] = zeroed[1, 0] = 0.0
    assert _dense_csc(zeroed).nnz == sp.csc_matrix(zeroed).nnz == p.P.nnz - 2


@pytest.mark.parametrize("solver", [s for s in ("qoco", "ecos") if fast_paths.enabled(s)])
@pytest.mark.parametrize("method", ["linf-dq", "linf-kron", "linf-screw", "l2-dq"])
def test_public_fallback_gives_the_same_x(monkeypatch: pytest.MonkeyPatch, solver: str, method: str) -> None:
    if method.startswith("l2") and solver == "ecos":
        pytest.skip("ECOS solves no QP")
    motions = synthetic_motions(10, 0.01, 0.01, 5).motions
    eye, hand = motions.absolute_poses()

    def x() -> np.ndarray:
        return handeye_bench.calibrate(hand, eye, method=method, solver=solver, bootstrap=0).X

    fast = x()
    monkeypatch.setenv(fast_paths.ENV, "0")
    assert not fast_paths.enabled(solver)
    np.testing.assert_array_equal(x(), fast)
