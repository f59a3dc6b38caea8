"""PSD cone, SDP relaxations of the L2 costs and their certificates (issue 11), on the real solvers."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from handeye_bench.baselines import casadi_nlp, formulation_nlp
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import formulation
from handeye_bench.formulations.conic import Cones, ConicProblem
from handeye_bench.formulations.errors import ProblemClassError
from handeye_bench.formulations.geometry import geodesic_deg, invert_transform
from handeye_bench.formulations.motions import motions_from_poses
from handeye_bench.formulations.psd import smat, svec, tri_size, upper_colmajor_order
from handeye_bench.formulations.qcqp import shor
from handeye_bench.solvers.base import Settings
from handeye_bench.solvers.verify import residual_check
from scipy.spatial.transform import Rotation

from handeye_bench import solvers
from handeye_bench.certify import (
    CERTIFIABLE,
    LOCAL_OF,
    certify,
    gap_tolerance,
    judge,
    lower_bound,
    relaxation,
)
from handeye_bench.methods import METHODS, MethodOptions, estimate
from handeye_bench.options import Start

SDP_BACKENDS = ["clarabel", "scs", "cvxopt", "cvxpy-clarabel"]
#: SCS is first order: its default accuracy (1e-4) fails the check, so it is compared at "high"
PROFILE_OF = {"scs": "high"}


def _local(name: str, motions, **extra):
    if name in ("hd", "zs"):
        return (casadi_nlp.run_hd if name == "hd" else casadi_nlp.run_zs)(motions, extra)
    return formulation_nlp.run(formulation(name.removeprefix("nlp-")), motions, extra)


# --- PSD vectorisation ---------------------------------------------------------------------------------


def test_svec_round_trip_and_trace_inner_product():
    rng = np.random.default_rng(1)
    for n in (1, 2, 5, 13):
        A, B = rng.normal(size=(2, n, n))
        S, Z = A + A.T, B + B.T
        assert svec(S).shape == (tri_size(n),)
        np.testing.assert_allclose(smat(svec(S)), S, rtol=1e-15, atol=0)  # ×√2 then ÷√2: 1 ulp
        assert svec(S) @ svec(Z) == pytest.approx(np.trace(S @ Z), rel=1e-12)
    # the canonical order is the lower triangle, column-major, √2 off the diagonal
    S = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 5.0], [3.0, 5.0, 6.0]])
    r2 = np.sqrt(2.0)
    np.testing.assert_allclose(svec(S), [1.0, 2 * r2, 3 * r2, 4.0, 5 * r2, 6.0])
    # Clarabel's order: upper triangle, column-major: S00, S01, S11, S02, S12, S22
    np.testing.assert_allclose(svec(S)[upper_colmajor_order(3)], [1.0, 2 * r2, 4.0, 3 * r2, 5 * r2, 6.0])


def _eig_problem(n: int = 4):
    """min tr(C Z) s.t. tr(Z) = 1, Z ⪰ 0, whose value is λ_min(C)."""
    rng = np.random.default_rng(0)
    C = rng.normal(size=(n, n))
    C = C + C.T
    L = tri_size(n)
    A = sp.vstack([sp.csr_matrix(svec(np.eye(n))[None]), -sp.identity(L)], format="csc")
    b = np.concatenate([[1.0], np.zeros(L)])
    return ConicProblem(svec(C), A, b, Cones(zero=1, psd=(n,))), C


def test_check_rejects_a_slack_or_a_dual_with_one_negative_eigenvalue():
    data, C = _eig_problem()
    sol = solvers.solve(data, "clarabel")
    assert data.problem_class == "SDP" and sol.check.success
    lam, U = np.linalg.eigh(smat(sol.z))
    # one negative eigenvalue in Z = the slack of the PSD rows (tr Z = 1 kept)
    bad = (U * np.array([-0.01, 0.0, 0.0, 1.01])) @ U.T
    c = residual_check(data, svec(bad), sol.y, Settings())
    assert not c.success and c.reason.startswith("primal residual")
    # the distance is the svec of the negative part −0.01 u uᵀ: its Frobenius norm is 0.01
    assert 1e-3 < c.primal_res <= 0.01 * np.sqrt(2) + 1e-12
    # the dual of the PSD rows with one negative eigenvalue: the dual cone check says no
    y = sol.y.copy()
    Y = smat(y[1:])
    w, V = np.linalg.eigh(Y)
    w[0] = -0.01
    y[1:] = svec((V * w) @ V.T)
    c2 = residual_check(data, sol.z, y, Settings())
    assert not c2.success and c2.reason.startswith("dual") and 1e-3 < c2.dual_cone_res <= 0.01 * np.sqrt(2) + 1e-12
    # the same perturbation by +0.01 (still PSD) passes the cone tests
    good = (U * np.array([0.01, 0.0, 0.0, 0.99])) @ U.T
    assert residual_check(data, svec(good), None, Settings()).primal_res < 1e-12


@pytest.mark.parametrize("name", sorted({*SDP_BACKENDS, "cvxpy-sdpa", *(  # every registered SDP backend
    name for name, b in solvers.registry().items() if "SDP" in b.problem_classes)}))
def test_every_sdp_backend_solves_the_eigenvalue_sdp(name):
    if not solvers.is_available(name):
        pytest.skip(f"{name} is not installed (an optional extra: [sdpa], [mosek])")
    data, C = _eig_problem()
    sol = solvers.solve(data, name, Settings(PROFILE_OF.get(name.removeprefix("cvxpy-"), "default")))
    assert sol.status == "optimal" and sol.check.success, sol.check.reason
    assert sol.objective == pytest.approx(np.linalg.eigvalsh(C)[0], abs=1e-6)


def test_a_backend_without_sdp_refuses_clearly_and_the_table_lists_sdp():
    data, _ = _eig_problem()
    with pytest.raises(ProblemClassError, match="'ecos' takes LP/SOCP problems, not SDP"):
        solvers.solve(data, "ecos")
    table = {r.name: r.problem_classes for r in solvers.solver_table()}
    for name in ("clarabel", "scs", "cvxopt", "cvxpy-clarabel"):
        assert "SDP" in table[name]
    assert "SDP" not in table["ecos"] and "SDP" not in table["qoco"]


def test_cvxopt_joins_the_socp_comparison():
    m = synthetic_motions(10, 0.05, 0.005, seed=4).motions
    a = estimate(m, "linf-dq", MethodOptions(solver="cvxopt"))
    b = estimate(m, "linf-dq", MethodOptions(solver="clarabel"))
    assert a.check.success
    assert a.objective == pytest.approx(b.objective, rel=1e-6)
    np.testing.assert_allclose(a.R, b.R, atol=1e-5)


# --- the relaxations -----------------------------------------------------------------------------------


@pytest.mark.parametrize("local", CERTIFIABLE)
def test_qcqp_cost_is_the_local_methods_own_objective(local):
    m = synthetic_motions(10, 0.05, 0.005, seed=2).motions
    est = _local(local, m)
    p = relaxation(local, m)
    assert p.cost_at(est.R, est.t) == pytest.approx(est.objective, rel=1e-8)
    assert p.violation(p.lift(est.R, est.t)) < 1e-12


def _bound_below_costs(seeds, sigmas):
    """Every local method on seeded noisy problems: the bound never exceeds the cost of the truth or of
    the local answer by more than the certificate's tolerance."""
    settings = Settings()
    n = above = 0
    for seed in seeds:
        for sigma in sigmas:
            s = synthetic_motions(10, sigma, 0.1 * sigma, seed=seed)
            for local in CERTIFIABLE:
                p = relaxation(local, s.motions)
                b = lower_bound(p, "clarabel", settings)
                assert b.verified, (local, seed, sigma, b.solution.check.reason)
                truth = p.cost_at(s.R_X, s.t_X)
                est = _local(local, s.motions)
                cost = p.cost_at(est.R, est.t)
                assert b.value <= truth + gap_tolerance(settings, truth), (local, seed, sigma)
                assert b.value <= cost + gap_tolerance(settings, cost), (local, seed, sigma)
                n += 1
                above += truth > b.value + gap_tolerance(settings, truth)
    assert above >= 0.9 * n  # noise makes the truth's cost exceed the optimum: the comparisons are not vacuous
    return n


