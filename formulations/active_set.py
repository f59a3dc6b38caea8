"""Exact L∞ at scale by constraint generation (active set), for every L∞ formulation.

The L∞ problem ``δ* = min_x max_i ‖C_i x − d_i‖`` (under the formulation's normalisation rows) has an
optimum supported by a few motions (generically n_vars + 1). Constraint generation solves it on a small
working set W and grows W:

1. W ← a deterministic, well-spread initial set (evenly spaced indices, ``initial`` of them);
2. solve the SOCP on W: optimum δ_W at x_W. **δ_W ≤ δ*** (fewer constraints, same normalisation);
3. evaluate the residuals of *all* N motions at x_W (vectorised, :mod:`formulations.fast_residuals`):
   **max_i r_i(x_W) ≥ δ*** (x_W is feasible for the full problem);
4. stop when ``max_i r_i ≤ δ_W (1 + tol) + atol``; otherwise add the ``batch`` most violated motions
   (r_i > δ_W (1 + tol)) to W and go to 2.

W only grows, so δ_W is non-decreasing and the loop ends after at most ⌈N / batch⌉ rounds. The pair
(lower, upper) = (δ_W, max_i r_i(x_W)) is an optimality certificate for the returned x_W: its objective is
within the factor (1 + tol) of the optimum. Bounds are in the SOCP's objective units (the undivided
residuals; for Q and S divide by ‖q‖ to get the residual convention of :meth:`Blocks.residuals`).

Why step 3 evaluates all N residuals every round (measured on linf-dq at 10⁶ motions, 6 rounds): a screen
``r_i(x) ≤ r_i(x₀) + ‖C_i‖₂ ‖x − x₀‖`` from the last full pass x₀ (for Q and S ‖C_i‖₂ ≤ ½(s' + √(s'² + 4s²)),
s = |u⃗| + |v⃗|, s' = |u⃗'| + |v⃗'|) keeps over 99 % of the rows in rounds 2–5: x moves by 0.03–0.45 between
rounds, mostly along the ray q' + βq, while the rows' slack below the threshold is ~1e-2. With that ray taken
out (homogeneity: ``r_i(γx₀ + b[0; q₀] + Δ) ≤ |γ| r_i(x₀) + |b| ‖C_i[:3, :4] q₀‖ + ‖C_i‖₂ ‖Δ‖``) it keeps 7 % and
2 % of the rows in rounds 4 and 5: 4 full passes instead of 6, with bit-identical results. But the per-row
norms cost ~50 ms and each screen ~20 ms, against ~60 ms per pass saved: −17 ms CPU (median of 12 paired
calls, −1.5 %), within the noise. The last round needs the full pass anyway, for the returned residuals.

The algorithm knows no solver: it takes a ``solve`` callable mapping the working set's
:class:`~formulations.blocks.Blocks` to a :class:`WorkingSolve`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .blocks import Blocks
from .errors import HandEyeError
from .fast_residuals import ResidualModel

DEFAULT_INITIAL = 16
DEFAULT_BATCH = 16
#: Relative optimality gap at which the loop stops; IPM solvers return working-set optima to ~1e-8.
DEFAULT_TOL = 1e-6
#: Absolute slack for noise-free data, where δ* = 0 and the solver's δ_W is ~1e-9.
DEFAULT_ATOL = 1e-9


@dataclass(frozen=True)
class WorkingSolve:
    """What the ``solve`` callable returns for one working-set problem.

    ``z`` = [x; δ] (or None on failure); ``objective`` = δ_W; ``solve_s`` = solver-reported time,
    ``build_s`` = cone-data assembly time, ``iterations`` as reported.
    """

    ok: bool
    z: np.ndarray | None
    objective: float
    status: str
    solve_s: float = 0.0
    build_s: float = 0.0
    iterations: int | None = None
    message: str = ""


@dataclass(frozen=True, eq=False)
class ActiveSetResult:
    """Outcome of :func:`solve`: ``z`` of the last working-set solve, the bounds, and the history.

    ``converged`` is True when ``upper ≤ lower (1 + tol) + atol``; ``working_set`` are model indices.
    ``history`` has one (working-set size, δ_W, max residual) per round.
    """

    ok: bool
    status: str
    z: np.ndarray | None
    lower: float
    upper: float
    rounds: int
    working_set: np.ndarray
    converged: bool
    raw_residuals: np.ndarray | None
    solve_s: float
    build_s: float
    iterations: int
    history: list[tuple[int, float, float]] = field(default_factory=list)
    message: str = ""


def initial_set(n: int, k: int) -> np.ndarray:
    """k evenly spaced indices of 0..n−1 (all of them when n ≤ k): deterministic and spread over the
    recording, so consecutive (correlated) motions are not all picked."""
    if n <= k:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, k).round().astype(np.int64))


def most_violated(r: np.ndarray, threshold: float, in_set: np.ndarray, batch: int) -> np.ndarray:
    """Indices of up to ``batch`` motions outside the working set with r > threshold, largest first."""
    cand = r > threshold
    cand[in_set] = False
    idx = np.flatnonzero(cand)
    if len(idx) > batch:
        idx = idx[np.argpartition(r[idx], len(idx) - batch)[-batch:]]
    return idx[np.argsort(-r[idx])]


def solve(model: ResidualModel, solve_fn: Callable[[Blocks], WorkingSolve], *, initial: int = DEFAULT_INITIAL,
          batch: int = DEFAULT_BATCH, tol: float = DEFAULT_TOL, atol: float = DEFAULT_ATOL,
          max_rounds: int | None = None) -> ActiveSetResult:
    """Constraint generation on ``model`` (see the module docstring)."""
    if initial < 2 or batch < 1:
        raise HandEyeError(f"active set needs initial >= 2 and batch >= 1 (got {initial}, {batch})")
    if tol < 0 or atol < 0:
        raise HandEyeError("active-set tolerances must be >= 0")
    n = model.n
    W = initial_set(n, initial)
    in_set = np.zeros(n, dtype=bool)
    in_set[W] = True
    limit = max_rounds if max_rounds is not None else n // batch + 2
    lower, upper = 0.0, float("inf")
    history: list[tuple[int, float, float]] = []
    solve_s = build_s = 0.0
    iters = 0
    z = r = None
    for rounds in range(1, limit + 1):
        ws = solve_fn(model.blocks(W))
        solve_s += ws.solve_s
        build_s += ws.build_s
        iters += ws.iterations or 0
        if not ws.ok:
            return ActiveSetResult(False, ws.status, z, lower, upper, rounds, W, False, r, solve_s, build_s,
                                   iters, history, ws.message or f"working-set solve failed: {ws.status}")
        z = ws.z
        lower = max(lower, float(ws.objective))
        r = model.raw_residuals(z[: model.n_vars])
        upper = float(r.max())
        history.append((len(W), float(ws.objective), upper))
        threshold = lower * (1.0 + tol) + atol
        if upper <= threshold:
            return ActiveSetResult(True, ws.status, z, lower, upper, rounds, W, True, r, solve_s, build_s,
                                   iters, history)
        add = most_violated(r, threshold, in_set, batch)
        if not len(add):  # violators are all in W already: the solver's own accuracy limits the gap
            return ActiveSetResult(True, "inaccurate", z, lower, upper, rounds, W, False, r, solve_s,
                                   build_s, iters, history,
                                   "working-set solution violates its own constraints beyond tol")
        in_set[add] = True
        W = np.concatenate([W, add])
    return ActiveSetResult(True, "max_iter", z, lower, upper, limit, W, False, r, solve_s, build_s, iters,
                           history, f"no certificate within {limit} rounds")
