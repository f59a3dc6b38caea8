"""Conic and QP backends behind one interface (see :mod:`solvers.base`).

``BACKENDS`` maps a backend name to its module; adding a backend is one module and one line here.
``available_solvers`` lists the importable ones. ``solve(data, name, settings)`` dispatches, refuses a
problem class the backend does not take before solving, and attaches the independent residual check.
"""

from __future__ import annotations

import importlib
from functools import cache
from types import ModuleType

from formulations.cone import ConeData
from formulations.errors import HandEyeError, ProblemClassError

from .base import PROFILES, STATUSES, Settings, Solution, guarded

#: name → module path (relative to this package). Order = display order.
BACKENDS: dict[str, str] = {
    "clarabel": ".clarabel_solver",
}


@cache
def backend(name: str) -> ModuleType:
    """The module of backend ``name`` (ImportError when its package is missing)."""
    if name not in BACKENDS:
        raise HandEyeError(f"unknown solver {name!r}: known solvers are {', '.join(BACKENDS)}")
    return importlib.import_module(BACKENDS[name], __name__)


def is_available(name: str) -> bool:
    try:
        return backend(name).version() is not None
    except ImportError:
        return False


available_solvers: list[str] = [n for n in BACKENDS if is_available(n)]


def solve(data: ConeData, name: str, settings: Settings | None = None) -> Solution:
    """Solve ``data`` with backend ``name``; never raises for solver failures (see ``guarded``)."""
    settings = settings or Settings()
    mod = backend(name)
    if data.problem_class not in mod.PROBLEM_CLASSES:
        raise ProblemClassError(
            f"solver {name!r} takes {'/'.join(sorted(mod.PROBLEM_CLASSES))} problems, not {data.problem_class}")
    if mod.version() is None:
        raise HandEyeError(f"solver {name!r} is not installed")
    return guarded(name, mod.solve, data, settings)


__all__ = ["BACKENDS", "PROFILES", "STATUSES", "Settings", "Solution", "available_solvers", "backend",
           "is_available", "solve"]
