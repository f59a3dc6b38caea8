"""The paper's claims on real data that C5 does not cover, as ledger rows C8–C10 (rules on the real windows).

Every row is judged on the ``real-windows`` study (:func:`bench.report.summary.windows_table`: every window
of consecutive poses of each recording, fit on the first motions, predict the rest), the data the paper
matrix already produces, so no new study is needed. Windows overlap (window w and w + 1 share most poses), so
every interval is a moving-block bootstrap (:func:`bench.report.stats.block_bootstrap`, block = the windows
one window overlaps, as C5), at level 1 − α/m (Bonferroni over the m intervals of the claim).

* **C8** "quaternion methods beat matrix methods on real data": OUR2 (dual quaternions) and HD (quaternions)
  against OUR1 (the Kronecker / matrix form), per recording, in rotation and in translation prediction error.
  A part is the RMS ratio quaternion / matrix: reproduced when its interval lies below 1, contradicted when
  above 1, else not significant.
* **C9** Table II's running-time ratios on real data (ZS/OUR1 3.5×, HD/OUR1 14.9×, ZS/OUR2 2.6×,
  HD/OUR2 11.1×): per recording and ratio, the median CPU time ratio other / ours with its interval, judged
  twice: *direction* (ours faster: interval above 1 reproduced, below 1 contradicted) and *size* (interval at
  or above the paper's factor reproduced, below it contradicted), as C4 judges Table I's speed-ups.
* **C10** "our two algorithms have nearly the same running time": an equivalence rule on the median CPU time
  ratio OUR2 / OUR1 per recording (real windows) and on the synthetic Table I trials (paired bootstrap):
  reproduced when the interval lies inside [1/m, m] with m = :data:`C10_MARGIN` (the package's margin: the
  paper states none), contradicted when it lies wholly outside, else not significant.

Times are CPU times (``cpu_s``, :func:`bench.report.claims.time_column`; wall time only for a store written
before CPU time was recorded) of the whole timed call (data → X and the method's own checks: conservative for
"ours faster", since OUR1/OUR2's call also runs their independent residual check), the wall-time ratio of the
same calls and the machine's load are listed beside them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import stats
from .claims import (
    ALPHA,
    CONTRADICTED,
    HD,
    MIXED,
    NO_DATA,
    NOT_SIGNIFICANT,
    OUR1,
    OUR2,
    REPRODUCED,
    ZS,
    Part,
    Verdict,
    _block_of,
    _load_text,
    _name,
    _side_outcome,
    claim_word,
    deciding_parts,
    time_column,
)

#: C8's comparisons: (quaternion method, matrix method).
C8_PAIRS = ((OUR2, OUR1), (HD, OUR1))
#: C8's metrics: (windows_table column, name).
C8_METRICS = (("pred_rot_deg_mean", "rotation"), ("pred_trans_mm_mean", "translation"))
#: Table II of the paper: average running-time ratio other / ours on its real data.
TABLE_II = ((ZS, OUR1, 3.5), (HD, OUR1, 14.9), (ZS, OUR2, 2.6), (HD, OUR2, 11.1))
#: C10 [the package's margin, not the paper's]: "nearly the same running time" means the median CPU time
#: ratio OUR2 / OUR1 lies within [1 / C10_MARGIN, C10_MARGIN]. Chosen so that the paper's own numbers count as
#: "nearly the same": Table II has OUR2/OUR1 = 0.1805 / 0.1347 s = 1.34, Table I 0.2025 / 0.1935 s = 1.05.
C10_MARGIN = 1.5

RULES = (
    ("C8 (quaternion vs matrix, real data)",
     "per recording and metric (rotation, translation prediction error of a window), the RMS ratios OUR2 / OUR1 "
     "and HD / OUR1 across every window with a moving-block bootstrap (block = the windows one window overlaps) "
     f"at level 1 − {ALPHA:g}/m (Bonferroni over the m parts): reproduced below 1, contradicted above 1."),
    ("C9 (Table II's time ratios, real data)",
     "per recording and ratio (ZS/OUR1, HD/OUR1, ZS/OUR2, HD/OUR2) the median CPU time ratio other / ours across "
     f"the windows (whole timed call, as C4), moving-block bootstrap at level 1 − {ALPHA:g}/m (m ratios): "
     "'direction' reproduced when the "
     "interval lies above 1 (ours faster), contradicted below 1; 'size' reproduced when it lies at or above "
     "the paper's factor, contradicted below it; else not significant. Wall-time ratio and load listed."),
    ("C10 (OUR1 and OUR2 equally fast)",
     "equivalence: the median CPU time ratio OUR2 / OUR1 per recording (real windows, moving-block bootstrap) "
     f"and on Table I's synthetic trials (paired bootstrap), at level 1 − {ALPHA:g}/m: reproduced when the "
     f"interval lies inside [1/{C10_MARGIN:g}, {C10_MARGIN:g}] (the package's margin; the paper states none, and "
     "its own Table II ratio 1.34 lies inside), "
     "contradicted when it lies wholly outside, else not significant."),
)


def _wide(g: pd.DataFrame, col: str) -> pd.DataFrame:
    """One row per window, one column per method, of ``col`` (NaN where a method gave no answer)."""
    return g.set_index(["window", "method"])[col].unstack("method")


def _recordings(windows: pd.DataFrame | None, need: set[str]) -> list[tuple[str, pd.DataFrame]]:
    if windows is None or windows.empty or not need <= set(windows["method"]):
        return []
    return [(ds, g) for ds, g in windows.groupby("dataset") if need <= set(g["method"])]


def _pick(parts: list[Part], word: str) -> str:
    """The summary's one number: a part of the outcome that decides the word."""
    want = CONTRADICTED if word in (MIXED, CONTRADICTED) else REPRODUCED if word == REPRODUCED else NOT_SIGNIFICANT
    p = next((p for p in parts if p.outcome == want), parts[0] if parts else None)
    return f"{p.label}: {p.number}" if p else ""


