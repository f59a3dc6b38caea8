"""Every available backend on the same cone data, with the real solvers (no mocks).

Tests are parametrised over ``solvers.available_solvers`` and the problem classes each backend declares,
so registering a backend is enough for it to be tested. Instances: ``synthetic_motions`` with
σ_r = 0.01 rad, σ_t = 0.001 m (noisy) or no noise, N = 10 motions, seeds 0..2.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import Cones, ConicProblem, HandEyeProblem, formulation, l2_qp, linf_socp
from handeye_bench.formulations.errors import HandEyeError, ProblemClassError
from handeye_bench.formulations.status import FAILED_STATUSES
from handeye_bench.solvers import names_for
from handeye_bench.solvers.base import Settings

from handeye_bench import solvers

FORMS = ("kron", "dq", "screw")
SEEDS = (0, 1, 2)
NOISE = {"sigma_r": 0.01, "sigma_t": 0.001}
AVAILABLE = solvers.available_solvers


def takes(cls: str) -> list[str]:
    return [n for n in AVAILABLE if cls in solvers.backend(n).problem_classes]


SOCP, QP, LP = takes("SOCP"), takes("QP"), takes("LP")
#: Backends that take only LP (e.g. cvxpy-scipy): exercised on the LP instance below.
LP_ONLY = [n for n in LP if n not in SOCP and n not in QP]


@cache
def motions(seed: int, noisy: bool = True):
    return synthetic_motions(10, seed=seed, **(NOISE if noisy else {}))


@cache
def socp(form: str, seed: int, noisy: bool = True) -> HandEyeProblem:
    return linf_socp(formulation(form).build(motions(seed, noisy).motions))


@cache
def qp(form: str, seed: int, noisy: bool = True) -> HandEyeProblem:
    return l2_qp(formulation(form).build(motions(seed, noisy).motions))


@cache
def lp(form: str, seed: int) -> HandEyeProblem:
    """Element-wise L∞ (an LP): min δ s.t. −δ ≤ (C_i x − d_i)_j ≤ δ, plus the formulation's linear rows."""
    blocks = formulation(form).build(motions(seed).motions)
    N, r, n = blocks.C.shape
    C = blocks.C.reshape(N * r, n)
    d = blocks.d.reshape(-1)
    one = np.ones((N * r, 1))
    top = np.hstack([blocks.eq.D, np.zeros((blocks.eq.k, 1))])
    ineq = np.hstack([-blocks.ineq.D, np.zeros((blocks.ineq.k, 1))])
    A = np.vstack([top, ineq, np.hstack([C, -one]), np.hstack([-C, -one])])
    b = np.concatenate([blocks.eq.f, -blocks.ineq.f, d, -d])
    c = np.zeros(n + 1)
    c[-1] = 1.0
    import scipy.sparse as sp

    conic = ConicProblem(c, sp.csc_matrix(A), b, Cones(blocks.eq.k, blocks.ineq.k + 2 * N * r))
    return HandEyeProblem(conic, n, blocks.recover, blocks.residuals, label=f"lp-{form}")


#: Per-backend options for the tightest accuracy each one reaches here (a backend not listed runs at
#: ``high``). Used for the reference and for the "tight" agreement test.
TIGHT: dict[str, dict[str, object]] = {
    "clarabel": {"tol_feas": 1e-11, "tol_gap_abs": 1e-11, "tol_gap_rel": 0.0, "tol_ktratio": 1e-11},
    "ecos": {"feastol": 1e-12, "abstol": 1e-12, "reltol": 1e-14, "max_iters": 300},
    "sedumi": {"eps": 1e-12},
    "scs": {"eps_abs": 1e-12},
    "qoco": {"abstol": 1e-12, "reltol": 0.0, "max_iters": 300},
    "moreau": {"tol_feas": 1e-11, "tol_gap_abs": 1e-11, "tol_gap_rel": 1e-16, "tol_ktratio": 1e-11},
}


#: Translation agreement of the "tight" test per backend where its tightest options cannot reach 1e-5
#: (measured): CVXOPT's conelp ends in "ValueError: math domain error" below abstol = feastol = 1e-9 on 6
#: of these 9 instances at 1e-11, so its tightest is ``high``, which leaves t 2.9e-5 from the reference
#: (dq, seed 0; SeDuMi, comparable, is within 1e-5 only with eps = 1e-12).
TIGHT_T_REL = {"cvxopt": 5e-5}


