"""The shared backend battery: every registered backend that is installed, on the same cone data, with
the real solvers (no mocks), in the spirit of CVXPY's standard solver tests.

Tests are parametrised over ``solvers.available_solvers`` and the problem classes each backend declares,
so registering a backend is enough for it to be tested. The battery names no backend: what it expects of
one beyond the common bounds (its tightest options, tolerances, measured shortfalls, what an unknown
option's error names) is read from the backend's declaration (``Backend.accuracy``,
:class:`solvers.declaration.Accuracy`, and ``Backend.unknown_option_error`` / ``ignores_unknown_options``);
the reference points come from the registry's default backends. Instances: ``synthetic_motions`` with
σ_r = 0.01 rad, σ_t = 0.001 m (noisy) or no noise, N = 10 motions, seeds 0..2.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from functools import cache

import numpy as np
import pytest
import scipy.sparse as sp
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import Cones, ConicProblem, HandEyeProblem, formulation, l2_qp, linf_socp
from handeye_bench.formulations.errors import HandEyeError, ProblemClassError
from handeye_bench.formulations.qcqp import shor
from handeye_bench.formulations.sdp import formulation_qcqp
from handeye_bench.formulations.status import FAILED_STATUSES
from handeye_bench.solvers import cvxpy_solver, names_for
from handeye_bench.solvers.base import Settings
from handeye_bench.solvers.declaration import Accuracy

from handeye_bench import solvers
from tests.conftest import REPO

FORMS = ("kron", "dq", "screw")
SEEDS = (0, 1, 2)
#: Seed 0 runs in the README's fast set for every backend and form; the other seeds of the same checks run
#: in the slow set (CI runs both), so nothing is checked less, and a change that breaks a backend shows in
#: the fast set already.
SEED = [0, *(pytest.param(s, marks=pytest.mark.slow) for s in SEEDS[1:])]
NOISE = {"sigma_r": 0.01, "sigma_t": 0.001}
AVAILABLE = solvers.available_solvers


def takes(cls: str) -> list[str]:
    return [n for n in AVAILABLE if cls in solvers.backend(n).problem_classes]


SOCP, QP, LP = takes("SOCP"), takes("QP"), takes("LP")
#: Backends that take only LP: exercised on the LP instance below.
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
    conic = ConicProblem(c, sp.csc_matrix(A), b, Cones(blocks.eq.k, blocks.ineq.k + 2 * N * r))
    return HandEyeProblem(conic, n, blocks.recover, blocks.residuals, label=f"lp-{form}")


def accuracy(name: str) -> Accuracy:
    """What backend ``name``'s declaration says the battery may expect of it."""
    return solvers.backend(name).accuracy


#: The reference point of the SOCP tests: the default SOCP backend with its declared tightest options.
REFERENCE = solvers.default_solver("SOCP")


