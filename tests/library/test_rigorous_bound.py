"""The certificate's lower bound is rigorous for the [h; R; t] costs (hd, zs, nlp-kron): the translation,
which no constraint touches, is eliminated by its Schur complement and the constraints fix tr Z_cc = 4, so
the λ_min correction needs no bound on t (docs/mathematics.md §11.4). Tested on data built for each
outcome: the bound never exceeds a known global minimum, the SDP bound no longer moves with the solver's
t block (the old rule's did), global answers still certify, and a wrong-basin answer is still refused."""

from __future__ import annotations

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions, synthetic_poses
from handeye_bench.formulations.motions import motions_from_poses
from handeye_bench.formulations.psd import smat
from handeye_bench.formulations.qcqp import shor
from scipy.spatial.transform import Rotation

from handeye_bench.certify import _dual_bound, certify, fast_certificate, lower_bound, proven_up_to, relaxation
from handeye_bench.kkt import constrained, fixed_trace, kkt_bound, schur
from handeye_bench.methods import estimate, parse
from handeye_bench.verdict import judge

RT = ["hd", "zs", "nlp-kron"]


def _motions(seed: int, sigma: float):
    return synthetic_motions(10, sigma, sigma, seed).motions


@pytest.mark.parametrize("method", RT)
def test_the_constraints_fix_the_trace_of_the_constrained_block(method):
    problem = relaxation(method, _motions(0, 0.01))
    c = constrained(problem.E)
    assert c.sum() == 10 and not c[10:].any()  # h and R constrained, t free
    assert fixed_trace(problem.E, problem.b, c) == pytest.approx(4.0, abs=1e-12)


@pytest.mark.parametrize("method", ["nlp-dq", "nlp-screw"])
def test_nothing_fixes_the_norm_of_a_dual_quaternion(method):
    problem = relaxation(method, _motions(0, 0.01))
    c = constrained(problem.E)
    assert c.all() and fixed_trace(problem.E, problem.b, c) is None


@pytest.mark.parametrize("method", ["nlp-dq", "nlp-screw"])
def test_a_dual_quaternion_bound_states_the_translations_it_covers(method):
    """Where λ_min < 0 the dq bound uses the point's |ŵ|²: it is flagged not rigorous and covers the X with
    |t| ≤ t_max = 2·sqrt(|ŵ|² − 1) = |t̂| (the answer itself satisfies it); where λ_min ≥ 0 it is rigorous."""
    m = _motions(6, 0.05)
    problem = relaxation(method, m)
    est = estimate(m, method, parse(method))
    rng = np.random.default_rng(2)
    seen = set()
    for R, t in [(est.R, est.t)] + [(est.R @ Rotation.from_rotvec(0.3 * rng.standard_normal(3)).as_matrix(),
                                     est.t + rng.standard_normal(3)) for _ in range(5)]:
        b = kkt_bound(problem, problem.lift(R, t))
        seen.add(b.rigorous)
        if b.rigorous:
            assert b.lambda_min >= 0 and b.t_max == np.inf
        else:
            assert b.lambda_min < 0 and b.t_max == pytest.approx(np.linalg.norm(t), rel=1e-9)
    assert False in seen  # the perturbed points have λ_min < 0


def test_the_schur_complement_is_a_lower_bound_of_the_quadratic_form():
    rng = np.random.default_rng(3)
    G = rng.standard_normal((20, 13))
    S = G.T @ G - np.diag(np.r_[np.full(10, 2.0), np.zeros(3)])  # indefinite on c, PSD on u
    c = np.r_[np.ones(10, bool), np.zeros(3, bool)]
    St = schur(S, c)
    for _ in range(20):
        w = rng.standard_normal(13)
        assert w @ S @ w >= w[c] @ St @ w[c] - 1e-9
        # the minimum over the free block is attained: equality at the minimiser
    wc = rng.standard_normal(10)
    wu = -np.linalg.pinv(S[10:, 10:]) @ S[10:, :10] @ wc
    w = np.r_[wc, wu]
    assert w @ S @ w == pytest.approx(wc @ St @ wc)