def c8(windows: pd.DataFrame | None) -> Verdict:
    """C8: OUR2 and HD (quaternion methods) more accurate than OUR1 (matrix method) on the real windows."""
    st = "On real data the quaternion methods (OUR2, HD) are more accurate than the matrix method (OUR1)"
    groups = _recordings(windows, {OUR1, OUR2, HD})
    if not groups:
        return Verdict("C8", st, NO_DATA, "no real-data windows with OUR1, OUR2 and HD", decided_by="no windows")
    level = 1 - ALPHA / (len(groups) * len(C8_PAIRS) * len(C8_METRICS))
    parts, texts = [], []
    for ds, g in groups:
        block = _block_of(g)
        sub = []
        for col, name in C8_METRICS:
            wide = _wide(g, col)
            for q, m in C8_PAIRS:
                pc = stats.block_bootstrap(wide[q].to_numpy(float), wide[m].to_numpy(float), block, level=level)
                o = NO_DATA if pc.n < stats.MIN_PAIRS or not np.isfinite(pc.rms.hi) else _side_outcome(pc.rms.side)
                pair = f"{_name(q)}/{_name(m)}"
                parts.append(Part(f"{ds} {name} {_name(q)}<{_name(m)}", o,
                                  f"{pair} {pc.rms.ratio:.3g} [{pc.rms.lo:.3g}, {pc.rms.hi:.3g}]"))
                sub.append(f"{name} {pair} RMS ratio {pc.rms.text()} (median ratio {pc.median.ratio:.3g}; "
                           f"{_name(q)} lower in {pc.a_lower}/{pc.n}"
                           + (f"; {pc.dropped} windows without an answer" if pc.dropped else "") + f"): {o}")
        texts.append(f"{ds} ({g['window'].nunique()} windows, block of {block}): " + "; ".join(sub))
    word = claim_word([p.outcome for p in parts])
    return Verdict("C8", st, word, "; ".join(texts) + f" (moving-block bootstrap, {level:.2%} intervals)", (),
                   tuple(parts), deciding_parts(parts, word), headline=_pick(parts, word))


def _time_interval(a: np.ndarray, b: np.ndarray, block: int | None, level: float) -> stats.PairedComparison:
    """Median-ratio interval of paired times a/b: moving-block bootstrap over windows (``block``), else the
    paired trial bootstrap (synthetic trials)."""
    if block is None:
        return stats.paired_bootstrap(a, b, level=level)
    return stats.block_bootstrap(a, b, block, level=level)


def _wall_note(g: pd.DataFrame, other: str, ours: str, col: str, block: int | None, level: float) -> str:
    """The wall-time ratio beside a CPU-time one (same span where stored)."""
    if col != "cpu_s":
        return "wall time: no CPU time stored"
    wcol = "call_s" if "call_s" in g and pd.to_numeric(g["call_s"], errors="coerce").notna().all() else "total_s"
    w = _wide(g, wcol) if "window" in g else None
    if w is None:
        w = stats.pairs(g, other, ours, wcol)
    pc = _time_interval(w[other].to_numpy(float), w[ours].to_numpy(float), block, level)
    return f"wall {pc.median.ratio:.3g}x [{pc.median.lo:.3g}, {pc.median.hi:.3g}]"


