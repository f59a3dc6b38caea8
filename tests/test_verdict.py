"""One verdict per answer (handeye_bench.verdict): every rule of ``trusted`` on real solves built to come
out each way, and the CLI's exit codes (0 trusted, 3 answered but not trusted, --allow-untrusted)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from handeye_bench.bench.cli import main
from handeye_bench.bench.commands.calibrate import DEMO, EXIT_UNTRUSTED
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.formulations.conic import ConicProblem
from handeye_bench.solvers.base import Settings, Solution
from handeye_bench.solvers.declaration import Backend

import handeye_bench
from handeye_bench import solvers
from tests.conftest import dataset

MOVEIT = ["@datasets/moveit/pose_samples.json", "--setup", "eye-to-hand", "--bootstrap", "0"]


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main(["calibrate", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def errors_of(err: str) -> list[str]:
    """stderr without the data's own near-π warnings."""
    return [ln for ln in err.splitlines() if "rotate by more than pi" not in ln]


def demo(setup: str = "eye-in-hand"):
    return synthetic_poses(DEMO["n_poses"], DEMO["sigma_r"], DEMO["sigma_t"], DEMO["seed"], setup)


def test_zs_from_identity_on_moveit_is_answered_but_not_trusted(capsys):
    """The issue's case: ZS from the identity lands 180° off on MoveIt; the certificate proves the gap and
    the CLI exits 3 with one line saying why (exit 0 and the same line as a warning with --allow-untrusted)."""
    rc, out, err = cli(capsys, *MOVEIT, "--method", "zs", "--start", "identity")
    lines = errors_of(err)
    assert rc == EXIT_UNTRUSTED == 3
    assert len(lines) == 1 and lines[0].startswith("handeye-bench: error: answer not trusted: NOT certified global")
    assert "NOT TRUSTED" in out and "certificate: NOT certified global" in out
    rc, out, err = cli(capsys, *MOVEIT, "--method", "zs", "--start", "identity", "--allow-untrusted", "--json")
    assert rc == 0 and errors_of(err)[0].startswith("handeye-bench: warning: answer not trusted: NOT certified")
    doc = json.loads(out)
    assert doc["trusted"] is False and doc["verdict"]["certificate"] == "not global"
    assert doc["certificate"]["global"] is False and doc["certificate"]["via"] == "sdp"
    # the same method from Daniilidis is certified global, by the fast test alone, and exits 0
    rc, out, err = cli(capsys, *MOVEIT, "--method", "zs", "--start", "daniilidis", "--json")
    doc = json.loads(out)
    assert rc == 0 and doc["trusted"] and doc["certificate"]["global"] and doc["certificate"]["via"] == "kkt"


def test_a_failed_independent_check_is_not_trusted(capsys):
    """SCS at its default accuracy answers the MoveIt L∞ problem "optimal" with a primal residual ~50× the
    check's bound: the check fails, the verdict names the residual, the CLI exits 3."""
    rc, out, err = cli(capsys, *MOVEIT, "--solver", "scs")
    lines = errors_of(err)
    assert rc == EXIT_UNTRUSTED
    assert len(lines) == 1 and "answer not trusted: independent check failed: primal residual" in lines[0]
    hand, eye = handeye_bench.load_poses(dataset("moveit", "pose_samples.json"))
    cal = handeye_bench.calibrate(hand, eye, setup="eye-to-hand", solver="scs", bootstrap=0)
    assert cal.ok and cal.status == "optimal"  # the solver's own word ...
    assert cal.check.state == "failed" and "primal residual" in cal.check.reason and not cal.trusted  # ... is not
    good = handeye_bench.calibrate(hand, eye, setup="eye-to-hand", bootstrap=0)
    assert good.check.state == "passed" and good.trusted


def test_trusted_answer_exits_zero_and_says_so(capsys):
    rc, out, err = cli(capsys, "--demo", "--bootstrap", "0", "--json")
    doc = json.loads(out)
    assert rc == 0 and doc["trusted"] and doc["verdict"]["check"]["state"] == "passed"
    assert doc["verdict"]["reason"] == "independent check passed"


