"""MOSEK as an optional backend (solvers/mosek_solver.py): without a licence it is "not available", skipped
with a one-line reason, never a failed run; with one it solves like every backend."""

from __future__ import annotations

import pytest
from handeye_bench.bench.availability import unavailable_note
from handeye_bench.bench.config import load_config
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.solvers import mosek_solver
from handeye_bench.solvers.base import Settings

from handeye_bench import solvers
from tests.bench.test_cbf import _first_problem
from tests.conftest import tiny_config, write_config

mosek = pytest.importorskip("mosek", reason="the [mosek] extra is not installed")
LICENSED = mosek_solver.unavailable_reason() is None

BACKENDS_STUDY = {"name": "b", "kind": "backends", "methods": ["linf-dq"], "solvers": ["clarabel", "mosek"]}
STUDY = tiny_config(BACKENDS_STUDY)


@pytest.mark.skipif(LICENSED, reason="a MOSEK licence is present here")
def test_without_a_licence_mosek_is_not_available_with_the_reason(tmp_path) -> None:
    assert mosek_solver.unavailable_reason() == "not available: no MOSEK licence"
    assert mosek_solver.version() is None and not solvers.is_available("mosek")
    assert unavailable_note("mosek") == "not available: no MOSEK licence"
    # CVXPY lists an importable MOSEK whatever the licence: its route is left out, so `cvxpy-*` globs of
    # studies and test sets do not gain a backend whose every solve would fail
    assert "cvxpy-mosek" not in solvers.registry()
    # a real solve meets the real licence error, mapped to the same reason (never a traceback)
    sol = mosek_solver.solve(_first_problem("small", "linf-dq"), Settings())
    assert sol.status == "error" and sol.message == "not available: no MOSEK licence"
    # a study skips it with the reason; without skip_unavailable it is one error naming it
    p = write_config(tmp_path, tiny_config({**BACKENDS_STUDY, "skip_unavailable": True}))
    cfg = load_config(p)
    assert cfg.studies[0].solvers == ("clarabel",)
    assert cfg.skipped == ("study 'b': solver 'mosek' not available: no MOSEK licence",)
    p.write_text(STUDY)
    with pytest.raises(HandEyeError, match="solver 'mosek' is not available: no MOSEK licence"):
        load_config(p)


@pytest.mark.skipif(not LICENSED, reason="no MOSEK licence here")
@pytest.mark.parametrize("method", ["linf-dq", "l2-dq", "sdp-kron"])
def test_with_a_licence_mosek_solves_to_clarabels_optimum(method) -> None:
    p = _first_problem("small", method)
    a, b = solvers.solve(p, "clarabel"), solvers.solve(p, "mosek")
    assert a.ok and b.ok and b.verified
    assert abs(a.objective - b.objective) <= 1e-6 * max(1.0, abs(a.objective))
