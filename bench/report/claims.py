"""The claims ledger: each claim of the paper, judged by a written rule on tables computed from the store.

Every rule is a pure function of pandas tables (see :mod:`bench.report.summary`) and returns a
:class:`Verdict` whose evidence carries the numbers it rests on, so the ledger is code, tested, not prose.
Verdicts: ``reproduced``, ``partly``, ``not reproduced``, ``contradicted``, ``conditional``, ``no data``.

The rules are summarised in :data:`RULES`, which the report prints as the ledger's intro.

Accuracy claims C1–C3:

1. A *comparison* is one claimed inequality "a is more accurate than b" on one metric (``e_R_fro`` or
   ``e_t_rel``, the per-trial errors behind Fig. 2) at one noise level σ > 0. Its statistic is the paired
   bootstrap 95 % interval of the RMS ratio a/b over the trials of that σ (:mod:`bench.report.stats`; pairs
   = the same trial, i.e. the same data seed). It is *reproduced* when the interval lies below 1,
   *contradicted* when it lies above 1, *not significant* otherwise; with fewer than
   :data:`~bench.report.stats.MIN_PAIRS` complete pairs it is not tested. The median ratio (with its
   interval) and the sign test are reported beside it as robust summaries; they do not decide.
2. A *part* is one inequality on one metric across the tested σ > 0 levels: reproduced when at least
   :data:`MAJORITY` of its levels are reproduced and none is contradicted; contradicted when at least
   :data:`MAJORITY` are contradicted and none is reproduced; otherwise *inconclusive*.
3. A claim's verdict from its parts: *reproduced* when every part is reproduced; *partly* when some but not
   all are; *contradicted* when none is reproduced and at least one is contradicted; *not reproduced* when
   none is reproduced or contradicted; *no data* when a part has no tested level.
4. *Conditional*: when the per-trial table carries a ``condition`` column (a stated modelling condition,
   e.g. the length unit of a sensitivity run) with more than one value, steps 1–3 run per condition; the
   verdict is the common one when all agree, else *conditional*, with each condition's verdict listed.
5. *Sensitivity study*: C1–C3 are judged on Fig. 2's trials (the default protocol) and again under each
   condition of the ``sens-*`` studies (length unit, σ_t, where the noise is applied, OUR2's gauge row and
   normalisation; one smaller sample each, the same trials in every condition). When the conditions'
   verdicts differ the claim is *conditional* (:func:`with_sensitivity`); else the default verdict stands.

C4 (speed): see :func:`c4`; C5 and C7 compare the real-data summary rows as documented on :func:`c5` and
:func:`c7`.

C6 (starting values, one verdict per nonlinear method, HD and ZS): a fit *fails* when it gives no answer or
does not reach the global optimum of its method's own cost. Where the per-trial table has a non-null
``certified_global`` (from a global-optimality certificate) that decides; otherwise the fit is counted as
failed when its rotation error exceeds :data:`WRONG_BASIN_DEG` (a different basin; the wrong local minima
seen are near 180°). L∞ fits take no start and fail only by no answer (or a negative certificate). The
claim is *not reproduced* when an L∞ fit fails or when no poor-start (identity, random) fit of the method
fails; *partly* when some fail but fewer than :data:`C6_FAIL_FRACTION`; *reproduced* otherwise. The
evidence gives the failure count with its exact 95 % (Clopper–Pearson) interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import stats

OUR1, OUR2, HD, ZS = "linf-kron", "linf-dq", "hd", "zs"
SHORT = {OUR1: "OUR1", OUR2: "OUR2", HD: "HD", ZS: "ZS"}
REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not reproduced"
CONTRADICTED, CONDITIONAL, NO_DATA = "contradicted", "conditional", "no data"
NOT_SIGNIFICANT = "not significant"
INCONCLUSIVE = "inconclusive"
#: The per-trial errors of C1–C3 and their names in Fig. 2.
METRICS = {"e_R_fro": "e_R", "e_t_rel": "e_t"}
#: A part (one inequality on one metric) is reproduced/contradicted at at least this fraction of σ > 0 levels.
MAJORITY = 0.8
#: C6 until certificates are present: a fit with a rotation error above this many degrees is in a wrong basin.
WRONG_BASIN_DEG = 90.0
#: C6: below this poor-start failure rate the claim holds only partly (failures are rare).
C6_FAIL_FRACTION = 0.1
#: C6-L∞: a poor prior may make OUR2 at most this much less accurate (RMS ratio of e_R) and still "need no
#: starting value".
C6_PRIOR_MARGIN = 1.1
#: C5: "at least as good" allows this relative slack.
C5_SLACK = 0.05
#: C7 with known outliers: a rule "removes the bad motions" at a threshold when its mean precision and mean
#: recall of the removed set are both at least this.
C7_PR = 0.9

RULES = (
    "C1–C3 are judged per noise level σ > 0 and metric (e_R, e_t) on paired trials (same data seed): the "
    f"paired bootstrap {stats.LEVEL * 100:g} % percentile interval of the RMS ratio (claimed-better / other; "
    f"{stats.RESAMPLES} resamples of trial indices with replacement, seed {stats.SEED}) *reproduces* the "
    "comparison when it lies below 1, *contradicts* it when above 1, else *not significant*. One inequality "
    f"on one metric is reproduced (contradicted) when at least {MAJORITY:.0%} of its σ levels are and none is "
    "the other way, else inconclusive. A claim is *reproduced* when all its inequalities are, *partly* when "
    "some are, *contradicted* when none is and at least one is contradicted, *not reproduced* otherwise; "
    "*conditional* when the verdict differs between the conditions of the sensitivity study (the same rule "
    "per condition; see the Sensitivity section), else the default protocol's verdict stands. Median ratios (with "
    "intervals) and sign tests are shown beside the RMS ratios as robust summaries; they do not decide. "
    "C4: each speed-up (other / ours, median data → X time over paired trials) with its paired bootstrap "
    "interval is *met* when the interval lies at or above the claimed factor, *contradicted* when below 1, "
    "else missed or undecided; all met: reproduced, some: partly, none met and one contradicted: "
    "contradicted, else not reproduced; per backend of OUR1/OUR2 (SeDuMi beside the modern ones), the claim "
    "*conditional* when the backends' verdicts differ; pairs pooled over every σ of the timing study, the per-σ "
    "spread shown; the cold-start ratio (first call: CasADi build, CVXPY compile) is listed, not deciding. "
    f"C5: over every window of consecutive poses of each recording (window length and fit/predict split: "
    "Protocol section), per "
    f"recording and metric (rotation, translation) the paired bootstrap interval of the RMS ratio OUR2/HD across "
    f"windows reproduces 'at least as good' when below {1 + C5_SLACK:g}, contradicts it when above; all: "
    "reproduced, some: partly, none and one contradicted: contradicted, else not reproduced (without windows: "
    f"the one split, OUR2 within {C5_SLACK:.0%} of HD). "
    "C7: with known outliers (synthetic), at each rule's recommended threshold (highest mean F1 of the removed "
    f"set among thresholds without a refusal), reproduced when the paper's batch rule reaches precision and recall "
    f">= {C7_PR:g} and lowers the rotation error on both OUR1 and OUR2, partly on one, else not reproduced; without "
    "that study, on recordings where Algorithm 1 (support mode) removed motions, reproduced when the max residual "
    "and the mean held-out rotation error both drop everywhere, partly when only the residual drops. "
    "C6 (per method HD, ZS): a fit fails when it gives no answer or misses the global optimum of its own cost "
    f"(certified where a certificate is stored, else rotation error > {WRONG_BASIN_DEG:g}°); *not reproduced* "
    "when no poor-start fit fails or an L∞ fit fails, *partly* below "
    f"{C6_FAIL_FRACTION:.0%} failures, else *reproduced*; the evidence gives exact 95 % intervals; on real windows "
    "(no truth) a fit's rotation error is its angle to the lowest-objective fit of the same method and window. "
    "C6-L∞ (OUR2 with a poor prior q̂, identity or random, against its default prior on the same trials): "
    f"*reproduced* when no poor-prior fit fails (> {WRONG_BASIN_DEG:g}° or no answer) and the paired RMS ratio "
    f"of e_R (poor / default) has its interval below {C6_PRIOR_MARGIN:g}, *contradicted* when "
    f"{C6_FAIL_FRACTION:.0%} or more fail or an interval lies above it, else *partly*.")


@dataclass(frozen=True)
class Comparison:
    """One claimed inequality (``better`` more accurate than ``worse``) on one metric at one σ."""

    claim: str
    better: str
    worse: str
    metric: str
    sigma: float
    stats: stats.PairedComparison

    @property
    def tested(self) -> bool:
        return self.stats.n >= stats.MIN_PAIRS

    @property
    def outcome(self) -> str:
        return _side_outcome(self.stats.rms.side)

    @property
    def median_outcome(self) -> str:
        return _side_outcome(self.stats.median.side)


@dataclass(frozen=True)
class Verdict:
    claim: str
    statement: str
    verdict: str
    evidence: str
    comparisons: tuple[Comparison, ...] = ()


def _side_outcome(side: int) -> str:
    return REPRODUCED if side < 0 else CONTRADICTED if side > 0 else NOT_SIGNIFICANT


def _name(m: str) -> str:
    return SHORT.get(m, m)


# --- C1–C3: paired comparisons ------------------------------------------------------------------------------


def comparisons(trials: pd.DataFrame, claim: str, inequalities: list[tuple[str, str]]) -> list[Comparison]:
    """Every (inequality, metric, σ > 0) comparison of a claim on a per-trial table
    (:func:`bench.report.summary.fig2_trials`)."""
    out = []
    if trials is None or trials.empty:
        return out
    present = set(trials["method"])
    t = trials[trials["sigma"] > 0]
    for better, worse in inequalities:
        if better not in present or worse not in present:
            continue
        for metric in METRICS:
            for sigma, st in stats.compare_by_sigma(t, better, worse, metric).items():
                out.append(Comparison(claim, better, worse, metric, sigma, st))
    return out


def _fmt_range(values: list[float]) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.3g}" if f"{lo:.3g}" == f"{hi:.3g}" else f"{lo:.3g}–{hi:.3g}"


def _part(comps: list[Comparison]) -> tuple[str, str]:
    """Outcome and evidence of one inequality on one metric across its tested σ levels."""
    c0 = comps[0]
    head = f"{_name(c0.better)} < {_name(c0.worse)} in {METRICS[c0.metric]}"
    tested = [c for c in comps if c.tested]
    if not tested:
        return NO_DATA, f"{head}: no σ level with {stats.MIN_PAIRS}+ complete pairs"
    n = len(tested)
    n_r = sum(c.outcome == REPRODUCED for c in tested)
    n_c = sum(c.outcome == CONTRADICTED for c in tested)
    if n_r >= MAJORITY * n and n_c == 0:
        outcome = REPRODUCED
    elif n_c >= MAJORITY * n and n_r == 0:
        outcome = CONTRADICTED
    else:
        outcome = INCONCLUSIVE
    s = [c.stats for c in tested]
    m_r = sum(c.median_outcome == REPRODUCED for c in tested)
    m_c = sum(c.median_outcome == CONTRADICTED for c in tested)
    wins, pairs = sum(x.a_lower for x in s), sum(x.n for x in s)
    lows = [x.rms.lo for x in s if np.isfinite(x.rms.lo)]
    highs = [x.rms.hi for x in s if np.isfinite(x.rms.hi)]
    envelope = f"; 95 % intervals within [{min(lows):.3g}, {max(highs):.3g}]" if lows and highs else ""
    dropped = sum(x.dropped for x in s)
    text = (f"{head}: {outcome} — RMS-ratio interval below 1 at {n_r}/{n} σ levels, above 1 at {n_c} "
            f"(RMS ratio {_fmt_range([x.rms.ratio for x in s])}{envelope}); median ratio "
            f"{_fmt_range([x.median.ratio for x in s])} (interval below 1 at {m_r}, above at {m_c}); "
            f"{_name(c0.better)} lower in {wins}/{pairs} pairs; n = {_fmt_range([x.n for x in s])} pairs per σ"
            + (f"; {dropped} pairs without an answer dropped" if dropped else ""))
    return outcome, text


def combine(parts: list[str]) -> str:
    """A claim's verdict from its parts' outcomes (rule 3 of the module docstring)."""
    if not parts or NO_DATA in parts:
        return NO_DATA
    if all(p == REPRODUCED for p in parts):
        return REPRODUCED
    if REPRODUCED in parts:
        return PARTLY
    if CONTRADICTED in parts:
        return CONTRADICTED
    return NOT_REPRODUCED


def _accuracy_rule(trials: pd.DataFrame, claim: str, statement: str,
                   inequalities: list[tuple[str, str]]) -> Verdict:
    comps = comparisons(trials, claim, inequalities)
    outcomes, texts = [], []
    for better, worse in inequalities:
        for metric in METRICS:
            mine = [c for c in comps if (c.better, c.worse, c.metric) == (better, worse, metric)]
            if not mine:
                outcomes.append(NO_DATA)
                texts.append(f"{_name(better)} < {_name(worse)} in {METRICS[metric]}: no trials")
                continue
            o, t = _part(mine)
            outcomes.append(o)
            texts.append(t)
    return Verdict(claim, statement, combine(outcomes), "; ".join(texts), tuple(comps))


def _by_condition(trials: pd.DataFrame, rule) -> Verdict:
    """Rule 4: run ``rule`` per stated condition when the table has more than one."""
    if trials is None or "condition" not in trials or trials["condition"].nunique(dropna=False) <= 1:
        return rule(trials)
    cond = trials["condition"].fillna("")
    per = {c: rule(trials[cond == c]) for c in sorted(cond.unique())}
    ref_name, ref = next(iter(per.items()))
    listing = "; ".join(f"[{c or 'default'}] {v.verdict}" for c, v in per.items())
    verdicts = {v.verdict for v in per.values()}
    if len(verdicts) == 1:
        return Verdict(ref.claim, ref.statement, ref.verdict,
                       f"same verdict under every condition ({listing}); [{ref_name or 'default'}] {ref.evidence}",
                       ref.comparisons)
    comps = tuple(c for v in per.values() for c in v.comparisons)
    return Verdict(ref.claim, ref.statement, CONDITIONAL,
                   f"verdict changes with the condition: {listing}; [{ref_name or 'default'}] {ref.evidence}",
                   comps)


#: The accuracy claims: statement and claimed inequalities (better, worse).
ACCURACY_CLAIMS = {
    "C1": ("OUR2 (dual quaternion) is more accurate than OUR1 (Kronecker)", [(OUR2, OUR1)]),
    "C2": ("HD is more accurate than OUR1 and OUR2 under Gaussian noise", [(HD, OUR1), (HD, OUR2)]),
    "C3": ("ZS is the least accurate of OUR1, OUR2, HD, ZS", [(OUR1, ZS), (OUR2, ZS), (HD, ZS)]),
}


def accuracy_claim(claim: str, trials: pd.DataFrame) -> Verdict:
    """C1, C2 or C3 on a per-trial table (rules 1–4 of the module docstring)."""
    st, ineq = ACCURACY_CLAIMS[claim]
    return _by_condition(trials, lambda t: _accuracy_rule(t, claim, st, ineq))


def c1(trials: pd.DataFrame) -> Verdict:
    """trials: per-trial fig2 errors (:func:`bench.report.summary.fig2_trials`)."""
    return accuracy_claim("C1", trials)


def c2(trials: pd.DataFrame) -> Verdict:
    return accuracy_claim("C2", trials)


def c3(trials: pd.DataFrame) -> Verdict:
    return accuracy_claim("C3", trials)


# --- the sensitivity study of C1–C3 ----------------------------------------------------------------------


def part_outcomes(v: Verdict) -> list[tuple[str, str]]:
    """(inequality and metric, outcome) of each part of an accuracy verdict, from its comparisons."""
    out = []
    st, ineq = ACCURACY_CLAIMS[v.claim]
    for better, worse in ineq:
        for metric in METRICS:
            mine = [c for c in v.comparisons if (c.better, c.worse, c.metric) == (better, worse, metric)]
            label = f"{_name(better)}<{_name(worse)} {METRICS[metric]}"
            out.append((label, _part(mine)[0] if mine else NO_DATA))
    return out


def sensitivity(sens: pd.DataFrame) -> dict[str, dict[str, Verdict]]:
    """Per accuracy claim, its verdict under each condition of the sensitivity table
    (:func:`bench.report.summary.sensitivity_trials`; column ``condition``)."""
    if sens is None or sens.empty:
        return {}
    return {claim: {c: accuracy_claim(claim, g.drop(columns="condition"))
                    for c, g in sens.groupby("condition", sort=False)}
            for claim in ACCURACY_CLAIMS}


def with_sensitivity(main: Verdict, per_condition: dict[str, Verdict] | None) -> Verdict:
    """Rule 5: the default-protocol verdict ``main`` (Fig. 2's trials) stands when the sensitivity
    conditions (like for like: the same smaller sample under each condition) all give one verdict;
    when they differ the claim is *conditional*, with each condition's verdict in the evidence."""
    if not per_condition:
        return main
    listing = "; ".join(f"[{c}] {v.verdict}" for c, v in per_condition.items())
    if len({v.verdict for v in per_condition.values()}) == 1:
        return Verdict(main.claim, main.statement, main.verdict,
                       f"{main.evidence}. Sensitivity study: one verdict under every condition ({listing})",
                       main.comparisons)
    return Verdict(main.claim, main.statement, CONDITIONAL,
                   f"verdict changes with the protocol condition (sensitivity table): {listing}. Default protocol "
                   f"(Fig. 2's trials): {main.verdict} — {main.evidence}", main.comparisons)


# --- C4, C5, C7: summary-table rules -----------------------------------------------------------------------


_C4_CHECKS = ((OUR1, ZS, 10.0), (OUR1, HD, 20.0), (OUR2, ZS, 10.0), (OUR2, HD, 20.0))


def _time_check(timing: pd.DataFrame, other: str, ours: str, target: float) -> tuple[str, str, str]:
    """C4: is ``other`` at least ``target`` times slower than ``ours`` (data → X, paired trials over every σ)?
    Returns the outcome, the full evidence (with the per-σ spread of the ratio) and a short form."""
    w = stats.pairs(timing, other, ours, "total_s")
    tot = stats.paired_bootstrap(w[other].to_numpy(), w[ours].to_numpy())
    ws = stats.pairs(timing, other, ours, "solve_s")
    sol = stats.paired_bootstrap(ws[other].to_numpy(), ws[ours].to_numpy())
    ci = tot.median
    if not (np.isfinite(ci.lo) and np.isfinite(ci.hi)):
        outcome = f"not tested (fewer than {stats.MIN_PAIRS} paired trials)"
    elif ci.lo >= target:
        outcome = "met"
    elif ci.hi < 1.0:
        outcome = CONTRADICTED  # ours is significantly slower
    elif ci.hi < target:
        outcome = "missed"
    else:
        outcome = "undecided"
    per_sigma = w.dropna().groupby("sigma").apply(lambda g: g[other].median() / g[ours].median())
    spread = (f"; per σ {_fmt_range(list(per_sigma))}x over {len(per_sigma)} σ levels" if len(per_sigma) > 1
              else "")
    return (outcome, f"{other}/{ours} data→X = {ci.ratio:.3g}x [95 %: {ci.lo:.3g}, {ci.hi:.3g}] "
                     f"({sol.median.ratio:.3g}x solve only; target {target:g}x; {tot.n} paired trials{spread}): "
                     f"{outcome}",
            f"{_name(other)}/{_name(ours)} {ci.ratio:.3g}x [{ci.lo:.3g}, {ci.hi:.3g}]")


def _c4_verdict(outcomes: list[str]) -> str:
    if all(o.startswith("not tested") for o in outcomes):
        return NO_DATA
    if all(o == "met" for o in outcomes):
        return REPRODUCED
    if "met" in outcomes:
        return PARTLY
    return CONTRADICTED if CONTRADICTED in outcomes else NOT_REPRODUCED


def _cold_text(cold: pd.DataFrame | None, default: str) -> str:
    """Cold start as its own ratio: the first call of HD/ZS (CasADi builds its NLP) against the first call
    of OUR1/OUR2 on the default backend and on each CVXPY route (which compiles the problem)."""
    if cold is None or cold.empty:
        return ""
    c = cold.set_index(["method", "solver"])["cold_s"]
    parts = []
    for ours, other, _ in _C4_CHECKS:
        o_rows = [(s, v) for (m, s), v in c.items() if m == ours and (s == default or s.startswith("cvxpy-"))]
        h = [v for (m, _s), v in c.items() if m == other]
        for s, v in o_rows:
            if h and v > 0:
                parts.append(f"{_name(other)}/{_name(ours)}[{s}] {h[0] / v:.3g}x ({h[0] * 1e3:.3g} / {v * 1e3:.3g} ms)")
    return ("Cold start (first call in a fresh worker: CasADi NLP build, CVXPY compile, imports excluded; "
            "not deciding): " + ", ".join(parts)) if parts else ""


def c4(timing: pd.DataFrame, by_solver: pd.DataFrame | None = None, cold: pd.DataFrame | None = None) -> Verdict:
    """timing: per-trial times of the default backend (:func:`bench.report.summary.timing_trials`);
    by_solver: the same for every backend (``all_solvers=True``); cold: first-call costs
    (:func:`bench.report.summary.cold_start_table`), reported as their own ratio.

    Each speed-up "other / ours" is the ratio of median data → X times over paired trials of every σ of the
    timing study, with its paired bootstrap 95 % interval (and the spread of the per-σ ratios): *met* when
    the interval lies at or above the claimed factor, *contradicted* when it lies below 1 (ours slower),
    *missed* when below the factor, else undecided. Per backend of OUR1/OUR2: reproduced when every check is
    met, partly when some are, contradicted when none is and one is contradicted, no data when none could be
    tested, else not reproduced. The claim's verdict is the common one of every backend (SeDuMi, the paper's
    solver, beside the modern ones), else *conditional* on the backend."""
    st = "OUR1/OUR2 are >= 10x faster than ZS and >= 20x faster than HD"
    need = [OUR1, OUR2, HD, ZS]
    if timing is None or timing.empty or any(m not in set(timing["method"]) for m in need):
        return Verdict("C4", st, NO_DATA, "missing timings")
    checks = [_time_check(timing, other, ours, target) for ours, other, target in _C4_CHECKS]
    default_verdict = _c4_verdict([o for o, _, _ in checks])
    default = str(timing.loc[timing["method"].isin([OUR1, OUR2]), "solver"].iloc[0])
    evidence = f"[{default}] " + "; ".join(text for _, text, _ in checks)
    verdicts = {default: default_verdict}
    if by_solver is not None and not by_solver.empty and set(need) <= set(by_solver["method"]):
        ours_rows = by_solver["method"].isin([OUR1, OUR2])
        lines = []
        for s in sorted(set(by_solver.loc[ours_rows, "solver"])):
            sub = by_solver[~ours_rows | (by_solver["solver"] == s)]
            per = [_time_check(sub, other, ours, target) for ours, other, target in _C4_CHECKS]
            verdicts[s] = _c4_verdict([o for o, _, _ in per])
            lines.append(f"{s}: {verdicts[s]} ({', '.join(t for _, _, t in per)})")
        evidence += ". Per backend of OUR1/OUR2: " + "; ".join(lines)
    cold_text = _cold_text(cold, default)
    if cold_text:
        evidence += ". " + cold_text
    tested = {s: v for s, v in verdicts.items() if v != NO_DATA}
    if len(set(tested.values())) > 1:
        listing = ", ".join(f"[{s}] {v}" for s, v in tested.items())
        return Verdict("C4", st, CONDITIONAL, f"verdict changes with the backend: {listing}. {evidence}")
    return Verdict("C4", st, default_verdict, evidence)


#: C5 over windows: the two prediction errors judged (column, name, unit).
C5_METRICS = (("pred_rot_deg_mean", "rotation", "deg"), ("pred_trans_mm_mean", "translation", "mm"))


def c5_windows(windows: pd.DataFrame) -> Verdict:
    """C5 over every window of each recording (:func:`bench.report.summary.windows_table`).

    Per recording and metric (mean rotation and translation prediction error of a window), the paired
    bootstrap interval of the RMS ratio OUR2/HD across windows (pairs = the same window): *reproduced*
    ("at least as good") when the interval lies below 1 + :data:`C5_SLACK`, *contradicted* when it lies
    above it, else not significant. The claim is reproduced when every (recording, metric) is, partly
    when some are, contradicted when none is and one is contradicted, else not reproduced. Windows overlap
    (they share poses), so the interval is optimistic; the evidence gives the share of windows where OUR2
    is at least as good on both metrics."""
    st = "On real data OUR2 is at least as good as HD"
    if windows is None or windows.empty or not {OUR2, HD} <= set(windows["method"]):
        return Verdict("C5", st, NO_DATA, "no real-data windows with both OUR2 and HD")
    outcomes, parts = [], []
    for ds, g in windows.groupby("dataset"):
        wide = g.set_index(["window", "method"])[[c for c, _, _ in C5_METRICS]].unstack("method")
        if OUR2 not in wide.columns.get_level_values(1) or HD not in wide.columns.get_level_values(1):
            continue
        both = np.ones(len(wide), bool)
        texts = []
        for col, name, _unit in C5_METRICS:
            a, b = wide[(col, OUR2)].to_numpy(float), wide[(col, HD)].to_numpy(float)
            pc = stats.paired_bootstrap(a, b)
            bound = 1 + C5_SLACK
            if pc.n < stats.MIN_PAIRS or not np.isfinite(pc.rms.hi):
                o = NO_DATA
            else:
                o = REPRODUCED if pc.rms.hi < bound else CONTRADICTED if pc.rms.lo > bound else NOT_SIGNIFICANT
            outcomes.append(o)
            with np.errstate(invalid="ignore"):
                both &= a <= b * bound
            texts.append(f"{name} OUR2/HD RMS ratio {pc.rms.text()} (median ratio {pc.median.ratio:.3g}; OUR2 "
                         f"lower in {pc.a_lower}/{pc.n}): {o}")
        parts.append(f"{ds} ({len(wide)} windows): " + "; ".join(texts)
                     + f"; OUR2 within {C5_SLACK:.0%} of HD on both in {int(both.sum())}/{len(wide)} windows")
    if not outcomes or NO_DATA in outcomes:
        return Verdict("C5", st, NO_DATA, "; ".join(parts) or "no recording with both OUR2 and HD")
    if all(o == REPRODUCED for o in outcomes):
        verdict = REPRODUCED
    elif REPRODUCED in outcomes:
        verdict = PARTLY
    else:
        verdict = CONTRADICTED if CONTRADICTED in outcomes else NOT_REPRODUCED
    return Verdict("C5", st, verdict, "; ".join(parts) + f" (claim: interval below {1 + C5_SLACK:g})")


def c5(real: pd.DataFrame, windows: pd.DataFrame | None = None) -> Verdict:
    """real: rows per (dataset, method) without selection; columns pred_rot_deg_mean, pred_trans_mm_mean
    and optionally n_pred (predicted motions). windows: when the store has the ``real-windows`` study
    (:func:`bench.report.summary.windows_table`) the verdict is :func:`c5_windows`'s, and the one split is
    listed after it.

    Reproduced when on every recording OUR2's mean rotation and translation prediction errors are both within
    :data:`C5_SLACK` of HD's (one fit/predict split per recording), partly on some, not reproduced on none."""
    st = "On real data OUR2 is at least as good as HD"
    if real is None or real.empty:
        return c5_windows(windows) if windows is not None and not windows.empty else \
            Verdict("C5", st, NO_DATA, "no dataset rows")
    results, parts = [], []
    for ds, g in real.groupby("dataset"):
        g = g.set_index("method")
        if OUR2 not in g.index or HD not in g.index:
            continue
        o, h = g.loc[OUR2], g.loc[HD]
        good = (o.pred_rot_deg_mean <= h.pred_rot_deg_mean * (1 + C5_SLACK)
                and o.pred_trans_mm_mean <= h.pred_trans_mm_mean * (1 + C5_SLACK))
        results.append(bool(good))
        n = f" (means over {int(o.n_pred)} predicted motions, one split)" if "n_pred" in g and \
            pd.notna(o.n_pred) else ""
        parts.append(f"{ds}: OUR2 {o.pred_rot_deg_mean:.3f} deg / {o.pred_trans_mm_mean:.2f} mm vs HD "
                     f"{h.pred_rot_deg_mean:.3f} deg / {h.pred_trans_mm_mean:.2f} mm{n}")
    if not results:
        return Verdict("C5", st, NO_DATA, "no dataset with both OUR2 and HD")
    verdict = REPRODUCED if all(results) else (PARTLY if any(results) else NOT_REPRODUCED)
    if windows is not None and not windows.empty:
        w = c5_windows(windows)
        return Verdict("C5", st, w.verdict, f"{w.evidence}. The paper's one split: " + "; ".join(parts))
    return Verdict("C5", st, verdict, "; ".join(parts))


# --- C6: starting values ----------------------------------------------------------------------------------


def start_failures(starts: pd.DataFrame) -> pd.DataFrame:
    """Per row of :func:`bench.report.summary.starts_table`: ``failed`` (bool) and ``criterion``.

    Criterion ``no answer``; else ``certificate`` where ``certified_global`` is present and not null (failed =
    not certified globally optimal); else, for HD/ZS rows, ``>90 deg`` (rotation error above
    :data:`WRONG_BASIN_DEG`); L∞ rows without a certificate fail only by giving no answer.
    """
    no_answer = starts["ok"] != 1
    linf = starts["method"].str.startswith("linf-").to_numpy()
    if "certified_global" in starts:
        cert = starts["certified_global"]
        has_cert = cert.notna().to_numpy()
        cert_fail = has_cert & ~cert.fillna(True).astype(bool).to_numpy()
    else:
        has_cert = np.zeros(len(starts), bool)
        cert_fail = has_cert
    basin = (starts["e_R_deg"].to_numpy(dtype=float) > WRONG_BASIN_DEG) & ~linf
    failed = no_answer.to_numpy() | np.where(has_cert, cert_fail, basin)
    criterion = np.where(no_answer, "no answer", np.where(has_cert, "certificate",
                                                         np.where(linf, "answered (L∞)", f">{WRONG_BASIN_DEG:g} deg")))
    return pd.DataFrame({"failed": failed, "criterion": criterion}, index=starts.index)


def _rate_text(k: int, n: int) -> str:
    lo, hi = stats.proportion_interval(k, n)
    return f"{k}/{n} = {k / n:.1%} [95 %: {lo:.1%}, {hi:.1%}]"


def c6(starts: pd.DataFrame, method: str) -> Verdict:
    """C6 for one nonlinear method (``hd`` or ``zs``). starts: one row per fit with columns method, start,
    sigma, trial, ok, e_R_deg and optionally certified_global (:func:`bench.report.summary.starts_table`)."""
    name = _name(method)
    claim = f"C6-{name}"
    st = f"L∞ methods need no starting value, while {name} from poor starts fails"
    if starts is None or starts.empty:
        return Verdict(claim, st, NO_DATA, "no start-sensitivity rows")
    # the L∞ fits with their default prior (a poor prior q̂ is C6-L∞'s question, :func:`c6_prior`)
    linf = starts["method"].str.startswith("linf-") & (starts["start"].fillna("") == "")
    mine = starts["method"] == method
    poor = mine & starts["start"].isin(["identity", "random"])
    if not linf.any() or not poor.any():
        return Verdict(claim, st, NO_DATA, f"need L∞ rows and {name} from identity/random starts")
    f = start_failures(starts)
    linf_k, linf_n = int(f.loc[linf, "failed"].sum()), int(linf.sum())
    k, n = int(f.loc[poor, "failed"].sum()), int(poor.sum())
    crit = f.loc[poor | linf, "criterion"].value_counts()
    crit_text = {"no answer": "no answer", "certificate": "certified global optimum",
                 f">{WRONG_BASIN_DEG:g} deg": f"rotation error > {WRONG_BASIN_DEG:g}° (no certificate stored)",
                 "answered (L∞)": "L∞ answer (convex, no certificate stored)"}
    parts = [f"L∞ fits failed: {_rate_text(linf_k, linf_n)}"]
    for s, g in starts[mine].groupby("start", sort=True):
        parts.append(f"{name} from {s}: {_rate_text(int(f.loc[g.index, 'failed'].sum()), len(g))} failed")
    parts.append(f"{name} from poor starts (identity, random): {_rate_text(k, n)} failed")
    if "scenario" in starts and starts.loc[poor, "scenario"].nunique() > 1:
        parts.append("by scenario: " + ", ".join(
            f"{sc} {int(f.loc[g.index, 'failed'].sum())}/{len(g)}" for sc, g in starts[poor].groupby("scenario")))
    parts.append("failure criterion used: " + ", ".join(f"{crit_text[c]} for {int(v)} fits"
                                                         for c, v in sorted(crit.items())))
    if linf_k > 0 or k == 0:
        verdict = NOT_REPRODUCED
    elif k / n < C6_FAIL_FRACTION:
        verdict = PARTLY
    else:
        verdict = REPRODUCED
    return Verdict(claim, st, verdict, "; ".join(parts) + f" (claim needs >= {C6_FAIL_FRACTION:.0%} failures)")


def c6_prior(starts: pd.DataFrame) -> Verdict:
    """C6's L∞ half: OUR2 with a poor prior q̂ (rows whose start is ``prior identity`` / ``prior random``,
    studies ``start-prior-*``) against its default prior (start "") on the same trials.

    A poor-prior fit fails when it gives no answer or its rotation error exceeds :data:`WRONG_BASIN_DEG`
    (synthetic: against the truth; real windows: against the default-prior fit). On the synthetic trials
    with σ > 0 the paired bootstrap RMS ratio of e_R_deg (poor / default) is computed per prior. *Reproduced*
    (the prior does not matter) when no poor-prior fit fails and every ratio's interval lies below
    :data:`C6_PRIOR_MARGIN`; *contradicted* when at least :data:`C6_FAIL_FRACTION` fail or an interval lies
    above it; else *partly*."""
    claim, st = "C6-L∞", "OUR2 needs no starting value: a poor prior q̂ (identity, random) gives the same answer"
    if starts is None or starts.empty:
        return Verdict(claim, st, NO_DATA, "no start-sensitivity rows")
    dq = starts[starts["method"] == OUR2]
    poor = dq[dq["start"].fillna("").str.startswith("prior ")]
    if poor.empty or not (dq["start"].fillna("") == "").any():
        return Verdict(claim, st, NO_DATA, "need OUR2 rows with a poor prior (start-prior-*) and its default")
    failed = (poor["ok"] != 1) | (poor["e_R_deg"].astype(float) > WRONG_BASIN_DEG)
    k, n = int(failed.sum()), len(poor)
    parts = [f"poor-prior fits failed: {_rate_text(k, n)}"]
    sides = []
    synth = dq[(dq["kind"] != "dataset") & (dq["sigma"].fillna(0) > 0)] if "kind" in dq else dq[dq["sigma"] > 0]
    for prior, g in poor.groupby("start"):
        pk = int(failed.loc[g.index].sum())
        text = f"{prior}: {pk}/{len(g)} failed"
        sub = synth[synth["start"].fillna("").isin(["", prior])]
        sub = sub.assign(method=np.where(sub["start"] == prior, "poor", "default"))
        if not sub.empty and {"poor", "default"} <= set(sub["method"]):
            pc = stats.paired_bootstrap(*(stats.pairs(sub, "poor", "default", "e_R_deg")[c].to_numpy()
                                          for c in ("poor", "default")))
            if pc.n >= stats.MIN_PAIRS and np.isfinite(pc.rms.hi):
                sides.append(1 if pc.rms.lo > C6_PRIOR_MARGIN else -1 if pc.rms.hi < C6_PRIOR_MARGIN else 0)
            text += f", e_R RMS ratio poor/default {pc.rms.text()} over {pc.n} synthetic trials"
        real = g[g["kind"] == "dataset"] if "kind" in g else g.iloc[:0]
        if len(real):
            text += (f", real windows: median angle to the default-prior fit "
                     f"{float(real['e_R_deg'].median()):.3g}° (max {float(real['e_R_deg'].max()):.3g}°)")
        parts.append(text)
    if k >= C6_FAIL_FRACTION * n or any(s > 0 for s in sides):
        verdict = CONTRADICTED
    elif k == 0 and sides and all(s < 0 for s in sides):
        verdict = REPRODUCED
    else:
        verdict = PARTLY
    return Verdict(claim, st, verdict, "; ".join(parts) + f" (same answer: ratio interval below "
                                                          f"{C6_PRIOR_MARGIN:g} and no failure)")


def c6_all(starts: pd.DataFrame) -> list[Verdict]:
    """C6 split by method: HD, then ZS, then the L∞ half (OUR2's prior) when the store has it."""
    out = [c6(starts, HD), c6(starts, ZS)]
    if starts is not None and not starts.empty and starts["start"].fillna("").str.startswith("prior ").any():
        out.append(c6_prior(starts))
    return out


# --- C7: Algorithm 1 --------------------------------------------------------------------------------------



def outlier_summary(outliers: pd.DataFrame) -> pd.DataFrame:
    """Per (method, rule, threshold) over the trials of every outlier scenario: runs, refused (no answer),
    mean precision, mean recall, mean F1 (a run that removed nothing has F1 0; a refused run counts 0), and
    the median e_R_deg / e_t_rel after, beside the same method's median without selection (``before``; for
    RANSAC the plain Park–Martin fit)."""
    if outliers is None or outliers.empty:
        return pd.DataFrame()
    t = outliers.copy()
    p, r = t["precision"].fillna(0.0), t["recall"].fillna(0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t["f1"] = np.where(p + r > 0, 2 * p * r / (p + r), 0.0)
    t.loc[t["ok"] != 1, "f1"] = 0.0
    none = t[t["rule"] == "none"]
    before = none.groupby("method")[["e_R_deg", "e_t_rel"]].median()
    sel = t[t["rule"] != "none"]
    g = sel.groupby(["method", "rule", "threshold"])
    out = pd.DataFrame({"runs": g.size(), "refused": g["ok"].apply(lambda s: int((s != 1).sum())),
                        "precision": g["precision"].mean(), "recall": g["recall"].mean(), "f1": g["f1"].mean(),
                        "e_R_after": g["e_R_deg"].median(), "e_t_after": g["e_t_rel"].median()}).reset_index()
    ref = out["method"].where(out["rule"] != "ransac", "park")
    out["e_R_before"] = ref.map(before["e_R_deg"]) if len(before) else np.nan
    out["e_t_before"] = ref.map(before["e_t_rel"]) if len(before) else np.nan
    return out


def recommend_thresholds(summary_: pd.DataFrame) -> pd.DataFrame:
    """The recommended threshold per (method, rule), by the written rule: among the swept thresholds at which
    no run was refused, the one of highest mean F1 of the removed set (ties: the larger threshold, which
    removes less); none when every threshold had a refusal."""
    rows = []
    if summary_ is None or summary_.empty:
        return pd.DataFrame()
    for _, g in summary_.groupby(["method", "rule"]):
        cand = g[g["refused"] == 0]
        if cand.empty:
            continue
        best = cand.sort_values(["f1", "threshold"], ascending=[False, False]).iloc[0]
        rows.append(best)
    return pd.DataFrame(rows).reset_index(drop=True)


def c7_outliers(outliers: pd.DataFrame) -> tuple[str, str]:
    """C7's synthetic half: (verdict, evidence). At each (method, rule)'s recommended threshold, the paper's
    batch rule on OUR1 and on OUR2 "removes the bad motions" when its mean precision and recall are both at
    least :data:`C7_PR` and its median rotation error after is below before. Both: reproduced; one:
    partly; neither: not reproduced. The support variant and RANSAC are listed, not deciding."""
    rec = recommend_thresholds(outlier_summary(outliers))
    if rec.empty:
        return NO_DATA, "no outlier study rows (or every threshold refused)"
    texts, good = [], {}
    for r in rec.itertuples():
        ok = bool(r.precision >= C7_PR and r.recall >= C7_PR and r.e_R_after < r.e_R_before)
        if r.rule == "batch":
            good[r.method] = ok
        texts.append(f"{_name(r.method)} {r.rule} at e = {r.threshold:g}: precision {r.precision:.2f}, recall "
                     f"{r.recall:.2f}, median e_R {r.e_R_before:.3g} → {r.e_R_after:.3g} deg, e_t "
                     f"{r.e_t_before:.3g} → {r.e_t_after:.3g} ({int(r.runs)} runs)")
    missing = [m for m in (OUR1, OUR2) if m not in good]
    if len(missing) == 2:
        return NOT_REPRODUCED, ("the batch rule was refused at every threshold on OUR1 and OUR2; "
                                + "; ".join(texts))
    n_ok = sum(good.values())
    verdict = REPRODUCED if n_ok == 2 else PARTLY if n_ok == 1 else NOT_REPRODUCED
    note = f" (no refusal-free threshold for {', '.join(_name(m) for m in missing)})" if missing else ""
    return verdict, ("known outliers, at the recommended threshold of each rule: " + "; ".join(texts) + note
                     + f"; reproduced = the batch rule with precision and recall >= {C7_PR:g} and a lower "
                       "rotation error on OUR1 and OUR2")


def screw_gap_text(selection: pd.DataFrame) -> str:
    """Real data: median |θ_A − θ_B| (deg, X-independent) of the motions Algorithm 1 removed vs kept."""
    if selection is None or selection.empty or "screw_gap_deg" not in selection:
        return ""
    parts = []
    for r in selection.itertuples():
        gaps, removed = r.screw_gap_deg, r.removed
        if not isinstance(gaps, list) or not isinstance(removed, list) or not removed:
            continue
        rem = [gaps[i] for i in removed if i < len(gaps)]
        kept = [g for i, g in enumerate(gaps) if i not in set(removed)]
        parts.append(f"{r.dataset} {r.select}: |θ_A − θ_B| removed median {np.median(rem):.3g}° vs kept "
                     f"{np.median(kept):.3g}°" if kept else f"{r.dataset} {r.select}: all removed")
    return "; ".join(parts)


def c7(selection: pd.DataFrame, outliers: pd.DataFrame | None = None) -> Verdict:
    """C7: with a known-outlier study (:func:`bench.report.summary.outlier_table`) its verdict
    (:func:`c7_outliers`) decides and the real-data evidence (:func:`c7_real`, with the screw-congruence gap
    of removed vs kept motions) follows; without one, :func:`c7_real` decides."""
    real = c7_real(selection)
    gap = screw_gap_text(selection)
    real_text = real.evidence + (f"; {gap}" if gap else "")
    if outliers is None or outliers.empty:
        return Verdict(real.claim, real.statement, real.verdict, real_text)
    verdict, text = c7_outliers(outliers)
    return Verdict(real.claim, real.statement, verdict, f"{text}. Real data ({real.verdict} by the real-data "
                                                        f"rule): {real_text}")


def c7_real(selection: pd.DataFrame) -> Verdict:
    """selection: rows per (dataset, select) for one L∞ method; columns select ('' = none), n_kept, n_fit,
    residual_max, pred_rot_deg_mean, pred_trans_mm_mean, ok, message.

    Judged on the recordings where support mode removed motions: reproduced when there the max residual and
    the mean held-out rotation error both drop, partly when only the residual drops somewhere, else (or when
    nothing was removed anywhere) not reproduced."""
    st = "Algorithm 1 removes bad motions"
    if selection is None or selection.empty:
        return Verdict("C7", st, NO_DATA, "no selection rows")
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
        return Verdict("C7", st, NO_DATA if not parts else NOT_REPRODUCED,
                       "; ".join(parts) or "no dataset with and without selection")
    # Reproduced: removal lowers the max residual and improves held-out prediction; partly: it lowers the
    # residual (the motions it removed were the worst fitted) but prediction does not improve.
    verdict = (REPRODUCED if all(a and p for a, p in outcomes)
               else PARTLY if any(a for a, _ in outcomes) else NOT_REPRODUCED)
    return Verdict("C7", st, verdict, "; ".join(parts))
