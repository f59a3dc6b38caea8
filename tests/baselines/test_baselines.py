"""Baselines (closed forms, hd/zs, nlp-*, opencv-*): exact on noise-free data in both setups, the real
MoveIt recording, the Ipopt cache and timing fields, start options and status mapping."""

from __future__ import annotations

import numpy as np
import pytest
from handeye_bench.baselines import casadi_nlp, closed_forms, formulation_nlp, registry
from handeye_bench.bench.synthetic import synthetic_motions, synthetic_poses
from handeye_bench.formulations import REGISTRY, formulation, motions_from_poses
from handeye_bench.formulations.geometry import geodesic_deg, invert_transform
from scipy.spatial.transform import Rotation

from handeye_bench.methods import METHODS, estimate, parse

BASELINES = sorted(registry())
CLOSED = list(closed_forms.ALGORITHMS)
L2_BASELINES = [n for n, b in registry().items() if b.family in ("closed-form", "nonlinear", "nlp")]


def _user_error(est, X_user: np.ndarray) -> float:
    """max(‖ΔR‖_F, ‖Δt‖) between the estimate's X⁻¹ (user-facing) and the true user-facing X."""
    X = invert_transform(X_user)
    return max(float(np.linalg.norm(est.R - X[:3, :3])), float(np.linalg.norm(est.t - X[:3, 3])))


def test_registry_lists_every_baseline_with_family_and_solver():
    reg = registry()
    expected = (set(CLOSED) | {"hd", "zs", "zs-lm", "ransac-park"} | {f"nlp-{f.name}" for f in REGISTRY}
                | {f"opencv-{n}" for n in CLOSED})
    assert set(reg) == expected
    fam = {n: (b.family, b.solver) for n, b in reg.items()}
    assert fam["tsai"] == ("closed-form", "closed-form")
    assert fam["hd"] == ("nonlinear", "ipopt") and fam["zs"] == ("nonlinear", "ipopt")
    assert fam["zs-lm"] == ("nonlinear", "scipy-lm")
    assert fam["nlp-dq"] == ("nlp", "ipopt") and reg["nlp-dq"].formulation == "dq"
    assert fam["opencv-park"] == ("opencv", "opencv") and fam["ransac-park"] == ("closed-form", "closed-form")
    assert all(m in METHODS for m in reg)


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
@pytest.mark.parametrize("name", [n for n in BASELINES if n not in ("zs", "zs-lm")])  # ZS: next tests
def test_noise_free_recovery_both_setups(name, setup):
    p = synthetic_poses(11, 0.0, 0.0, seed=5, setup=setup)
    m = motions_from_poses(p.hand, p.eye, setup)
    est = estimate(m, name)
    assert est.ok and est.status == "optimal", est.message
    assert _user_error(est, p.X_true) <= 1e-6


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_zs_noise_free_recovery_from_a_good_start(setup):
    # From the identity (the paper's start) ZS can stop in a local minimum (next test); seeds 0 and 3
    # have the identity in the right basin for both setups; Daniilidis' start always is.
    for seed in (0, 3):
        p = synthetic_poses(11, 0.0, 0.0, seed=seed, setup=setup)
        m = motions_from_poses(p.hand, p.eye, setup)
        assert _user_error(estimate(m, "zs"), p.X_true) <= 1e-6
    p = synthetic_poses(11, 0.0, 0.0, seed=5, setup=setup)
    m = motions_from_poses(p.hand, p.eye, setup)
    est = estimate(m, "zs", parse("zs", start="daniilidis"))
    assert est.start == "daniilidis" and _user_error(est, p.X_true) <= 1e-6


def test_zs_from_identity_can_end_in_a_genuine_local_minimum():
    # Noise-free data, seed 5 eye-to-hand: Ipopt converges (status optimal, zero gradient) to a point about
    # 180 degrees from X with a strictly positive cost, while the truth has cost 0: a local minimum.
    p = synthetic_poses(11, 0.0, 0.0, seed=5, setup="eye-to-hand")
    m = motions_from_poses(p.hand, p.eye, "eye-to-hand")
    est = estimate(m, "zs")
    X = invert_transform(p.X_true)
    assert est.status == "optimal" and est.objective > 1.0
    assert geodesic_deg(est.R, X[:3, :3]) > 170.0
    good = estimate(m, "zs", parse("zs", start="daniilidis"))
    assert good.objective < 1e-12


def test_hd_zs_cache_and_separate_timings():
    casadi_nlp.clear_cache()
    s = synthetic_motions(9, 0.01, 0.001, seed=2)
    for name in ("hd", "zs"):
        first = estimate(s.motions, name)
        second = estimate(synthetic_motions(9, 0.01, 0.001, seed=3).motions, name)
        assert first.cache_hit is False and first.build_s > 0
        assert second.cache_hit is True and second.build_s == 0.0
        assert 0 < second.solve_s < second.total_s and second.iterations is not None
        assert first.solver == "ipopt" and first.status == "optimal"
    other = estimate(synthetic_motions(7, 0.01, 0.001, seed=2).motions, "hd")
    assert other.cache_hit is False  # another N is another problem shape


def test_ipopt_limits_and_status_mapping():
    s = synthetic_motions(10, 0.05, 0.005, seed=4)
    est = estimate(s.motions, "zs", parse("zs", max_iter=1))
    assert est.status == "max_iter" and est.raw_status == "Maximum_Iterations_Exceeded"
    assert casadi_nlp.ipopt_status("Solve_Succeeded") == "optimal"
    assert casadi_nlp.ipopt_status("Solved_To_Acceptable_Level") == "inaccurate"
    assert casadi_nlp.ipopt_status("Maximum_WallTime_Exceeded") == "time_limit"
    assert casadi_nlp.ipopt_status("Maximum_CpuTime_Exceeded") == "time_limit"
    assert casadi_nlp.ipopt_status("Invalid_Number_Detected") == "error"


