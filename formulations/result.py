"""The result of one hand-eye method on one motion set, whatever the method (conic, NLP, closed form)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import make_transform
from .selection import SelectionRound
from .status import usable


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


@dataclass(frozen=True)
class Certificate:
    """A global-optimality certificate of one L2 answer (:mod:`handeye_bench.certify` states the rule).

    ``lower_bound`` ℓ on the global minimum of the method's own cost (from its SDP relaxation, solved on
    ``solver``), ``cost`` f of the certified point (same units), ``gap`` = f − ℓ, ``relative_gap`` =
    gap / max(|f|, 1e-12), ``is_global``: the relaxation passed the independent check and gap ≤
    ``tolerance``; ``verified``: the relaxation passed the check; ``eig_ratio`` = λ₂/λ₁ of the
    relaxation's matrix (a diagnostic only); ``solve_s`` the relaxation's solve time (s). Non-finite
    numbers (a failed relaxation) are NaN. ``via``: how the bound was obtained, ``"kkt"`` (the Lagrange
    multipliers of the local answer and one smallest-eigenvalue test, no SDP solved; ``solver`` is then
    "kkt" and ``eig_ratio`` NaN) or ``"sdp"`` (the relaxation solved); ``kkt_lambda_min``: λ_min of the
    KKT certificate matrix when that test ran (None otherwise); ``t_max``: the translation norm (length unit
    of the data) up to which ``lower_bound`` is proven — inf where it holds for every feasible point (always
    for hd, zs, nlp-kron), finite for the dual-quaternion costs where λ_min < 0 (docs/mathematics.md §11.4):
    a certificate with a finite ``t_max`` proves the answer global among the X with |t| ≤ t_max only.
    """

    lower_bound: float
    cost: float
    gap: float
    relative_gap: float
    is_global: bool
    solver: str
    tolerance: float
    verified: bool
    eig_ratio: float
    solve_s: float
    via: str = "sdp"
    kkt_lambda_min: float | None = None
    t_max: float = float("inf")

    def as_dict(self) -> dict[str, object]:
        """The JSON form (``calibrate --json``): keys lower_bound, cost, gap, relative_gap, global,
        solver, tolerance, relaxation_verified, eig_ratio, solve_s, via, kkt_lambda_min, t_max (None: the
        bound holds for every translation); NaN as None."""
        def num(v: float) -> float | None:
            return float(v) if np.isfinite(v) else None

        return {"lower_bound": num(self.lower_bound), "cost": num(self.cost), "gap": num(self.gap),
                "relative_gap": num(self.relative_gap), "global": self.is_global, "solver": self.solver,
                "tolerance": self.tolerance, "relaxation_verified": self.verified,
                "eig_ratio": num(self.eig_ratio), "solve_s": self.solve_s, "via": self.via,
                "kkt_lambda_min": None if self.kkt_lambda_min is None else num(self.kkt_lambda_min),
                "t_max": None if not np.isfinite(self.t_max) else float(self.t_max)}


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
    - ``certificate``: the global-optimality :class:`Certificate` of an ``sdp-*`` answer;
      ``relaxation_X``: the (R, t) read from its relaxation before the local refinement.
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
    certificate: Certificate | None = None
    relaxation_X: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def X(self) -> np.ndarray:
        return make_transform(self.R, self.t)

    @property
    def ok(self) -> bool:
        """A usable answer (the one meaning of ``ok``: :func:`formulations.status.usable`)."""
        return usable(self.status, self.R, self.t)


def failed(method: str, solver: str, status: str, message: str, **times: float) -> Estimate:
    """An Estimate carrying no answer (NaN X) and the reason."""
    nan3 = np.full(3, np.nan)
    return Estimate(np.full((3, 3), np.nan), nan3, method, solver, status, message=message, **times)
