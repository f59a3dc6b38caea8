"""The residual kernels of the active set (formulations.fast_residuals models) against a reference written out
motion by motion: ``‖C_i x − d_i‖`` from each motion's own block, over several row blocks of the kernels (so
the last, partial block is covered), and each motion's residual independent of the rows around it."""

from __future__ import annotations

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import dualquat, formulation
from handeye_bench.formulations.fast_residuals import RESIDUAL_CHUNK


@pytest.fixture(scope="module")
def motions():
    # two full row blocks and a partial one
    return synthetic_motions(2 * RESIDUAL_CHUNK + 37, 0.02, 0.01, seed=5).motions


@pytest.mark.parametrize("name", ["dq", "screw", "kron"])
def test_kernel_matches_motion_by_motion_reference(motions, name):
    decl = formulation(name)
    blocks, model = decl.build(motions), decl.model(motions)
    rng = np.random.default_rng(3)
    for x in (rng.normal(size=model.n_vars), decl.encode(np.eye(3), np.zeros(3)) if name != "kron" else
              rng.normal(size=model.n_vars) * 1e-3):
        # each motion's own block times x (a batched product over the materialised blocks), and a few
        # motions literally one by one
        ref = np.linalg.norm(np.einsum("nij,j->ni", blocks.C, x) - blocks.d, axis=1)
        got = model.raw_residuals(x)
        assert got.shape == ref.shape
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14 * np.abs(x).max())
        for i in (0, RESIDUAL_CHUNK, len(ref) - 1):
            assert abs(got[i] - np.linalg.norm(blocks.C[i] @ x - blocks.d[i])) <= 1e-12 * max(ref[i], 1e-3)


def test_screw_kernel_rows_are_independent(motions):
    """A motion's residual is the same bits alone, in another row block, or in the full stack."""
    a, ad, b, bd = motions.dual_quaternions
    x = np.random.default_rng(4).normal(size=8)
    full = dualquat.screw_residuals(a, b, ad, bd, x)
    idx = np.array([0, 17, RESIDUAL_CHUNK - 1, RESIDUAL_CHUNK, 2 * RESIDUAL_CHUNK + 36])
    sub = dualquat.screw_residuals(a[idx], b[idx], ad[idx], bd[idx], x)
    np.testing.assert_array_equal(sub, full[idx])
    for i in idx[:2]:
        one = dualquat.screw_residuals(a[i:i + 1], b[i:i + 1], ad[i:i + 1], bd[i:i + 1], x)
        np.testing.assert_array_equal(one, full[i:i + 1])


def test_screw_kernel_is_zero_at_the_true_x_without_noise():
    m = synthetic_motions(50, 0.0, 0.0, seed=2)
    a, ad, b, bd = m.motions.dual_quaternions
    x = formulation("dq").encode(m.R_X, m.t_X)
    assert dualquat.screw_residuals(a, b, ad, bd, x).max() < 1e-12
    # and not zero at a wrong X (the test can fail)
    assert dualquat.screw_residuals(a, b, ad, bd, formulation("dq").encode(np.eye(3), m.t_X)).max() > 1e-3
