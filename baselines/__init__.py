"""Baselines: closed forms, CasADi/Ipopt nonlinear L2 fits, the OpenCV peer adapter.

``registry()`` returns the baseline methods as :class:`bench.methods`-compatible entries; the
dependency points one way (baselines → formulations), so this package never imports ``bench``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class BaselineMethod:
    """One baseline: ``run(motions, options) -> Estimate`` where options is a dict of method options
    (``start``, ``seed``, ``max_iter``, ``time_limit``, ...). ``available()`` is False when an optional
    dependency (OpenCV) is missing; such methods are listed as unavailable, not errors."""

    name: str
    family: str  # "closed-form" | "nonlinear" | "nlp" | "opencv"
    solver: str  # "closed-form" | "ipopt" | "opencv"
    run: Callable
    available: Callable[[], bool]
    formulation: str | None = None
    description: str = ""


def registry() -> dict[str, BaselineMethod]:
    """All baseline methods by name (filled in by the modules of this package)."""
    return {}
