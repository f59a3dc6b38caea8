"""The intervals of X (handeye_bench/uncertainty.py): the L∞ methods' intervals from the wild bootstrap of their
L2 companion enlarged by the distance between the two answers, on real solver calls."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.formulations.geometry import geodesic_deg
from handeye_bench.formulations.motions import motions_from_poses
from scipy.spatial.transform import Rotation

import handeye_bench
from handeye_bench import uncertainty
from handeye_bench.calibration import options_for
from handeye_bench.methods import estimate


def _to_user(R, t):
    return R.T, -R.T @ t


def _l2_solve(method="l2-dq"):
    opts = replace(options_for(method, check=False), certify=False)
    return lambda m: estimate(m, method, opts)


def _errors(cal, X_true):
    return (float(geodesic_deg(cal.X[:3, :3], X_true[:3, :3])),
            float(np.linalg.norm(cal.X[:3, 3] - X_true[:3, 3]) * 1e3))


def test_l2_companion_names_the_same_formulation_and_only_for_linf():
    assert uncertainty.l2_companion("linf-dq") == "l2-dq"
    assert uncertainty.l2_companion("linf-kron") == "l2-kron"
    assert uncertainty.l2_companion("linf-screw") == "l2-screw"
    assert all(uncertainty.l2_companion(m) is None for m in ("l2-dq", "tsai", "hd", "nlp-dq", "sdp-dq"))


def test_wild_samples_keep_the_hand_motions_and_the_size_of_every_misfit():
    p = synthetic_poses(11, 0.01, 0.01, 3, "eye-in-hand")
    m = motions_from_poses(p.hand, p.eye)
    est = _l2_solve()(m)
    R, t = est.R, est.t
    R_pred = R @ m.RB @ R.T
    t_pred = m.tB @ R.T + (t - R_pred @ t)

    def misfit(RA, tA):  # E = A Â⁻¹: its angle and its translation's length
        R_err = RA @ R_pred.transpose(0, 2, 1)
        return (Rotation.from_matrix(R_err).magnitude(),
                np.linalg.norm(tA - np.einsum("nij,nj->ni", R_err, t_pred), axis=1))

    ang, dist = misfit(m.RA, m.tA)
    samples = list(uncertainty.wild_samples(m, R, t, 5, seed=1))
    assert len(samples) == 5
    flipped = 0
    for s in samples:
        assert np.array_equal(s.RB, m.RB) and np.array_equal(s.tB, m.tB)
        a, d = misfit(s.RA, s.tA)
        np.testing.assert_allclose(a, ang, rtol=1e-9, atol=1e-12)  # E or E⁻¹: the same angle and length
        np.testing.assert_allclose(d, dist, rtol=1e-9, atol=1e-12)
        flipped += int(np.sum(np.abs(s.RA - m.RA).max(axis=(1, 2)) > 1e-12))
    assert 0 < flipped < 5 * m.n  # some signs flipped, not all
    noise_free = synthetic_poses(11, 0.0, 0.0, 3, "eye-in-hand")
    m0 = motions_from_poses(noise_free.hand, noise_free.eye)
    X = np.linalg.inv(noise_free.X_true)  # the method frame's X = C_T_E
    for s in uncertainty.wild_samples(m0, X[:3, :3], X[:3, 3], 3, seed=0):  # no misfit: the data themselves
        np.testing.assert_allclose(s.RA, m0.RA, atol=1e-12)
        np.testing.assert_allclose(s.tA, m0.tA, atol=1e-12)


@pytest.mark.slow
def test_a_linf_interval_is_the_l2_wild_interval_enlarged_by_the_distance_between_the_answers():
    p = synthetic_poses(11, 0.01, 0.01, 5, "eye-in-hand")
    linf = handeye_bench.calibrate(p.hand, p.eye, method="linf-dq", bootstrap=40, bootstrap_seed=2)
    l2 = handeye_bench.calibrate(p.hand, p.eye, method="l2-dq", bootstrap=0)
    u = linf.uncertainty
    d_deg = float(geodesic_deg(linf.X[:3, :3], l2.X[:3, :3]))
    d_mm = float(np.linalg.norm(linf.X[:3, 3] - l2.X[:3, 3]) * 1e3)
    assert u.companion == "l2-dq" and u.offset_deg == pytest.approx(d_deg) and u.offset_mm == pytest.approx(d_mm)
    assert d_deg > 0 and d_mm > 0  # the two answers differ on noisy data
    m = motions_from_poses(p.hand, p.eye)
    solve = _l2_solve()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        wild = uncertainty.wild_bootstrap(m, solve, solve(m), _to_user, 40, 2)
    assert u.rotation_deg == pytest.approx(wild.rotation_deg + d_deg)
    assert u.translation_mm == pytest.approx(wild.translation_mm + d_mm)
    t_mm = linf.X[:3, 3] * 1e3
    assert np.all(u.translation_interval_mm[:, 0] <= t_mm) and np.all(t_mm <= u.translation_interval_mm[:, 1])
    assert np.all(u.translation_interval_mm[:, 0] <= wild.translation_interval_mm[:, 0])
    assert np.all(u.rotation_interval_deg[:, 0] <= 0) and np.all(u.rotation_interval_deg[:, 1] >= 0)
    assert "wild bootstrap of the L2 companion l2-dq" in u.method
    assert l2.X.tolist() == handeye_bench.calibrate(p.hand, p.eye, method="l2-dq").X.tolist()  # X unmoved
    assert handeye_bench.calibrate(p.hand, p.eye, method="l2-dq", bootstrap=20).uncertainty.companion is None


@pytest.mark.slow
def test_the_linf_intervals_cover_the_truth_at_their_level_on_built_data():
    # 40 seeded datasets of the --demo protocol at σ = 0.01: a 95 % interval misses ~2 of them; 8 misses
    # (coverage 0.80) would be far outside its binomial spread (P ≈ 0.0003 at 0.95)
    hits_R = hits_t = 0
    for seed in range(40):
        p = synthetic_poses(11, 0.01, 0.01, 500 + seed, "eye-in-hand")
        cal = handeye_bench.calibrate(p.hand, p.eye, method="linf-dq", bootstrap=50)
        e_deg, e_mm = _errors(cal, p.X_true)
        hits_R += e_deg <= cal.uncertainty.rotation_deg
        hits_t += e_mm <= cal.uncertainty.translation_mm
    assert hits_R >= 33 and hits_t >= 33


@pytest.mark.slow
def test_a_systematic_scale_error_makes_the_linf_interval_wide_enough_to_hold_the_truth():
    # eye translations ×1.3 (an unmodelled scale, as from monocular odometry): X's translation is biased far
    # beyond the pose noise (σ = 0.002); the interval must widen with the misfit and still hold the truth
    for seed in range(3):
        p = synthetic_poses(11, 0.002, 0.002, seed, "eye-in-hand")
        eye = p.eye.copy()
        eye[:, :3, 3] *= 1.3
        clean = handeye_bench.calibrate(p.hand, p.eye, method="linf-dq", bootstrap=50).uncertainty
        cal = handeye_bench.calibrate(p.hand, eye, method="linf-dq", bootstrap=50)
        e_deg, e_mm = _errors(cal, p.X_true)
        u = cal.uncertainty
        assert e_mm > 10 * clean.translation_mm  # the scale error biases X far beyond the noise
        assert u.translation_mm > 10 * clean.translation_mm  # and the interval says so
        assert e_deg <= u.rotation_deg and e_mm <= u.translation_mm