@pytest.mark.slow
@pytest.mark.parametrize("method", RT)
def test_both_bounds_stay_below_the_global_minimum(method):
    """(a) On noise-free and noisy data, the SDP bound and the multiplier bound of several points (the
    answer, and points perturbed in R and by up to 10 in t) lie below the global minimum: the cost of the
    sdp-* answer, certified global."""
    rng = np.random.default_rng(11)
    for seed, sigma in ((0, 0.0), (1, 0.01), (2, 0.05), (3, 0.1)):
        m = _motions(seed, sigma)
        problem = relaxation(method, m)
        est = estimate(m, f"sdp-{method.removeprefix('nlp-')}", parse(f"sdp-{method.removeprefix('nlp-')}"))
        assert est.certificate.is_global
        opt = est.certificate.cost
        assert est.certificate.lower_bound <= opt + 1e-12
        for scale in (0.0, 0.1, 10.0):
            t = est.t + scale * rng.standard_normal(3)
            b = kkt_bound(problem, problem.lift(est.R, t))
            assert b.rigorous and b.value <= opt + 1e-9, (seed, scale, b.value, opt)


@pytest.mark.parametrize("method", RT)
def test_the_sdp_dual_bound_is_independent_of_the_trace_of_t(method):
    """The SDP path's bound does not change when the solver's Z is replaced by one with a huge t block
    (the old rule multiplied λ_min(S) by tr Z, which that would change)."""
    m = _motions(5, 0.05)
    problem = relaxation(method, m)
    bound = lower_bound(problem)
    data = shor(problem)
    Z = smat(bound.solution.z[: data.n_x])
    Zbig = Z.copy()
    Zbig[10:, 10:] += 1e6 * np.eye(3)
    y, k = bound.solution.y, data.conic.cones.zero
    a = _dual_bound(data.conic, y, Z, problem)[0]
    assert a == _dual_bound(data.conic, y, Zbig, problem)[0]
    # (b) the old rule, −bᵀy + min(λ_min(S), 0)·tr Z at the solver's Z, moves with the t block: it was a
    # bound only over the Z whose trace does not exceed the solver's
    S = smat(data.conic.c + data.conic.A[:k].T @ y[:k])
    lam_min = min(float(np.linalg.eigvalsh(S)[0]), 0.0)
    old = -float(data.conic.b[:k] @ y[:k]) + lam_min * np.trace(Z)
    if lam_min < 0:
        assert -float(data.conic.b[:k] @ y[:k]) + lam_min * np.trace(Zbig) < old
    assert a <= bound.problem.cost_at(*problem.decode_matrix(Z)) + 1e-9


@pytest.mark.parametrize("method", RT)
def test_global_answers_still_certify_and_a_wrong_basin_does_not(method):
    """(b, c) The rigorous bound is tight enough: Daniilidis-started / default answers certify by both
    paths; ZS from the identity in a wrong basin (seed 0 of tests/baselines, 180° off) is refused."""
    m = _motions(1, 0.02)
    opts = parse(method, start="daniilidis" if method in ("hd", "zs") else None)
    est = estimate(m, method, opts)
    assert certify(est, m, method).is_global
    assert certify(est, m, method, fast=False).is_global


def test_zs_from_the_identity_in_a_wrong_basin_is_not_certified():
    """(c) Noise-free data, seed 5 eye-to-hand (tests/baselines): ZS from the identity converges ~180° from
    X with cost > 1 while the truth costs 0. Neither path may certify it."""
    p = synthetic_poses(11, 0.0, 0.0, seed=5, setup="eye-to-hand")
    m = motions_from_poses(p.hand, p.eye, "eye-to-hand")
    est = estimate(m, "zs", parse("zs", start="identity"))
    assert est.objective > 1.0
    fast = fast_certificate(relaxation("zs", m), est.R, est.t)
    assert not fast.is_global and fast.kkt_lambda_min < 0
    sdp = certify(est, m, "zs", fast=False)
    assert not sdp.is_global and sdp.gap > 100 * sdp.tolerance and sdp.lower_bound <= 1e-6


