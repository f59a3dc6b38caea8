"""The independent check (solvers.verify): cone projections, residual formulas, and the success rule."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import Cones, ConicProblem, HandEyeProblem, formulation, l2_qp, linf_socp
from handeye_bench.solvers import verify
from handeye_bench.solvers.base import Settings, Tolerance
from handeye_bench.solvers.verify import Check, cone_distance, residual_check

from handeye_bench import solvers


def test_cone_distance_zero_nonneg_soc() -> None:
    cones = Cones(zero=1, nonneg=2, soc=(3, 2))
    v = np.array([0.5, -2.0, 3.0, 1.0, 3.0, 4.0, -1.0, 0.5])
    d = cone_distance(v, cones)
    assert d[0] == 0.5  # zero cone: the whole entry
    assert list(d[1:3]) == [-2.0, 0.0]  # nonneg: the negative part
    # (1, 3, 4): ‖x‖ = 5 > t = 1 → projection ((1+5)/2)(1, x/5) = (3, 1.8, 2.4)
    np.testing.assert_allclose(d[3:6], [1 - 3.0, 3 - 1.8, 4 - 2.4])
    # (−1, 0.5): ‖x‖ = 0.5 < −t → projection 0
    np.testing.assert_allclose(d[6:8], [-1.0, 0.5])
    inside = np.array([0.0, 1.0, 0.0, 5.0, 3.0, 4.0, 1.0, -1.0])
    assert np.all(cone_distance(inside, cones) == 0.0)


def test_dual_cone_of_zero_rows_is_free() -> None:
    cones = Cones(zero=2, nonneg=1)
    d = cone_distance(np.array([-7.0, 9.0, -1.0]), cones, dual=True)
    assert list(d) == [0.0, 0.0, -1.0]


def _clarabel(data: HandEyeProblem):
    return solvers.solve(data.conic, "clarabel", Settings("high"))


@pytest.mark.parametrize("form", ["kron", "dq"])
def test_optimal_answer_passes_and_perturbed_fails(form: str) -> None:
    data = linf_socp(formulation(form).build(synthetic_motions(10, 0.01, 0.001, 0).motions))
    sol = _clarabel(data)
    settings = Settings("high")
    good = residual_check(data.conic, sol.z, sol.y, settings)
    assert isinstance(good, Check) and good.success and good.certified
    assert good.primal_res <= 1e-8 and good.dual_res <= 1e-8 and good.gap <= 1e-8
    assert abs(good.primal_objective - sol.objective) <= 1e-9
    # δ too small by 1e-6: the SOCs are violated → primal residual
    z = sol.z.copy()
    z[-1] -= 1e-6
    bad = residual_check(data.conic, z, sol.y, settings)
    assert not bad.success and bad.reason.startswith("primal residual")
    # wrong dual sign convention: y ∉ K* and Aᵀy + c ≠ 0
    flipped = residual_check(data.conic, sol.z, -sol.y, settings)
    assert not flipped.success and "dual" in flipped.reason
    # the same answer passes the looser profile
    assert residual_check(data.conic, z, sol.y, Settings("low")).success


def test_gap_detected() -> None:
    """A feasible but suboptimal z with the optimal y: residuals fine, duality gap not."""
    data = linf_socp(formulation("dq").build(synthetic_motions(10, 0.01, 0.001, 1).motions))
    sol = _clarabel(data)
    z = sol.z.copy()
    z[-1] += 1e-4  # a larger δ stays feasible
    c = residual_check(data.conic, z, sol.y, Settings("high"))
    assert c.primal_res <= 1e-8 and c.dual_res <= 1e-8
    assert not c.success and c.reason.startswith("duality gap")
    assert abs(c.gap - 1e-4) < 1e-6


def test_qp_dual_residual_uses_p() -> None:
    data = l2_qp(formulation("dq").build(synthetic_motions(10, 0.01, 0.001, 0).motions))
    sol = _clarabel(data)
    c = residual_check(data.conic, sol.z, sol.y, Settings("high"))
    assert c.success
    # objective recomputed with the offset equals the formulation's Σ‖C_i x − d_i‖²
    assert abs(c.primal_objective - sol.objective) <= 1e-10


def test_without_duals_only_primal_feasibility() -> None:
    data = linf_socp(formulation("kron").build(synthetic_motions(10, 0.01, 0.001, 0).motions))
    sol = _clarabel(data)
    c = residual_check(data.conic, sol.z, None, Settings("high"))
    assert c.success and not c.certified
    assert c.dual_res is None and c.gap is None


def test_non_finite_or_missing_z_fails() -> None:
    data = ConicProblem(np.array([1.0]), sp.csc_matrix(np.array([[-1.0]])), np.array([0.0]), Cones(nonneg=1))
    assert not residual_check(data, None, None, Settings()).success
    assert not residual_check(data, np.array([np.nan]), None, Settings()).success
    ok = residual_check(data, np.array([0.0]), np.array([1.0]), Settings())
    assert ok.success and ok.tolerance == Tolerance(1e-7, 1e-7)  # default profile's check tolerance


def test_solve_attaches_check() -> None:
    data = linf_socp(formulation("screw").build(synthetic_motions(10, 0.01, 0.001, 2).motions))
    sol = solvers.solve(data.conic, "clarabel", Settings("low"))
    assert sol.check is not None and sol.verified
    assert sol.check.tolerance == Tolerance(1e-3, 1e-3)
    assert set(sol.check.as_dict()) >= {"primal_res", "dual_res", "gap", "success"}


def test_cone_residual_equals_the_norm_of_cone_distance() -> None:
    """The check's residuals (cone_residual) are ‖cone_distance‖∞ bit for bit, NaN and ∞ included, on
    inside, outside, polar and boundary SOC rows and signed zero / nonneg rows."""
    from handeye_bench.solvers.verify import _norm_inf, cone_residual

    rng = np.random.default_rng(5)
    cones = Cones(zero=2, nonneg=3, soc=(4, 4, 4, 3, 1, 5, 5))
    for trial in range(800):
        v = rng.normal(size=cones.rows) * rng.choice([1e-9, 1.0, 1e3])
        if trial % 3 == 0:  # mostly satisfied cones, as in a good answer
            v[5:] = np.abs(v[5:]) * 0.1
            v[[5, 9, 13, 16, 17, 22]] = 10.0
        if trial % 5 == 1:  # on the boundary up to rounding (an optimal L∞ slack): outside rows, none polar
            for lo, k in ((5, 4), (9, 4), (13, 4), (17, 3), (21, 5), (26, 5)):
                v[lo] = np.linalg.norm(v[lo + 1:lo + k]) * (1.0 + rng.choice([-1, 1]) * 1e-15)
        if trial % 11 == 2:  # cones inside with a zero tail beside cones outside (the masked division)
            v[[6, 7, 8, 10, 11, 12]] = 0.0
            v[[5, 9]] = np.abs(v[[5, 9]])
        if trial % 13 == 3:  # a zero cone (inside and polar at once) beside cones outside
            v[13:17] = 0.0
        if trial % 7 == 0:
            v[rng.integers(cones.rows)] = rng.choice([np.inf, -np.inf, np.nan, -0.0])
        for dual in (False, True):
            a = cone_residual(v, cones, dual)
            with np.errstate(invalid="ignore"):  # ∞ − ∞ in the reference, on purpose
                b = _norm_inf(cone_distance(v, cones, dual))
            assert (np.isnan(a) and np.isnan(b)) or a == b, (trial, dual, a, b)


def test_check_matvecs_give_the_bits_of_scipys_operators() -> None:
    """verify.matvec / rmatvec (a gather and a bincount over A's stored entries) give exactly ``A @ z`` and
    ``A.T @ y``: the three formulations, L∞ and L2, several N, values over ten decades."""
    rng = np.random.default_rng(0)
    for form in ("dq", "kron", "screw"):
        for n in (3, 10, 200):
            m = synthetic_motions(n, 0.01, 0.01, 1).motions
            for p in (linf_socp(formulation(form).build(m)).conic, l2_qp(formulation(form).build(m)).conic):
                z = rng.normal(size=p.n) * 10.0 ** rng.integers(-5, 5, size=p.n)
                y = rng.normal(size=p.m) * 1e3
                assert np.array_equal(verify.matvec(p, z), p.A @ z), (form, n)
                assert np.array_equal(verify.rmatvec(p, y), p.A.T @ y), (form, n)
