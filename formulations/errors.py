"""Errors raised on bad or degenerate input; the CLI turns them into one-line messages and exit code 2."""

from __future__ import annotations


class HandEyeError(ValueError):
    """Base class of every user-facing error of the package (bad data, degenerate motions, bad config)."""


class DegenerateMotionError(HandEyeError):
    """The motions do not determine X (too few, or all rotation axes parallel: κ_t below the threshold)."""

    def __init__(self, message: str, kappa: float | None = None, n_motions: int | None = None):
        super().__init__(message)
        self.kappa = kappa
        self.n_motions = n_motions


class ProblemClassError(HandEyeError):
    """A backend was asked for a problem class (SOCP, QP, NLP) it does not take."""
