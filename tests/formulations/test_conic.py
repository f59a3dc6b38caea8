"""The conic problem type: validation, immutability, a structure token derived from A (the stale-token
regression of issue 15), frozen settings options, and the cache / reuse helpers of solvers/cache.py."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
import scipy.sparse as sp
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import Cones, ConicProblem, formulation, l2_qp, linf_socp
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.solvers.base import Settings
from handeye_bench.solvers.cache import SIZES, BoundedCache, borrow

from handeye_bench import solvers

ROW_SPLIT = [n for n in ("ecos", "qoco") if n in solvers.available_solvers]


def socp(seed: int = 0, form: str = "dq") -> ConicProblem:
    return linf_socp(formulation(form).build(synthetic_motions(10, 0.01, 0.001, seed).motions)).conic


def permuted_tails(p: ConicProblem) -> tuple[sp.csc_matrix, np.ndarray]:
    """A and b with the tail entries s̄ of every SOC reversed: ‖s̄‖ is unchanged, so the problem has the
    same optimum, while A has the same number of non-zeros in another pattern (the C_i rows differ)."""
    perm = np.arange(p.m)
    row = p.cones.zero + p.cones.nonneg
    for k in p.cones.soc:
        perm[row + 1:row + k] = perm[row + 1:row + k][::-1]
        row += k
    A = sp.csc_matrix(p.A.toarray()[perm])
    return A, p.b[perm]


@pytest.mark.parametrize("name", ROW_SPLIT)
def test_replacing_a_with_another_pattern_never_reuses_a_stale_row_split(name: str) -> None:
    """Issue 15: ``dataclasses.replace(data, A=A2)`` used to carry the old structure token over, and ECOS /
    QOCO then gathered A2's values with A's row-split plan (IndexError with fewer non-zeros; with the same
    count, ECOS said *optimal* at max|Δz| = 0.70). The token is derived from A now, so both cases solve
    the problem they were given."""
    p = socp(0)
    ref = solvers.solve(p, name, Settings("high"))  # fills the row-split cache for p's structure
    assert ref.verified
    # same number of non-zeros, another pattern: the same optimum
    A2, b2 = permuted_tails(p)
    assert A2.nnz == p.A.nnz and (A2 != p.A).nnz
    same = dataclasses.replace(p, A=A2, b=b2)
    assert same.structure != p.structure
    sol = solvers.solve(same, name, Settings("high"))
    assert sol.status == "optimal" and sol.verified, sol.check
    assert np.max(np.abs(sol.z - ref.z)) <= 1e-6
    # fewer non-zeros: one coefficient dropped from the pattern; Clarabel (no row split) is the reference
    A3 = p.A.copy()
    A3.data[np.flatnonzero(A3.indices >= p.cones.zero)[3]] = 0.0
    A3.eliminate_zeros()
    fewer = dataclasses.replace(p, A=A3)
    assert fewer.nnz == p.nnz - 1 and fewer.structure != p.structure
    sol3 = solvers.solve(fewer, name, Settings("high"))
    clar = solvers.solve(fewer, "clarabel", Settings("high"))
    assert sol3.status == "optimal" and sol3.verified, sol3.check
    assert np.max(np.abs(sol3.z - clar.z)) <= 1e-5


def test_structure_is_derived_not_passed() -> None:
    p = socp(1)
    with pytest.raises(ValueError, match="structure"):
        dataclasses.replace(p, structure=socp(2).structure)
    q = socp(2)  # same shape: the same (vouched) token, found by identity
    assert q.structure is p.structure
    copied = dataclasses.replace(p, A=p.A.copy())  # hashed afresh: equal by value
    assert copied.structure == p.structure and copied.structure is not p.structure
    kron = socp(1, "kron")
    assert kron.structure != p.structure


def test_arrays_are_read_only_and_owned() -> None:
    c, b = np.array([1.0, 0.0]), np.array([1.0, 0.0])
    A = sp.csc_matrix(np.array([[-1.0, 0.0], [0.0, -1.0]]))
    p = ConicProblem(c, A, b, Cones(nonneg=2))
    c[0] = 5.0
    A.data[0] = 7.0
    assert p.c[0] == 1.0 and p.A.data[0] == -1.0  # the caller's arrays were copied
    for arr in (p.c, p.b, p.A.data, p.A.indices, p.A.indptr):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.c = c  # type: ignore[misc]


@pytest.mark.parametrize(("change", "message"), [
    ({"b": np.zeros(3)}, "the cones cover 2 rows, b has 3"),
    ({"c": np.zeros(3)}, r"A has shape \(2, 2\), expected \(2, 3\)"),
    ({"cones": Cones(nonneg=1, soc=(1,))}, None),  # same rows: valid
    ({"cones": Cones(nonneg=-1, soc=(3,))}, "cone sizes must be non-negative"),
    ({"P": sp.csc_matrix(np.array([[1.0, 2.0], [0.0, 1.0]]))}, "P is not symmetric"),
    ({"P": sp.csc_matrix(np.eye(3))}, r"P has shape \(3, 3\), expected \(2, 2\)"),
    ({"A": np.eye(2)}, "A must be a scipy sparse matrix"),
    ({"offset": float("inf")}, "offset is not finite"),
])
def test_validation_names_the_field(change: dict, message: str | None) -> None:
    base = ConicProblem(np.array([1.0, 0.0]), sp.csc_matrix(-np.eye(2)), np.array([1.0, 0.0]), Cones(nonneg=2))
    if message is None:
        assert dataclasses.replace(base, **change).problem_class == "SOCP"
        return
    with pytest.raises(HandEyeError, match=message):
        dataclasses.replace(base, **change)


def test_problem_classes_and_sizes() -> None:
    q = l2_qp(formulation("kron").build(synthetic_motions(10, 0.01, 0.001, 0).motions))  # kron: d ≠ 0
    assert q.conic.problem_class == "QP" and q.offset == q.conic.offset > 0 and q.n_x == q.conic.n == 12
    s = socp(0)
    assert s.problem_class == "SOCP" and (s.n, s.m) == (9, 2 + 10 * 7) and s.nnz == s.A.nnz


def test_solve_takes_the_conic_problem_only() -> None:
    h = linf_socp(formulation("dq").build(synthetic_motions(10, 0.01, 0.001, 0).motions))
    with pytest.raises(TypeError, match="HandEyeProblem's .conic"):
        solvers.solve(h, "clarabel")  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------ settings, caches


def test_settings_options_are_a_frozen_copy() -> None:
    opts = {"max_iters": 5}
    s = Settings(options=opts)
    key = s.cache_key
    opts["max_iters"] = 6
    opts["abstol"] = 1.0
    assert dict(s.options) == {"max_iters": 5} and s.cache_key == key
    with pytest.raises(TypeError):
        s.options["max_iters"] = 7  # type: ignore[index]
    again = pickle.loads(pickle.dumps(s))
    assert again == s and again.cache_key == key
    assert Settings(options={"a": 1}) == Settings(options={"a": 1})


def test_bounded_cache_evicts_least_recent() -> None:
    cache: BoundedCache[int, int] = BoundedCache("solvers")
    for i in range(SIZES["solvers"] + 3):
        cache.put(i, i)
        cache.get(0)  # keep 0 the most recent
    assert len(cache) == SIZES["solvers"] and cache.get(0) == 0 and cache.get(1) is None


def test_borrow_keeps_only_after_an_optimal_solve_and_drops_on_exception() -> None:
    cache: BoundedCache[str, tuple] = BoundedCache("solvers", per_thread=True)
    solver = object()
    with borrow(cache, "k") as loan:
        assert not loan.reused
        loan.solver, loan.status = solver, "optimal"
    with borrow(cache, "k") as loan:
        assert loan.reused and loan.solver is solver
        assert len(cache) == 0  # out of the cache while borrowed
        loan.status = "optimal"
    with pytest.raises(RuntimeError), borrow(cache, "k") as loan:
        assert loan.reused
        raise RuntimeError("the update raised")
    assert len(cache) == 0  # a solver whose update raised is not handed out again
    with borrow(cache, "k") as loan:
        loan.solver, loan.status = solver, "max_iter"
    assert len(cache) == 0
    with borrow(cache, None) as loan:  # reuse not permitted: nothing is kept
        loan.solver, loan.status = solver, "optimal"
    assert len(cache) == 0


def test_linf_socp_builds_the_problem_the_checked_constructor_would() -> None:
    """linf_socp's problem (A's index arrays vouched for) has every field the validated
    constructor gives over the same arrays, read-only, and non-finite values in the data raise the
    constructor's error."""
    for form in ("dq", "kron", "screw"):
        p = socp(3, form)
        q = ConicProblem(p.c, p.A, p.b, p.cones, p.P, p.offset)
        for f in dataclasses.fields(ConicProblem):
            a, b = getattr(p, f.name), getattr(q, f.name)
            if sp.issparse(a):
                assert all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("data", "indices", "indptr"))
                assert a.shape == b.shape and a.has_sorted_indices
            elif isinstance(a, np.ndarray):
                assert np.array_equal(a, b) and not a.flags.writeable
            else:
                assert a == b, f.name
        assert p.b_norm_inf == np.abs(p.b).max() and p.c_norm_inf == 1.0  # the check's cached scales
    blocks = formulation("dq").build(synthetic_motions(10, 0.01, 0.001, 0).motions)
    for field_name, what in (("C", "A"), ("d", "b")):
        bad = getattr(blocks, field_name).copy()
        bad[(0,) * bad.ndim] = np.nan  # (C[0, 0, 0] is in the pattern: it reaches A)
        with pytest.raises(HandEyeError, match=f"conic problem: {what} has non-finite entries"):
            linf_socp(dataclasses.replace(blocks, **{field_name: bad}))
