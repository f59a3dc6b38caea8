"""The QP-only native backends (OSQP, PIQP, DAQP, HiGHS, ProxSuite, ...: the registry's) called through
their own APIs against the default QP backend on the L2 problems, per profile; the sign of their duals;
their refusal of SOCPs. Real solvers, no mocks (the shared battery, tests/solvers/test_backends.py, covers
them too, since they are registered)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import formulation, l2_qp, linf_socp
from handeye_bench.formulations.errors import ProblemClassError
from handeye_bench.solvers.base import Settings
from handeye_bench.solvers.verify import residual_check

from handeye_bench import solvers

#: The installed native backends that take QPs only (the registry's; ProxSuite is one of them).
NEW_QP = [b.name for b in solvers.BACKENDS if b.problem_classes == {"QP"} and b.name in solvers.available_solvers]


@cache
def qp(form: str, seed: int, halfspace: bool = False):
    m = synthetic_motions(10, 0.02, 0.002, seed=seed).motions
    opts = {"normalisation": "halfspace"} if halfspace else {}
    return l2_qp(formulation(form).build(m, **opts)).conic


@pytest.mark.parametrize("profile", ["high", "low"])
@pytest.mark.parametrize("name", NEW_QP)
def test_agrees_with_the_default_qp_backend_to_the_profile_tolerance(name: str, profile: str) -> None:
    """z within 10·(tol + tol·|z|) of the default QP backend's ``high`` answer, the check passes, objectives match."""
    tol = Settings(profile).check_tolerance
    for form in ("kron", "dq", "screw"):
        for seed in (0, 1):
            data = qp(form, seed)
            ref = solvers.solve(data, solvers.default_solver("QP"), Settings("high"))
            sol = solvers.solve(data, name, Settings(profile))
            assert sol.status == "optimal" and sol.verified, (form, seed, sol.status, sol.check)
            bound = 10 * (max(tol.abs, 1e-8) + tol.rel * np.abs(ref.z).max())
            # the L2 optimum is sharp (P ≻ 0 on the feasible set), so z moves like the residuals do
            assert np.abs(sol.z - ref.z).max() <= max(bound, 1e-6), (form, seed)
            assert abs(sol.objective - ref.objective) <= 10 * (tol.abs + tol.rel * abs(ref.objective)) + 1e-9
            assert sol.solve_s is not None and sol.solve_s >= 0.0 and sol.iterations is not None


@pytest.mark.parametrize("name", NEW_QP)
def test_inequality_duals_have_the_canonical_sign(name: str) -> None:
    """On the half-space normalisation (one active nonneg row) the dual is ≥ 0 there and certifies the
    answer; flipping its sign must make the independent check say no."""
    data = qp("dq", 0, halfspace=True)
    sol = solvers.solve(data, name, Settings("high"))
    assert sol.verified and sol.check.certified, sol.check
    k = data.cones.zero
    assert sol.y[k] > 0  # active at the optimum (q̂ᵀq = 1): strictly positive multiplier
    flipped = sol.y.copy()
    flipped[k] = -flipped[k]
    bad = residual_check(data, sol.z, flipped, Settings("high"))
    assert not bad.success and "dual" in bad.reason


@pytest.mark.parametrize("name", NEW_QP)
def test_socp_refused(name: str) -> None:
    data = linf_socp(formulation("dq").build(synthetic_motions(10, 0.01, 0.001, seed=0).motions)).conic
    with pytest.raises(ProblemClassError, match=f"'{name}' takes QP problems, not SOCP"):
        solvers.solve(data, name)


@pytest.mark.skipif("daqp" not in NEW_QP, reason="daqp is not installed")
def test_daqp_overrun_is_a_time_limit_record() -> None:
    """DAQP checks its time limit between iterations: a one-step solve past the limit says optimal, which
    the backend records as time_limit (and within the limit, as optimal)."""
    data = qp("kron", 0)
    over = solvers.solve(data, "daqp", Settings("high", time_limit=1e-12))
    assert over.status == "time_limit" and "time_limit" in over.message and not over.ok
    assert solvers.solve(data, "daqp", Settings("high", time_limit=10.0)).status == "optimal"