@pytest.mark.slow
def test_sdp_bound_never_above_a_feasible_cost_fast():
    # 10 seeds × 2 σ × every certifiable method (the nlp-* of every registered formulation, hd, zs)
    assert _bound_below_costs(range(10), (0.01, 0.05)) == 20 * len(CERTIFIABLE)


@pytest.mark.slow
def test_sdp_bound_never_above_a_feasible_cost_100_problems():
    assert _bound_below_costs(range(100, 150), (0.01, 0.05)) == 100 * len(CERTIFIABLE)  # 100 problems each


@pytest.mark.parametrize("name", list(LOCAL_OF))
def test_noise_free_every_sdp_method_is_exact_and_certified(name):
    s = synthetic_motions(10, 0.0, 0.0, seed=7)
    est = estimate(s.motions, name)
    c = est.certificate
    assert est.ok and c.is_global and c.verified and est.check.success
    assert abs(c.lower_bound) <= c.tolerance
    np.testing.assert_allclose(est.R, s.R_X, atol=1e-6)
    np.testing.assert_allclose(est.t, s.t_X, atol=1e-6)
    # the X read from the relaxation itself (before refinement) is already the truth
    R0, t0 = est.relaxation_X
    np.testing.assert_allclose(R0, s.R_X, atol=1e-5)


