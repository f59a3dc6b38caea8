"""The one status vocabulary of every method and backend, and which statuses carry a usable answer.

Neutral (imports nothing of the package): backends (:mod:`solvers`), baselines, results
(:class:`formulations.result.Estimate`) and the benchmark's records all use these names.
"""

from __future__ import annotations

from typing import Literal

Status = Literal["optimal", "inaccurate", "infeasible", "max_iter", "time_limit", "error"]
#: Every status, in display order.
STATUSES: tuple[Status, ...] = ("optimal", "inaccurate", "infeasible", "max_iter", "time_limit", "error")
#: Statuses whose answer is usable (a finite primal answer comes with them).
OK_STATUSES: frozenset[Status] = frozenset({"optimal", "inaccurate"})
#: Statuses with nothing usable (the solver said so, a limit was hit, or it failed).
FAILED_STATUSES: frozenset[Status] = frozenset(STATUSES) - OK_STATUSES
