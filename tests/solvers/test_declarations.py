"""Backend declarations are the one source of per-backend facts: the registry, the default backend, the
settings profiles, the matrix's scheduling weight, the scaling and timing studies and the environment
record all read them (no backend is named anywhere else)."""

from __future__ import annotations

import pytest
from handeye_bench.bench import env_info, scaling, tasks, timing
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.solvers import clarabel_solver, cvxpy_solver, ecos_solver, profiles
from handeye_bench.solvers.base import Settings
from handeye_bench.solvers.declaration import HIGH_T_REL, Accuracy, Backend, OptionNames

from handeye_bench import solvers


def test_every_native_backend_is_one_declaration() -> None:
    names = [b.name for b in solvers.BACKENDS]
    assert names[:6] == ["clarabel", "ecos", "scs", "sedumi", "proxsuite", "qoco"]  # a new one goes after
    for b in solvers.BACKENDS:
        assert isinstance(b, Backend) and isinstance(b.options, OptionNames) and b.native
        assert b.problem_classes <= {"LP", "SOCP", "QP", "SDP"}
        assert b.distribution is None or isinstance(b.distribution, str)  # None: not in the environment record
        assert solvers.backend(b.name) is b


def test_default_solver_follows_the_declarations() -> None:
    # the first native light backend that certifies infeasibility: Clarabel (QOCO does not certify)
    assert {solvers.default_solver(c) for c in ("LP", "SOCP", "QP", "SDP")} == {"clarabel"}
    assert not solvers.backend("qoco").certifies_infeasibility
    with pytest.raises(HandEyeError, match="no registered backend takes MIQP"):
        solvers.default_solver("MIQP")


def test_bench_reads_costs_caps_and_distributions_from_declarations() -> None:
    assert scaling.default_solvers()[:4] == ("clarabel", "ecos", "scs", "qoco")  # named, not derived
    assert solvers.backend("scs").max_monolithic == 1000
    assert tasks._weight("sedumi") == 10.0 and tasks._weight("clarabel") == 1.0
    assert tasks._weight("ipopt") == 1.0  # a baseline's own solver is no backend
    assert set(timing.native_socp_backends()) <= set(scaling.default_solvers())
    assert {b.distribution for b in solvers.BACKENDS if b.distribution} <= set(env_info.packages())


def test_profiles_use_the_declared_option_names() -> None:
    opts, notes = profiles.native_options("ecos", ecos_solver.OPTIONS, Settings("high", time_limit=1.0))
    assert opts == {"feastol": 1e-9, "abstol": 1e-9, "reltol": 1e-14} and notes == [
        "ecos has no time limit; time_limit ignored"]
    assert solvers.names_for("clarabel") is clarabel_solver.OPTIONS
    assert solvers.names_for("cvxpy-clarabel") is clarabel_solver.OPTIONS  # a route takes its native names
    assert solvers.names_for("cvxpy-ecos") is ecos_solver.OPTIONS


def test_a_cvxpy_route_takes_the_option_names_of_the_backend_of_its_solver_name_only():
    # a native backend's distribution never gives a route its names (an SLSQP backend from scipy must not
    # change cvxpy-scipy); the backend named like the CVXPY solver does, and the aliases of NATIVE_BACKEND_OF
    names = OptionNames(abs=("eps",))
    slsqp = Backend(name="slsqp-test", problem_classes=frozenset({"QP"}), version=lambda: "1",
                    solve=lambda p, s: None, options=names, distribution="scipy")
    glpk = Backend(name="glpk", problem_classes=frozenset({"QP"}), version=lambda: "1",
                   solve=lambda p, s: None, options=names, distribution="cvxopt")
    assert solvers.route_options("SCIPY") is None
    solvers.register(slsqp)
    solvers.register(glpk)
    try:
        assert solvers.route_options("SCIPY") is None
        assert solvers.route_options("GLPK") is names
        assert solvers.route_options("CLARABEL") is clarabel_solver.OPTIONS
        assert solvers.route_options("ECOS_BB") is ecos_solver.OPTIONS  # an alias of NATIVE_BACKEND_OF
        assert solvers.route_options("PROXQP") is solvers.backend("proxsuite").options
    finally:
        solvers.unregister("slsqp-test")
        solvers.unregister("glpk")


