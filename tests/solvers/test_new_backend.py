"""Adding a backend is one declaration and one registry line: a throwaway backend declared here — a real
solver, the KKT system of an equality-constrained QP solved by numpy — is registered and runs through the
benchmark matrix (config validation, task expansion by problem class, the process-pool runner, the store)
with nothing else changed anywhere, and its answers agree with Clarabel's and pass the independent check."""

from __future__ import annotations

import time

import numpy as np
import pytest
from handeye_bench.bench import runner
from handeye_bench.bench.config import load_config
from handeye_bench.bench.executors import isolated, process_pool
from handeye_bench.bench.store import load_tasks
from handeye_bench.formulations.conic import ConicProblem
from handeye_bench.solvers.base import Settings, Solution, failure
from handeye_bench.solvers.declaration import Backend

from handeye_bench import solvers
from tests.conftest import tiny_config

NAME = "kkt-numpy"


def _solve(problem: ConicProblem, settings: Settings) -> Solution:
    """min ½zᵀPz + cᵀz s.t. A z = b: the KKT system [[P, Aᵀ], [A, 0]] [z; y] = [−c; b], one dense solve.
    Its y satisfies P z + Aᵀ y + c = 0, the canonical dual convention."""
    t0 = time.perf_counter()
    if problem.cones.nonneg or problem.cones.soc:
        return failure(NAME, "error", "kkt-numpy takes equality-constrained QPs only", time.perf_counter() - t0)
    n, k = problem.n, problem.m
    A = problem.A.toarray()
    K = np.block([[problem.P.toarray(), A.T], [A, np.zeros((k, k))]])
    zy = np.linalg.solve(K, np.concatenate([-problem.c, problem.b]))
    z, y = zy[:n], zy[n:]
    obj = 0.5 * float(z @ (problem.P @ z)) + float(problem.c @ z) + problem.offset
    wall = time.perf_counter() - t0
    return Solution(NAME, "optimal", "solved", z, obj, 1, None, wall, wall, y=y, s=np.zeros(k))


#: The whole backend: this declaration (a backend file would hold it and its solve) ...
KKT = Backend(name=NAME, problem_classes=frozenset({"QP"}), version=lambda: np.__version__, solve=_solve,
              certifies_infeasibility=False, description="equality-constrained QP by its KKT system (numpy)")

CONFIG = tiny_config({"name": "new-backend", "scenarios": ["s"], "methods": ["l2-dq", "l2-screw", "l2-kron", "linf-dq"],
                      "solvers": [NAME, "clarabel"], "profiles": ["high"]},
                     run={"seed": 3}, scenario={"name": "s", "sigma": [0.0, 0.02], "trials": 3})


@pytest.fixture
def registered(monkeypatch):
    """... plus its one registry line (``solvers.register`` at run time). Workers are forked here so they
    inherit it, as they inherit a backend listed in ``solvers.BACKENDS`` by importing the package."""
    monkeypatch.setattr(process_pool, "process_starter", lambda: isolated.process_starter("fork"))
    solvers.register(KKT)
    yield KKT
    solvers.unregister(NAME)


@pytest.mark.slow
def test_a_registered_backend_runs_through_the_matrix(registered, tmp_path) -> None:
    assert NAME in solvers.available_solvers and solvers.backend(NAME) is registered
    cfg_path = tmp_path / "c.toml"
    cfg_path.write_text(CONFIG)
    summary = runner.run(load_config(cfg_path), tmp_path / "s.sqlite", workers=2, progress=False)
    df = load_tasks(tmp_path / "s.sqlite")
    # 2 σ × 3 trials × (3 L2 methods × 2 solvers + linf-dq on clarabel only: the QP backend takes no SOCP)
    assert summary.n_tasks == len(df) == 2 * 3 * (3 * 2 + 1) and summary.n_failed == 0
    assert set(df.loc[df["method"] == "linf-dq", "solver"]) == {"clarabel"}
    mine = df[df["solver"] == NAME].set_index(["method", "sigma", "trial"]).sort_index()
    ref = df[(df["solver"] == "clarabel") & (df["family"] == "l2")].set_index(["method", "sigma", "trial"]).sort_index()
    assert len(mine) == 18 and (mine["status"] == "optimal").all() and (mine["check_ok"] == 1).all()
    np.testing.assert_allclose(mine["objective"], ref["objective"], rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(mine["e_R_fro"], ref["e_R_fro"], rtol=1e-5, atol=1e-9)
    noise_free = mine.xs(0.0, level="sigma")
    assert (noise_free["e_R_fro"] < 1e-9).all() and (noise_free["e_t_abs"] < 1e-9).all()


def test_unregistered_backend_is_unknown_again(registered) -> None:
    solvers.unregister(NAME)
    with pytest.raises(Exception, match=f"unknown solver '{NAME}'"):
        solvers.backend(NAME)
    solvers.register(KKT)  # for the fixture's teardown
    with pytest.raises(Exception, match="already registered"):
        solvers.register(KKT)