def _hessian_on_so3_r3(cost, R, t, h=1e-4):
    """Gradient and Hessian (central differences) of f(R exp([ω]×), t + δ) at (ω, δ) = 0."""
    def f(v):
        return cost(R @ Rotation.from_rotvec(v[:3]).as_matrix(), t + v[3:])
    e = np.eye(6) * h
    g = np.array([(f(e[i]) - f(-e[i])) / (2 * h) for i in range(6)])
    H = np.array([[(f(e[i] + e[j]) - f(e[i] - e[j]) - f(-e[i] + e[j]) + f(-e[i] - e[j])) / (4 * h * h)
                   for j in range(6)] for i in range(6)])
    return g, 0.5 * (H + H.T)


def test_the_wrong_basin_fit_is_a_strict_local_minimum_by_a_second_order_check():
    """What the certificate cannot show, a second-order check does: at ZS's fit from the identity (seed 5,
    noise-free, eye-to-hand; ~180° off, cost > 1, certified not global above) the gradient of ZS's cost on
    SO(3) × R³ vanishes and its Hessian is positive definite — a strict local minimum. At the certified
    global answer the same check passes too, and at a point 20° away it fails (gradient far from 0)."""
    p = synthetic_poses(11, 0.0, 0.0, seed=5, setup="eye-to-hand")
    m = motions_from_poses(p.hand, p.eye, "eye-to-hand")
    problem = relaxation("zs", m)
    est = estimate(m, "zs", parse("zs", start="identity"))
    g, H = _hessian_on_so3_r3(problem.cost_at, est.R, est.t)
    lam = np.linalg.eigvalsh(H)
    assert np.abs(g).max() < 1e-5 * max(1.0, est.objective)
    assert lam[0] > 1e-3 * lam[-1] > 0
    good = estimate(m, "zs", parse("zs", start="daniilidis"))
    g1, H1 = _hessian_on_so3_r3(problem.cost_at, good.R, good.t)
    assert np.abs(g1).max() < 1e-6 and np.linalg.eigvalsh(H1)[0] > 0
    moved = est.R @ Rotation.from_rotvec([0.35, 0.0, 0.0]).as_matrix()
    g2, _ = _hessian_on_so3_r3(problem.cost_at, moved, est.t)
    assert np.abs(g2).max() > 1e-2


def test_proven_up_to_is_the_translation_where_the_gap_meets_the_tolerance():
    """cost − (base + λ_min·(1 + T²/4)) = τ exactly at T = proven_up_to(...); inf for λ_min ≥ 0; 0 where even
    t = 0 leaves the gap above τ (such a certificate is not global anyway)."""
    base, lam, cost, tau = 1.0, -1e-9, 1.0 + 2e-7, 1e-6
    T = proven_up_to(base, lam, cost, tau)
    assert cost - (base + lam * (1.0 + T * T / 4.0)) == pytest.approx(tau, rel=1e-9)
    assert proven_up_to(base, 0.0, cost, tau) == np.inf == proven_up_to(base, 1e-3, cost, tau)
    assert proven_up_to(base, lam, base + 2 * tau, tau) == 0.0


def test_a_dual_quaternion_certificate_says_which_translations_it_covers():
    """nlp-dq / nlp-screw answers whose certificate matrix has λ_min < 0 (round-off, ~1e-15) are certified
    among every X with |t| up to t_max (finite, and kilometres here), and the verdict says so; λ_min ≥ 0 (and
    every hd certificate) gives t_max = inf and the plain words."""
    seen = set()
    for method in ("nlp-dq", "nlp-screw", "hd"):
        for seed, sigma in ((1, 0.0), (2, 0.01), (3, 0.05), (4, 0.01), (6, 0.05), (7, 0.1)):
            m = _motions(seed, sigma)
            est = estimate(m, method, parse(method))
            cert = fast_certificate(relaxation(method, m), est.R, est.t)
            assert cert.is_global, (method, seed)
            words = judge(est, "nlp", cert).reason
            finite = bool(np.isfinite(cert.t_max))
            seen.add((method == "hd", finite))
            assert finite == (cert.kkt_lambda_min < 0 and method != "hd"), (method, seed, cert.kkt_lambda_min)
            assert ("among every X with |t| <=" in words) == finite, words
            assert (cert.as_dict()["t_max"] is None) == (not finite)
            if finite:
                assert cert.t_max > 1e3 * max(np.linalg.norm(est.t), 1e-3), cert.t_max
    assert (False, True) in seen and (True, True) not in seen  # a dq case with λ_min < 0 was among them
