"""The report's known-outlier section (C7): precision and recall of the removed set per rule and threshold,
X error before and after, and the threshold each rule is recommended at (:func:`claims.recommend_thresholds`)."""

from __future__ import annotations

import pandas as pd

from . import claims
from .markdown import table


def _rows(s: pd.DataFrame) -> list[tuple]:
    return [(claims.SHORT.get(r.method, r.method), r.rule, r.threshold, int(r.runs), int(r.refused), r.precision,
             r.recall, r.f1, r.e_R_before, r.e_R_after, r.e_t_before, r.e_t_after) for r in s.itertuples()]


HEAD = ["method", "rule", "e", "runs", "refused", "precision", "recall", "F1", "e_R before (deg)",
        "e_R after (deg)", "e_t before", "e_t after"]


def section(outliers: pd.DataFrame) -> list[str]:
    md = ["## C7: Algorithm 1 with known outliers", ""]
    s = claims.outlier_summary(outliers)
    if s.empty:
        return md + ["No `outliers-*` studies in this store.", ""]
    scen = ", ".join(sorted(outliers["scenario"].unique()))
    rec = claims.recommend_thresholds(s)
    md += [f"Synthetic trials with injected gross outlier motions (scenarios {scen}; their sizes are in the "
           "config). Precision = removed motions that are outliers / removed; recall = outliers removed / "
           "outliers; means over runs (precision over runs that removed something); a refused run (too few "
           "motions left) is counted in `refused`. Errors are medians; `before` = the same method without "
           "selection (Park–Martin for RANSAC). Threshold units: each method's formulation residual (RANSAC: "
           "OUR2's).", "",
           "**Recommended threshold per rule** (rule: the swept e without any refusal of highest mean F1 of the "
           "removed set; ties: the larger e)", "",
           table(HEAD, _rows(rec), digits=3), "",
           "<details><summary>Every threshold of the sweep</summary>", "",
           table(HEAD, _rows(s), digits=3), "", "</details>", ""]
    return md