def test_certificate_says_no_for_a_point_180_degrees_away_and_for_an_unchecked_relaxation():
    s = synthetic_motions(10, 0.01, 0.001, seed=3)
    p = relaxation("zs", s.motions)
    b = lower_bound(p, "clarabel")
    est = _local("zs", s.motions, start="daniilidis")
    good = judge(b, est.R, est.t)
    assert good.is_global and good.gap <= good.tolerance
    flip = Rotation.from_rotvec(np.pi * np.array([0.0, 0.0, 1.0])).as_matrix()
    bad = judge(b, est.R @ flip, est.t)
    assert not bad.is_global and bad.gap > 1e4 * bad.tolerance
    # a relaxation stopped after 3 iterations fails the check: its "bound" certifies nothing
    weak = judge(lower_bound(p, "clarabel", Settings(max_iter=3)), est.R, est.t)
    assert not weak.verified and not weak.is_global


@pytest.mark.parametrize("local", CERTIFIABLE)
def test_same_bound_on_every_sdp_backend(local):
    m = synthetic_motions(10, 0.05, 0.005, seed=11).motions
    p = relaxation(local, m)
    bounds = {}
    for name in SDP_BACKENDS:
        b = lower_bound(p, name, Settings(PROFILE_OF.get(name, "default")))
        assert b.verified, (name, b.solution.check.reason)
        bounds[name] = b.value
    ref = bounds["clarabel"]
    tau = gap_tolerance(Settings(), ref)
    assert all(abs(v - ref) <= tau for v in bounds.values()), bounds
    if solvers.is_available("sdpa"):
        # double-precision SDPA: a valid but looser bound (measured up to 2.2 τ below Clarabel's)
        b = lower_bound(p, "sdpa")
        assert b.verified and ref - 5 * tau <= b.value <= ref + tau


def test_shor_rows_and_cones():
    m = synthetic_motions(10, 0.0, 0.0, seed=1).motions
    data = shor(relaxation("zs", m)).conic
    assert data.cones == Cones(zero=1 + 6 + 5 + 9, psd=(13,)) and data.n == tri_size(13)
    assert data.problem_class == "SDP" and data.m == data.cones.rows


def test_synthetic_zs_from_identity_local_minimum_is_certified_as_such():
    # noise-free seed 6: ZS from R = I, t = 0 converges (status optimal) to a point 177° from the truth
    s = synthetic_motions(10, 0.0, 0.0, seed=6)
    trapped = _local("zs", s.motions)
    assert trapped.status == "optimal" and geodesic_deg(trapped.R, s.R_X) > 170.0
    c = certify(trapped, s.motions, "zs")
    assert not c.is_global and c.gap > 1e5 * c.tolerance and abs(c.lower_bound) <= c.tolerance
    fixed = estimate(s.motions, "sdp-zs")  # the relaxation's X, refined by ZS from there
    assert fixed.certificate.is_global
    np.testing.assert_allclose(fixed.R, s.R_X, atol=1e-6)


