"""Conic and QP backends behind one interface (see :mod:`solvers.base` and :mod:`solvers.declaration`).

``BACKENDS`` is the registry: one :class:`~solvers.declaration.Backend` declaration per native backend,
each from its own file; adding a backend is that file and one line here. Every solver CVXPY reports as
installed is added as a ``cvxpy-<name>`` route (:func:`registry`; ``cvxpy-clarabel``, ``cvxpy-ecos`` and
``cvxpy-scs`` are always listed). ``available_solvers`` lists the importable ones (computed on first use,
since finding CVXPY's solvers imports CVXPY). ``solve(problem, name, settings)`` dispatches, refuses a
problem class the backend does not take before solving, and attaches the independent residual check
(:mod:`solvers.verify`) to the answer. ``default_solver(problem_class)`` is the backend a method uses when
none is named.
"""

from __future__ import annotations

import copy
import dataclasses

from handeye_bench.formulations.conic import ConicProblem
from handeye_bench.formulations.errors import HandEyeError, ProblemClassError
from handeye_bench.formulations.status import FAILED_STATUSES, OK_STATUSES, STATUSES, Status

from . import (
    clarabel_solver,
    cvxopt_solver,
    cvxpy_solver,
    daqp_solver,
    ecos_solver,
    highs_solver,
    moreau_solver,
    mosek_solver,
    osqp_solver,
    piqp_solver,
    proxsuite_solver,
    qoco_solver,
    scs_solver,
    sdpa_solver,
    sedumi_solver,
)
from .base import PROFILES, Settings, Solution, failure, guarded
from .cache import BoundedCache
from .declaration import Backend, OptionNames
from .verify import verify as verify_solution

#: The registry: native backends, in display order.
BACKENDS: list[Backend] = [
    clarabel_solver.BACKEND,
    ecos_solver.BACKEND,
    scs_solver.BACKEND,
    sedumi_solver.BACKEND,
    proxsuite_solver.BACKEND,
    qoco_solver.BACKEND,
    osqp_solver.BACKEND,
    piqp_solver.BACKEND,
    daqp_solver.BACKEND,
    highs_solver.BACKEND,
    cvxopt_solver.BACKEND,
    sdpa_solver.BACKEND,
    moreau_solver.BACKEND,
    mosek_solver.BACKEND,
]
#: CVXPY solvers always listed as routes (``cvxpy-<name>``), installed or not, before the other installed ones.
CVXPY_ROUTES: tuple[str, ...] = ("CLARABEL", "ECOS", "SCS")

#: Generated cvxpy-* declarations (building one imports CVXPY), and installed versions per backend name
#: (a package-metadata look-up costs ~0.3 ms, and a version does not change within a process).
_ROUTES: BoundedCache[str, Backend] = BoundedCache("backends")
_VERSIONS: BoundedCache[str, tuple[str | None]] = BoundedCache("backends")


def register(backend: Backend) -> None:
    """Add ``backend`` to the registry (what the one line in :data:`BACKENDS` does, at run time)."""
    if is_registered(backend.name):
        raise HandEyeError(f"solver {backend.name!r} is already registered")
    BACKENDS.append(backend)
    _VERSIONS.pop(backend.name)


def unregister(name: str) -> None:
    """Remove the native backend ``name`` from the registry (the reverse of :func:`register`)."""
    BACKENDS[:] = [b for b in BACKENDS if b.name != name]
    _VERSIONS.pop(name)


def _native(name: str) -> Backend | None:
    for b in BACKENDS:
        if b.name == name:
            return b
    return None


def _route(solver: str) -> Backend:
    name = cvxpy_solver.PREFIX + solver.lower()
    def build() -> Backend:
        native = _native_of(solver)
        return cvxpy_solver.route(solver, route_options(solver), None if native is None else native.accuracy)

    return _ROUTES.get_or_build(name, build)


def route_options(solver: str) -> OptionNames | None:
    """The option names the route ``cvxpy-<solver>`` sends: :data:`cvxpy_solver.OPTIONS` where CVXPY names
    them differently, else those of its native backend (same solver, same names) — the registered backend
    named ``solver`` lower-cased, or the one :data:`cvxpy_solver.NATIVE_BACKEND_OF` names. Keyed by solver
    name only: a backend's ``distribution`` plays no part. None when there is no native backend."""
    key = solver.upper()
    if key in cvxpy_solver.OPTIONS:
        return cvxpy_solver.OPTIONS[key]
    native = _native_of(key)
    return native.options if native is not None else None


def _native_of(solver: str) -> Backend | None:
    """The native backend of CVXPY solver ``solver``: the registered backend named ``solver`` lower-cased,
    or the one :data:`cvxpy_solver.NATIVE_BACKEND_OF` names (None where there is none)."""
    key = solver.upper()
    native_name = cvxpy_solver.NATIVE_BACKEND_OF.get(key, key.lower())
    return _native(native_name) if native_name is not None else None