def test_hd_start_options_and_random_seed_reproducible():
    s = synthetic_motions(10, 0.02, 0.002, seed=6)
    d = estimate(s.motions, "hd")
    assert d.start == "daniilidis"
    r1 = estimate(s.motions, "hd", parse("hd", start="random", seed=11))
    r2 = estimate(s.motions, "hd", parse("hd", start="random", seed=11))
    assert np.array_equal(r1.R, r2.R) and r1.start == "random"
    i = estimate(s.motions, "hd", parse("hd", start="identity"))
    assert i.ok
    # the objective at Daniilidis' start is a local optimum: no start found a lower cost
    assert d.objective <= min(r1.objective, i.objective) + 1e-9


def test_hd_matches_its_own_cost_definition():
    s = synthetic_motions(10, 0.02, 0.002, seed=8)
    est = estimate(s.motions, "hd")
    rot, tr = casadi_nlp.hd_cost_terms(s.motions, est.R, est.t)
    assert est.objective == pytest.approx(np.sum(rot**2) + np.sum(tr**2), rel=1e-8)
    assert est.constraint_violation < 1e-8


@pytest.mark.parametrize("name", [f"nlp-{f.name}" for f in REGISTRY])
def test_nlp_uses_the_formulation_blocks_and_manifold(name):
    s = synthetic_motions(10, 0.02, 0.002, seed=1)
    est = estimate(s.motions, name)
    decl = formulation(name.removeprefix("nlp-"))
    blocks = decl.build(s.motions)
    x = np.asarray(decl.encode(est.R, est.t))
    # the reported objective is the blocks' L2 cost at the (manifold) answer
    assert est.objective == pytest.approx(float(np.sum(blocks.residuals(x) ** 2)), rel=1e-5)
    # and no worse than the conic L2 QP answer (which satisfies only the linear rows) pushed to the manifold
    start = formulation_nlp.project(blocks, decl, formulation_nlp.l2_start(blocks))
    assert est.objective <= float(np.sum(blocks.residuals(start) ** 2)) + 1e-12
    assert est.start == "l2" and est.solver == "ipopt" and est.constraint_violation < 1e-8


def test_closed_form_orientation_camera_also_exact_and_andreff_refit_option():
    s = synthetic_motions(10, 0.0, 0.0, seed=7)
    for name in CLOSED:
        est = estimate(s.motions, name, parse(name, orientation="camera"))
        assert np.linalg.norm(est.R - s.R_X) < 1e-9 and np.linalg.norm(est.t - s.t_X) < 1e-9
    noisy = synthetic_motions(10, 0.05, 0.005, seed=7).motions
    a = estimate(noisy, "andreff")
    b = estimate(noisy, "andreff", parse("andreff", refit_t=False))
    assert np.allclose(a.R, b.R) and not np.allclose(a.t, b.t)


def test_closed_forms_are_vectorised_and_fast():
    m = synthetic_motions(2000, 0.01, 0.001, seed=0).motions
    for name in CLOSED:
        assert estimate(m, name).solve_s < 0.5


def _moveit_reference() -> tuple[np.ndarray, np.ndarray]:
    R = Rotation.from_euler("XYZ", [0.230, -2.540, 1.950]).as_matrix()  # Eigen eulerAngles(0, 1, 2)
    return R, np.array([0.659, -0.249, 0.830])


def _moveit_errors(moveit_file, name: str, extra: dict | None = None) -> tuple[float, float]:
    """(relative translation error, rotation error in degrees) of the camera pose in the base."""
    from handeye_bench.pose_files import load_poses

    ps = load_poses(moveit_file)
    m = motions_from_poses(ps.hand, ps.eye, "eye-to-hand")
    X = invert_transform(estimate(m, name, parse(name, **(extra or {}))).X)
    R_ref, t_ref = _moveit_reference()
    dt = np.linalg.norm(X[:3, 3] - t_ref) / np.linalg.norm(t_ref)
    return float(dt), float(geodesic_deg(X[:3, :3], R_ref))


@pytest.mark.dataset
@pytest.mark.filterwarnings("ignore:.*rotate by more than pi")
@pytest.mark.parametrize("name", [n for n in L2_BASELINES if n not in ("zs", "zs-lm")]
                         + ["zs-from-daniilidis", "zs-lm-from-daniilidis"])
def test_moveit_every_l2_baseline_within_one_percent_and_one_degree(name, moveit_file):
    extra = {"start": "daniilidis"} if name.endswith("-from-daniilidis") else None
    dt, dr = _moveit_errors(moveit_file, name.removesuffix("-from-daniilidis"), extra)
    assert dt <= 0.01 and dr <= 1.0


@pytest.mark.dataset
@pytest.mark.filterwarnings("ignore:.*rotate by more than pi")
def test_moveit_zs_from_identity_is_trapped_in_a_local_minimum(moveit_file):
    # The paper's start for ZS (R = I, t = 0) converges, with status optimal, to a point 180 degrees away:
    # the honest outcome of "ZS lacks a good initial value" on this recording.
    dt, dr = _moveit_errors(moveit_file, "zs")
    assert dr > 170.0 and dt > 0.5