def test_a_registered_backend_joins_no_heavy_study_unasked():
    new = Backend(name="light-socp-test", problem_classes=frozenset({"SOCP", "QP"}), version=lambda: "1",
                  solve=lambda p, s: None, options=OptionNames(), distribution=None)
    before = (scaling.default_solvers(), timing.native_socp_backends())
    solvers.register(new)
    try:
        assert new.native and new.cost == "light"  # what used to put a backend into both studies
        assert (scaling.default_solvers(), timing.native_socp_backends()) == before
    finally:
        solvers.unregister("light-socp-test")


def test_accuracy_facts_are_typed_and_validated():
    """``Backend.accuracy`` (what the backend battery expects of a backend) takes a mapping or pairs, stays
    hashable, and refuses a tolerance outside (0, 1e-3] or a fact that is not a string, naming the field."""
    acc = Accuracy(tight_options={"eps": 1e-12}, tight_t_rel=5e-5)
    assert acc.tight_options == (("eps", 1e-12),) and acc.tight == {"eps": 1e-12} and hash(acc)
    assert Accuracy(tight_options=(("eps", 1e-12),)) == acc.__class__(tight_options={"eps": 1e-12})
    assert Accuracy().tight == {} and Accuracy().high_t_rel == HIGH_T_REL
    bad = {"tight_t_rel": 0.0, "high_t_rel": 1.0, "qp_tol": float("nan"), "tight_options": [("eps",)],
           "lp_shortfall": None, "qp_check_shortfall": 3, "qp_inequality_shortfall": b"x"}
    for field, value in bad.items():
        with pytest.raises(ValueError, match=f"Accuracy.{field} must be"):
            Accuracy(**{field: value})
    with pytest.raises(ValueError, match="Accuracy.qp_tol must be a number"):
        Accuracy(qp_tol=True)
    with pytest.raises(ValueError, match="'x': accuracy must be an Accuracy, got dict"):
        Backend(name="x", problem_classes=frozenset({"QP"}), version=lambda: "1", solve=lambda p, s: None,
                accuracy={"qp_tol": 1e-5})
    with pytest.raises(ValueError, match="'x': cost must be one of"):
        Backend(name="x", problem_classes=frozenset({"QP"}), version=lambda: "1", solve=lambda p, s: None,
                cost="medium")


def test_every_declaration_states_its_accuracy_and_routes_inherit_their_native_backends():
    """Every registered backend (installed or not) carries an ``Accuracy``; a CVXPY route takes its native
    backend's tightest options and tight-solve tolerance (same solver, same names), with its own measured
    shortfalls (``cvxpy_solver.ROUTE_ACCURACY``) over them; the route of a solver with no native backend
    is held to the defaults."""
    reg = solvers.registry()
    assert all(isinstance(b.accuracy, Accuracy) for b in reg.values())
    for name, b in reg.items():
        if not name.startswith(cvxpy_solver.PREFIX):
            continue
        solver = name.removeprefix(cvxpy_solver.PREFIX).upper()
        native = solvers._native_of(solver)
        expected = Accuracy(**({} if native is None else {"tight_options": native.accuracy.tight_options,
                                                          "tight_t_rel": native.accuracy.tight_t_rel})
                            | cvxpy_solver.ROUTE_ACCURACY.get(solver, {}))
        assert b.accuracy == expected, name
        assert b.unknown_option_error == cvxpy_solver.UNKNOWN_OPTION_ERROR.get(solver, "")
    assert reg["cvxpy-clarabel"].accuracy.tight == clarabel_solver.BACKEND.accuracy.tight != {}
    assert reg["cvxpy-ecos"].accuracy.tight == ecos_solver.BACKEND.accuracy.tight != {}
    assert reg["cvxpy-scs"].accuracy.qp_check_shortfall and not solvers.backend("scs").accuracy.qp_check_shortfall
