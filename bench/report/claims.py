"""The claims ledger: each claim of the paper, judged by a written rule on tables computed from the store.

Every rule is a pure function of pandas tables (see :mod:`bench.report.summary`) and returns a
:class:`Verdict` whose evidence carries the numbers it rests on, so the ledger is code, tested, not prose.

**Parts and words.** Every claim is split into *parts*, each one statement that the data can reproduce,
contradict or leave open (one inequality on one metric; one speed-up; one failure rate). Each part has one
outcome: ``reproduced``, ``contradicted`` or ``not significant`` (``no data`` when it cannot be tested).
The claim's word is computed from its parts by one rule (:func:`claim_word`), in a fixed vocabulary
(:data:`VOCABULARY`):

* *reproduced*: every part reproduced;
* *mixed*: at least one part reproduced and at least one contradicted;
* *contradicted*: at least one part contradicted, none reproduced;
* *not reproduced*: no part contradicted, but not every part reproduced;
* *no data*: a part could not be tested.

**Conditions** (:func:`with_conditions`). A claim judged under stated conditions (the sensitivity study of
C1–C3: length unit, σ_t, noise model, λ, OUR2's options; the backends of C4) keeps the main run's word
unless a condition *contradicts the main result*: a part contradicted under the condition that the main run
did not contradict, or reproduced under it where the main run contradicted it. Then the word is *depends on
<conditions>*, and the cell names the part that flips and how. A part that is only significant in one of
the two never changes the word (it is listed).

**Accuracy claims C1–C3: one test per inequality** (:func:`accuracy_claim`). A part is one claimed
inequality "a is more accurate than b" on one metric (``e_R_fro`` or ``e_t_rel``, Fig. 2's per-trial errors)
over *every* σ > 0 at once: trials share geometry and noise draws across σ, so the σ levels are one
experiment, not ten (:func:`bench.report.stats.pooled_paired_bootstrap`: the statistic is the geometric
mean over σ of the RMS ratios a/b, resampling whole trials). The parts of one claim are tested together with
Holm's step-down correction (:func:`bench.report.stats.holm`) at family-wise level :data:`ALPHA`: a part is
reproduced when its Holm-adjusted p-value is below :data:`ALPHA` and the ratio is below 1, contradicted when
the adjusted p is below :data:`ALPHA` and the ratio above 1. The per-σ intervals, median ratios and sign
tests are listed beside it; they do not decide.

C4–C7: see their functions; each maps its checks onto parts and uses :func:`claim_word`. C8–C10 (the paper's
claims on real data beyond C5: quaternion against matrix methods, Table II's time ratios, OUR1 and OUR2
equally fast) are in :mod:`bench.report.claims_real`, by the same words.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import stats

OUR1, OUR2, HD, ZS = "linf-kron", "linf-dq", "hd", "zs"
SHORT = {OUR1: "OUR1", OUR2: "OUR2", HD: "HD", ZS: "ZS"}
#: The names spelled out (the report's summary uses them).
LONG = {OUR1: "OUR1 (Kronecker / matrix L∞ method)", OUR2: "OUR2 (dual-quaternion L∞ method)",
        HD: "HD (Horaud–Dornaika, nonlinear least squares)", ZS: "ZS (Zhuang–Shiu, nonlinear least squares)"}
REPRODUCED, MIXED, NOT_REPRODUCED = "reproduced", "mixed", "not reproduced"
CONTRADICTED, DEPENDS, NO_DATA = "contradicted", "depends on", "no data"
#: The claim words (``depends on`` is followed by the conditions that flip a part).
VOCABULARY = (REPRODUCED, MIXED, NOT_REPRODUCED, CONTRADICTED, DEPENDS, NO_DATA)
NOT_SIGNIFICANT = "not significant"
#: The per-trial errors of C1–C3 and their names in Fig. 2.
METRICS = {"e_R_fro": "e_R", "e_t_rel": "e_t"}
#: Family-wise error level of each claim's parts (Holm for C1–C3, Bonferroni intervals elsewhere).
ALPHA = 0.05
#: Rotation error (deg) above which a fit is counted "in a wrong basin" in Fig. 2's descriptive table
#: (not a verdict criterion: C6 uses the certificate or the objective).
WRONG_BASIN_DEG = 90.0
#: C6 [the package's threshold]: "fails from poor starts" means a failure rate of at least this; "needs no
#: starting value" means a rate below it. Decided by the exact interval against it.
C6_FAIL_FRACTION = 0.1
#: C6: a fit without a certificate misses its cost's global optimum when its objective exceeds the lowest
#: objective of any start of the same method on the same data by more than this relative amount.
C6_OBJECTIVE_RTOL = 1e-6
#: C6-L∞: a poor prior may make OUR2 at most this much less accurate (RMS ratio of e_R) and still "need no
#: starting value" [the package's margin].
C6_PRIOR_MARGIN = 1.1
#: C7 [the package's criterion, not the paper's]: a rule "removes the bad motions" at a threshold when its
#: mean precision and mean recall of the removed set are both at least this.
C7_PR = 0.9

RULES = (
    ("How a claim's word is made",
     "each claim is split into parts (one inequality on one metric, one speed-up, one failure rate); each "
     "part is reproduced, contradicted or not significant. Word: reproduced = every part reproduced; mixed = "
     "some reproduced and some contradicted; contradicted = some contradicted, none reproduced; not "
     "reproduced = none contradicted but not all reproduced; no data = a part could not be tested. Under "
     "stated conditions (sensitivity study, backends) the main run's word stands unless a condition "
     "contradicts the main result (a part contradicted there that the main run did not contradict, or "
     "reproduced there where the main run contradicted it): then the word is 'depends on <condition>'. "
     "The cell names the deciding part."),
    ("C1–C3 (accuracy)",
     "one test per inequality and metric over all σ > 0 levels: a paired bootstrap that resamples whole "
     f"trials (the same trials at every σ; {stats.RESAMPLES} resamples, seed {stats.SEED}) of the geometric "
     "mean over σ of the RMS ratios (claimed-better / other); two-sided bootstrap p-value; Holm's correction "
     f"across the parts of the claim at family-wise level {ALPHA:g}. Reproduced when the adjusted p < "
     f"{ALPHA:g} and the ratio < 1, contradicted when the adjusted p < {ALPHA:g} and the ratio > 1. Per-σ "
     "intervals, median ratios and sign tests are listed, not deciding. Pairs without an answer are counted "
     "in the evidence."),
    ("C4 (speed)",
     "each claimed speed-up (other / ours, median data → X time over paired trials of every σ) with a "
     f"paired bootstrap interval at level 1 − {ALPHA:g}/4 (Bonferroni over the four): reproduced when the "
     "interval lies at or above the claimed factor, contradicted when below it, else not significant; the "
     "default backend is the main run, the other backends of OUR1/OUR2 are conditions. Decided on the CPU "
     "time of the timed calls (a shared machine's other processes inflate wall time); the wall-time ratio of "
     "the same calls and the machine's 1-minute load are listed beside it (wall time data → X decides only for "
     "a store without CPU times). The CPU time spans the whole call: data → X plus the degeneracy check of every "
     "method and OUR1/OUR2's independent residual check, which their data → X time excludes, so it is "
     "conservative for the claim (it counts more of OUR1/OUR2's time than of HD/ZS's)."),
    ("C5 (real data)",
     "OUR2's prediction error below HD's ('slightly superior'): per recording and metric the RMS ratio "
     "OUR2 / HD across every window of consecutive poses, with a moving-block bootstrap (block = the windows "
     f"one window overlaps) at level 1 − {ALPHA:g}/m (Bonferroni over the m parts): reproduced below 1, "
     "contradicted above 1."),
    ("C6 (starting values)",
     "one statement with parts: HD fails from poor starts (identity, random); ZS fails from poor starts; "
     "L∞ fits fail (no answer or an answer that is not verified); OUR2 with a poor prior q̂ gives the same "
     "accuracy. A fit fails when it gives no answer or misses the global optimum of its own cost (the SDP "
     "certificate where stored; else its objective above the lowest of any start of that method on the same "
     f"data by > {C6_OBJECTIVE_RTOL:g} relative). Failure rates are decided by their exact interval (level 1 − "
     f"{ALPHA:g}/m) against {C6_FAIL_FRACTION:.0%} (the package's threshold): 'fails' reproduced when the "
     "interval lies above it, contradicted when below; 'L∞ needs no start' the other way round. The prior: "
     f"paired RMS ratio of e_R (poor / default prior) below {C6_PRIOR_MARGIN:g} reproduced, above it "
     "contradicted."),
    ("C7 (Algorithm 1)",
     "with known outliers (synthetic): the batch rule's threshold is chosen on half of the trials (highest "
     "mean F1 of the removed set among thresholds without a refusal) and scored on the other half; per "
     f"method (OUR1, OUR2) reproduced when precision and recall are both ≥ {C7_PR:g} (the package's own "
     "criterion; the paper states none) and the rotation error drops, contradicted when both are below it "
     "or the error rises, else not significant."),
)


@dataclass(frozen=True)
class Comparison:
    """One claimed inequality (``better`` more accurate than ``worse``) on one metric at one σ (listed in the
    details table; the decision is the pooled :class:`Part`)."""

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
class Part:
    """One part of a claim: a label (e.g. ``OUR2<OUR1 e_t``), its outcome, and a short number with its
    interval (the one the summary shows)."""

    label: str
    outcome: str
    number: str = ""


@dataclass(frozen=True)
class Verdict:
    claim: str
    statement: str
    verdict: str
    evidence: str
    comparisons: tuple[Comparison, ...] = ()
    parts: tuple[Part, ...] = ()
    #: The part (or condition) that decides the word, named in the ledger cell.
    decided_by: str = ""
    #: The claim's word under each stated condition (name → verdict), when judged under conditions.
    conditions: dict = field(default_factory=dict, compare=False)
    #: One number with its interval and one sentence, for the one-screen summary.
    headline: str = ""


def _side_outcome(side: int) -> str:
    return REPRODUCED if side < 0 else CONTRADICTED if side > 0 else NOT_SIGNIFICANT


def _name(m: str) -> str:
    return SHORT.get(m, m)


# --- the word of a claim from its parts --------------------------------------------------------------------


def claim_word(outcomes: list[str]) -> str:
    """A claim's word from its parts' outcomes (the module docstring's rule)."""
    if not outcomes or NO_DATA in outcomes:
        return NO_DATA
    if all(o == REPRODUCED for o in outcomes):
        return REPRODUCED
    if REPRODUCED in outcomes and CONTRADICTED in outcomes:
        return MIXED
    if CONTRADICTED in outcomes:
        return CONTRADICTED
    return NOT_REPRODUCED


def deciding_parts(parts: tuple[Part, ...] | list[Part], word: str) -> str:
    """The parts that decide ``word``: the contradicted and reproduced ones of a mixed claim, the
    contradicted ones of a contradicted claim, the open ones of a claim not reproduced, every part of a
    reproduced one."""
    def names(outcome: str) -> str:
        return ", ".join(p.label for p in parts if p.outcome == outcome)

    if word == REPRODUCED:
        return f"all {len(parts)} parts reproduced" if len(parts) > 1 else f"{parts[0].label} reproduced"
    if word == MIXED:
        return f"{names(CONTRADICTED)} contradicted; {names(REPRODUCED)} reproduced"
    if word == CONTRADICTED:
        return f"{names(CONTRADICTED)} contradicted"
    if word == NOT_REPRODUCED:
        return f"{names(NOT_SIGNIFICANT)} not significant"
    return ", ".join(p.label for p in parts if p.outcome == NO_DATA) + " not tested" if parts else "no parts"


def flips(main: tuple[Part, ...], other: tuple[Part, ...]) -> list[tuple[str, str, str]]:
    """(label, main outcome, other outcome) of every part where ``other`` contradicts the main result: the
    part contradicted there and not in the main run, or reproduced there where the main run contradicted it."""
    ref = {p.label: p.outcome for p in main}
    out = []
    for p in other:
        m = ref.get(p.label, NO_DATA)
        if (p.outcome == CONTRADICTED and m != CONTRADICTED) or (p.outcome == REPRODUCED and m == CONTRADICTED):
            out.append((p.label, m, p.outcome))
    return out


def with_conditions(main: Verdict, per_condition: dict[str, Verdict] | None, kind: str = "condition") -> Verdict:
    """The main run's verdict, judged beside the same claim under each stated condition (module docstring):
    its word stands unless a condition contradicts the main result; then the word is ``depends on <c>``."""
    if not per_condition:
        return main
    listing = "; ".join(f"[{c}] {v.verdict}" for c, v in per_condition.items())
    flipped = {c: f for c, v in per_condition.items() if (f := flips(main.parts, v.parts))}
    conditions = {c: v.verdict for c, v in per_condition.items()}
    if not flipped:
        return Verdict(main.claim, main.statement, main.verdict,
                       f"{main.evidence}. Under every {kind} no part contradicts the main result ({listing})",
                       main.comparisons, main.parts, main.decided_by, conditions, main.headline)
    how = "; ".join(f"{label} {m} in the main run, {o} under {c}" for c, fs in flipped.items()
                    for label, m, o in fs)
    short = []
    for c, fs in flipped.items():  # grouped: the parts that flip the same way under one condition
        groups: dict[tuple[str, str], list[str]] = {}
        for label, m, o in fs:
            groups.setdefault((m, o), []).append(label)
        short.append(f"under {c}: " + "; ".join(f"{', '.join(labels)} {o} (main run: {m})"
                                                for (m, o), labels in groups.items()))
    word = f"{DEPENDS} {', '.join(flipped)}"
    return Verdict(main.claim, main.statement, word,
                   f"a {kind} contradicts the main result: {how}. Per {kind}: {listing}. Main run: "
                   f"{main.verdict} ({main.decided_by}) — {main.evidence}",
                   main.comparisons, main.parts, "; ".join(short) + f". Main run {main.verdict}: {main.decided_by}",
                   conditions, main.headline)


# --- C1–C3: paired comparisons ------------------------------------------------------------------------------


def comparisons(trials: pd.DataFrame, claim: str, inequalities: list[tuple[str, str]]) -> list[Comparison]:
    """Every (inequality, metric, σ > 0) comparison of a claim on a per-trial table
    (:func:`bench.report.summary.fig2_trials`), for the details table."""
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


def part_label(better: str, worse: str, metric: str) -> str:
    return f"{_name(better)}<{_name(worse)} {METRICS[metric]}"


def _pooled_parts(trials: pd.DataFrame, inequalities: list[tuple[str, str]]
                  ) -> list[tuple[str, str, str, stats.PooledComparison | None]]:
    t = trials[trials["sigma"] > 0] if trials is not None and not trials.empty else None
    present = set(t["method"]) if t is not None else set()
    out = []
    for better, worse in inequalities:
        for metric in METRICS:
            if better not in present or worse not in present:
                out.append((better, worse, metric, None))
                continue
            a, b, _ = stats.trial_matrix(t, better, worse, metric)
            out.append((better, worse, metric, stats.pooled_paired_bootstrap(a, b) if a.size else None))
    return out


def _accuracy_rule(trials: pd.DataFrame, claim: str, statement: str,
                   inequalities: list[tuple[str, str]]) -> Verdict:
    comps = comparisons(trials, claim, inequalities)
    pooled = _pooled_parts(trials, inequalities)
    tested = [pc for *_, pc in pooled if pc is not None and np.isfinite(pc.ratio.hi)]
    adjusted = iter(stats.holm([pc.p for pc in tested]))
    parts, texts = [], []
    for better, worse, metric, pc in pooled:
        label = part_label(better, worse, metric)
        if pc is None:
            parts.append(Part(label, NO_DATA))
            texts.append(f"{label}: no trials")
            continue
        if not np.isfinite(pc.ratio.hi):
            parts.append(Part(label, NO_DATA))
            texts.append(f"{label}: not tested (fewer than {stats.MIN_PAIRS} complete pairs at some σ)")
            continue
        p_adj = next(adjusted)
        outcome = (NOT_SIGNIFICANT if p_adj >= ALPHA else REPRODUCED if pc.ratio.ratio < 1 else CONTRADICTED)
        mine = [c.stats for c in comps if (c.better, c.worse, c.metric) == (better, worse, metric) and c.tested]
        number = f"{pc.ratio.ratio:.3g} [{pc.ratio.lo:.3g}, {pc.ratio.hi:.3g}]"
        parts.append(Part(label, outcome, number))
        per_sigma = (f"; per σ RMS ratio {_fmt_range([x.rms.ratio for x in mine])}, median ratio "
                     f"{_fmt_range([x.median.ratio for x in mine])}; {_name(better)} lower in "
                     f"{sum(x.a_lower for x in mine)}/{sum(x.n for x in mine)} pairs") if mine else ""
        texts.append(f"{label}: {outcome} — geometric-mean RMS ratio over {pc.n_strata} σ levels {number} "
                     f"(95 %), p = {pc.p:.3g}, Holm p = {p_adj:.3g}; {pc.n_trials} trials × {pc.n_strata} σ = "
                     f"{pc.pairs} complete pairs" + (f", {pc.dropped} pairs without an answer counted as "
                                                     "missing" if pc.dropped else "") + per_sigma)
    word = claim_word([p.outcome for p in parts])
    decided = deciding_parts(parts, word)
    return Verdict(claim, statement, word, "; ".join(texts), tuple(comps), tuple(parts), decided,
                   headline=_accuracy_headline(parts, word))


def _accuracy_headline(parts: list[Part], word: str) -> str:
    """The one number of a C1–C3 claim: the deciding part's ratio with its interval."""
    order = {MIXED: CONTRADICTED, CONTRADICTED: CONTRADICTED, NOT_REPRODUCED: NOT_SIGNIFICANT}
    want = order.get(word, REPRODUCED)
    pick = next((p for p in parts if p.outcome == want and p.number), next((p for p in parts if p.number), None))
    return f"{pick.label} RMS ratio {pick.number}" if pick else ""


def _by_condition(trials: pd.DataFrame, rule) -> Verdict:
    """Run ``rule`` per stated condition when the per-trial table has a ``condition`` column with more than
    one value: the default condition ("" when present, else the first) is the main run, the others conditions
    (:func:`with_conditions`)."""
    if trials is None or "condition" not in trials or trials["condition"].nunique(dropna=False) <= 1:
        return rule(trials)
    cond = trials["condition"].fillna("")
    per = {c: rule(trials[cond == c]) for c in sorted(cond.unique())}
    main_name = next(iter(per))
    main = per.pop(main_name)
    return with_conditions(main, per)


#: The accuracy claims: statement and claimed inequalities (better, worse).
ACCURACY_CLAIMS = {
    "C1": ("OUR2 (dual quaternion) is more accurate than OUR1 (Kronecker)", [(OUR2, OUR1)]),
    "C2": ("HD is more accurate than OUR1 and OUR2 under Gaussian noise", [(HD, OUR1), (HD, OUR2)]),
    "C3": ("ZS is the least accurate of OUR1, OUR2, HD, ZS", [(OUR1, ZS), (OUR2, ZS), (HD, ZS)]),
}


def accuracy_claim(claim: str, trials: pd.DataFrame) -> Verdict:
    """C1, C2 or C3 on a per-trial table (module docstring)."""
    st, ineq = ACCURACY_CLAIMS[claim]
    return _by_condition(trials, lambda t: _accuracy_rule(t, claim, st, ineq))


def c1(trials: pd.DataFrame) -> Verdict:
    """trials: per-trial fig2 errors (:func:`bench.report.summary.fig2_trials`)."""
    return accuracy_claim("C1", trials)


def c2(trials: pd.DataFrame) -> Verdict:
    return accuracy_claim("C2", trials)


def c3(trials: pd.DataFrame) -> Verdict:
    return accuracy_claim("C3", trials)


# --- C3 split: accuracy at the certified global optimum, and the not-global rate -------------------------


def c3_split(trials: pd.DataFrame) -> tuple[Verdict, pd.DataFrame]:
    """C3 split in two (the RMS verdict of C3 can rest on the few trials where a nonlinear fit lands in a
    wrong basin):

    * the verdict of C3's inequalities on the trials where every nonlinear fit compared (HD, ZS) is
      certified globally optimal for its own cost (``cert_global`` = 1): a fit not certified global, or not
      certified, is a missing pair (counted);
    * the table of each nonlinear method's fits: certified global, not certified global (gap above
      tolerance; with the tight relaxation of these costs the fit is proven not global — Ipopt's converged
      point in another basin — but not shown to be a local minimum; the rate with its exact 95 % interval),
      without a certificate or without an answer.

    Returns (the verdict ``C3-global``, the table)."""
    st, ineq = ACCURACY_CLAIMS["C3"]
    statement = "ZS is the least accurate, among fits at their certified global optimum"
    if trials is None or trials.empty or "cert_global" not in trials:
        return Verdict("C3-global", statement, NO_DATA, "no certificates", decided_by="no certificates"), \
            pd.DataFrame()
    t = trials.copy()
    nonlinear = t["method"].isin([HD, ZS])
    off = nonlinear & (t["cert_global"] != 1)
    t.loc[off, ["e_R_fro", "e_t_rel"]] = np.nan
    sub = t[t["sigma"] > 0]
    if not (nonlinear & (trials["cert_global"].notna())).any():
        return Verdict("C3-global", statement, NO_DATA, "no certified HD/ZS fits in Fig. 2's trials",
                       decided_by="no certificates"), pd.DataFrame()
    v = _accuracy_rule(sub, "C3-global", statement, ineq)
    rows = []
    for m in (HD, ZS):
        g = trials[(trials["method"] == m) & (trials["sigma"] > 0)]
        n = len(g)
        glob = int((g["cert_global"] == 1).sum())
        wrong = int((g["cert_global"] == 0).sum())
        lo, hi = stats.proportion_interval(wrong, glob + wrong)
        rows.append({"method": _name(m), "fits": n, "certified global": glob, "not certified global": wrong,
                     "not-global rate [95 %]": f"{wrong / max(glob + wrong, 1):.1%} [{lo:.1%}, {hi:.1%}]",
                     "no certificate": int((g["cert_global"].isna() & (g["ok"] == 1)).sum()),
                     "no answer": int((g["ok"] != 1).sum())})
    table_ = pd.DataFrame(rows)
    rates = "; ".join(f"{r['method']} not certified global {r['not certified global']}/"
                      f"{r['certified global'] + r['not certified global']}" for r in rows)
    return Verdict(v.claim, statement, v.verdict, f"{v.evidence}; {rates} (those fits left out)", (),
                   v.parts, v.decided_by, headline=v.headline), table_


# --- the sensitivity study of C1–C3 ----------------------------------------------------------------------


def part_outcomes(v: Verdict) -> list[tuple[str, str]]:
    """(part label, outcome) of each part of a verdict."""
    return [(p.label, p.outcome) for p in v.parts]


def sensitivity(sens: pd.DataFrame) -> dict[str, dict[str, Verdict]]:
    """Per accuracy claim, its verdict under each condition of the sensitivity table
    (:func:`bench.report.summary.sensitivity_trials`; column ``condition``)."""
    if sens is None or sens.empty:
        return {}
    return {claim: {c: accuracy_claim(claim, g.drop(columns="condition"))
                    for c, g in sens.groupby("condition", sort=False)}
            for claim in ACCURACY_CLAIMS}


def with_sensitivity(main: Verdict, per_condition: dict[str, Verdict] | None) -> Verdict:
    """The main verdict (Fig. 2's trials) beside the sensitivity conditions (:func:`with_conditions`)."""
    return with_conditions(main, per_condition, "sensitivity condition")


# --- C4, C5, C7: summary-table rules -----------------------------------------------------------------------


_C4_CHECKS = ((OUR1, ZS, 10.0), (OUR1, HD, 20.0), (OUR2, ZS, 10.0), (OUR2, HD, 20.0))


#: C4's checks are judged by intervals at this level (Bonferroni over the four speed-ups).
C4_LEVEL = 1 - ALPHA / len(_C4_CHECKS)


def time_column(timing: pd.DataFrame) -> str:
    """The time a speed verdict decides on: ``cpu_s`` (CPU time of the timed calls; on a shared machine wall
    time also counts the other processes) when every row has it, else ``total_s`` (wall, data → X) for a
    store written before CPU time was recorded."""
    if "cpu_s" in timing and len(timing) and pd.to_numeric(timing["cpu_s"], errors="coerce").notna().all():
        return "cpu_s"
    return "total_s"


def _load_text(timing: pd.DataFrame) -> str:
    """The machine's 1-minute load while the timed calls ran (median and range), or '' when not recorded."""
    load = pd.to_numeric(timing["load_1m"], errors="coerce").dropna() if "load_1m" in timing else pd.Series()
    if load.empty:
        return ""
    return f"load (1-min average) median {load.median():.2f}, {load.min():.2f}–{load.max():.2f}"


def _time_check(timing: pd.DataFrame, other: str, ours: str, target: float) -> tuple[Part, str]:
    """C4: is ``other`` at least ``target`` times slower than ``ours`` (data → X, paired trials over every σ)?
    Decided on CPU time (:func:`time_column`), wall time listed beside it. Returns the part (reproduced: the
    interval at :data:`C4_LEVEL` lies at or above the target; contradicted: below it; else not significant)
    and its evidence with the per-σ spread of the ratio."""
    col = time_column(timing)
    w = stats.pairs(timing, other, ours, col)
    tot = stats.paired_bootstrap(w[other].to_numpy(), w[ours].to_numpy(), level=C4_LEVEL)
    # wall time over the same span as the CPU time (the whole call), where stored
    same_span = col == "cpu_s" and "call_s" in timing and pd.to_numeric(timing["call_s"], errors="coerce").notna().all()
    wcol = "call_s" if same_span else "total_s"
    ww = stats.pairs(timing, other, ours, wcol)
    wall = stats.paired_bootstrap(ww[other].to_numpy(), ww[ours].to_numpy(), level=C4_LEVEL)
    ws = stats.pairs(timing, other, ours, "solve_s")
    sol = stats.paired_bootstrap(ws[other].to_numpy(), ws[ours].to_numpy(), level=C4_LEVEL)
    ci = tot.median
    label = f"{_name(other)}/{_name(ours)} ≥ {target:g}x"
    if not (np.isfinite(ci.lo) and np.isfinite(ci.hi)):
        outcome = NO_DATA
    elif ci.lo >= target:
        outcome = REPRODUCED
    elif ci.hi < target:
        outcome = CONTRADICTED
    else:
        outcome = NOT_SIGNIFICANT
    per_sigma = w.dropna().groupby("sigma").apply(lambda g: g[other].median() / g[ours].median())
    spread = (f"; per σ {_fmt_range(list(per_sigma))}x over {len(per_sigma)} σ levels" if len(per_sigma) > 1
              else "")
    number = f"{ci.ratio:.3g}x [{ci.lo:.3g}, {ci.hi:.3g}]"
    what = "CPU" if col == "cpu_s" else "wall (no CPU time stored)"
    beside = (f"wall {'call' if wcol == 'call_s' else 'data→X'} {wall.median.ratio:.3g}x "
              f"[{wall.median.lo:.3g}, {wall.median.hi:.3g}]; "
              if col == "cpu_s" else "")
    return (Part(label, outcome, number),
            f"{other}/{ours} data→X {what} = {number} ({C4_LEVEL:.2%} interval; {beside}"
            f"{sol.median.ratio:.3g}x solve only; target {target:g}x; {tot.n} paired trials{spread}): {outcome}")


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


def _c4_run(timing: pd.DataFrame, label: str) -> Verdict:
    st = "OUR1/OUR2 are >= 10x faster than ZS and >= 20x faster than HD"
    checks = [_time_check(timing, other, ours, target) for ours, other, target in _C4_CHECKS]
    parts = tuple(p for p, _ in checks)
    word = claim_word([p.outcome for p in parts])
    pick = min((p for p in parts if p.number), key=lambda p: float(p.number.split("x")[0]), default=None)
    load = _load_text(timing)
    return Verdict("C4", st, word, f"[{label}] " + "; ".join(t for _, t in checks) + (f" ({load})" if load else ""),
                   (), parts,
                   deciding_parts(parts, word), headline=f"{pick.label.split(' ')[0]}: {pick.number}" if pick else "")


def c4(timing: pd.DataFrame, by_solver: pd.DataFrame | None = None, cold: pd.DataFrame | None = None) -> Verdict:
    """timing: per-trial times of the default backend (:func:`bench.report.summary.timing_trials`);
    by_solver: the same for every backend (``all_solvers=True``); cold: first-call costs
    (:func:`bench.report.summary.cold_start_table`), reported as their own ratio.

    Parts: the four speed-ups "other / ours" (ratio of median data → X times over paired trials of every σ
    of the timing study), each with its paired bootstrap interval at :data:`C4_LEVEL`: reproduced when the
    interval lies at or above the claimed factor, contradicted when below it, else not significant. The
    default backend is the main run; every other backend of OUR1/OUR2 is a condition
    (:func:`with_conditions`: ``depends on <backend>`` when one flips a part)."""
    st = "OUR1/OUR2 are >= 10x faster than ZS and >= 20x faster than HD"
    need = [OUR1, OUR2, HD, ZS]
    if timing is None or timing.empty or any(m not in set(timing["method"]) for m in need):
        return Verdict("C4", st, NO_DATA, "missing timings", decided_by="no timing rows")
    default = str(timing.loc[timing["method"].isin([OUR1, OUR2]), "solver"].iloc[0])
    main = _c4_run(timing, default)
    per: dict[str, Verdict] = {}
    if by_solver is not None and not by_solver.empty and set(need) <= set(by_solver["method"]):
        ours_rows = by_solver["method"].isin([OUR1, OUR2])
        for s in sorted(set(by_solver.loc[ours_rows, "solver"])):
            if s == default:
                continue
            v = _c4_run(by_solver[~ours_rows | (by_solver["solver"] == s)], s)
            if v.verdict != NO_DATA:
                per[s] = v
    lines = "; ".join(f"{s}: {v.verdict} ({', '.join(f'{p.label.split(chr(32))[0]} {p.number}' for p in v.parts)})"
                      for s, v in per.items())
    cold_text = _cold_text(cold, default)
    evidence = main.evidence + (f". Per backend of OUR1/OUR2: {lines}" if lines else "") + (
        f". {cold_text}" if cold_text else "")
    main = Verdict("C4", st, main.verdict, evidence, (), main.parts, main.decided_by, headline=main.headline)
    return with_conditions(main, per, "backend")


#: C5 over windows: the two prediction errors judged (column, name, unit).
C5_METRICS = (("pred_rot_deg_mean", "rotation", "deg"), ("pred_trans_mm_mean", "translation", "mm"))


def _block_of(g: pd.DataFrame) -> int:
    """Windows one window overlaps: its poses (n_fit + n_pred motions + 1) over the step between windows."""
    poses = int((g["n_fit"].max() if "n_fit" in g else 0) + (g["n_pred"].max() if "n_pred" in g else 0) + 1)
    starts = np.unique(g["window"].to_numpy())
    step = int(np.diff(starts).min()) if len(starts) > 1 else 1
    return max(1, -(-poses // max(step, 1)))


def c5_windows(windows: pd.DataFrame) -> Verdict:
    """C5 over every window of each recording (:func:`bench.report.summary.windows_table`).

    The paper: OUR2 is "slightly superior" to HD on real data, i.e. its prediction errors are lower. Parts:
    per recording and metric (mean rotation and translation prediction error of a window), the RMS ratio
    OUR2/HD across windows with a moving-block bootstrap interval (:func:`bench.report.stats.block_bootstrap`,
    block = the windows one window overlaps, since overlapping windows share poses) at level 1 − α/m
    (Bonferroni over the m parts): reproduced below 1, contradicted above 1, else not significant. Windows
    where either method gave no answer are counted in the evidence."""
    st = "On real data OUR2 is slightly more accurate than HD (lower prediction error)"
    if windows is None or windows.empty or not {OUR2, HD} <= set(windows["method"]):
        return Verdict("C5", st, NO_DATA, "no real-data windows with both OUR2 and HD",
                       decided_by="no windows")
    groups = [(ds, g) for ds, g in windows.groupby("dataset") if {OUR2, HD} <= set(g["method"])]
    level = 1 - ALPHA / max(1, len(groups) * len(C5_METRICS))
    parts, texts = [], []
    for ds, g in groups:
        wide = g.set_index(["window", "method"])[[c for c, _, _ in C5_METRICS]].unstack("method")
        block = _block_of(g)
        sub = []
        for col, name, _unit in C5_METRICS:
            a, b = wide[(col, OUR2)].to_numpy(float), wide[(col, HD)].to_numpy(float)
            pc = stats.block_bootstrap(a, b, block, level=level)
            if pc.n < stats.MIN_PAIRS or not np.isfinite(pc.rms.hi):
                o = NO_DATA
            else:
                o = _side_outcome(pc.rms.side)
            label = f"{ds} {name}"
            parts.append(Part(label, o, f"OUR2/HD {pc.rms.ratio:.3g} [{pc.rms.lo:.3g}, {pc.rms.hi:.3g}]"))
            sub.append(f"{name} OUR2/HD RMS ratio {pc.rms.text()} (median ratio {pc.median.ratio:.3g}; OUR2 "
                       f"lower in {pc.a_lower}/{pc.n}" + (f"; {pc.dropped} windows without an answer" if pc.dropped
                                                          else "") + f"): {o}")
        texts.append(f"{ds} ({len(wide)} windows, block of {block}): " + "; ".join(sub))
    word = claim_word([p.outcome for p in parts])
    pick = next((p for p in parts if p.outcome == (CONTRADICTED if word in (MIXED, CONTRADICTED) else
                                                    REPRODUCED)), parts[0] if parts else None)
    return Verdict("C5", st, word, "; ".join(texts) + f" (moving-block bootstrap, {level:.2%} intervals)", (),
                   tuple(parts), deciding_parts(parts, word) if parts else "no recording",
                   headline=f"{pick.label}: {pick.number}" if pick else "")


def c5(real: pd.DataFrame, windows: pd.DataFrame | None = None) -> Verdict:
    """real: rows per (dataset, method) without selection; columns pred_rot_deg_mean, pred_trans_mm_mean
    and optionally n_pred (predicted motions). windows: when the store has the ``real-windows`` study
    (:func:`bench.report.summary.windows_table`) the verdict is :func:`c5_windows`'s, and the one split is
    listed after it. Without windows the one split per recording cannot be tested (one number per method):
    the verdict is *no data*, with the numbers listed."""
    st = "On real data OUR2 is slightly more accurate than HD (lower prediction error)"
    parts = []
    if real is not None and not real.empty:
        for ds, g in real.groupby("dataset"):
            g = g.set_index("method")
            if OUR2 not in g.index or HD not in g.index:
                continue
            o, h = g.loc[OUR2], g.loc[HD]
            n = f" (means over {int(o.n_pred)} predicted motions, one split)" if "n_pred" in g and \
                pd.notna(o.n_pred) else ""
            parts.append(f"{ds}: OUR2 {o.pred_rot_deg_mean:.3f} deg / {o.pred_trans_mm_mean:.2f} mm vs HD "
                         f"{h.pred_rot_deg_mean:.3f} deg / {h.pred_trans_mm_mean:.2f} mm{n}")
    if windows is not None and not windows.empty:
        w = c5_windows(windows)
        if parts:
            return Verdict("C5", st, w.verdict, f"{w.evidence}. The paper's one split: " + "; ".join(parts), (),
                           w.parts, w.decided_by, headline=w.headline)
        return w
    return Verdict("C5", st, NO_DATA, "; ".join(parts) or "no dataset rows",
                   decided_by="one split per recording, no windows: not testable")


# --- C6: starting values ----------------------------------------------------------------------------------


def start_failures(starts: pd.DataFrame) -> pd.DataFrame:
    """Per row of :func:`bench.report.summary.starts_table`: ``failed`` (bool) and ``criterion``.

    A fit fails when it gives no answer (criterion ``no answer``) or misses the global optimum of its own
    cost: where ``certified_global`` is present and not null, the certificate decides (``certificate``);
    else for HD/ZS the objective decides (``objective``): the fit fails when its objective exceeds the lowest
    objective of any start of the same method on the same data (scenario, σ, trial, window) by more than
    :data:`C6_OBJECTIVE_RTOL` (relative). An answered L∞ fit is the verified optimum of a convex problem
    (``verified (convex)``); it fails only by giving no answer. Rows without either (no objective stored)
    are ``uncertified`` and not counted as failed."""
    no_answer = (starts["ok"] != 1).to_numpy()
    linf = starts["method"].str.startswith("linf-").to_numpy()
    if "certified_global" in starts:
        cert = starts["certified_global"]
        has_cert = cert.notna().to_numpy()
        cert_fail = has_cert & ~cert.fillna(True).astype(bool).to_numpy()
    else:
        has_cert = np.zeros(len(starts), bool)
        cert_fail = has_cert
    has_obj = np.zeros(len(starts), bool)
    obj_fail = np.zeros(len(starts), bool)
    if "objective" in starts:
        obj = pd.to_numeric(starts["objective"], errors="coerce")
        key = [c for c in ("method", "scenario", "sigma", "trial", "window") if c in starts]
        ok_obj = obj.where(~pd.Series(no_answer, index=starts.index))
        best = ok_obj.groupby([starts[c].fillna(-1) if c != "method" else starts[c] for c in key]).transform("min")
        has_obj = (obj.notna() & best.notna()).to_numpy() & ~linf
        obj_fail = has_obj & (obj > best + C6_OBJECTIVE_RTOL * np.maximum(np.abs(best), 1e-12)).to_numpy()
    failed = no_answer | np.where(has_cert, cert_fail, obj_fail)
    criterion = np.where(no_answer, "no answer", np.where(
        has_cert, "certificate", np.where(linf, "verified (convex)", np.where(has_obj, "objective",
                                                                               "uncertified"))))
    return pd.DataFrame({"failed": failed, "criterion": criterion}, index=starts.index)


def _rate_text(k: int, n: int, level: float = stats.LEVEL) -> str:
    lo, hi = stats.proportion_interval(k, n, level)
    return f"{k}/{n} = {k / n:.1%} [{level:.1%}: {lo:.1%}, {hi:.1%}]"


def _rate_outcome(k: int, n: int, level: float, fails_claimed: bool) -> str:
    """A failure rate against :data:`C6_FAIL_FRACTION` by its exact interval: with ``fails_claimed`` the
    claim is "fails" (reproduced when the interval lies at or above the threshold, contradicted when below);
    else "does not fail" (the other way round)."""
    if n == 0:
        return NO_DATA
    lo, hi = stats.proportion_interval(k, n, level)
    above, below = lo >= C6_FAIL_FRACTION, hi < C6_FAIL_FRACTION
    if fails_claimed:
        return REPRODUCED if above else CONTRADICTED if below else NOT_SIGNIFICANT
    return REPRODUCED if below else CONTRADICTED if above else NOT_SIGNIFICANT


_CRITERION_TEXT = {"no answer": "no answer", "certificate": "SDP certificate", "objective":
                   "objective against the best start", "verified (convex)": "verified convex optimum (L∞)",
                   "uncertified": "no certificate or objective stored (not counted)"}


def c6(starts: pd.DataFrame, method: str | None = None) -> Verdict:
    """C6 as one statement: "the L∞ methods need no starting value, while HD and ZS from poor starts fail".

    starts: one row per fit (:func:`bench.report.summary.starts_table`). Parts (``method`` keeps only that
    nonlinear method's part, for tests and diagnostics):

    * ``HD fails`` / ``ZS fails``: the failure rate (:func:`start_failures`) of the method from poor starts
      (identity, random), by :func:`_rate_outcome` with the claim "fails";
    * ``L∞ no failure``: the failure rate of the L∞ fits (default prior; no answer) with the claim "does
      not fail";
    * ``OUR2 prior``: OUR2 with a poor prior q̂ (``prior identity`` / ``prior random``, studies
      ``start-prior-*``) against its default prior on the same synthetic trials with σ > 0: per prior the
      paired RMS ratio of e_R_deg (poor / default): reproduced when every interval lies below
      :data:`C6_PRIOR_MARGIN` and the poor-prior failure rate (no answer) is below the threshold,
      contradicted when an interval lies above the margin or that rate lies above the threshold.

    Intervals at level 1 − α/m over the m intervals judged (Bonferroni). The word is :func:`claim_word`'s."""
    st = "L∞ methods need no starting value, while HD and ZS from poor starts fail"
    if starts is None or starts.empty:
        return Verdict("C6", st, NO_DATA, "no start-sensitivity rows", decided_by="no start rows")
    start = starts["start"].fillna("")
    linf = starts["method"].str.startswith("linf-") & (start == "")
    methods = [method] if method else [HD, ZS]
    poor_rows = {m: (starts["method"] == m) & start.isin(["identity", "random"]) for m in methods}
    dq = starts[starts["method"] == OUR2]
    priors = sorted(p for p in dq["start"].fillna("").unique() if p.startswith("prior "))
    m_tests = len(methods) + 1 + len(priors)
    level = 1 - ALPHA / m_tests
    f = start_failures(starts)
    parts, texts = [], []
    for m, poor in poor_rows.items():
        name = _name(m)
        k, n = int(f.loc[poor, "failed"].sum()), int(poor.sum())
        o = _rate_outcome(k, n, level, fails_claimed=True)
        parts.append(Part(f"{name} fails", o, f"{name} poor-start failures {_rate_text(k, n, level)}" if n else ""))
        by_start = ", ".join(f"{s} {int(f.loc[g.index, 'failed'].sum())}/{len(g)}"
                             for s, g in starts[starts["method"] == m].groupby("start", sort=True))
        texts.append(f"{name} fails from poor starts: {o} — {_rate_text(k, n, level) if n else 'no rows'} "
                     f"(by start: {by_start})")
    k, n = int(f.loc[linf, "failed"].sum()), int(linf.sum())
    o = _rate_outcome(k, n, level, fails_claimed=False)
    parts.append(Part("L∞ no failure", o, f"L∞ failures {_rate_text(k, n, level)}" if n else ""))
    texts.append(f"L∞ fits fail: {o} — {_rate_text(k, n, level) if n else 'no rows'}")
    if priors:
        parts_prior, ptexts = [], []
        poor = dq[dq["start"].isin(priors)]
        pk, pn = int((poor["ok"] != 1).sum()), len(poor)
        rate_o = _rate_outcome(pk, pn, level, fails_claimed=False)
        synth = dq[(dq["kind"] != "dataset") & (dq["sigma"].fillna(0) > 0)] if "kind" in dq else dq
        sides = []
        for prior in priors:
            sub = synth[synth["start"].fillna("").isin(["", prior])]
            sub = sub.assign(method=np.where(sub["start"] == prior, "poor", "default"))
            text = f"{prior}: {int((poor['start'] == prior).sum() - (poor[poor['start'] == prior]['ok'] == 1).sum())}" \
                   f"/{int((poor['start'] == prior).sum())} without an answer"
            if {"poor", "default"} <= set(sub["method"]):
                w = stats.pairs(sub, "poor", "default", "e_R_deg")
                pc = stats.paired_bootstrap(w["poor"].to_numpy(), w["default"].to_numpy(), level=level)
                if pc.n >= stats.MIN_PAIRS and np.isfinite(pc.rms.hi):
                    sides.append(1 if pc.rms.lo > C6_PRIOR_MARGIN else -1 if pc.rms.hi < C6_PRIOR_MARGIN else 0)
                    parts_prior.append(f"{prior[len('prior '):]} {pc.rms.ratio:.3g} [{pc.rms.lo:.3g}, {pc.rms.hi:.3g}]")
                text += f", e_R RMS ratio poor/default {pc.rms.text()} over {pc.n} synthetic trials"
            real = poor[(poor["start"] == prior) & (poor["kind"] == "dataset")] if "kind" in poor else poor.iloc[:0]
            if len(real):
                text += (f", real windows: median angle to the default-prior fit "
                         f"{float(real['e_R_deg'].median()):.3g}° (max {float(real['e_R_deg'].max()):.3g}°)")
            ptexts.append(text)
        if not sides:
            po = NO_DATA
        elif any(x > 0 for x in sides) or rate_o == CONTRADICTED:
            po = CONTRADICTED
        elif all(x < 0 for x in sides) and rate_o == REPRODUCED:
            po = REPRODUCED
        else:
            po = NOT_SIGNIFICANT
        parts.append(Part("OUR2 prior", po, "OUR2 e_R poor/default prior: " + ", ".join(parts_prior)))
        texts.append(f"OUR2 with a poor prior gives the same accuracy (ratio below {C6_PRIOR_MARGIN:g}): {po} — "
                     f"no answer {_rate_text(pk, pn, level)}; " + "; ".join(ptexts))
    crit = f.loc[linf | np.logical_or.reduce(list(poor_rows.values())), "criterion"].value_counts()
    texts.append("failure criterion used: " + ", ".join(f"{_CRITERION_TEXT[c]} for {int(v)} fits"
                                                         for c, v in sorted(crit.items())))
    word = claim_word([p.outcome for p in parts])
    decisive = [p for p in parts if p.outcome == (CONTRADICTED if word in (MIXED, CONTRADICTED) else
                                                  NOT_SIGNIFICANT if word == NOT_REPRODUCED else REPRODUCED)]
    pick = next((p for p in decisive if p.number), None)
    return Verdict("C6", st, word, "; ".join(texts) + f" (threshold {C6_FAIL_FRACTION:.0%}, the package's; "
                   f"{level:.2%} exact intervals)", (), tuple(parts), deciding_parts(parts, word),
                   headline=pick.number if pick else "")


def c6_all(starts: pd.DataFrame) -> list[Verdict]:
    """C6 as one ledger row (:func:`c6`)."""
    return [c6(starts)]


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


def split_halves(outliers: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The known-outlier runs split by trial: even trials choose the threshold, odd trials score it (the
    same split for every rule and method, so a threshold is never scored on the runs it was chosen on)."""
    even = outliers["trial"].astype(int) % 2 == 0
    return outliers[even], outliers[~even]


def c7_outliers(outliers: pd.DataFrame) -> tuple[str, str, tuple[Part, ...]]:
    """C7's synthetic half: (word, evidence, parts). Per (method, rule) the threshold is recommended
    (:func:`recommend_thresholds`) on the even trials and scored on the odd ones (:func:`split_halves`).
    Parts: the paper's batch rule on OUR1 and on OUR2: reproduced when on the held-out trials its mean
    precision and recall are both at least :data:`C7_PR` (the package's criterion) and its median rotation
    error after is below before; contradicted when both are below :data:`C7_PR` or the error rises (or every
    threshold was refused); else not significant. The support variant and RANSAC are listed, not deciding."""
    if outliers is None or outliers.empty:
        return NO_DATA, "no outlier study rows", ()
    choose, score = split_halves(outliers)
    rec = recommend_thresholds(outlier_summary(choose))
    held = outlier_summary(score)
    if rec.empty or held.empty:
        return NO_DATA, "no outlier study rows (or every threshold refused)", ()
    texts, parts = [], {}
    for r in rec.itertuples():
        h = held[(held["method"] == r.method) & (held["rule"] == r.rule) & (held["threshold"] == r.threshold)]
        if h.empty:
            continue
        h = h.iloc[0]
        if r.rule == "batch":
            meets = h.precision >= C7_PR and h.recall >= C7_PR
            fails = (max(h.precision, h.recall) < C7_PR) or h.e_R_after > h.e_R_before or h.refused > 0
            o = REPRODUCED if meets and h.e_R_after < h.e_R_before else CONTRADICTED if fails else NOT_SIGNIFICANT
            parts[r.method] = Part(f"{_name(r.method)} batch", o,
                                   f"{_name(r.method)} precision {h.precision:.2f}, recall {h.recall:.2f}")
        texts.append(f"{_name(r.method)} {r.rule} at e = {r.threshold:g} (chosen on {int(r.runs)} runs): held-out "
                     f"precision {h.precision:.2f}, recall {h.recall:.2f}, median e_R {h.e_R_before:.3g} → "
                     f"{h.e_R_after:.3g} deg, e_t {h.e_t_before:.3g} → {h.e_t_after:.3g} ({int(h.runs)} runs"
                     + (f", {int(h.refused)} refused" if h.refused else "") + ")")
    for m in (OUR1, OUR2):
        if m not in parts and (outliers["method"] == m).any():
            parts[m] = Part(f"{_name(m)} batch", CONTRADICTED, "refused at every threshold")
    ps = tuple(parts[m] for m in (OUR1, OUR2) if m in parts)
    word = claim_word([p.outcome for p in ps])
    return word, ("known outliers, threshold chosen on the even trials, scored on the odd ones: "
                  + "; ".join(texts) + f"; criterion (the package's): precision and recall >= {C7_PR:g} and a "
                  "lower rotation error"), ps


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
        return real
    word, text, parts = c7_outliers(outliers)
    pick = next((p for p in parts if p.outcome == (CONTRADICTED if word in (MIXED, CONTRADICTED)
                                                   else REPRODUCED)), parts[0] if parts else None)
    return Verdict(real.claim, real.statement, word, f"{text}. Real data ({real.verdict} by the real-data "
                                                     f"rule, not deciding): {real_text}", (), parts,
                   deciding_parts(parts, word) if parts else "no outlier rows",
                   headline=f"{pick.label}: {pick.number}" if pick else "")


def c7_real(selection: pd.DataFrame) -> Verdict:
    """selection: rows per (dataset, select) for one L∞ method; columns select ('' = none), n_kept, n_fit,
    residual_max, pred_rot_deg_mean, pred_trans_mm_mean, ok, message.

    Parts: the recordings where support mode removed motions: reproduced when there the max residual and
    the mean held-out rotation error both drop, contradicted when the held-out error rises, else not
    significant (a single split per recording: no interval). No recording with removed motions: no data."""
    st = "Algorithm 1 removes bad motions"
    if selection is None or selection.empty:
        return Verdict("C7", st, NO_DATA, "no selection rows", decided_by="no selection rows")
    texts, parts = [], []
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
            o = REPRODUCED if res_down and pred_down else CONTRADICTED if s.pred_rot_deg_mean > \
                b.pred_rot_deg_mean else NOT_SIGNIFICANT
            parts.append(Part(f"{ds} support", o, f"prediction {b.pred_rot_deg_mean:.3f} → "
                                                  f"{s.pred_rot_deg_mean:.3f} deg"))
        texts.append(f"{ds}: support removed {removed} of {int(s.n_fit)} motions, max residual "
                     f"{b.residual_max:.4g} → {s.residual_max:.4g}, prediction {b.pred_rot_deg_mean:.3f} → "
                     f"{s.pred_rot_deg_mean:.3f} deg")
        batch = g[g["select"] == "batch"]
        if not batch.empty:
            bt = batch.iloc[0]
            texts.append(f"{ds}: batch " + ("kept " + str(int(bt.n_kept)) if bool(bt.ok)
                                            else f"failed ({bt.message})"))
    word = claim_word([p.outcome for p in parts])
    return Verdict("C7", st, word, "; ".join(texts) or "no dataset with and without selection", (), tuple(parts),
                   deciding_parts(parts, word) if parts else "no recording where Algorithm 1 removed a motion")
