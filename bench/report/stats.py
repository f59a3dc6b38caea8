"""Paired statistics of two methods' per-trial errors: bootstrap ratio intervals and the sign test.

Pairs [choice]: trial k of method a and trial k of method b saw the same data (the same ``data_seed``: same
geometry and the same standard-normal noise draws, see :mod:`bench.tasks`), so the two error samples are
compared pair by pair (common random numbers), never as two independent samples.

Given n pairs ``(a_i, b_i)`` of non-negative errors (e.g. ``e_R_fro`` or ``e_t_rel`` of trial i, unitless):

* **RMS ratio** ``sqrt(mean a²) / sqrt(mean b²)``: the ratio of the paper's Fig. 2 aggregates
  (eqs. 20–21). **Median ratio** ``median(a) / median(b)``: the same for the per-trial medians, which a
  few trials in a wrong basin do not move. A ratio below 1 means a is more accurate than b.
* **Bootstrap (exact procedure).** ``rng = numpy.random.default_rng(seed)``; one index matrix
  ``I = rng.integers(0, n, size=(B, n))`` (trial indices drawn uniformly with replacement, one row per
  resample); row j resamples both methods with the same indices ``I[j]`` (pairs stay together) and gives
  the two ratios of the resampled pairs. The 95 % interval is the percentile interval: the 2.5 % and
  97.5 % quantiles (``numpy.quantile``, linear interpolation) of the B resampled ratios. The point value is
  the ratio of the original sample. Defaults: ``B = RESAMPLES``, ``seed = SEED``; the same (seed, n) give
  the same indices, so every result is reproducible bit for bit. A resample whose denominator is 0 gives a
  non-finite ratio; an interval with a non-finite end excludes nothing.
* **Sign test.** Among the pairs with ``a_i ≠ b_i`` (exact ties are dropped), the number with
  ``a_i < b_i`` is Binomial(n', ½) when neither method tends to be more accurate; the two-sided exact
  p-value is :func:`scipy.stats.binomtest`.

Pairs in which either error is missing (NaN: the method gave no answer) are dropped and counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.stats import binomtest

#: Bootstrap resamples.
RESAMPLES = 2000
#: Seed of the bootstrap index draws.
SEED = 12
#: Two-sided coverage of the intervals.
LEVEL = 0.95
#: Below this many complete pairs a comparison is not tested (its intervals are reported as missing).
MIN_PAIRS = 5


@dataclass(frozen=True)
class RatioInterval:
    """A ratio a/b of two methods' aggregates with its paired-bootstrap percentile interval."""

    ratio: float
    lo: float
    hi: float

    @property
    def side(self) -> int:
        """-1 when the interval lies below 1 (a more accurate), +1 above 1 (b more accurate), else 0."""
        if not (np.isfinite(self.lo) and np.isfinite(self.hi)):
            return 0
        return -1 if self.hi < 1.0 else 1 if self.lo > 1.0 else 0

    def text(self) -> str:
        return f"{self.ratio:.4g} [{self.lo:.4g}, {self.hi:.4g}]"


@dataclass(frozen=True)
class PairedComparison:
    """Method a against method b on n complete pairs of per-trial errors."""

    n: int
    dropped: int
    rms: RatioInterval
    median: RatioInterval
    a_lower: int  # pairs with a_i < b_i
    b_lower: int  # pairs with b_i < a_i
    sign_p: float  # two-sided exact binomial p-value of a_lower among a_lower + b_lower
    resamples: int
    seed: int


_MISSING = RatioInterval(float("nan"), float("nan"), float("nan"))


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return num / den


def paired_bootstrap(a: np.ndarray, b: np.ndarray, resamples: int = RESAMPLES, seed: int = SEED,
                     level: float = LEVEL) -> PairedComparison:
    """Paired bootstrap intervals of the RMS and median ratios a/b, and the sign test (module docstring).

    ``a[i]`` and ``b[i]`` are the two methods' errors on the same trial i (any unit, the same for both).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired samples must be 1-D of one length, got shapes {a.shape} and {b.shape}")
    keep = np.isfinite(a) & np.isfinite(b)
    dropped = int((~keep).sum())
    a, b = a[keep], b[keep]
    n = len(a)
    a_lower, b_lower = int((a < b).sum()), int((b < a).sum())
    sign_p = float(binomtest(a_lower, a_lower + b_lower, 0.5).pvalue) if a_lower + b_lower else 1.0
    if n < MIN_PAIRS:
        return PairedComparison(n, dropped, _MISSING, _MISSING, a_lower, b_lower, sign_p, resamples, seed)
    idx = np.random.default_rng(seed).integers(0, n, size=(resamples, n))
    ra, rb = a[idx], b[idx]  # (B, n): resampled pairs
    rms_boot = _ratio(np.sqrt(np.mean(ra * ra, axis=1)), np.sqrt(np.mean(rb * rb, axis=1)))
    med_boot = _ratio(np.median(ra, axis=1), np.median(rb, axis=1))
    q = [(1 - level) / 2, (1 + level) / 2]

    def interval(point: float, boot: np.ndarray) -> RatioInterval:
        if not np.all(np.isfinite(boot)):
            return RatioInterval(point, float("nan"), float("nan"))
        lo, hi = np.quantile(boot, q)
        return RatioInterval(point, float(lo), float(hi))

    rms_pt = float(_ratio(np.sqrt(np.mean(a * a)), np.sqrt(np.mean(b * b))))
    med_pt = float(_ratio(np.median(a), np.median(b)))
    return PairedComparison(n, dropped, interval(rms_pt, rms_boot), interval(med_pt, med_boot), a_lower,
                            b_lower, sign_p, resamples, seed)


def pairs(trials: pd.DataFrame, a: str, b: str, metric: str) -> pd.DataFrame:
    """Per-trial errors of methods a and b side by side, one row per ([scenario,] σ, trial[, data_seed]).

    ``trials``: one row per (method, σ, trial) with columns ``method``, ``sigma``, ``trial``, the metric
    and optionally ``data_seed`` (when it is set on every row, pairs must also share it). Missing answers stay
    NaN.
    """
    with_seed = "data_seed" in trials and trials["data_seed"].notna().all()
    # scenario too: two scenarios of one study may share σ and trial (their pairs are pooled per σ)
    key = (["scenario"] if "scenario" in trials else []) + ["sigma", "trial"] + (["data_seed"] if with_seed
                                                                                else [])
    sub = trials[trials["method"].isin([a, b])]
    # unstack, not pivot_table: a duplicate (method, σ, trial) is an error here, not something to average
    wide = sub.set_index([*key, "method"])[metric].unstack("method")
    return wide.reindex(columns=[a, b]).reset_index()


def compare_by_sigma(trials: pd.DataFrame, a: str, b: str, metric: str, resamples: int = RESAMPLES,
                     seed: int = SEED) -> dict[float, PairedComparison]:
    """:func:`paired_bootstrap` of a against b at every σ of ``trials`` (see :func:`pairs`)."""
    w = pairs(trials, a, b, metric)
    return {float(s): paired_bootstrap(g[a].to_numpy(), g[b].to_numpy(), resamples, seed)
            for s, g in w.groupby("sigma", sort=True)}


def proportion_interval(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """Exact (Clopper–Pearson) interval of a proportion k/n (:meth:`scipy.stats.binomtest.proportion_ci`)."""
    if n == 0:
        return float("nan"), float("nan")
    ci = binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return float(ci.low), float(ci.high)