# --- the known local minimum on the MoveIt recording ------------------------------------------------------


@pytest.mark.dataset
@pytest.mark.filterwarnings("ignore:.*rotate by more than pi")
def test_moveit_zs_from_identity_is_a_certified_local_minimum(moveit_file):
    from handeye_bench.pose_files import load_poses

    ps = load_poses(moveit_file)
    m = motions_from_poses(ps.hand, ps.eye, "eye-to-hand")
    trapped = estimate(m, "zs")
    good = estimate(m, "zs", MethodOptions(start=Start("daniilidis")))
    assert geodesic_deg(invert_transform(trapped.X)[:3, :3], invert_transform(good.X)[:3, :3]) > 170.0
    c_bad, c_good = certify(trapped, m, "zs"), certify(good, m, "zs")
    assert not c_bad.is_global and c_bad.gap > 1e5 * c_bad.tolerance
    assert c_good.is_global
    assert c_bad.lower_bound == pytest.approx(c_good.lower_bound, abs=c_good.tolerance)


# --- CLI and matrix ----------------------------------------------------------------------------------------


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "handeye_bench.bench.cli", *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.slow
def test_calibrate_certify_json_and_text_and_refusal(capsys):
    from handeye_bench.bench.cli import main

    assert main(["calibrate", "--demo", "--method", "hd", "--certify", "--json", "--bootstrap", "0"]) == 0
    cert = json.loads(capsys.readouterr().out)["certificate"]
    assert {"lower_bound", "cost", "gap", "relative_gap", "global", "solver", "via"} <= set(cert)
    # certified by the multiplier test: no SDP was needed
    assert cert["global"] is True and cert["solver"] == "kkt" and cert["via"] == "kkt"
    assert main(["calibrate", "--demo", "--method", "sdp-zs", "--solver", "cvxopt"]) == 0
    out = capsys.readouterr().out
    assert "certificate: global optimum (certified)" in out and "SDP on cvxopt" in out
    assert main(["calibrate", "--demo", "--method", "linf-dq", "--certify"]) == 2
    assert "certify (--certify) applies to" in capsys.readouterr().err


@pytest.mark.slow
def test_matrix_records_certificates(tmp_path):
    from handeye_bench.bench.store import load_tasks

    cfg = tmp_path / "c.toml"
    cfg.write_text("""
[run]
name = "cert"
seed = 1
[[scenario]]
name = "s"
kind = "synthetic"
sigma = [0.02]
sigma_t_factor = 0.1
trials = 2
[[study]]
name = "start-local"
scenarios = ["s"]
methods = ["zs", "tsai"]
certify = true
[[study]]
name = "sdp"
scenarios = ["s"]
methods = ["sdp-dq"]
solvers = ["clarabel", "ecos"]
""")
    store = tmp_path / "c.sqlite"
    r = _cli("run", str(cfg), "--store", str(store), "--workers", "1", "--no-progress")
    assert r.returncode == 0, r.stderr
    df = load_tasks(store).set_index("method")
    assert set(df.index) == {"zs", "tsai", "sdp-dq"}  # ecos takes no SDP: skipped
    assert (df.loc["zs", "cert_global"] == 1).all() and (df.loc["sdp-dq", "cert_global"] == 1).all()
    assert df.loc["tsai", "cert_global"].isna().all()
    assert (df.loc["zs", "cert_gap"].abs() < 1e-5).all()
    # C6 reads the certificates: the store's cert_global is the start table's certified_global
    from handeye_bench.bench.report.claims import start_failures
    from handeye_bench.bench.report.summary import starts_table

    starts = starts_table(load_tasks(store))
    zs = starts[starts["method"] == "zs"]
    assert len(zs) == 2 and zs["certified_global"].tolist() == [True, True]
    assert (start_failures(zs)["criterion"] == "certificate").all() and not start_failures(zs)["failed"].any()
    # a store without certificates has no such column (C6 then judges by the rotation error)
    plain = load_tasks(store).assign(cert_global=np.nan)
    assert "certified_global" not in starts_table(plain)