def tight_options(name: str) -> dict[str, object]:
    inner = name[len("cvxpy-"):] if name.startswith("cvxpy-") else name
    return TIGHT.get(inner.replace("_bb", ""), {})


@cache
def reference(form: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Clarabel at its tightest (gap ≈ 1e-13): the point every backend is compared with."""
    data = socp(form, seed)
    sol = solvers.solve(data.conic, "clarabel", Settings("high", options=tight_options("clarabel")))
    assert sol.ok and sol.verified, sol.check
    return data.recover(sol.z)


def t_rel(t: np.ndarray, t_ref: np.ndarray) -> float:
    return float(np.linalg.norm(t - t_ref) / np.linalg.norm(t_ref))


# ---------------------------------------------------------------------------------------------------- SOCP


#: Translation agreement at ``high`` (measured, not the 1e-5 asked for): the L∞ optimum is not sharp in t
#: (the objective grows quadratically away from it), so a duality gap g leaves t uncertain by ~√g. At the
#: ``high`` profile (gaps 1e-11 … 1e-10) SeDuMi lands up to 3.0e-5 (relative) from the tight reference on
#: these instances (dq, seed 0), ECOS up to 2.3e-5, Clarabel up to 1.4e-5 (kron, seed 1), SCS up to
#: 1.4e-6; rotation agrees to ≤ 2.4e-6 everywhere. With each solver's tightest settings all agree to ≤ 1.3e-6
#: (``test_socp_tight_agrees``).
HIGH_T_REL = 5e-5


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", SOCP)
def test_socp_high_agrees_and_verifies(name: str, form: str) -> None:
    """At ``high`` every SOCP backend passes the check and matches the reference: ‖ΔR‖_F ≤ 1e-5,
    ‖Δt‖/‖t‖ ≤ HIGH_T_REL (see above for why not 1e-5)."""
    for seed in SEEDS:
        data = socp(form, seed)
        sol = solvers.solve(data.conic, name, Settings("high"))
        assert sol.status == "optimal", (seed, sol.status, sol.raw_status, sol.message)
        assert sol.verified, (seed, sol.check)
        R, t = data.recover(sol.z)
        R_ref, t_ref = reference(form, seed)
        assert np.linalg.norm(R - R_ref) <= 1e-5, seed
        assert t_rel(t, t_ref) <= HIGH_T_REL, seed
        assert math.isclose(sol.objective, sol.check.primal_objective, rel_tol=1e-6, abs_tol=1e-9)


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", SOCP)
def test_socp_tight_agrees(name: str, form: str) -> None:
    """With each backend's tightest options the answers agree to 1e-5 in R (Frobenius) and t (relative)."""
    for seed in SEEDS:
        data = socp(form, seed)
        sol = solvers.solve(data.conic, name, Settings("high", options=tight_options(name)))
        assert sol.ok, (seed, sol.status, sol.raw_status)
        R, t = data.recover(sol.z)
        R_ref, t_ref = reference(form, seed)
        assert np.linalg.norm(R - R_ref) <= 1e-5, seed
        limit = TIGHT_T_REL.get(name.removeprefix("cvxpy-"), 1e-5)
        assert t_rel(t, t_ref) <= limit, (seed, t_rel(t, t_ref))


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", SOCP)
def test_socp_low_within_low_tolerance(name: str, form: str) -> None:
    """At ``low`` the answers move, but the independent residuals stay within 10 × 1e-3."""
    for seed in SEEDS:
        data = socp(form, seed)
        sol = solvers.solve(data.conic, name, Settings("low"))
        assert sol.ok, (seed, sol.status, sol.raw_status)
        assert sol.verified, (seed, sol.check)
        assert sol.check.tolerance.abs == 1e-3
        R, _ = data.recover(sol.z)
        assert np.linalg.norm(R - reference(form, seed)[0]) < 1e-1  # same basin, looser answer


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", SOCP)
def test_socp_noise_free_recovers_x(name: str, form: str) -> None:
    for seed in SEEDS[:2]:
        data = socp(form, seed, noisy=False)
        sol = solvers.solve(data.conic, name, Settings("high"))
        assert sol.ok, (seed, sol.status, sol.raw_status)
        R, t = data.recover(sol.z)
        truth = motions(seed, noisy=False)
        assert np.linalg.norm(R - truth.R_X) <= 1e-6
        assert np.linalg.norm(t - truth.t_X) <= 1e-6


# ------------------------------------------------------------------------------------------------------ QP


def kkt_solution(problem: HandEyeProblem) -> np.ndarray:
    """Closed-form L2 answer: the KKT system [[P, Aᵀ], [A, 0]] [z; ν] = [−c; b] of the equality-only QP."""
    data = problem.conic
    assert data.cones.nonneg == 0 and not data.cones.soc
    A = data.A.toarray()
    k, n = A.shape
    K = np.block([[data.P.toarray(), A.T], [A, np.zeros((k, k))]])
    return np.linalg.solve(K, np.concatenate([-data.c, data.b]))[:n]


#: Measured shortfalls at ``high`` that are not faked away: the answer agrees, the residual bound fails.
HIGH_CHECK_SHORTFALL = {
    # CVXPY lifts ½‖Fz‖² to w = Fz with P = I; SCS then stalls at its 1e5-iteration cap with z within
    # 1e-9 of Clarabel but ‖Pz + c‖∞ ≈ 3e-8 > 1e-8 (measured on l2-kron, seed 0).
    "cvxpy-scs": "SCS on CVXPY's lifted QP stops at max_iters with dual residual ~3e-8 > 1e-8",
    # Moreau 0.4.1 through CVXPY: its `auto` algorithm (CVXPY gives no way to choose IPM) solves the lifted
    # QP in 1 iteration with z within 1e-6 of the KKT point but dual residual ~9e-7 > 1e-8 (measured on
    # l2-kron, seed 0); the native moreau backend (IPM) passes.
    "cvxpy-moreau": "Moreau's auto algorithm on CVXPY's lifted QP leaves dual residual ~9e-7 > 1e-8",
}


#: Agreement with the KKT point at ``high`` where a route cannot reach 1e-6 (measured): cvxpy-moreau's t is
#: 1.2e-6 (relative) from it on l2-kron, seed 0 (the shortfall above); every other backend is held to 1e-6.
QP_AGREEMENT = {"cvxpy-moreau": 1e-5}


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", QP)
def test_qp_agrees_with_kkt(name: str, form: str) -> None:
    """L2 (QP) answers of every QP backend equal the closed-form KKT solution (and so each other)."""
    for seed in SEEDS[:2]:
        data = qp(form, seed)
        z_star = kkt_solution(data)
        sol = solvers.solve(data.conic, name, Settings("high"))
        assert sol.z is not None, (seed, sol.status, sol.message)
        tol = QP_AGREEMENT.get(name, 1e-6)
        assert np.max(np.abs(sol.z - z_star)) <= tol * max(1.0, np.max(np.abs(z_star))), seed
        R, t = data.recover(sol.z)
        R_ref, t_ref = data.recover(z_star)
        assert np.linalg.norm(R - R_ref) <= tol and t_rel(t, t_ref) <= tol, seed
        if name in HIGH_CHECK_SHORTFALL and not sol.verified:
            continue  # documented above; agreement still asserted
        assert sol.status == "optimal", (seed, sol.status, sol.raw_status)
        assert sol.verified, (seed, sol.check)


#: Backends whose solver itself gives up at ``high`` on the noise-free (rank-deficient) QPs; they must
#: still return a failure record, and must recover X at ``default``.
HIGH_SOLVE_SHORTFALL = {
    # HiGHS 1.16's QP solver: "claims optimality, but with ... primal infeasibilities" ~6e-8 > 1e-9 →
    # "Solve error" on l2-dq / l2-screw (measured, seed 0).
    "cvxpy-highs": "HiGHS QP reports a solve error at primal feasibility 1e-9",
}


@pytest.mark.parametrize("name", QP)
def test_qp_noise_free_recovers_x(name: str) -> None:
    for form in FORMS:
        data = qp(form, 0, noisy=False)
        sol = solvers.solve(data.conic, name, Settings("high"))
        if name in HIGH_SOLVE_SHORTFALL and sol.z is None:
            assert sol.status == "error" and sol.message, (form, sol.status)
            sol = solvers.solve(data.conic, name, Settings("default"))
        if sol.status == "max_iter":  # the iteration cap (e.g. cvxpy-qoco 0.3.2 on dq at high): reported as such
            assert not sol.ok and not sol.verified, (form, sol.status)
            continue
        assert sol.z is not None, (form, sol.status)
        R, t = data.recover(sol.z)
        truth = motions(0, noisy=False)
        assert np.linalg.norm(R - truth.R_X) <= 1e-6, form
        assert np.linalg.norm(t - truth.t_X) <= 1e-6, form


@pytest.mark.parametrize("name", QP)
def test_qp_with_inequality_rows(name: str) -> None:
    """The half-space normalisation q̂ᵀq ≥ 1 gives a nonnegative row; it is active, so the KKT answer holds."""
    blocks = formulation("dq").build(motions(0).motions, normalisation="halfspace")
    data = l2_qp(blocks)
    eq = l2_qp(formulation("dq").build(motions(0).motions))
    sol = solvers.solve(data.conic, name, Settings("high"))
    assert sol.z is not None, sol.status
    z_star = kkt_solution(eq)
    assert np.max(np.abs(sol.z - z_star)) <= 1e-5
    assert sol.y is not None and sol.y[data.conic.cones.zero] >= -1e-8  # y ∈ K* on the nonneg row


# ------------------------------------------------------------------------------------------------------ LP


#: Measured: OSQP (first order) cannot bring this degenerate LP to 1e-9; it stops at its iteration cap
#: (1e4 by default: primal residual 1.4e-4; with 1e5 iterations still 6.6e-5, objective off by 3e-6).
LP_HIGH_SHORTFALL = {"cvxpy-osqp"}


@pytest.mark.parametrize("name", LP)
def test_lp_objective_agrees(name: str) -> None:
    """The element-wise L∞ LP (zero + nonneg rows): optimal values agree (the LP optimum may be a face)."""
    ref = solvers.solve(lp("dq", 0).conic, "clarabel", Settings("high"))
    sol = solvers.solve(lp("dq", 0).conic, name, Settings("high"))
    if name in LP_HIGH_SHORTFALL:
        assert sol.status in ("max_iter", "inaccurate") and not sol.verified, sol.status
        return
    assert sol.ok, (sol.status, sol.raw_status, sol.message)
    assert abs(sol.objective - ref.objective) <= 1e-7
    assert sol.check.primal_res <= 1e-7


# ------------------------------------------------------------------------------------------ refusal, failure


def some_data(name: str) -> HandEyeProblem:
    classes = solvers.backend(name).problem_classes
    if classes == {"SDP"}:  # an SDP-only backend (SDPA): the relaxation of nlp-dq's cost
        from handeye_bench.formulations.qcqp import shor
        from handeye_bench.formulations.sdp import formulation_qcqp

        decl = formulation("dq")
        return shor(formulation_qcqp(decl.build(motions(0).motions), decl.encode))
    return socp("dq", 0) if "SOCP" in classes else qp("dq", 0) if "QP" in classes else lp("dq", 0)


@pytest.mark.parametrize("name", AVAILABLE)
def test_wrong_problem_class_refused(name: str) -> None:
    classes = solvers.backend(name).problem_classes
    for data in (socp("dq", 0).conic, qp("dq", 0).conic):
        if data.problem_class in classes:
            continue
        with pytest.raises(ProblemClassError, match=f"{name}.*not {data.problem_class}"):
            solvers.solve(data, name)


def test_ecos_and_proxsuite_refusals() -> None:
    with pytest.raises(ProblemClassError, match="'ecos' takes LP/SOCP problems, not QP"):
        solvers.solve(qp("kron", 0).conic, "ecos")
    with pytest.raises(ProblemClassError, match="'proxsuite' takes QP problems, not SOCP"):
        solvers.solve(socp("kron", 0).conic, "proxsuite")
    with pytest.raises(HandEyeError, match="unknown solver 'nope'"):
        solvers.solve(socp("kron", 0).conic, "nope")


FAILED = FAILED_STATUSES - {"infeasible"}  # a limit or an error: never "infeasible" on these problems


@pytest.mark.parametrize("name", AVAILABLE)
def test_iteration_cap_gives_failure_record(name: str) -> None:
    if not names_for(name).max_iter:
        pytest.skip(f"{name} has no iteration cap option")
    data = some_data(name)
    sol = solvers.solve(data.conic, name, Settings("high", max_iter=1))
    assert sol.status == "max_iter", (sol.status, sol.raw_status, sol.message)  # the cap, said as such
    assert not sol.ok


@pytest.mark.parametrize("name", AVAILABLE)
def test_time_limit_gives_failure_record(name: str) -> None:
    data = some_data(name)
    sol = solvers.solve(data.conic, name, Settings("high", time_limit=1e-9))
    if not names_for(name).time_limit:
        assert "time_limit ignored" in sol.message  # said, not silently dropped
        return
    assert sol.status in FAILED, (sol.status, sol.raw_status)


@pytest.mark.parametrize("field", ["c", "b", "A", "P"])
def test_nan_data_is_refused_when_the_problem_is_built(field: str) -> None:
    """Non-finite data never reaches a backend: the conic problem refuses it, naming the field."""
    import dataclasses

    good = qp("dq", 0).conic
    arrays = {"c": good.c.copy(), "b": good.b.copy(), "A": good.A.copy(), "P": good.P.copy()}
    target = arrays[field].data if field in ("A", "P") else arrays[field]
    target[-1] = np.nan
    with pytest.raises(HandEyeError, match=f"conic problem: {field} has non-finite entries"):
        dataclasses.replace(good, **{field: arrays[field]})


#: What the error message names where it is not the option (CVXPY's SCIPY route wants ``scipy_options``).
OPTION_ERROR = {"cvxpy-scipy": "scipy_options"}


@pytest.mark.parametrize("name", AVAILABLE)
def test_raising_solver_gives_error_record(name: str) -> None:
    """The unknown-option rule of :class:`solvers.declaration.Backend`: an option the solver does not know
    makes it raise, which is an ``error`` record, not an exception — unless the declaration says why the
    solver drops it."""
    sol = solvers.solve(some_data(name).conic, name, Settings(options={"no_such_option_xyz": 1}))
    if solvers.backend(name).ignores_unknown_options:  # declared: the option is dropped, the normal answer
        assert sol.status in ("optimal", "inaccurate") and sol.verified, (sol.status, sol.message)  # SDPA: often
        # "inaccurate" (double precision)
    else:
        named = OPTION_ERROR.get(name, "no_such_option_xyz")
        assert sol.status == "error" and named in sol.message, (sol.status, sol.message)


# ------------------------------------------------------------------------------------------- registry, CVXPY


def test_registry_and_table() -> None:
    names = [r.name for r in solvers.solver_table()]
    assert names[:5] == ["clarabel", "ecos", "scs", "sedumi", "proxsuite"]
    assert {"cvxpy-clarabel", "cvxpy-ecos", "cvxpy-scs"} <= set(names)
    for r in solvers.solver_table():
        assert r.importable == (r.name in AVAILABLE)
        assert set(r.as_dict()) == {"name", "version", "importable", "problem_classes"}
    assert solvers.backend("proxsuite").problem_classes == frozenset({"QP"})
    assert "QP" not in solvers.backend("ecos").problem_classes


@pytest.mark.parametrize("name", [n for n in AVAILABLE if n.startswith("cvxpy-")])
def test_cvxpy_compiles_once_per_shape(name: str) -> None:
    """Second solve of the same shape (new data, same sparsity) reuses the compiled DPP problem."""
    from handeye_bench.solvers import cvxpy_solver

    cvxpy_solver.clear_cache()  # so the first solve compiles, whichever tests ran before in this process
    first = solvers.solve(some_data(name).conic, name, Settings("high", options={}))
    data2 = {"SOCP": lambda: socp("dq", 1), "QP": lambda: qp("dq", 1), "LP": lambda: lp("dq", 1)}[
        some_data(name).conic.problem_class]()
    second = solvers.solve(data2.conic, name, Settings("high"))
    third = solvers.solve(data2.conic, name, Settings("high"))
    assert first.compile_s is not None and second.compile_s is not None
    assert "compiled" in first.message and "cached" in second.message and "cached" in third.message
    # one model, built once, for all three (a count, not a timing: the cached compile_s is a few ms, noisy)
    assert cvxpy_solver.cache_info()["models"] == 1


def test_solvers_command(capsys) -> None:
    import json

    from handeye_bench.bench.cli import main

    assert main(["solvers", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == [r.name for r in solvers.solver_table()]
    assert all(set(r) == {"name", "version", "importable", "problem_classes"} for r in rows)
    assert next(r for r in rows if r["name"] == "proxsuite")["problem_classes"] == ["QP"]
    assert main(["solvers"]) == 0
    out = capsys.readouterr().out
    assert "clarabel" in out and "cvxpy-scs" in out


_SAME_BITS = """
import hashlib, solvers
from handeye_bench.solvers import Settings
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import formulation, l2_qp, linf_socp
out = []
for name in ("clarabel", "ecos", "scs", "proxsuite"):
    h = hashlib.sha256()
    for f in ("dq", "kron", "screw"):
        for seed in range(4):
            b = formulation(f).build(synthetic_motions(10, 0.05, 0.005, seed=seed).motions)
            data = l2_qp(b) if name == "proxsuite" else linf_socp(b)
            h.update(solvers.solve(data.conic, name, Settings("default")).z.tobytes())
    out.append(name + ":" + h.hexdigest()[:16])
print(" ".join(out))
"""


@pytest.mark.slow
def test_native_backends_are_bit_reproducible_across_processes() -> None:
    """The same input gives the same bits in fresh processes (the store's accuracy columns rely on it;
    ProxQP's dense backend did not, see solvers/proxsuite_solver.py)."""
    import subprocess
    import sys

    from tests.conftest import REPO

    runs = {subprocess.run([sys.executable, "-c", _SAME_BITS], capture_output=True, text=True, cwd=REPO,
                           check=True).stdout.strip() for _ in range(4)}
    assert len(runs) == 1, runs


# ------------------------------------------------------------------------------------------- solver reuse


def test_clarabel_reuse_keys_on_options_and_drops_failures() -> None:
    """A kept solver serves only the same options; a failed solve is not kept (QOCO, which used to be the
    reusing backend here, never reuses: tests/solvers/test_reuse.py)."""
    from handeye_bench.solvers import clarabel_solver

    data = socp("dq", 0)
    off = {"equilibrate_enable": False}
    clarabel_solver.CACHE.clear()
    solvers.solve(data.conic, "clarabel", Settings("high", options=off))
    assert "reused" not in solvers.solve(data.conic, "clarabel", Settings("low", options=off)).message
    assert "reused" in solvers.solve(data.conic, "clarabel", Settings("high", options=off)).message
    capped = solvers.solve(data.conic, "clarabel", Settings("high", max_iter=1, options=off))
    assert capped.status == "max_iter"
    again = solvers.solve(data.conic, "clarabel", Settings("high", max_iter=1, options=off))
    assert "reused" not in again.message  # a failed solve is not kept


def test_clarabel_reuses_only_without_equilibration() -> None:
    """Clarabel's update keeps the first data's equilibration: no reuse by default; with equilibration off
    the updated solver is reused and gives the bits of a fresh one, in any order."""
    from handeye_bench.solvers import clarabel_solver

    items = [socp(form, seed) for form in ("dq", "kron") for seed in SEEDS] + [qp("dq", s) for s in SEEDS]
    clarabel_solver.CACHE.clear()
    for d in items[:3]:
        assert "reused" not in solvers.solve(d.conic, "clarabel", Settings()).message
    assert len(clarabel_solver.CACHE) == 0
    off = Settings(options={"equilibrate_enable": False})
    fresh = [solvers.solve(d.conic, "clarabel", Settings(options=off.options, reuse=False)) for d in items]
    reused = 0
    for i in [*np.random.default_rng(3).permutation(len(items)), *range(len(items))]:
        sol = solvers.solve(items[i].conic, "clarabel", off)
        reused += "reused" in sol.message
        assert np.array_equal(sol.z, fresh[i].z), i
        assert np.array_equal(sol.y, fresh[i].y), i
        assert sol.iterations == fresh[i].iterations, i
    assert reused >= 2 * len(items) - 3  # one fresh solver per structure (dq, kron, QP)


def test_large_problems_are_not_kept(monkeypatch) -> None:
    from handeye_bench.solvers import clarabel_solver, declaration

    data = socp("dq", 1)
    monkeypatch.setattr(declaration, "MAX_NNZ", data.conic.A.nnz - 1)
    clarabel_solver.CACHE.clear()
    off = Settings(options={"equilibrate_enable": False})
    for _ in range(2):
        assert "reused" not in solvers.solve(data.conic, "clarabel", off).message
    assert len(clarabel_solver.CACHE) == 0
