"""CBF export (bench/cbf.py, bench/cbf_export.py): the files round-trip, and a read-back file solves to the
original optimum on Clarabel and a second backend."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.sparse as sp
from handeye_bench.bench import cbf
from handeye_bench.bench.cbf_export import conic_instance, export
from handeye_bench.bench.cli import main
from handeye_bench.bench.testsets import load, problem_class
from handeye_bench.bench.testsets.data import motions_of
from handeye_bench.formulations.conic import Cones, ConicProblem
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.solvers.base import Settings

from handeye_bench import solvers

SECOND = {"SOCP": "ecos", "QP": "ecos", "SDP": "scs"}  # a QP file reads back as its SOCP form
TOL = Settings("default").check_tolerance


def _same_optimum(original, path, cls: str) -> None:
    back = cbf.read(path)
    for name in ("clarabel", SECOND[cls]):
        # the original on the same backend where it takes the class (ECOS takes no QP: Clarabel's QP optimum)
        takes = cls in solvers.backend(name).problem_classes
        a = solvers.solve(original, name if takes else "clarabel", Settings("default"))
        b = solvers.solve(back, name, Settings("default"))
        assert a.ok and b.ok, (path.name, name, a.status, b.status)
        assert abs(a.objective - b.objective) <= TOL.abs + TOL.rel * abs(a.objective), (path.name, name)


def _first_problem(name: str, method: str):
    ts = load(name)
    p = ts.problems[len(ts.problems) // 2]
    return conic_instance(method, motions_of(p.spec, p.path)[0])


@pytest.mark.parametrize("method", ["linf-dq", "linf-kron", "sdp-kron"])
def test_socp_and_sdp_files_read_back_to_the_same_problem_exactly(tmp_path, method) -> None:
    p = _first_problem("small", method)
    cbf.write(p, tmp_path / "x.cbf")
    q = cbf.read(tmp_path / "x.cbf")
    assert q.cones == p.cones and q.offset == p.offset
    assert np.array_equal(q.c, p.c) and np.array_equal(q.b, p.b)
    sqrt2_rows = q.A - p.A  # PSD off-diagonal rows pass through ×(1/√2) and back: equal to the last bits
    assert abs(sqrt2_rows).max() <= 1e-15 * abs(p.A).max()


def test_a_qp_is_written_in_conic_form_with_the_same_optimum(tmp_path) -> None:
    p = _first_problem("small", "l2-dq")
    assert p.problem_class == "QP"
    text, size = cbf.to_text(p)
    assert "QR " in text and size.variables == p.n + 1
    cbf.write(p, tmp_path / "q.cbf")
    back = cbf.read(tmp_path / "q.cbf")
    assert back.problem_class == "SOCP"
    f_qp = solvers.solve(p, "clarabel", Settings("high")).objective
    for name in ("clarabel", "ecos"):
        f = solvers.solve(back, name, Settings("high")).objective
        assert abs(f - f_qp) <= TOL.abs + TOL.rel * abs(f_qp)


def _least_squares_qp(scale: float, residual: float):
    """min ‖C x − d‖² (as l2_qp builds it: P = 2CᵀC, c = −2Cᵀd, offset = ‖d‖²) with ‖d‖ ≈ ``scale`` and an
    optimum of ``residual``²: the objective's terms are ~scale² and cancel to residual²."""
    rng = np.random.default_rng(7)
    C = rng.standard_normal((30, 6))
    x = rng.standard_normal(6)
    x *= scale / np.linalg.norm(C @ x)
    Q, _ = np.linalg.qr(C, mode="complete")
    d = C @ x + residual * Q[:, -1]  # a residual orthogonal to C's range: the optimum is residual² at x
    P = sp.csc_matrix(2.0 * C.T @ C)
    return ConicProblem(-2.0 * C.T @ d, sp.csc_matrix((0, 6)), np.zeros(0), Cones(), P=P,
                        offset=float(d @ d)), residual ** 2


def test_a_qp_whose_terms_cancel_reads_back_to_its_optimum(tmp_path) -> None:
    """The QP's square is completed in the file (bench/cbf.py): terms of 1e4 cancelling to an optimum of 1e-4
    leave the solver only t ≈ 0 and the constant, summed by the writer. With (t, 1, F z) ∈ QR and the
    offset apart (the writer before this fix), the read-back file missed the optimum by 1.4e-4 on Clarabel
    (status inaccurate) and 1.3e-5 on ECOS, the stopping rules being relative to terms of 1e4; here both
    backends meet the default tolerance."""
    p, opt = _least_squares_qp(100.0, 1e-2)
    q = cbf.qp_objective(p.P, p.c, p.offset)
    assert abs(q.k - opt) <= 64 * np.finfo(float).eps * p.offset and not q.r.any()  # a few ulp of the offset
    # the identity of the module docstring at any z, also away from the optimum
    z = np.random.default_rng(1).standard_normal(6)
    f = 0.5 * z @ (p.P @ z) + p.c @ z + p.offset
    assert 0.5 * np.sum((q.F @ z + q.g) ** 2) + q.r @ z + q.k == pytest.approx(f, rel=1e-12)
    cbf.write(p, tmp_path / "ls.cbf")
    back = cbf.read(tmp_path / "ls.cbf")
    for name in ("clarabel", "ecos"):
        sol = solvers.solve(back, name, Settings("default"))
        assert sol.ok and abs(sol.objective - opt) <= TOL.abs + TOL.rel * opt, (name, sol.objective, opt)