@cache
def reference(form: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The reference backend with its declared tightest options: the point every backend is compared with."""
    data = socp(form, seed)
    sol = solvers.solve(data.conic, REFERENCE, Settings("high", options=accuracy(REFERENCE).tight))
    assert sol.ok and sol.verified, sol.check
    return data.recover(sol.z)


def t_rel(t: np.ndarray, t_ref: np.ndarray) -> float:
    return float(np.linalg.norm(t - t_ref) / np.linalg.norm(t_ref))


# ---------------------------------------------------------------------------------------------------- SOCP


@pytest.mark.parametrize("seed", SEED)
@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", SOCP)
def test_socp_high_agrees_and_verifies(name: str, form: str, seed: int) -> None:
    """At ``high`` every SOCP backend passes the check and matches the reference: ‖ΔR‖_F ≤ 1e-5,
    ‖Δt‖/‖t‖ ≤ its declared ``high_t_rel`` (``declaration.HIGH_T_REL`` says why not 1e-5)."""
    data = socp(form, seed)
    sol = solvers.solve(data.conic, name, Settings("high"))
    assert sol.status == "optimal", (seed, sol.status, sol.raw_status, sol.message)
    assert sol.verified, (seed, sol.check)
    R, t = data.recover(sol.z)
    R_ref, t_ref = reference(form, seed)
    assert np.linalg.norm(R - R_ref) <= 1e-5, seed
    assert t_rel(t, t_ref) <= accuracy(name).high_t_rel, seed
    assert math.isclose(sol.objective, sol.check.primal_objective, rel_tol=1e-6, abs_tol=1e-9)


@pytest.mark.parametrize("seed", SEED)
@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", SOCP)
def test_socp_tight_agrees(name: str, form: str, seed: int) -> None:
    """With each backend's declared tightest options the answers agree to 1e-5 in R (Frobenius) and to its
    declared ``tight_t_rel`` (1e-5 unless it cannot get there) in t (relative)."""
    data = socp(form, seed)
    sol = solvers.solve(data.conic, name, Settings("high", options=accuracy(name).tight))
    assert sol.ok, (seed, sol.status, sol.raw_status)
    R, t = data.recover(sol.z)
    R_ref, t_ref = reference(form, seed)
    assert np.linalg.norm(R - R_ref) <= 1e-5, seed
    assert t_rel(t, t_ref) <= accuracy(name).tight_t_rel, (seed, t_rel(t, t_ref))


@pytest.mark.parametrize("seed", SEED)
@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", SOCP)
def test_socp_low_within_low_tolerance(name: str, form: str, seed: int) -> None:
    """At ``low`` the answers move, but the independent residuals stay within 10 × 1e-3."""
    data = socp(form, seed)
    sol = solvers.solve(data.conic, name, Settings("low"))
    assert sol.ok, (seed, sol.status, sol.raw_status)
    assert sol.verified, (seed, sol.check)
    assert sol.check.tolerance.abs == 1e-3
    R, _ = data.recover(sol.z)
    assert np.linalg.norm(R - reference(form, seed)[0]) < 1e-1  # same basin, looser answer


@pytest.mark.parametrize("seed", SEED[:2])
@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", SOCP)
def test_socp_noise_free_recovers_x(name: str, form: str, seed: int) -> None:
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


@pytest.mark.parametrize("seed", SEED[:2])
@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", QP)
def test_qp_agrees_with_kkt(name: str, form: str, seed: int) -> None:
    """L2 (QP) answers of every QP backend equal the closed-form KKT solution (and so each other), to its
    declared ``qp_tol``; optimal and verified unless its declaration gives a ``qp_check_shortfall``."""
    data = qp(form, seed)
    z_star = kkt_solution(data)
    sol = solvers.solve(data.conic, name, Settings("high"))
    assert sol.z is not None, (seed, sol.status, sol.message)
    tol = accuracy(name).qp_tol
    assert np.max(np.abs(sol.z - z_star)) <= tol * max(1.0, np.max(np.abs(z_star))), seed
    R, t = data.recover(sol.z)
    R_ref, t_ref = data.recover(z_star)
    assert np.linalg.norm(R - R_ref) <= tol and t_rel(t, t_ref) <= tol, seed
    if accuracy(name).qp_check_shortfall and not sol.verified:
        return  # declared, with the measurement; agreement still asserted
    assert sol.status == "optimal", (seed, sol.status, sol.raw_status)
    assert sol.verified, (seed, sol.check)


@pytest.mark.parametrize("name", QP)
def test_qp_noise_free_recovers_x(name: str) -> None:
    """Noise-free (rank-deficient) QPs give X to 1e-6 at ``high``; a backend whose declaration gives a
    ``qp_noise_free_shortfall`` may fail there with an error record, and must then recover X at ``default``."""
    for form in FORMS:
        data = qp(form, 0, noisy=False)
        sol = solvers.solve(data.conic, name, Settings("high"))
        if accuracy(name).qp_noise_free_shortfall and sol.z is None:
            assert sol.status == "error" and sol.message, (form, sol.status)
            sol = solvers.solve(data.conic, name, Settings("default"))
        if sol.status == "max_iter":  # an iteration cap reached (a first-order or route's cap): reported as such
            assert not sol.ok and not sol.verified, (form, sol.status)
            continue
        assert sol.z is not None, (form, sol.status)
        R, t = data.recover(sol.z)
        truth = motions(0, noisy=False)
        assert np.linalg.norm(R - truth.R_X) <= 1e-6, form
        assert np.linalg.norm(t - truth.t_X) <= 1e-6, form


@pytest.mark.parametrize("name", QP)
def test_qp_with_inequality_rows(name: str) -> None:
    """The half-space normalisation q̂ᵀq ≥ 1 gives a nonnegative row; it is active, so the KKT answer holds
    (a backend whose declaration gives a ``qp_inequality_shortfall`` must refuse it with an error record)."""
    blocks = formulation("dq").build(motions(0).motions, normalisation="halfspace")
    data = l2_qp(blocks)
    eq = l2_qp(formulation("dq").build(motions(0).motions))
    sol = solvers.solve(data.conic, name, Settings("high"))
    if accuracy(name).qp_inequality_shortfall:
        assert sol.status == "error" and sol.z is None and sol.message, (sol.status, sol.message)
        return
    assert sol.z is not None, sol.status
    z_star = kkt_solution(eq)
    assert np.max(np.abs(sol.z - z_star)) <= 1e-5
    assert sol.y is not None and sol.y[data.conic.cones.zero] >= -1e-8  # y ∈ K* on the nonneg row


# ------------------------------------------------------------------------------------------------------ LP


@pytest.mark.parametrize("name", LP)
def test_lp_objective_agrees(name: str) -> None:
    """The element-wise L∞ LP (zero + nonneg rows): optimal values agree with the default LP backend's (the
    LP optimum may be a face); a backend whose declaration gives an ``lp_shortfall`` must fail visibly."""
    ref = solvers.solve(lp("dq", 0).conic, solvers.default_solver("LP"), Settings("high"))
    sol = solvers.solve(lp("dq", 0).conic, name, Settings("high"))
    if accuracy(name).lp_shortfall:
        assert sol.status in ("max_iter", "inaccurate") and not sol.verified, sol.status
        return
    assert sol.ok, (sol.status, sol.raw_status, sol.message)
    assert abs(sol.objective - ref.objective) <= 1e-7
    assert sol.check.primal_res <= 1e-7


# ------------------------------------------------------------------------------------------ refusal, failure


def some_data(name: str) -> HandEyeProblem:
    classes = solvers.backend(name).problem_classes
    if classes == {"SDP"}:  # an SDP-only backend: the relaxation of nlp-dq's cost
        decl = formulation("dq")
        return shor(formulation_qcqp(decl.build(motions(0).motions), decl.encode))
    return socp("dq", 0) if "SOCP" in classes else qp("dq", 0) if "QP" in classes else lp("dq", 0)


@pytest.mark.parametrize("name", AVAILABLE)
def test_wrong_problem_class_refused(name: str) -> None:
    """A problem of a class the declaration does not list is refused before solving, naming both."""
    classes = solvers.backend(name).problem_classes
    takes = "/".join(sorted(classes))
    for data in (socp("dq", 0).conic, qp("dq", 0).conic, lp("dq", 0).conic):
        if data.problem_class in classes:
            continue
        with pytest.raises(ProblemClassError, match=f"'{name}' takes {takes} problems, not {data.problem_class}$"):
            solvers.solve(data, name)


def test_unknown_solver_is_refused() -> None:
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
    good = qp("dq", 0).conic
    arrays = {"c": good.c.copy(), "b": good.b.copy(), "A": good.A.copy(), "P": good.P.copy()}
    target = arrays[field].data if field in ("A", "P") else arrays[field]
    target[-1] = np.nan
    with pytest.raises(HandEyeError, match=f"conic problem: {field} has non-finite entries"):
        dataclasses.replace(good, **{field: arrays[field]})


@pytest.mark.parametrize("name", AVAILABLE)
def test_raising_solver_gives_error_record(name: str) -> None:
    """The unknown-option rule of :class:`solvers.declaration.Backend`: an option the solver does not know
    makes it raise, which is an ``error`` record naming the option (or the declared
    ``unknown_option_error``), not an exception — unless the declaration says why the solver drops it."""
    sol = solvers.solve(some_data(name).conic, name, Settings(options={"no_such_option_xyz": 1}))
    decl = solvers.backend(name)
    if decl.ignores_unknown_options:  # declared: the option is dropped, the normal answer
        assert sol.status in ("optimal", "inaccurate") and sol.verified, (sol.status, sol.message)  # a double-
        # precision SDP solver often ends "inaccurate"
    else:
        named = decl.unknown_option_error or "no_such_option_xyz"
        assert sol.status == "error" and named in sol.message, (sol.status, sol.message)


# ------------------------------------------------------------------------------------------- registry, CVXPY


@pytest.mark.parametrize("name", [n for n in AVAILABLE if n.startswith("cvxpy-")])
def test_cvxpy_compiles_once_per_shape(name: str) -> None:
    """Second solve of the same shape (new data, same sparsity) reuses the compiled DPP problem."""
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


#: The native backends held to bit-for-bit reproducibility across processes: the installed ones that do not
#: declare themselves nondeterministic, of light cost (a heavy one would take minutes over 4 processes).
SAME_BITS = [b.name for b in solvers.BACKENDS if b.name in AVAILABLE and not b.nondeterministic and b.cost == "light"
             and b.problem_classes & {"SOCP", "QP"}]

_SAME_BITS = """
import hashlib, sys
from handeye_bench import solvers
from handeye_bench.solvers import Settings
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import formulation, l2_qp, linf_socp
out = []
for name in sys.argv[1:]:
    h = hashlib.sha256()
    for f in ("dq", "kron", "screw"):
        for seed in range(4):
            b = formulation(f).build(synthetic_motions(10, 0.05, 0.005, seed=seed).motions)
            data = linf_socp(b) if "SOCP" in solvers.backend(name).problem_classes else l2_qp(b)
            h.update(solvers.solve(data.conic, name, Settings("default")).z.tobytes())
    out.append(name + ":" + h.hexdigest()[:16])
print(" ".join(out))
"""


@pytest.mark.slow
def test_native_backends_are_bit_reproducible_across_processes() -> None:
    """The same input gives the same bits in fresh processes (the store's accuracy columns rely on it),
    for every native backend that does not declare itself ``nondeterministic``."""
    runs = {subprocess.run([sys.executable, "-c", _SAME_BITS, *SAME_BITS], capture_output=True, text=True,
                           cwd=REPO, check=True).stdout.strip() for _ in range(4)}
    assert len(runs) == 1, runs
