"""The result of one hand-eye method on one motion set, whatever the method (conic, NLP, closed form)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .geometry import make_transform
from .status import OK_STATUSES


@dataclass(frozen=True, eq=False)
class Estimate:
    """X = C_T_E of ``A X = X B`` (see :mod:`formulations.motions`) and how it was obtained.

    Times are seconds: ``build_s`` = problem construction (cone data assembly; CasADi ``nlpsol`` build),
    ``solve_s`` = the solver's own reported solve time (wall time of the solve call where the solver
    reports none), ``total_s`` = wall time data → X. ``status`` is one of
    :data:`formulations.status.STATUSES` (``optimal`` for closed forms that returned a finite answer).
    ``residuals`` are the per-motion residuals of the method's own formulation (or None), for the motions
    listed in ``info["kept"]`` when the method drops some.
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
    info: Mapping[str, object] = field(default_factory=dict)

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
    return Estimate(np.full((3, 3), np.nan), nan3, method, solver, status, info={"message": message},
                    **times)
