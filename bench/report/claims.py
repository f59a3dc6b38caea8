"""The claims ledger: each claim of the paper, judged by a rule on the summary tables.

Every rule is a pure function of pandas tables computed from the store (see :mod:`bench.report.summary`)
and returns a :class:`Verdict` with the numbers it used, so the ledger is code, tested, not prose.
Verdicts: ``reproduced``, ``partly``, ``not reproduced``, or ``no data`` when the store lacks the rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

OUR1, OUR2, HD, ZS = "linf-kron", "linf-dq", "hd", "zs"
#: A curve "beats" another when it is lower at at least this fraction of the noise levels σ > 0.
MAJORITY = 0.8
#: C6: a nonlinear fit from a poor start "fails" when its rotation error exceeds that of HD started from
#: Daniilidis on the same trial by more than this many degrees (a different basin), or it gives no answer.
WRONG_BASIN_DEG = 5.0
#: C6: the claim holds when at least this fraction of poor-start fits fail.
C6_FAIL_FRACTION = 0.1
#: C5: "at least as good" allows this relative slack.
C5_SLACK = 0.05


@dataclass(frozen=True)
class Verdict:
    claim: str
    statement: str
    verdict: str
    evidence: str


def _fraction_lower(curves: pd.DataFrame, a: str, b: str, metric: str) -> float | None:
    """Fraction of σ > 0 levels where method a's metric is below method b's (curves: index σ, cols methods)."""
    if curves is None or a not in curves or b not in curves:
        return None
    c = curves[curves.index > 0][[a, b]].dropna()
    if c.empty:
        return None
    return float((c[a] < c[b]).mean())


def _beats(fig2: dict[str, pd.DataFrame], a: str, b: str) -> tuple[bool | None, str]:
    fr = [_fraction_lower(fig2.get(m), a, b, m) for m in ("e_R", "e_t")]
    if any(f is None for f in fr):
        return None, f"{a} vs {b}: no data"
    return all(f >= MAJORITY for f in fr), f"{a} < {b} at {fr[0]:.0%} of σ>0 levels in e_R, {fr[1]:.0%} in e_t"


def c1(fig2: dict[str, pd.DataFrame]) -> Verdict:
    st = "OUR2 (dual quaternion) is more accurate than OUR1 (Kronecker)"
    ok, ev = _beats(fig2, OUR2, OUR1)
    if ok is None:
        return Verdict("C1", st, "no data", ev)
    fr = [_fraction_lower(fig2[m], OUR2, OUR1, m) for m in ("e_R", "e_t")]
    verdict = "reproduced" if ok else ("partly" if max(fr) >= MAJORITY else "not reproduced")
    return Verdict("C1", st, verdict, ev)


def c2(fig2: dict[str, pd.DataFrame]) -> Verdict:
    st = "HD is more accurate than OUR1 and OUR2 under Gaussian noise"
    r1, e1 = _beats(fig2, HD, OUR1)
    r2, e2 = _beats(fig2, HD, OUR2)
    if r1 is None or r2 is None:
        return Verdict("C2", st, "no data", f"{e1}; {e2}")
    verdict = "reproduced" if (r1 and r2) else ("partly" if (r1 or r2) else "not reproduced")
    return Verdict("C2", st, verdict, f"{e1}; {e2}")


def c3(fig2: dict[str, pd.DataFrame]) -> Verdict:
    st = "ZS is the least accurate of OUR1, OUR2, HD, ZS"
    others = [OUR1, OUR2, HD]
    parts, wins = [], []
    for metric in ("e_R", "e_t"):
        c = fig2.get(metric)
        if c is None or ZS not in c or any(o not in c for o in others):
            return Verdict("C3", st, "no data", "missing curves")
        c = c[c.index > 0][[ZS, *others]].dropna()
        worst = (c[ZS] >= c[others].max(axis=1)).mean() if len(c) else np.nan
        wins.append(worst)
        parts.append(f"ZS worst in {metric} at {worst:.0%} of σ>0 levels")
    verdict = ("reproduced" if min(wins) >= MAJORITY else "partly" if max(wins) >= MAJORITY
               else "not reproduced")
    return Verdict("C3", st, verdict, "; ".join(parts))


def c4(times: pd.DataFrame) -> Verdict:
    """times: index method, columns ``total_s`` and ``solve_s`` (medians per trial)."""
    st = "OUR1/OUR2 are >= 10x faster than ZS and >= 20x faster than HD"
    need = [OUR1, OUR2, HD, ZS]
    if times is None or any(m not in times.index for m in need):
        return Verdict("C4", st, "no data", "missing timings")
    checks, parts = [], []
    for ours in (OUR1, OUR2):
        for other, target in ((ZS, 10.0), (HD, 20.0)):
            r_tot = times.loc[other, "total_s"] / times.loc[ours, "total_s"]
            r_sol = times.loc[other, "solve_s"] / times.loc[ours, "solve_s"]
            checks.append(r_tot >= target)
            parts.append(f"{other}/{ours} = {r_tot:.2f}x data→X ({r_sol:.2f}x solve only; target {target:g}x)")
    verdict = "reproduced" if all(checks) else ("partly" if any(checks) else "not reproduced")
    return Verdict("C4", st, verdict, "; ".join(parts))


def c5(real: pd.DataFrame) -> Verdict:
    """real: rows per (dataset, method) without selection; columns pred_rot_deg_mean, pred_trans_mm_mean."""
    st = "On real data OUR2 is at least as good as HD"
    if real is None or real.empty:
        return Verdict("C5", st, "no data", "no dataset rows")
    results, parts = [], []
    for ds, g in real.groupby("dataset"):
        g = g.set_index("method")
        if OUR2 not in g.index or HD not in g.index:
            continue
        o, h = g.loc[OUR2], g.loc[HD]
        good = (o.pred_rot_deg_mean <= h.pred_rot_deg_mean * (1 + C5_SLACK)
                and o.pred_trans_mm_mean <= h.pred_trans_mm_mean * (1 + C5_SLACK))
        results.append(bool(good))
        parts.append(f"{ds}: OUR2 {o.pred_rot_deg_mean:.3f} deg / {o.pred_trans_mm_mean:.2f} mm vs HD "
                      f"{h.pred_rot_deg_mean:.3f} deg / {h.pred_trans_mm_mean:.2f} mm")
    if not results:
        return Verdict("C5", st, "no data", "no dataset with both OUR2 and HD")
    verdict = "reproduced" if all(results) else ("partly" if any(results) else "not reproduced")
    return Verdict("C5", st, verdict, "; ".join(parts))


def c6(starts: pd.DataFrame) -> Verdict:
    """starts: one row per trial with columns method, start, sigma, trial, ok, e_R_deg (see
    :func:`bench.report.summary.starts_table`). L∞ rows fail only by giving no answer (they take no start).
    An HD/ZS fit from an identity or random start fails when it gives no answer or errs in rotation by more
    than WRONG_BASIN_DEG beyond HD from its Daniilidis start on the same trial (a different basin)."""
    st = "L∞ methods need no starting value, while HD/ZS from poor starts fail"
    if starts is None or starts.empty:
        return Verdict("C6", st, "no data", "no start-sensitivity rows")
    linf = starts["method"].str.startswith("linf-")
    poor = starts["method"].isin([HD, ZS]) & starts["start"].isin(["identity", "random"])
    ref = starts[(starts["method"] == HD) & (starts["start"].str.startswith("daniilidis"))]
    if not linf.any() or not poor.any() or ref.empty:
        return Verdict("C6", st, "no data", "need L∞ rows, HD from Daniilidis and HD/ZS from identity/random")
    ref_err = ref.set_index(["sigma", "trial"])["e_R_deg"]
    key = pd.MultiIndex.from_frame(starts[["sigma", "trial"]])
    base = ref_err.reindex(key).to_numpy()
    fail = (~starts["ok"].astype(bool)) | ((starts["e_R_deg"].to_numpy() - base) > WRONG_BASIN_DEG)
    linf_fail = int((~starts.loc[linf, "ok"].astype(bool)).sum())
    parts = [f"L∞ without an answer: {linf_fail}/{int(linf.sum())}"]
    for (m, s), g in starts[poor].groupby(["method", "start"]):
        parts.append(f"{m} from {s}: {int(fail[g.index].sum())}/{len(g)} in a wrong basin or no answer")
    poor_fail = float(fail[poor].mean())
    if linf_fail == 0 and poor_fail >= C6_FAIL_FRACTION:
        verdict = "reproduced"
    elif linf_fail == 0:
        verdict = "partly"  # the L∞ half holds by construction; the failure half shows rarely or not at all
    else:
        verdict = "not reproduced"
    return Verdict("C6", st, verdict, "; ".join(parts) + f" (threshold: {WRONG_BASIN_DEG:g} deg beyond HD "
                   f"from Daniilidis; claim needs >= {C6_FAIL_FRACTION:.0%} failures)")


def c7(selection: pd.DataFrame) -> Verdict:
    """selection: rows per (dataset, select) for one L∞ method; columns select ('' = none), n_kept, n_fit,
    residual_max, pred_rot_deg_mean, pred_trans_mm_mean, ok, message."""
    st = "Algorithm 1 removes bad motions"
    if selection is None or selection.empty:
        return Verdict("C7", st, "no data", "no selection rows")
    parts, outcomes = [], []
    for ds, g in selection.groupby("dataset"):
        base = g[g["select"] == ""]
        sup = g[(g["select"] == "support") & g["ok"].astype(bool)]
        if base.empty or sup.empty:
            continue
        b, s = base.iloc[0], sup.iloc[0]
        removed = int(s.n_fit - s.n_kept)
        res_down = s.residual_max < b.residual_max
        pred_down = s.pred_rot_deg_mean < b.pred_rot_deg_mean
        if removed > 0:  # a dataset where every residual is already below e is neutral evidence
            outcomes.append((res_down, pred_down))
        parts.append(f"{ds}: support removed {removed} of {int(s.n_fit)} motions, max residual "
                     f"{b.residual_max:.4g} → {s.residual_max:.4g}, prediction {b.pred_rot_deg_mean:.3f} → "
                     f"{s.pred_rot_deg_mean:.3f} deg")
        batch = g[g["select"] == "batch"]
        if not batch.empty:
            bt = batch.iloc[0]
            parts.append(f"{ds}: batch " + ("kept " + str(int(bt.n_kept)) if bool(bt.ok)
                                            else f"failed ({bt.message})"))
    if not outcomes:
        return Verdict("C7", st, "no data" if not parts else "not reproduced",
                       "; ".join(parts) or "no dataset with and without selection")
    # Reproduced: removal lowers the max residual and improves held-out prediction; partly: it lowers the
    # residual (the motions it removed were the worst fitted) but prediction does not improve.
    verdict = ("reproduced" if all(a and p for a, p in outcomes)
               else "partly" if any(a for a, _ in outcomes) else "not reproduced")
    return Verdict("C7", st, verdict, "; ".join(parts))
