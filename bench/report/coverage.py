"""The report's coverage section: how often the 95 % intervals of X contain the known truth.

Rendered from the store's ``coverage`` table (one row per dataset, written by :mod:`bench.coverage` for the
config's study of kind ``coverage``). Per source and group it shows the datasets, those calibrate refused,
and the fraction of the calibrated ones whose true X lies within each interval, with the Clopper–Pearson
95 % interval of that fraction for the two radii (0/1 per dataset), and the median ratio of the error to
the radius (above 1: the interval missed). The band a 95 % interval should meet is :data:`BAND`; a
fraction outside it is marked **outside** when its whole Clopper–Pearson interval misses the band, else
"too few datasets to tell".
"""

from __future__ import annotations

import pandas as pd
from handeye_bench.bench.coverage import KINHEC, SYNTHETIC, summarise
from scipy.stats import binomtest

from handeye_bench.uncertainty import LEVEL, l2_companion

from .markdown import fmt, table

#: The coverage a 95 % interval should show on these sample sizes (issue 19's acceptance band).
BAND = (0.90, 0.99)
KINHEC_HINT = ("pip install 'handeye-bench[kinhec]' (`reproduce` then generates KinHEC's smoke tier itself), or "
               "pass a KinHEC folder: `handeye-bench reproduce --kinhec DATA` (or DATA as `kinhec/` under "
               "--data DIR or $HANDEYE_DATASETS)")


def _frac(hits: float | None, n: int) -> str:
    """``0.955 [0.916, 0.979]``: the fraction with its Clopper–Pearson 95 % interval."""
    if hits is None or n == 0:
        return "–"
    ci = binomtest(round(hits * n), n).proportion_ci(0.95)
    if BAND[0] <= hits <= BAND[1]:
        mark = ""
    elif ci.high < BAND[0] or ci.low > BAND[1]:  # the whole interval of the fraction misses the band
        mark = " **outside**"
    else:
        mark = " (outside, too few datasets to tell)"
    return f"{hits:.3f} [{ci.low:.3f}, {ci.high:.3f}]{mark}"


def section(df: pd.DataFrame | None) -> list[str]:
    pct = f"{100 * LEVEL:.0f} %"
    md = [f"## Uncertainty of X: coverage of the {pct} intervals", ""]
    if df is None or df.empty:
        return md + ["No coverage rows in this store: `handeye-bench reproduce` computes a config's study of kind "
                     "`coverage` (docs/configs.md); `run` does not.", ""]
    first = df.iloc[0]
    syn = df[df["source"] == SYNTHETIC]
    seeds = ", ".join(f"{int(g['seed'].min())}–{int(g['seed'].max())}" for _, g in syn.groupby("sigma")) or "–"
    method = str(first["method"])
    companion = l2_companion(method)
    how = (f"for an L∞ answer, the wild bootstrap of its L2 companion `{companion}` (every motion kept, its "
           "misfit against the L2 fit re-applied with a random sign), widened by √(n / (n − 6)) and enlarged by "
           "the distance between the two answers (`handeye_bench/uncertainty.py`; docs/mathematics.md §13)"
           if companion is not None else
           "a bootstrap over the motions, centred on the bootstrap mean and widened by √(n / (n − 6)) "
           "(`handeye_bench/uncertainty.py`)")
    md += [f"`calibrate(method={method!r}, bootstrap={int(first['resamples'])}, "
           f"bootstrap_seed={int(first['bootstrap_seed'])})` on every dataset: {how}. "
           "A dataset is covered when the true X lies within the interval: the rotation radius (angle to the "
           "true rotation), the translation radius (distance to the true translation, mm), and per axis (the "
           "fraction of the three axes of rotation, and of translation, inside their intervals). Synthetic: "
           f"the `calibrate --demo` protocol (eye-in-hand, {int(syn['n_motions'].iloc[0]) + 1 if len(syn) else '–'} "
           f"poses, noise σ rad and σ_t m on every pose), dataset seeds {seeds} (level k, dataset i: seed + "
           "100000·k + i). KinHEC: each sequence's keyframe motions against KinHEC's ground truth. Datasets "
           "that calibrate refuses (κ_t, the data doctor) are counted apart; *withheld*: calibrated, but no "
           "interval (every resample failed), counted, never dropped. Band of a "
           f"{pct} interval on these sizes: [{BAND[0]:.2f}, {BAND[1]:.2f}]; the radii show the Clopper–Pearson "
           "95 % interval of the fraction (**outside**: the whole interval misses the band). KinHEC's tracks "
           "noise, motion and pnp have random errors only; the others add systematic ones (clock offsets, an "
           "unknown monocular scale, uncalibrated robot kinematics, gross outliers), which bias X: the intervals "
           "are for random errors, and widen with a systematic misfit only as far as the data's misfits and the "
           "two answers' disagreement show it.", ""]
    rows = [(r.source, r.group, r.datasets, r.refused, r.withheld, _frac(r.rotation, r.calibrated),
             _frac(r.translation, r.calibrated), fmt(r.rotation_axes, 3), fmt(r.translation_axes, 3),
             fmt(r.error_radius_deg, 2), fmt(r.error_radius_mm, 2)) for r in summarise(df).itertuples(index=False)]
    md += [table(["source", "group", "datasets", "refused", "withheld", "rotation radius", "translation radius",
                  "rotation per axis", "translation per axis", "error/radius R (median)",
                  "error/radius t (median)"], rows), ""]
    if not (df["source"] == KINHEC).any():
        md += [f"KinHEC sequences: not run (see Skipped: {KINHEC_HINT}).", ""]
    return md


def skipped(df: pd.DataFrame | None) -> list[tuple[str, str, str]]:
    """The Skipped section's row for a coverage study without its KinHEC part."""
    if df is None or df.empty or (df["source"] == KINHEC).any():
        return []
    return [("coverage study: KinHEC sequences", "no KinHEC folder found (or the kinhec package is missing)",
             KINHEC_HINT)]