def test_study_certify_without_a_certifiable_method_is_refused(tmp_path, capsys):
    from handeye_bench.bench.cli import main

    cfg = tmp_path / "c.toml"
    cfg.write_text('[run]\nname = "x"\n[[scenario]]\nname = "s"\nkind = "synthetic"\nsigma = [0.0]\n'
                   'sigma_t_factor = 0.1\n[[study]]\nname = "a"\nmethods = ["tsai"]\ncertify = true\n')
    assert main(["run", str(cfg), "--store", str(tmp_path / "s.sqlite"), "--dry-run"]) == 2
    assert "certify: no method of this study can be certified" in capsys.readouterr().err


def test_sdp_methods_are_registered_with_problem_class_sdp():
    for name, local in LOCAL_OF.items():
        m = METHODS[name]
        assert m.family == "sdp" and m.problem_class == "SDP" and m.default_solver == "clarabel"
        assert local in METHODS


def test_no_warnings_from_a_relaxation_solve():
    m = synthetic_motions(10, 0.05, 0.005, seed=0).motions
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in SDP_BACKENDS:
            lower_bound(relaxation("nlp-dq", m), name, Settings(PROFILE_OF.get(name, "default")))


@pytest.mark.filterwarnings("ignore:.*rotate by more than pi")
@pytest.mark.slow
def test_api_certify_fills_the_calibration_and_refuses_where_it_does_not_apply():
    from handeye_bench.bench.synthetic import synthetic_poses
    from handeye_bench.formulations.errors import HandEyeError
    from handeye_bench.formulations.result import Certificate

    import handeye_bench

    demo = synthetic_poses(11, 0.002, 0.001, 0, "eye-in-hand")
    plain = handeye_bench.calibrate(demo.hand, demo.eye, method="zs", certify=False)
    assert plain.certificate is None
    cal = handeye_bench.calibrate(demo.hand, demo.eye, method="zs", certify=True)
    assert isinstance(cal.certificate, Certificate) and cal.certificate.is_global
    assert cal.certificate.cost == pytest.approx(cal.objective, rel=1e-8)
    np.testing.assert_array_equal(cal.X, plain.X)  # certifying changes no answer
    sdp = handeye_bench.calibrate(demo.hand, demo.eye, method="sdp-hd", solver="scs", profile="high")
    assert sdp.certificate.is_global and sdp.certificate.solver == "scs" and sdp.solver == "scs"
    with pytest.raises(HandEyeError, match=r"certify \(--certify\) applies to .* not to method 'tsai'"):
        handeye_bench.calibrate(demo.hand, demo.eye, method="tsai", certify=True)
    for bad, match in (({"start": "identity"}, "start .* does not apply to method 'sdp-zs'"),
                       ({"strategy": "active-set"}, "does not apply to method 'sdp-zs'"),
                       ({"select": "batch", "threshold": 0.1}, "does not apply to method 'sdp-zs'")):
        with pytest.raises(HandEyeError, match=match):
            handeye_bench.calibrate(demo.hand, demo.eye, method="sdp-zs", **bad)
    with pytest.raises(HandEyeError, match="'ecos' takes LP/SOCP problems, not SDP"):
        handeye_bench.calibrate(demo.hand, demo.eye, method="sdp-zs", solver="ecos")


@pytest.mark.slow
def test_sdp_methods_run_in_a_test_set(tmp_path):
    from handeye_bench.bench import backend_bench as bb
    from handeye_bench.bench import backend_results as br
    from handeye_bench.bench.store import load_tasks

    path = tmp_path / "sdp.toml"
    path.write_text("""name = "sdp"
version = 1
description = "the dq relaxation on three backends"
seed = 3
time_limit = 10.0
methods = ["sdp-dq"]
[[backends]]
solvers = ["clarabel", "ecos", "cvxopt"]
profiles = ["default"]
[[group]]
name = "g"
n_motions = 10
sigma = [0.0, 0.02]
""")
    store = tmp_path / "testset-sdp.sqlite"
    s = bb.run_test_set(str(path), store, workers=1, progress=False)
    assert s.n_tasks == 2 * 2 and s.n_done == s.n_tasks  # ecos takes no SDP: not run
    tasks = load_tasks(store)
    df = br.rows(tasks)
    assert set(df["cls"]) == {"SDP"} and set(df["solver"]) == {"clarabel", "cvxopt"}
    assert df["success"].all() and (tasks["cert_global"] == 1).all()
