"""The result of one hand-eye method on one motion set, whatever the method (conic, NLP, closed form)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import make_transform
from .selection import SelectionRound
from .status import OK_STATUSES


@dataclass(frozen=True, eq=False)
class ActiveSetReport:
    """How the active-set strategy reached its answer (see :mod:`formulations.active_set`).

    ``working_set`` = input motion indices of the last working set; ``history`` = one
    (working-set size, δ_W, max residual) per round (SOCP objective units); ``gap_rel`` =
    (upper − lower) / lower; ``model_s`` = seconds to build the residual model.
    """

    converged: bool
    working_set: np.ndarray
    history: tuple[tuple[int, float, float], ...]
    gap_rel: float
    model_s: float

    @property
    def working_set_size(self) -> int:
        return int(len(self.working_set))


@dataclass(frozen=True, eq=False)
class Estimate:
    """X = C_T_E of ``A X = X B`` (see :mod:`formulations.motions`) and how it was obtained.

    Times are seconds: ``build_s`` = problem construction (cone data assembly; CasADi ``nlpsol`` build),
    ``solve_s`` = the solver's own reported solve time (wall time of the solve call where the solver
    reports none), ``total_s`` = wall time data → X. ``status`` is one of
    :data:`formulations.status.STATUSES` (``optimal`` for closed forms that returned a finite answer).
    ``residuals`` are the per-motion residuals of the method's own formulation (or None), for the motions
    listed in ``kept`` when the method drops some.

    Optional fields (None where the method has no such thing):

    - ``message``: why the estimate failed, or the strategy's note on an inexact certificate.
    - ``raw_status``: the backend's (or Ipopt's) own status string.
    - ``kept``: input motion indices the answer uses; ``removed`` / ``dropped``: motions removed by
      Algorithm 1 / left out by the formulation inside it (``--select``).
    - ``rounds``: number of solves (Algorithm 1 rounds, or active-set rounds); ``selection_rounds``:
      Algorithm 1's per-round record.
    - ``lower_bound`` ≤ optimum ≤ ``upper_bound`` (active set; SOCP objective units); ``active_set``: the
      rest of its record.
    - ``setup_s`` / ``compile_s`` / ``wall_solver_s``: what the backend reports besides ``solve_s``
      (seconds); ``check``: the independent re-check of the answer (:func:`solvers.attach_check`),
      ``check_s`` its wall time (s; not part of ``total_s``).
    - ``cache_hit``: the CasADi problem was reused; ``start``: the starting point a local method ran from;
      ``constraint_violation``: how far a nonlinear method's raw solution is off its manifold.
    """

    R: np.ndarray
    t: np.ndarray
    method: str
    solver: str
    status: str
    objective: float = float("nan")
    iterations: int | None = None
    build_s: float = 0.0
    solve_s: float = 0.0
    total_s: float = 0.0
    residuals: np.ndarray | None = None
    message: str = ""
    raw_status: str | None = None
    kept: np.ndarray | None = None
    removed: np.ndarray | None = None
    dropped: np.ndarray | None = None
    rounds: int | None = None
    selection_rounds: tuple[SelectionRound, ...] = ()
    lower_bound: float | None = None
    upper_bound: float | None = None
    active_set: ActiveSetReport | None = None
    setup_s: float | None = None
    compile_s: float | None = None
    wall_solver_s: float | None = None
    check: object | None = None
    check_s: float | None = None
    cache_hit: bool | None = None
    start: str | None = None
    constraint_violation: float | None = None

    @property
    def X(self) -> np.ndarray:
        return make_transform(self.R, self.t)

    @property
    def ok(self) -> bool:
        return self.status in OK_STATUSES and bool(
            np.all(np.isfinite(self.R)) and np.all(np.isfinite(self.t)))


def failed(method: str, solver: str, status: str, message: str, **times: float) -> Estimate:
    """An Estimate carrying no answer (NaN X) and the reason."""
    nan3 = np.full(3, np.nan)
    return Estimate(np.full((3, 3), np.nan), nan3, method, solver, status, message=message, **times)