def test_no_certify_turns_the_certificate_off_and_says_so(capsys):
    rc, out, err = cli(capsys, "--demo", "--bootstrap", "0", "--method", "hd", "--no-certify", "--json")
    doc = json.loads(out)
    assert rc == EXIT_UNTRUSTED and "certificate" not in doc and doc["verdict"]["certificate"] == "off"
    assert "certificate switched off (--no-certify)" in doc["verdict"]["reason"]
    assert "--no-certify" in errors_of(err)[0]
    p = demo()
    on = handeye_bench.calibrate(p.hand, p.eye, method="nlp-dq", bootstrap=0)
    off = handeye_bench.calibrate(p.hand, p.eye, method="nlp-dq", bootstrap=0, certify=False)
    assert on.trusted and on.certificate.is_global and on.verdict.certificate == "global"
    assert not off.trusted and off.certificate is None and off.verdict.certificate == "off"
    assert on.X.tolist() == off.X.tolist()  # the certificate verifies; it does not move the answer


def test_closed_forms_are_trusted_and_sdp_methods_by_their_certificate():
    p = demo()
    cal = handeye_bench.calibrate(p.hand, p.eye, method="tsai", bootstrap=0)
    assert cal.trusted and cal.check.state == "n/a" and cal.verdict.certificate == "n/a"
    sdp = handeye_bench.calibrate(p.hand, p.eye, method="sdp-dq", bootstrap=0)
    assert sdp.trusted == sdp.certificate.is_global is True and sdp.verdict.certificate == "global"


# --- a backend that returns no dual (rule 3): real solves by Clarabel with the dual dropped --------------

def _no_dual(name: str, inflate: float):
    """A backend declaration that solves on Clarabel and returns z without y; ``inflate`` > 1 raises the
    epigraph variable δ of the L∞ SOCP (the last entry of z: t ≥ every residual norm) by that factor, which
    keeps z feasible (a larger δ satisfies every cone) at an objective ``inflate``× the optimum — the
    issue's "passes at 1.17× the optimum"."""

    def solve(problem: ConicProblem, settings: Settings) -> Solution:
        t0 = time.perf_counter()
        sol = solvers.solve(problem, "clarabel", settings, check=False)
        z = np.array(sol.z, dtype=float)
        if inflate != 1.0:
            z[-1] *= inflate
        wall = time.perf_counter() - t0
        return Solution(name, sol.status, sol.raw_status, z, float(problem.c @ z) + problem.offset,
                        sol.iterations, None, wall, wall)

    return Backend(name=name, problem_classes=frozenset({"SOCP", "QP"}), version=lambda: "1",
                   solve=solve, certifies_infeasibility=False, description="clarabel without its dual")


@pytest.fixture
def no_dual_backends():
    honest, inflated = _no_dual("nodual-exact", 1.0), _no_dual("nodual-117", 1.17)
    solvers.register(honest)
    solvers.register(inflated)
    yield honest.name, inflated.name
    solvers.unregister(honest.name)
    solvers.unregister(inflated.name)


def test_a_backend_without_duals_needs_an_agreeing_second_backend(no_dual_backends):
    honest, inflated = no_dual_backends
    p = demo()
    # the linf-dq epigraph variable is the last entry of z (checked here, not assumed)
    ref = handeye_bench.calibrate(p.hand, p.eye, bootstrap=0)
    ok = handeye_bench.calibrate(p.hand, p.eye, solver=honest, bootstrap=0)
    assert ok.objective == pytest.approx(ref.objective, rel=1e-9)
    assert ok.check.state == "unverified" and ok.check.confirmed_by == "clarabel" and ok.trusted
    assert "returned no dual" in ok.verdict.reason
    bad = handeye_bench.calibrate(p.hand, p.eye, solver=inflated, bootstrap=0)
    assert bad.objective == pytest.approx(1.17 * ref.objective, rel=1e-6)
    assert bad.estimate.check.success  # primal feasible: the old check passed it ...
    assert bad.check.state == "unverified" and bad.check.confirmed_by is None and not bad.trusted  # ... no more
    assert bad.verdict.reason.startswith("unverified: the backend returned no dual")