def test_a_qp_with_a_linear_term_outside_ps_range_keeps_it(tmp_path) -> None:
    # min x0² + x1 s.t. x1 >= 2 (P = diag(2, 0)): the linear term on x1 is outside P's range; optimum 2
    P = sp.csc_matrix(np.diag([2.0, 0.0]))
    A = sp.csc_matrix(np.array([[0.0, -1.0]]))
    p = ConicProblem(np.array([0.0, 1.0]), A, np.array([-2.0]), Cones(nonneg=1), P=P)
    q = cbf.qp_objective(p.P, p.c, p.offset)
    assert np.array_equal(q.r, [0.0, 1.0]) and q.k == 0.0
    cbf.write(p, tmp_path / "r.cbf")
    sol = solvers.solve(cbf.read(tmp_path / "r.cbf"), "clarabel", Settings("default"))
    assert sol.ok and abs(sol.objective - 2.0) < 1e-7


def test_the_reader_names_the_line_of_bad_input(tmp_path) -> None:
    f = tmp_path / "bad.cbf"
    f.write_text("VER\n3\nOBJSENSE\nMIN\nVAR\n2 1\nF 2\nCON\n1 1\nL+ 1\nACOORD\n1\n0 x 1.0\n")
    with pytest.raises(HandEyeError, match=r"bad.cbf:13: expected 2 index\(es\) and a value"):
        cbf.read(f)
    f.write_text("VER\n3\nOBJSENSE\nMIN\nVAR\n2 1\nF 3\n")
    with pytest.raises(HandEyeError, match="cone sizes add up to 3, not 2"):
        cbf.read(f)
    f.write_text("VER\n3\nOBJSENSE\nMIN\nVAR\n1 1\nF 1\nPOWCONES\n")
    with pytest.raises(HandEyeError, match="keyword 'POWCONES' is not read here"):
        cbf.read(f)


def test_a_max_problem_reads_as_the_min_of_its_negation(tmp_path) -> None:
    # max x0 s.t. 1 - x0 >= 0: optimum 1
    f = tmp_path / "m.cbf"
    f.write_text("VER\n3\nOBJSENSE\nMAX\nVAR\n1 1\nF 1\nCON\n1 1\nL+ 1\nOBJACOORD\n1\n0 1.0\n"
                 "ACOORD\n1\n0 0 -1.0\nBCOORD\n1\n0 1.0\n")
    sol = solvers.solve(cbf.read(f), "clarabel")
    assert sol.ok and abs(sol.objective + 1.0) < 1e-8


@pytest.mark.slow
def test_export_cbf_command_writes_files_and_a_manifest(tmp_path, capsys) -> None:
    assert main(["export-cbf", "--test-set", "near-degenerate", "--out", str(tmp_path), "--no-progress"]) == 0
    doc = json.loads((tmp_path / "near-degenerate" / "manifest.json").read_text())
    ts = load("near-degenerate")
    assert doc["instances"] == sum(len(p.methods or ts.methods) for p in ts.problems) == len(doc["entries"])
    e = doc["entries"][0]
    assert set(e) >= {"file", "problem", "problem_class", "variables", "rows", "nnz", "known_optimum", "source"}
    assert all((tmp_path / "near-degenerate" / x["file"]).is_file() for x in doc["entries"])
    assert all(x["known_optimum"] is not None for x in doc["entries"] if x["problem_class"] != "SDP")
    assert (tmp_path / "near-degenerate" / "manifest.csv").read_text().count("\n") == doc["instances"] + 1
    assert "CBF files" in capsys.readouterr().out
    assert main(["export-cbf", "--test-set", "nope", "--out", str(tmp_path)]) == 2


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("name", ["small", "real"])
def test_every_instance_of_small_and_real_round_trips_to_its_optimum(tmp_path, name) -> None:
    """Every instance: the read-back file solves to the original's optimum within the default profile's
    tolerance on Clarabel and a second backend (ECOS for the SOCPs and the QPs' conic form, SCS for SDPs)."""
    entries = export(name, tmp_path)
    ts = load(name)
    assert len(entries) == sum(len([m for m in (p.methods or ts.methods) if problem_class(m) != "other"])
                               for p in ts.problems)
    by_pid = {p.pid: p for p in ts.problems}
    for e in entries:
        p = by_pid[e.problem]
        original = conic_instance(e.method, motions_of(p.spec, p.path)[0])
        _same_optimum(original, tmp_path / name / e.file, e.problem_class)
