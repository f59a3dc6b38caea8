"""The backend registry as a user sees it: ``solvers.solver_table()`` and ``handeye-bench solvers``, in the
display order of ``solvers.BACKENDS`` (the per-backend battery is tests/solvers/test_backends.py)."""

from __future__ import annotations

import json

from handeye_bench.bench.cli import main

from handeye_bench import solvers


def test_registry_and_table() -> None:
    names = [r.name for r in solvers.solver_table()]
    assert names[:5] == ["clarabel", "ecos", "scs", "sedumi", "proxsuite"]
    assert {"cvxpy-clarabel", "cvxpy-ecos", "cvxpy-scs"} <= set(names)
    for r in solvers.solver_table():
        assert r.importable == (r.name in solvers.available_solvers)
        assert set(r.as_dict()) == {"name", "version", "importable", "problem_classes"}
    assert solvers.backend("proxsuite").problem_classes == frozenset({"QP"})
    assert "QP" not in solvers.backend("ecos").problem_classes


def test_solvers_command(capsys) -> None:
    assert main(["solvers", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == [r.name for r in solvers.solver_table()]
    assert all(set(r) == {"name", "version", "importable", "problem_classes"} for r in rows)
    assert next(r for r in rows if r["name"] == "proxsuite")["problem_classes"] == ["QP"]
    assert main(["solvers"]) == 0
    out = capsys.readouterr().out
    assert "clarabel" in out and "cvxpy-scs" in out
