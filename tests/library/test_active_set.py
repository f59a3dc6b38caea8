"""Active-set (constraint generation) L∞: same X as the monolithic SOCP, with a certificate that holds.

Real solves (Clarabel), no mocks. Also checks the pieces it rests on: the vectorised residual model equals
the blocks' own residuals and builds the same subset blocks, and the prior from the features equals
``dualquat.rotation_prior`` on the full stack.
"""

from __future__ import annotations

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import active_set, dualquat, formulation
from handeye_bench.formulations.errors import HandEyeError

from handeye_bench.methods import MethodOptions, estimate, parse
from handeye_bench.options import ActiveSet

ACTIVE = MethodOptions(strategy=ActiveSet())


@pytest.fixture(scope="module")
def motions():
    return synthetic_motions(600, 0.01, 0.01, seed=11).motions


@pytest.mark.parametrize("form", ["kron", "dq", "screw"])
def test_model_matches_blocks(motions, form):
    blocks = formulation(form).build(motions)
    model = formulation(form).model(motions)
    x = np.random.default_rng(1).normal(size=blocks.n_vars)
    np.testing.assert_allclose(model.residuals(x), blocks.residuals(x), rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(model.kept, blocks.kept)
    idx = np.array([0, 5, 17, 300])
    sub = model.blocks(idx)
    np.testing.assert_array_equal(sub.C, blocks.C[idx])
    np.testing.assert_array_equal(sub.kept, blocks.kept[idx])
    if form != "kron":
        np.testing.assert_allclose(model.prior, dualquat.rotation_prior(blocks.C), atol=1e-12)
        np.testing.assert_allclose(sub.eq.D, blocks.eq.D, atol=1e-12)  # same normalisation rows


@pytest.mark.parametrize("form", ["kron", "dq", "screw"])
@pytest.mark.parametrize("n", [200, 2000])
def test_same_x_as_monolithic(form, n):
    m = synthetic_motions(n, 0.01, 0.01, seed=n + 3).motions
    mono = estimate(m, f"linf-{form}")
    act = estimate(m, f"linf-{form}", ACTIVE)
    assert mono.ok and act.ok
    assert act.active_set.converged
    tol = 1e-6
    lo, up = act.lower_bound, act.upper_bound
    assert lo <= up <= lo * (1 + tol) + 1e-9
    # the monolithic optimum lies between the bounds (up to the solvers' own accuracy, ~1e-8 relative)
    assert lo * (1 - 1e-7) <= mono.objective <= up * (1 + 1e-7)
    assert act.active_set.working_set_size < n
    assert act.rounds >= 1
    # same X within the default profile's accuracy
    assert np.linalg.norm(act.R - mono.R) < 1e-5
    assert np.linalg.norm(act.t - mono.t) < 1e-5
    # residuals in the convention of Blocks.residuals, for every kept motion
    assert act.residuals.shape == mono.residuals.shape
    np.testing.assert_allclose(act.residuals.max(), mono.residuals.max(), rtol=1e-5)
    np.testing.assert_array_equal(act.kept, mono.kept)


def test_noise_free_recovers_truth():
    sm = synthetic_motions(300, 0.0, 0.0, seed=2)
    est = estimate(sm.motions, "linf-dq", ACTIVE)
    assert est.ok and est.active_set.converged
    assert np.linalg.norm(est.R - sm.R_X) < 1e-6
    assert np.linalg.norm(est.t - sm.t_X) < 1e-6
    assert est.upper_bound < 1e-6


def test_small_n_is_one_round():
    m = synthetic_motions(12, 0.01, 0.01, seed=4).motions
    est = estimate(m, "linf-dq", ACTIVE)
    mono = estimate(m, "linf-dq")
    assert est.rounds == 1 and est.active_set.working_set_size == 12
    assert np.linalg.norm(est.R - mono.R) < 1e-6


def test_options_and_history():
    m = synthetic_motions(500, 0.01, 0.01, seed=5).motions
    est = estimate(m, "linf-dq", MethodOptions(strategy=ActiveSet(initial=4, batch=2)))
    assert est.ok and est.active_set.converged
    hist = est.active_set.history
    sizes = [h[0] for h in hist]
    assert sizes[0] == 4 and all(b - a <= 2 for a, b in zip(sizes, sizes[1:], strict=False))
    lows = [h[1] for h in hist]
    assert all(b >= a * (1 - 1e-7) for a, b in zip(lows, lows[1:], strict=False))  # δ_W does not decrease
    assert all(h[1] <= h[2] * (1 + 1e-7) for h in hist)  # each round: lower ≤ upper
    with pytest.raises(HandEyeError):
        estimate(m, "linf-dq", MethodOptions(strategy=ActiveSet(initial=1)))


def test_initial_set_and_violators():
    np.testing.assert_array_equal(active_set.initial_set(5, 16), np.arange(5))
    s = active_set.initial_set(1000, 16)
    assert len(s) == 16 and s[0] == 0 and s[-1] == 999
    r = np.array([0.1, 0.9, 0.5, 0.95, 0.2])
    in_set = np.array([False, False, False, True, False])
    np.testing.assert_array_equal(active_set.most_violated(r, 0.3, in_set, 5), [1, 2])
    np.testing.assert_array_equal(active_set.most_violated(r, 0.3, in_set, 1), [1])


def test_solver_failure_is_reported():
    m = synthetic_motions(100, 0.01, 0.01, seed=6).motions
    model = formulation("dq").model(m)

    def failing(blocks):
        return active_set.WorkingSolve(False, None, float("nan"), "max_iter", message="gave up")

    res = active_set.solve(model, failing)
    assert not res.ok and res.status == "max_iter" and res.z is None


def test_unknown_strategy_refused():
    with pytest.raises(HandEyeError, match="unknown strategy 'bogus'"):
        parse("linf-dq", strategy="bogus")


# ---------------------------------------------------------------------------------------------------------
# The lean native path the active set and the benchmarks rely on: same numbers as the plain formulas.

def test_quaternions_match_scipy_on_every_path():
    from handeye_bench.formulations.geometry import CHUNK, dq_from_rt, hamilton, project_so3, quat_from_matrix
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    R = Rotation.random(2 * CHUNK + 5, random_state=4).as_matrix()  # three row blocks, the last of 5 rows
    ref = Rotation.from_matrix(R).as_quat(scalar_first=True)
    ref *= np.where(ref[:, :1] < 0, -1.0, 1.0)
    np.testing.assert_allclose(quat_from_matrix(R), ref, atol=1e-13)
    np.testing.assert_allclose(quat_from_matrix(R[:7]), ref[:7], atol=1e-13)  # one block
    noisy = R[:7] + 1e-6 * rng.normal(size=(7, 3, 3))  # not a rotation: the nearest rotation's quaternion
    ref_noisy = Rotation.from_matrix(project_so3(noisy)).as_quat(scalar_first=True)  # (scipy < 1.17 does not project)
    ref_noisy *= np.where(ref_noisy[:, :1] < 0, -1.0, 1.0)
    np.testing.assert_allclose(quat_from_matrix(noisy), ref_noisy, atol=1e-13)
    t = rng.normal(size=(len(R), 3))
    for sl in (slice(0, 7), slice(0, 300), slice(None)):  # one path: one block, one block, three blocks
        q, qd = dq_from_rt(R[sl], t[sl])
        tq = np.concatenate([np.zeros((len(q), 1)), t[sl]], axis=1)
        np.testing.assert_allclose(qd, 0.5 * hamilton(tq, q), atol=1e-14)


def test_linf_socp_layout_matches_dense_definition(motions):
    from handeye_bench.formulations import linf_socp

    for form in ("kron", "dq", "screw"):
        blocks = formulation(form).build(motions.subset(np.arange(7)))
        data = linf_socp(blocks).conic
        N, r, n = blocks.C.shape
        top = np.vstack([blocks.eq.D, -blocks.ineq.D])
        dense = np.zeros((len(top) + N * (r + 1), n + 1))
        dense[:len(top), :n] = top
        for i in range(N):
            base = len(top) + i * (r + 1)
            dense[base, n] = -1.0
            dense[base + 1:base + 1 + r, :n] = blocks.C[i]
        np.testing.assert_array_equal(data.A.toarray(), dense)
        assert data.A.has_sorted_indices and data.A.nnz == N * (blocks.pattern.sum() + 1) + np.count_nonzero(top)
        b = np.concatenate([blocks.eq.f, -blocks.ineq.f, np.concatenate(
            [np.zeros((N, 1)), blocks.d], axis=1).ravel()])
        np.testing.assert_array_equal(data.b, b)