# --- per-motion residuals in user units and the uncertainty of X in the CLI and JSON ----------------------

def test_motion_residuals_are_degrees_and_millimetres_of_the_predicted_eye_motion(capsys):
    """Recomputed here from the absolute poses and the printed X: A_k = eye_{k+1} eye_k⁻¹ against
    X B_k X⁻¹ with B_k = hand_{k+1}⁻¹ hand_k and X = (cam2gripper)⁻¹."""
    p = demo()
    rc, out, err = cli(capsys, "--demo", "--bootstrap", "0", "--json")
    doc = json.loads(out)
    X = np.linalg.inv(np.asarray(doc["X"]))
    A = p.eye[1:] @ np.linalg.inv(p.eye[:-1])
    B = np.linalg.inv(p.hand[1:]) @ p.hand[:-1]
    A_hat = X @ B @ np.linalg.inv(X)
    trans_mm = 1e3 * np.linalg.norm(A[:, :3, 3] - A_hat[:, :3, 3], axis=1)
    cos = (np.einsum("nij,nij->n", A[:, :3, :3], A_hat[:, :3, :3]) - 1) / 2
    rot_deg = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    r = doc["motion_residuals"]
    assert len(r["rotation_deg"]) == len(r["translation_mm"]) == doc["n_motions"] == 10
    np.testing.assert_allclose(r["translation_mm"], trans_mm, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(r["rotation_deg"], rot_deg, atol=1e-5)
    assert r["poses"] == [[i, i + 1] for i in range(10)]
    # the demo's noise (0.002 rad, 1 mm on every pose) shows in those units
    assert 0.01 < np.median(r["rotation_deg"]) < 1.0 and 0.1 < np.median(r["translation_mm"]) < 10.0
    rc, out, err = cli(capsys, "--demo", "--bootstrap", "0")
    assert "motion residuals (A_i against X B_i X^-1): rotation median" in out and "mm (motion " in out


def test_uncertainty_in_the_json_and_the_text(capsys):
    rc, out, err = cli(capsys, "--demo", "--bootstrap", "40", "--bootstrap-seed", "7", "--json")
    u = json.loads(out)["uncertainty"]
    assert rc == 0 and u["resamples"] == 40 and u["used"] == 40 and u["seed"] == 7 and u["level"] == 0.95
    assert u["rotation_deg"] > 0 and u["translation_mm"] > 0
    X = np.asarray(json.loads(out)["X"])
    for (lo, hi), t in zip(u["translation_interval_mm"], 1e3 * X[:3, 3], strict=True):
        assert lo < t < hi  # the basic interval of each axis holds the answer (symmetric noise)
    rc, out, err = cli(capsys, "--demo", "--bootstrap", "40", "--bootstrap-seed", "7")
    assert "uncertainty (95%, bootstrap of 40/40 resamples, seed 7): rotation within" in out
    rc, out, err = cli(capsys, "--demo", "--bootstrap", "0", "--json")
    assert "uncertainty" not in json.loads(out)
    with pytest.raises(SystemExit) as exc:  # argparse's one-line error, exit code 2
        main(["calibrate", "--demo", "--bootstrap", "-3"])
    assert exc.value.code == 2 and "--bootstrap: must be a whole number >= 0" in capsys.readouterr().err


@pytest.mark.slow
def test_coverage_study_prints_its_table(capsys):
    from handeye_bench.bench import coverage

    coverage.main(["--datasets", "4", "--resamples", "20"])
    out = capsys.readouterr().out
    assert "| source | group | datasets |" in out and out.count("\n| synthetic | σ = 0.") == 3
