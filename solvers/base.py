"""The uniform backend interface: settings in, one normalised ``Solution`` out.

Every backend (one file per solver, in the spirit of qpsolvers) ends with one declaration
(:class:`solvers.declaration.Backend`) naming its ``solve(problem: ConicProblem, settings: Settings) ->
Solution``. ``solve`` never raises for solver trouble: a solver that raises, returns NaN or hits a limit
gives a ``Solution`` with a failure status. A backend never knows which formulation it solves.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from importlib.metadata import PackageNotFoundError, version

import numpy as np
from handeye_bench.formulations.status import OK_STATUSES, STATUSES, Status, usable

__all__ = ["DEFAULT_CHECK_TOL", "Check", "PROFILES", "STATUSES", "FrozenOptions", "Settings", "Solution", "Status",
           "Tolerance", "dist_version", "failure", "guarded"]


@dataclass(frozen=True)
class Tolerance:
    """Absolute and relative feasibility / gap tolerances of a settings profile."""

    abs: float
    rel: float


#: Settings profiles (like qpbenchmark): ``default`` keeps each solver's own defaults; its tolerance is
#: what the independent residual check uses for it.
PROFILES: dict[str, Tolerance | None] = {
    "default": None,
    "high": Tolerance(1e-9, 0.0),
    "low": Tolerance(1e-3, 1e-3),
}
#: Tolerance the independent check assumes for the ``default`` profile.
DEFAULT_CHECK_TOL = Tolerance(1e-7, 1e-7)


class FrozenOptions(Mapping[str, object]):
    """A read-only copy of a solver-options mapping: changing the caller's dict afterwards changes nothing
    here, so a key computed from it (``Settings.cache_key``) cannot go stale."""

    __slots__ = ("_items",)

    def __init__(self, options: Mapping[str, object] | None = None) -> None:
        self._items = dict(options or {})

    def __getitem__(self, key: str) -> object:
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"FrozenOptions({self._items!r})"

    def __reduce__(self):
        return FrozenOptions, (self._items,)


@dataclass(frozen=True)
class Settings:
    """Solver settings: a profile name, an optional time limit (s) and iteration cap, solver options, and
    whether a backend may reuse its solver across solves of one structure (``reuse``).

    ``options`` are passed to the backend unchanged under its own names, after the profile's options, so
    they override them; they are copied into a read-only :class:`FrozenOptions` on construction.
    ``time_limit`` and ``max_iter`` are mapped to each backend's own option where it has one (its
    declaration's ``options``); where it has none the solve notes that in ``Solution.message``.
    """

    profile: str = "default"
    time_limit: float | None = None
    options: Mapping[str, object] = field(default_factory=dict)
    verbose: bool = False
    max_iter: int | None = None
    #: Let a backend keep its solver object for the next solve of the same sparsity structure and only
    #: update the values, where that gives the same bits as a fresh solve (QOCO); others ignore it.
    reuse: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.options, FrozenOptions):
            object.__setattr__(self, "options", FrozenOptions(self.options))
        if self.profile not in PROFILES:
            raise ValueError(f"unknown settings profile {self.profile!r}: use one of {sorted(PROFILES)}")

    @cached_property
    def cache_key(self) -> tuple | None:
        """A hashable key of everything that decides a solver's options (profile, limits, verbosity,
        options; not ``reuse``), or None when an option value is unhashable. Keys the per-settings caches
        of the backends (option tables, kept solvers); computed once per Settings (they are frozen, and so
        are their options)."""
        key = (self.profile, self.time_limit, self.max_iter, self.verbose, tuple(self.options.items()))
        try:
            hash(key)
        except TypeError:
            return None
        return key

    @property
    def tolerance(self) -> Tolerance | None:
        return PROFILES[self.profile]

    @property
    def check_tolerance(self) -> Tolerance:
        return self.tolerance or DEFAULT_CHECK_TOL


@dataclass(frozen=True)
class Check:
    """Independently recomputed residuals of one answer (∞-norms, data units) and the verdict.

    ``dual_res``, ``dual_cone_res`` and ``gap`` are None when the backend returned no dual ``y``.
    ``success`` applies the tolerance rule of :mod:`solvers.verify`; ``certified`` says whether it
    covers optimality (duals available) or only primal feasibility; ``reason`` names the first failed
    bound ("" on success).
    """

    primal_res: float
    primal_scale: float
    dual_res: float | None
    dual_cone_res: float | None
    dual_scale: float | None
    gap: float | None
    gap_scale: float | None
    primal_objective: float
    tolerance: Tolerance
    success: bool
    certified: bool
    reason: str = ""

    def as_dict(self) -> dict[str, object]:
        return {"primal_res": self.primal_res, "dual_res": self.dual_res, "dual_cone_res": self.dual_cone_res,
                "gap": self.gap, "success": self.success, "certified": self.certified, "reason": self.reason,
                "tol_abs": self.tolerance.abs, "tol_rel": self.tolerance.rel}


@dataclass(frozen=True, eq=False)
class Solution:
    """One backend's answer in one normalised record.

    ``z`` is the primal vector, ``y`` the dual of ``A z + s = b`` in the canonical cone order (None where
    the backend gives none), ``s`` the slack. Times are seconds: ``setup_s``/``solve_s`` as the solver
    reports them (None where it reports nothing; a backend whose solver reports no setup time may put
    the measured wall of its constructor in ``setup_s`` and says so with ``setup_reported=False`` in its
    declaration),
    ``wall_s`` measured around the whole backend call.
    ``check`` is filled by :func:`solvers.verify.verify` with independently recomputed residuals.
    """

    solver: str
    status: Status
    raw_status: str
    z: np.ndarray | None
    objective: float
    iterations: int | None
    setup_s: float | None
    solve_s: float | None
    wall_s: float
    y: np.ndarray | None = None
    s: np.ndarray | None = None
    message: str = ""
    compile_s: float | None = None
    check: Check | None = None

    @property
    def verified(self) -> bool:
        """The independent check (:mod:`solvers.verify`) passed: residuals within profile tolerance ×10."""
        return self.check is not None and self.check.success

    @property
    def solver_time_s(self) -> float:
        """The solver-reported solve time, or the wall time of the backend call where it reports none."""
        return self.solve_s if self.solve_s is not None else self.wall_s

    @property
    def ok(self) -> bool:
        """A usable primal answer (the one meaning of ``ok``: :func:`formulations.status.usable`)."""
        return usable(self.status, self.z)


def failure(solver: str, status: Status, message: str, wall_s: float, raw_status: str = "") -> Solution:
    """A failure record (nothing usable came back)."""
    return Solution(solver, status, raw_status or status, None, float("nan"), None, None, None, wall_s,
                    message=message)


def guarded(name: str, func, data, settings: Settings) -> Solution:
    """Run ``func(data, settings)`` and turn any exception or non-finite answer into a failure record."""
    t0 = time.perf_counter()
    try:
        sol = func(data, settings)
    except Exception as exc:  # noqa: BLE001 — a backend failure must not stop the caller
        return failure(name, "error", f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)
    bad_z = sol.z is not None and not np.isfinite(sol.z).all()
    if sol.status in OK_STATUSES and (sol.z is None or bad_z):
        return Solution(name, "error", sol.raw_status, None, float("nan"), sol.iterations, sol.setup_s,
                        sol.solve_s, sol.wall_s, message="solver returned no or non-finite values",
                        compile_s=sol.compile_s)
    return sol


def dist_version(dist: str) -> str | None:
    """Installed version of the distribution ``dist`` (its package metadata), or None when missing."""
    try:
        return version(dist)
    except PackageNotFoundError:
        return None
