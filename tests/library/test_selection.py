"""Algorithm 1 (motion selection): batch and support rules, refusals, solver-agnostic core, the CLI-facing
glue, and the noisy camodocal recording."""

from __future__ import annotations

import numpy as np
import pytest
from handeye_bench.baselines.formulation_nlp import l2_start
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import REGISTRY, formulation, linf_socp, motions_from_poses
from handeye_bench.formulations.errors import DegenerateMotionError, HandEyeError
from handeye_bench.formulations.motions import Motions
from handeye_bench.formulations.selection import select_motions
from scipy.spatial.transform import Rotation

from handeye_bench.methods import estimate, parse

OUTLIERS = (2, 7)


def _with_outliers():
    """12 motions with little noise; motions 2 and 7 corrupted by 17° and 5 cm on the camera side."""
    s = synthetic_motions(12, 0.002, 0.0005, seed=3)
    RA, tA = s.motions.RA.copy(), s.motions.tA.copy()
    kick = Rotation.from_rotvec(np.radians(17.0) * np.array([0.0, 0.6, 0.8])).as_matrix()
    for i in OUTLIERS:
        RA[i] = kick @ RA[i]
        tA[i] = tA[i] + np.array([0.05, 0.0, 0.0])
    return Motions(RA, tA, s.motions.RB, s.motions.tB), s


def _select(m, method, mode, e):
    return estimate(m, method, parse(method, select=mode, threshold=e))


@pytest.mark.parametrize("method", ["linf-kron", "linf-dq"])
def test_support_removes_the_outliers_and_reaches_the_threshold(method):
    m, s = _with_outliers()
    full = estimate(m, method)
    est = _select(m, method, "support", 0.02)
    assert set(OUTLIERS) <= set(est.removed.tolist())
    assert sorted(est.kept.tolist() + est.removed.tolist()) == list(range(m.n))
    rounds = est.selection_rounds
    assert est.rounds == len(rounds) >= 2 and rounds[-1].delta <= 0.02 < rounds[0].delta
    assert est.residuals.max() <= 0.02 < full.residuals.max()
    assert np.linalg.norm(est.R - s.R_X) < 0.01 < np.linalg.norm(full.R - s.R_X)


@pytest.mark.parametrize("method", [f"linf-{f.name}" for f in REGISTRY])
def test_batch_empties_the_set_in_one_step_and_says_so(method):
    # docs/mathematics.md §6: the minimax solution spreads the outlier error, so every residual exceeds e at once
    m, _ = _with_outliers()
    with pytest.raises(DegenerateMotionError, match=r"only 0 motions left") as info:
        _select(m, method, "batch", 0.02)
    assert "batch" in str(info.value) and "after 1 round" in str(info.value)
    assert info.value.n_motions == 0


def test_outlier_free_data_runs_once_and_removes_nothing():
    m = synthetic_motions(12, 0.002, 0.0005, seed=3).motions
    for mode in ("batch", "support"):
        est = _select(m, "linf-dq", mode, 0.02)
        assert est.removed.tolist() == [] and est.rounds == 1
        assert est.kept.tolist() == list(range(12)) and est.objective <= 0.02


def test_threshold_below_the_noise_refuses_with_the_count_left():
    m = synthetic_motions(10, 0.01, 0.001, seed=1).motions
    with pytest.raises(DegenerateMotionError, match=r"only [01] motions left"):
        _select(m, "linf-kron", "support", 1e-6)


def test_degenerate_remaining_set_is_refused_before_solving():
    # all rotation axes parallel: refused before the first solve, naming the count
    rng = np.random.default_rng(0)
    axis = np.array([0.0, 0.0, 1.0])
    RB = Rotation.from_rotvec(np.outer(rng.uniform(0.5, 2.0, 6), axis)).as_matrix()
    RX = Rotation.random(random_state=rng).as_matrix()
    m = Motions(RX @ RB @ RX.T, rng.normal(size=(6, 3)) * 0.1, RB, rng.normal(size=(6, 3)) * 0.1)
    build = formulation("kron").build
    with pytest.raises(DegenerateMotionError, match=r"only 6 motions left and they are degenerate"):
        select_motions(m, build, lambda b: np.zeros(b.n_vars), 0.1, "support")


def test_missing_or_bad_threshold_and_mode_are_clear_errors():
    m = synthetic_motions(8, 0.01, 0.001, seed=1).motions
    with pytest.raises(HandEyeError, match="--threshold"):
        parse("linf-dq", select="support")
    with pytest.raises(HandEyeError, match="must be a finite number"):
        _select(m, "linf-dq", "support", "abc")
    with pytest.raises(HandEyeError, match="batch' or 'support"):
        _select(m, "linf-dq", "nope", 0.1)


def test_core_is_solver_agnostic():
    # any callable blocks -> z works; here the L2 answer (numpy) and the L-infinity SOCP (Clarabel)
    from handeye_bench import solvers

    m, _ = _with_outliers()
    build = formulation("dq").build
    res_l2 = select_motions(m, build, l2_start, 0.02, "support")
    res_inf = select_motions(m, build, lambda b: solvers.solve(linf_socp(b).conic, "clarabel").z, 0.02, "support")
    for res in (res_l2, res_inf):
        assert set(OUTLIERS) <= set(res.removed.tolist()) and res.delta <= 0.02
        assert len(res.rounds) >= 2 and res.blocks.n_motions == len(res.kept)


@pytest.mark.dataset
def test_camodocal_support_removes_motions_and_reduces_the_max_residual(camodocal_file):
    from handeye_bench.pose_files import load_poses

    ps = load_poses(camodocal_file)
    m = motions_from_poses(ps.hand, ps.eye, "eye-to-hand")
    full = estimate(m, "linf-dq")
    est = _select(m, "linf-dq", "support", 0.05)
    assert 0 < len(est.removed) < m.n // 2
    assert est.residuals.max() <= 0.05 < full.residuals.max()
    assert est.selection_rounds[0].delta == pytest.approx(full.residuals.max(), rel=1e-5)


@pytest.mark.dataset
def test_camodocal_batch_behaviour(camodocal_file):
    from handeye_bench.pose_files import load_poses

    ps = load_poses(camodocal_file)
    m = motions_from_poses(ps.hand, ps.eye, "eye-to-hand")
    # with e = 0.02 on formulation M, the first batch removes all but one motion: refused, and the message
    # says how many are left
    with pytest.raises(DegenerateMotionError, match=r"only 1 motions left"):
        _select(m, "linf-kron", "batch", 0.02)
    # on Q with e = 0.05 the batch rule survives but discards about half the recording in one step
    est = _select(m, "linf-dq", "batch", 0.05)
    support = _select(m, "linf-dq", "support", 0.05)
    assert len(est.removed) > len(support.removed)
    assert est.residuals.max() <= 0.05
