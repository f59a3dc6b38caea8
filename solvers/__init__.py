"""Conic and QP backends behind one interface (see :mod:`solvers.base`).

``BACKENDS`` maps a backend name to its module (``".module"``) or to a CVXPY solver
(``".cvxpy_solver:NAME"``); adding a backend is one module and one line here. Every solver CVXPY reports
as installed is added as ``cvxpy-<name>`` automatically (:func:`registry`). ``available_solvers`` lists
the importable ones (computed on first use, since finding CVXPY's solvers imports CVXPY).
``solve(data, name, settings)`` dispatches, refuses a problem class the backend does not take before
solving, and attaches the independent residual check (:mod:`solvers.verify`) to the answer.
"""

from __future__ import annotations

import dataclasses
import importlib
from functools import cache
from typing import Any

from handeye_bench.formulations.cone import ConeData
from handeye_bench.formulations.errors import HandEyeError, ProblemClassError

from .base import PROFILES, STATUSES, Settings, Solution, failure, guarded

#: name → module path (relative to this package), or module:CVXPY-solver. Order = display order.
BACKENDS: dict[str, str] = {
    "clarabel": ".clarabel_solver",
    "ecos": ".ecos_solver",
    "scs": ".scs_solver",
    "sedumi": ".sedumi_solver",
    "proxsuite": ".proxsuite_solver",
    "qoco": ".qoco_solver",
    "osqp": ".osqp_solver",
    "piqp": ".piqp_solver",
    "daqp": ".daqp_solver",
    "highs": ".highs_solver",
    "cvxpy-clarabel": ".cvxpy_solver:CLARABEL",
    "cvxpy-ecos": ".cvxpy_solver:ECOS",
    "cvxpy-scs": ".cvxpy_solver:SCS",
}


@cache
def registry() -> dict[str, str]:
    """``BACKENDS`` plus one ``cvxpy-<name>`` entry per further solver CVXPY has installed."""
    from . import cvxpy_solver

    reg = dict(BACKENDS)
    for solver in cvxpy_solver.installed():
        reg.setdefault(cvxpy_solver.PREFIX + solver.lower(), f".cvxpy_solver:{solver}")
    return reg


@cache
def backend(name: str) -> Any:
    """The backend ``name``: a module (or a CVXPY backend object) with NAME, PROBLEM_CLASSES, version()
    and solve(data, settings). Raises HandEyeError for an unknown name."""
    target = BACKENDS.get(name)
    if target is None and name.startswith("cvxpy-"):
        target = registry().get(name)
    if target is None:
        raise HandEyeError(f"unknown solver {name!r}: known solvers are {', '.join(registry())}")
    module, _, inner = target.partition(":")
    mod = importlib.import_module(module, __name__)
    return mod.backend_for(inner) if inner else mod


def is_available(name: str) -> bool:
    try:
        return _installed_version(name) is not None
    except ImportError:
        return False


@cache
def _available() -> tuple[str, ...]:
    return tuple(n for n in registry() if is_available(n))


@dataclasses.dataclass(frozen=True)
class BackendInfo:
    """One row of :func:`solver_table`."""

    name: str
    version: str | None
    importable: bool
    problem_classes: tuple[str, ...]

    def as_dict(self) -> dict[str, object]:
        return {"name": self.name, "version": self.version, "importable": self.importable,
                "problem_classes": list(self.problem_classes)}


def solver_table() -> list[BackendInfo]:
    """Every registered backend: name, version (None if missing), importable, problem classes."""
    rows = []
    for name in registry():
        try:
            mod = backend(name)
            ver, classes = mod.version(), tuple(sorted(mod.PROBLEM_CLASSES))
        except ImportError:
            ver, classes = None, ()
        rows.append(BackendInfo(name, ver, ver is not None, classes))
    return rows


@cache
def _installed_version(name: str) -> str | None:
    # Package metadata look-ups cost ~0.3 ms; a backend's version does not change within a process.
    return backend(name).version()


def solve(data: ConeData, name: str, settings: Settings | None = None, check: bool = True) -> Solution:
    """Solve ``data`` with backend ``name`` and attach the independent check (``Solution.check``).

    ``check=False`` skips the check, for callers that time the solve and run :func:`attach_check` after
    their timer stops (the check is verification, not part of data → X).

    Raises ``ProblemClassError`` before solving when the backend does not take ``data.problem_class``,
    and ``HandEyeError`` for an unknown or uninstalled backend; never raises for solver failures (a
    solver that raises, returns NaN or hits a limit gives a failure record, see ``guarded``).
    """
    settings = settings or Settings()
    mod = backend(name)
    if data.problem_class not in mod.PROBLEM_CLASSES:
        takes = "/".join(sorted(mod.PROBLEM_CLASSES)) or "no"
        raise ProblemClassError(f"solver {name!r} takes {takes} problems, not {data.problem_class}")
    if _installed_version(name) is None:
        raise HandEyeError(f"solver {name!r} is not installed")
    sol = guarded(name, mod.solve, data, settings)
    return attach_check(data, sol, settings) if check else sol


def default_solver(problem_class: str) -> str:
    """The backend a method uses for ``problem_class`` ("LP", "SOCP", "QP") when the caller names none."""
    return "clarabel"


def attach_check(data: ConeData, sol: Solution, settings: Settings) -> Solution:
    """``sol`` with the independent residual check of :mod:`solvers.verify` attached (never raises)."""
    from .verify import verify

    name = sol.solver
    try:
        return dataclasses.replace(sol, check=verify(data, sol, settings))
    except Exception as exc:  # noqa: BLE001 — a check that cannot run must not stop the caller either
        return failure(name, "error", f"check failed: {type(exc).__name__}: {exc}", sol.wall_s,
                       sol.raw_status)


def __getattr__(attr: str):
    # ``available_solvers`` is computed on first access (PEP 562): finding CVXPY's solvers imports CVXPY,
    # which should not slow down every ``import solvers``.
    if attr == "available_solvers":
        return list(_available())
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


__all__ = ["BACKENDS", "PROFILES", "STATUSES", "BackendInfo", "Settings", "Solution", "available_solvers",
           "attach_check", "backend", "default_solver", "is_available", "registry", "solve", "solver_table"]