def c9(windows: pd.DataFrame | None) -> Verdict:
    """C9: Table II's running-time ratios (other / ours) on the real windows, by CPU time."""
    st = "Table II: on real data ZS/OUR1 3.5x, HD/OUR1 14.9x, ZS/OUR2 2.6x, HD/OUR2 11.1x slower"
    groups = _recordings(windows, {OUR1, OUR2, HD, ZS})
    if not groups:
        return Verdict("C9", st, NO_DATA, "no real-data windows with OUR1, OUR2, HD and ZS", decided_by="no windows")
    level = 1 - ALPHA / (len(groups) * len(TABLE_II))
    parts, texts = [], []
    for ds, g in groups:
        block = _block_of(g)
        g = g[g["ok"] == 1]  # times of fits that gave an answer
        col = time_column(g)
        wide = _wide(g, col)
        sub = []
        for other, ours, paper in TABLE_II:
            pc = _time_interval(wide[other].to_numpy(float), wide[ours].to_numpy(float), block, level)
            ci = pc.median
            ratio = f"{_name(other)}/{_name(ours)}"
            number = f"{ci.ratio:.3g}x [{ci.lo:.3g}, {ci.hi:.3g}]"
            if pc.n < stats.MIN_PAIRS or not (np.isfinite(ci.lo) and np.isfinite(ci.hi)):
                direction = size = NO_DATA
            else:
                direction = _side_outcome(-ci.side)  # above 1 (ours faster) reproduces the direction
                size = REPRODUCED if ci.lo >= paper else CONTRADICTED if ci.hi < paper else NOT_SIGNIFICANT
            parts += [Part(f"{ds} {ratio} > 1", direction, number),
                      Part(f"{ds} {ratio} ≥ {paper:g}x", size, number)]
            wall = _wall_note(g, other, ours, col, block, level)
            sub.append(f"{ratio} {'CPU' if col == 'cpu_s' else 'wall'} {number} ({wall}; paper {paper:g}x; "
                       f"{pc.n} windows): direction {direction}, size {size}")
        load = _load_text(g)
        texts.append(f"{ds} (block of {block}{'; ' + load if load else ''}): " + "; ".join(sub))
    word = claim_word([p.outcome for p in parts])
    return Verdict("C9", st, word, "; ".join(texts) + f" (moving-block bootstrap, {level:.2%} intervals)", (),
                   tuple(parts), deciding_parts(parts, word), headline=_pick(parts, word))


def _equivalence(ci: stats.RatioInterval, margin: float) -> str:
    if not (np.isfinite(ci.lo) and np.isfinite(ci.hi)):
        return NO_DATA
    if 1 / margin <= ci.lo and ci.hi <= margin:
        return REPRODUCED
    if ci.lo > margin or ci.hi < 1 / margin:
        return CONTRADICTED
    return NOT_SIGNIFICANT


def c10(windows: pd.DataFrame | None, timing: pd.DataFrame | None = None) -> Verdict:
    """C10: OUR1 and OUR2 take nearly the same time (median CPU time ratio OUR2/OUR1 within the margin), on
    each recording's windows and on Table I's synthetic trials (:func:`bench.report.summary.timing_trials`)."""
    st = "OUR1 and OUR2 have nearly the same running time"
    groups: list[tuple[str, pd.DataFrame, int | None]] = [
        (ds, g[g["ok"] == 1], _block_of(g)) for ds, g in _recordings(windows, {OUR1, OUR2})]
    if timing is not None and not timing.empty and {OUR1, OUR2} <= set(timing["method"]):
        groups.append(("synthetic (Table I)", timing, None))
    if not groups:
        return Verdict("C10", st, NO_DATA, "no windows or timings with OUR1 and OUR2", decided_by="no timings")
    level = 1 - ALPHA / len(groups)
    parts, texts = [], []
    for name, g, block in groups:
        col = time_column(g)
        w = _wide(g, col) if block is not None else stats.pairs(g, OUR2, OUR1, col)
        pc = _time_interval(w[OUR2].to_numpy(float), w[OUR1].to_numpy(float), block, level)
        ci = pc.median
        o = NO_DATA if pc.n < stats.MIN_PAIRS else _equivalence(ci, C10_MARGIN)
        number = f"OUR2/OUR1 {ci.ratio:.3g}x [{ci.lo:.3g}, {ci.hi:.3g}]"
        parts.append(Part(f"{name} OUR2≈OUR1", o, number))
        load = _load_text(g)
        texts.append(f"{name}: {'CPU' if col == 'cpu_s' else 'wall'} {number} "
                     f"({_wall_note(g, OUR2, OUR1, col, block, level)}; {pc.n} "
                     f"{'trials' if block is None else 'windows'}{'; ' + load if load else ''}): {o}")
    word = claim_word([p.outcome for p in parts])
    return Verdict("C10", st, word,
                   "; ".join(texts) + f" (margin [1/{C10_MARGIN:g}, {C10_MARGIN:g}], the package's; "
                   f"{level:.2%} intervals)", (), tuple(parts), deciding_parts(parts, word),
                   headline=_pick(parts, word))


def ledger_rows(windows: pd.DataFrame | None, timing: pd.DataFrame | None = None) -> list[Verdict]:
    """C8, C9 and C10 for the ledger (rows without data are kept: they say what is missing)."""
    return [c8(windows), c9(windows), c10(windows, timing)]