def registry() -> dict[str, Backend]:
    """Every backend by name: :data:`BACKENDS`, then the ``cvxpy-<name>`` routes (imports CVXPY)."""
    reg = {b.name: b for b in BACKENDS}
    for solver in (*CVXPY_ROUTES, *cvxpy_solver.installed()):
        route = _route(solver)
        reg.setdefault(route.name, route)
    return reg


def is_registered(name: str) -> bool:
    """Whether ``name`` is a backend of :func:`registry` (a ``cvxpy-*`` name makes CVXPY load)."""
    return _native(name) is not None or (name.startswith(cvxpy_solver.PREFIX) and name in registry())


def backend(name: str) -> Backend:
    """The declaration of backend ``name``. Raises HandEyeError for an unknown name."""
    b = _native(name)
    if b is None and name.startswith(cvxpy_solver.PREFIX):
        b = registry().get(name)
    if b is None:
        raise HandEyeError(f"unknown solver {name!r}: known solvers are {', '.join(registry())}")
    return b


def names_for(name: str) -> OptionNames:
    """The option names backend ``name`` declares (``cvxpy-<x>``: those of CVXPY solver X)."""
    return backend(name).options


def default_solver(problem_class: str) -> str:
    """The backend a method uses when none is named: the first registered native backend of light cost
    that takes ``problem_class`` and certifies infeasibility (so a failed solve says why)."""
    for b in BACKENDS:
        if b.native and b.cost == "light" and b.certifies_infeasibility and problem_class in b.problem_classes:
            return b.name
    raise HandEyeError(f"no registered backend takes {problem_class} problems")


def is_available(name: str) -> bool:
    """Whether ``name`` is a registered backend whose solver is installed (an unknown name is not)."""
    try:
        return _installed_version(name) is not None
    except (ImportError, HandEyeError):
        return False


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
    for name, b in registry().items():
        try:
            ver, classes = b.version(), tuple(sorted(b.problem_classes))
        except ImportError:
            ver, classes = None, ()
        rows.append(BackendInfo(name, ver, ver is not None, classes))
    return rows


def _installed_version(name: str) -> str | None:
    hit = _VERSIONS.get(name)
    if hit is None:
        hit = (backend(name).version(),)
        _VERSIONS.put(name, hit)
    return hit[0]


def solve(problem: ConicProblem, name: str, settings: Settings | None = None, check: bool = True) -> Solution:
    """Solve ``problem`` with backend ``name`` and attach the independent check (``Solution.check``).

    ``check=False`` skips the check, for callers that time the solve and run :func:`attach_check` after
    their timer stops (the check is verification, not part of data → X).

    Raises ``ProblemClassError`` before solving when the backend does not take ``problem.problem_class``,
    and ``HandEyeError`` for an unknown or uninstalled backend; never raises for solver failures (a
    solver that raises, returns NaN or hits a limit gives a failure record, see ``guarded``).
    """
    if not isinstance(problem, ConicProblem):
        raise TypeError(f"solvers.solve takes a ConicProblem (a HandEyeProblem's .conic), not {type(problem).__name__}")
    settings = settings or Settings()
    b = backend(name)
    if problem.problem_class not in b.problem_classes:
        takes = "/".join(sorted(b.problem_classes)) or "no"
        raise ProblemClassError(f"solver {name!r} takes {takes} problems, not {problem.problem_class}")
    if _installed_version(name) is None:
        raise HandEyeError(f"solver {name!r} is not installed")
    sol = guarded(name, b.solve, problem, settings)
    return attach_check(problem, sol, settings) if check else sol


def attach_check(problem: ConicProblem, sol: Solution, settings: Settings) -> Solution:
    """``sol`` with the independent residual check of :mod:`solvers.verify` attached (never raises)."""
    name = sol.solver
    try:
        out = copy.copy(sol)  # dataclasses.replace re-runs __init__ over 14 fields; the check is one
        object.__setattr__(out, "check", verify_solution(problem, sol, settings))
        return out
    except Exception as exc:  # noqa: BLE001 — a check that cannot run must not stop the caller either
        return failure(name, "error", f"check failed: {type(exc).__name__}: {exc}", sol.wall_s,
                       sol.raw_status)


def __getattr__(attr: str):
    # ``available_solvers`` is computed on first access (PEP 562): finding CVXPY's solvers imports CVXPY,
    # which should not slow down every ``import solvers``.
    if attr == "available_solvers":
        return list(_available())
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


__all__ = ["BACKENDS", "CVXPY_ROUTES", "FAILED_STATUSES", "OK_STATUSES", "PROFILES", "STATUSES", "Backend",
           "BackendInfo", "Settings", "Solution", "Status", "attach_check", "available_solvers", "backend",
           "default_solver", "is_available", "is_registered", "names_for", "register", "registry", "route_options",
           "solve",
           "solver_table", "unregister"]
