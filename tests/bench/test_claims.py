"""Every verdict path of every claims-ledger rule, on results stores crafted here from generated data.

Each test writes task rows (per-trial errors drawn with a known ratio between methods, common random
numbers per trial) into a real SQLite store, reads it back with ``load_tasks`` and runs the summary table the
report uses and then the rule, as ``bench/report/render.py`` does.
"""

import itertools
import json

import numpy as np
import pandas as pd
import pytest
from handeye_bench.bench.report import claims, stats, summary
from handeye_bench.bench.store import Store, load_tasks
from handeye_bench.bench.task_model import seed_of

OUR1, OUR2, HD, ZS = claims.OUR1, claims.OUR2, claims.HD, claims.ZS
SIGMAS = (0.0, 0.02, 0.05, 0.1)
N = 40
_ids = itertools.count()


def family(m):
    return "linf" if m.startswith("linf-") else "nonlinear"


def base(study, m, **kw):
    linf = m.startswith("linf-")
    row = dict(task_id=f"t{next(_ids):07d}", study=study, scenario=study, method=m, family=family(m),
               solver="clarabel" if linf else "ipopt", profile="default", ok=1)
    return {**row, **kw}


def stored(tmp_path, records):
    path = tmp_path / f"s{next(_ids)}.sqlite"
    with Store(path) as st:
        st.put(records, "crafted")
    return load_tasks(path)


def fig2_tasks(tmp_path, scales, n=N, seed=0, fail=0):
    """fig2 rows: method → (rotation, translation) error scale, or a function σ → scales. Trial k at σ has
    the same base errors for every method (common random numbers); each method adds its own jitter, so the
    population RMS and median ratios between two methods are the ratios of their scales. The first ``fail``
    trials of the first method give no answer."""
    rng = np.random.default_rng(seed)
    recs = []
    for sigma in SIGMAS:
        zR, zt = np.abs(rng.normal(size=(2, n))) + 0.2
        for i, (m, sc) in enumerate(scales.items()):
            r, t = sc(sigma) if callable(sc) else sc
            jR, jt = np.exp(0.15 * rng.normal(size=(2, n)))
            for k in range(n):
                ok = not (i == 0 and k < fail)
                recs.append(base("fig2", m, kind="synthetic", sigma=sigma, sigma_t=0.1 * sigma, n_motions=10,
                                 trial=k, data_seed=seed_of("data", seed, 10, k), ok=int(ok),
                                 status="optimal" if ok else "error",
                                 e_R_fro=float(r * sigma * zR[k] * jR[k]) if ok else None,
                                 e_t_rel=float(t * sigma * zt[k] * jt[k]) if ok else None))
    return stored(tmp_path, recs)


def trials_of(tmp_path, scales, **kw):
    return summary.fig2_trials(fig2_tasks(tmp_path, scales, **kw))


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


# --- C1–C3 -------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_c1_every_path(tmp_path):
    def c1(**scales):
        return claims.c1(trials_of(tmp_path, {OUR1: (1.0, 1.0), OUR2: scales["our2"]}))

    rep = c1(our2=(0.7, 0.7))
    assert rep.verdict == "reproduced" and rep.decided_by == "all 2 parts reproduced"
    assert [p.outcome for p in rep.parts] == ["reproduced", "reproduced"]
    assert "40 trials × 3 σ = 120 complete pairs" in rep.evidence and "Holm p = " in rep.evidence
    mixed = c1(our2=(1.4, 0.7))  # better in translation, worse in rotation: both show in the word
    assert mixed.verdict == "mixed"
    assert mixed.decided_by == "OUR2<OUR1 e_R contradicted; OUR2<OUR1 e_t reproduced"
    con = c1(our2=(1.4, 1.0))
    assert con.verdict == "contradicted" and "OUR2<OUR1 e_R: contradicted" in con.evidence
    assert con.decided_by == "OUR2<OUR1 e_R contradicted"
    level = c1(our2=(1.0, 1.0))
    assert level.verdict == "not reproduced" and "not significant" in level.decided_by
    assert claims.c1(trials_of(tmp_path, {OUR1: (1, 1), HD: (1, 1)})).verdict == "no data"
    few = claims.c1(trials_of(tmp_path, {OUR1: (1, 1), OUR2: (0.5, 0.5)}, n=stats.MIN_PAIRS - 1))
    assert few.verdict == "no data" and "not tested" in few.evidence
    assert claims.c1(summary.fig2_trials(stored(tmp_path, []))).verdict == "no data"


@pytest.mark.slow
def test_one_test_over_every_sigma_not_a_count_of_levels(tmp_path):
    """Better at small σ, worse at large σ by the same factor: the pooled statistic (geometric mean of the
    per-σ ratios) sits near 1, so the part is not significant; a consistent small advantage at every σ, too
    small for most single levels, is reproduced by the one pooled test."""
    flip = claims.c1(trials_of(tmp_path, {OUR1: (1.0, 1.0), OUR2: lambda s: (0.6, 0.6) if s < 0.03 else
                                          (1.0, 1.0) if s < 0.06 else (1 / 0.6, 1 / 0.6)}))
    assert flip.verdict == "not reproduced"
    per_sigma = [c.outcome for c in flip.comparisons if c.metric == "e_R_fro"]
    assert per_sigma[0] == "reproduced" and per_sigma[-1] == "contradicted"
    v = claims.c1(trials_of(tmp_path, {OUR1: (1.0, 1.0), OUR2: (0.9, 0.9)}))
    assert v.verdict == "reproduced"
    lo, hi = (float(x) for x in v.parts[0].number.split("[")[1].rstrip("]").split(", "))
    widths = [np.log(c.stats.rms.hi / c.stats.rms.lo) for c in v.comparisons if c.metric == "e_R_fro"]
    assert np.log(hi / lo) < np.median(widths)  # one test on every trial is sharper than a typical level


def test_holm_across_the_parts_of_a_claim(tmp_path):
    t = trials_of(tmp_path, {OUR1: (1.0, 1.0), OUR2: (0.6, 0.6), HD: (0.6, 0.6)})
    v = claims.c2(t)
    p = [float(x.split("Holm p = ")[1].split(";")[0]) for x in v.evidence.split("HD<")[1:]]
    raw = [float(x.split(", p = ")[1].split(",")[0]) for x in v.evidence.split("HD<")[1:]]
    assert p == pytest.approx(stats.holm(raw), rel=1e-2) and all(a >= b for a, b in zip(p, raw, strict=True))
    assert v.verdict == "not reproduced"  # HD beats OUR1, is level with OUR2
    assert v.decided_by == "HD<OUR2 e_R, HD<OUR2 e_t not significant"


@pytest.mark.slow
def test_c1_evidence_carries_the_numbers_it_rests_on(tmp_path):
    tasks = fig2_tasks(tmp_path, {OUR2: (0.7, 0.8), OUR1: (1.0, 1.0)}, fail=2)
    v = claims.c1(summary.fig2_trials(tasks))
    # 2 trials without an answer at each of the 3 levels σ > 0: counted
    assert v.verdict == "reproduced" and "6 pairs without an answer counted as missing" in v.evidence
    for c in v.comparisons:
        g = tasks[(tasks.sigma == c.sigma) & (tasks.ok == 1)].pivot(index="trial", columns="method",
                                                                     values=c.metric).dropna()
        assert c.stats.n == len(g) == N - 2
        assert c.stats.rms.ratio == pytest.approx(rms(g[OUR2]) / rms(g[OUR1]), rel=1e-12)
    # the pooled ratio is the geometric mean of the per-σ RMS ratios
    for metric, part in zip(claims.METRICS, v.parts, strict=True):
        per = [c.stats.rms.ratio for c in v.comparisons if c.metric == metric]
        assert part.number.startswith(f"{np.exp(np.mean(np.log(per))):.3g} [")
    assert claims.c1(summary.fig2_trials(tasks)) == v  # seeded: the same store gives the same ledger


@pytest.mark.slow
def test_c2_every_path(tmp_path):
    def c2(hd, our2=(1.0, 1.0)):
        return claims.c2(trials_of(tmp_path, {OUR1: (1.0, 1.0), OUR2: our2, HD: hd}))

    assert c2((0.6, 0.6)).verdict == "reproduced"
    assert c2((0.6, 0.6), our2=(0.6, 0.6)).verdict == "not reproduced"
    assert c2((0.6, 0.6), our2=(0.3, 0.3)).verdict == "mixed"
    assert c2((1.5, 1.5)).verdict == "contradicted"
    assert claims.c2(trials_of(tmp_path, {OUR1: (1, 1), OUR2: (1, 1)})).verdict == "no data"


@pytest.mark.slow
def test_c3_every_path(tmp_path):
    def c3(zs, hd=(1.0, 1.0)):
        return claims.c3(trials_of(tmp_path, {OUR1: (1.0, 1.0), OUR2: (1.0, 1.0), HD: hd, ZS: zs}))

    assert c3((2.0, 2.0)).verdict == "reproduced"
    assert c3((2.0, 2.0), hd=(2.0, 2.0)).verdict == "not reproduced"  # level with HD
    assert c3((2.0, 2.0), hd=(4.0, 4.0)).verdict == "mixed"  # worse than OUR1/OUR2, better than HD
    assert c3((0.5, 0.5)).verdict == "contradicted"
    assert claims.c3(trials_of(tmp_path, {OUR1: (1, 1), OUR2: (1, 1), HD: (1, 1)})).verdict == "no data"


@pytest.mark.slow
def test_c3_wrong_basin_trials_move_the_rms_not_the_median(tmp_path):
    tasks = fig2_tasks(tmp_path, {OUR1: (1.0, 1.0), OUR2: (1.0, 1.0), HD: (1.0, 1.0), ZS: (0.6, 0.6)})
    zs = (tasks.method == ZS) & tasks.trial.isin(range(0, N, 8)) & (tasks.sigma > 0)  # 5 of 40 trials
    tasks.loc[zs, "e_R_fro"] = 2.8  # ‖ΔR‖_F of a rotation error near 180°
    v = claims.c3(summary.fig2_trials(tasks))
    e_R = [c for c in v.comparisons if c.metric == "e_R_fro"]
    assert all(c.outcome == "reproduced" for c in e_R)  # the RMS decides: ZS is worst in rotation
    assert all(p.outcome == "reproduced" for p in v.parts if p.label.endswith("e_R"))
    # per trial ZS is better: the sign test sees it at every level, the median ratio at most of them
    assert all(c.stats.b_lower > 3 * c.stats.a_lower and c.stats.sign_p < 1e-3 for c in e_R)
    assert sum(c.median_outcome == "contradicted" for c in e_R) >= 6
    assert v.verdict == "mixed"  # in translation ZS is better: contradicted


@pytest.mark.slow
def test_a_condition_that_contradicts_the_main_result_shows_in_the_word(tmp_path):
    better = trials_of(tmp_path, {OUR1: (1, 1), OUR2: (0.7, 0.7), HD: (0.5, 0.5), ZS: (2, 2)}, seed=1)
    worse = trials_of(tmp_path, {OUR1: (1, 1), OUR2: (1.4, 1.4), HD: (1.5, 1.5), ZS: (0.5, 0.5)}, seed=2)
    both = pd.concat([better.assign(condition=""), worse.assign(condition="mm")], ignore_index=True)
    for rule in (claims.c1, claims.c2, claims.c3):
        v = rule(both)
        assert v.verdict == "depends on mm"
        assert "reproduced in the main run, contradicted under mm" in v.evidence
        assert v.conditions == {"mm": "contradicted"}
    # only translation flips (C1 in m vs mm): the word still shows it, naming the part
    t_flip = trials_of(tmp_path, {OUR1: (1, 1), OUR2: (0.7, 1.4)}, seed=2)
    v = claims.c1(pd.concat([better.assign(condition=""), t_flip.assign(condition="mm")], ignore_index=True))
    assert v.verdict == "depends on mm"
    assert v.decided_by.startswith("under mm: OUR2<OUR1 e_t contradicted (main run: reproduced)")
    # a condition where a part is merely not significant does not change the word
    level = trials_of(tmp_path, {OUR1: (1, 1), OUR2: (1.0, 0.7)}, seed=3)
    v = claims.c1(pd.concat([better.assign(condition=""), level.assign(condition="mm")], ignore_index=True))
    assert v.verdict == "reproduced" and "no part contradicts the main result" in v.evidence
    # a condition that reverses a contradiction of the main run also flips
    v = claims.c1(pd.concat([worse.assign(condition=""), better.assign(condition="gauge")], ignore_index=True))
    assert v.verdict == "depends on gauge" and "contradicted in the main run, reproduced under gauge" in v.evidence
    same = pd.concat([better.assign(condition=""), better.assign(condition="mm")], ignore_index=True)
    assert claims.c1(same).verdict == "reproduced"


def test_claim_word_rule():
    R, C, N_, X = "reproduced", "contradicted", "not significant", "no data"
    assert claims.claim_word([R, R]) == R
    assert claims.claim_word([R, C]) == claims.claim_word([R, C, N_]) == "mixed"
    assert claims.claim_word([C, N_]) == claims.claim_word([C, C]) == C
    assert claims.claim_word([R, N_]) == claims.claim_word([N_, N_]) == "not reproduced"
    assert claims.claim_word([R, X]) == claims.claim_word([]) == X
    assert set(claims.VOCABULARY) == {R, "mixed", "not reproduced", C, "depends on", X}


# --- C4 ----------------------------------------------------------------------------------------------------


def timing_tasks(tmp_path, speedup_zs, speedup_hd, n=12, methods=(OUR1, OUR2, HD, ZS), slow_backend=None,
                 cpu=None):
    """table1 rows: per-trial times drawn around 1 ms for the L∞ methods and speedup × 1 ms for ZS / HD, with
    a per-trial factor shared by every method (the same data); optionally a second backend ``slow_backend``
    = (name, factor) on which the L∞ methods take factor times longer. ``cpu`` = (ZS, HD) speed-ups of the
    CPU times (``cpu_s``, load 1.5) when they differ from the wall times' (None: no CPU time stored)."""
    rng = np.random.default_rng(5)
    scale = {OUR1: 1e-3, OUR2: 1e-3, ZS: speedup_zs * 1e-3, HD: speedup_hd * 1e-3}
    cpu_scale = {OUR1: 1e-3, OUR2: 1e-3, ZS: cpu[0] * 1e-3, HD: cpu[1] * 1e-3} if cpu else None
    common = np.exp(0.2 * rng.normal(size=n))
    recs = []
    for m in methods:
        backends = [("clarabel", 1.0)] + ([slow_backend] if slow_backend and m.startswith("linf-") else [])
        for solver, factor in backends:
            jitter = np.exp(0.1 * rng.normal(size=n))
            t = factor * scale[m] * common * jitter
            c = factor * cpu_scale[m] * common * jitter if cpu else None
            for k in range(n):
                recs.append(dict(base("table1", m, scenario="timing", kind="synthetic", sigma=0.05, trial=k,
                                      data_seed=seed_of("data", 0, 10, k), total_s=float(t[k]),
                                      solve_s=float(0.8 * t[k]), build_s=float(0.1 * t[k]),
                                      cpu_s=None if c is None else float(c[k]), load_1m=1.5 if cpu else None),
                                 **({"solver": solver} if m.startswith("linf-") else {})))
    return stored(tmp_path, recs)


def c4_of(tmp_path, *args, **kw):
    tasks = timing_tasks(tmp_path, *args, **kw)
    return claims.c4(summary.timing_trials(tasks), summary.timing_trials(tasks, all_solvers=True))


@pytest.mark.slow
def test_c4_every_path(tmp_path):
    tasks = timing_tasks(tmp_path, 15.0, 30.0)
    t = summary.timing_trials(tasks)
    v = claims.c4(t)
    assert v.verdict == "reproduced" and v.evidence.count("12 paired trials): reproduced") == 4
    hd, ours = t[t.method == HD].set_index("trial"), t[t.method == OUR2].set_index("trial")
    # a store without CPU times: wall time decides, and says so
    assert f"hd/linf-dq data→X wall (no CPU time stored) = {hd.total_s.median() / ours.total_s.median():.3g}x [" \
        in v.evidence
    assert "98.75% interval" in v.evidence  # Bonferroni over the four speed-ups
    part = c4_of(tmp_path, 15.0, 5.0)  # ZS speed-ups met, HD's missed: the claim of 20x is contradicted
    assert part.verdict == "mixed" and "HD/OUR1 ≥ 20x, HD/OUR2 ≥ 20x contradicted" in part.decided_by
    assert c4_of(tmp_path, 3.0, 5.0).verdict == "contradicted"
    assert c4_of(tmp_path, 0.5, 0.4).verdict == "contradicted"  # ours slower
    near = c4_of(tmp_path, 10.0, 20.0)  # exactly the claimed factors: the intervals straddle them
    assert near.verdict == "not reproduced"
    assert c4_of(tmp_path, 15.0, 30.0, methods=(OUR1, OUR2, HD)).verdict == "no data"
    few = c4_of(tmp_path, 15.0, 30.0, n=stats.MIN_PAIRS - 1)
    assert few.verdict == "no data"


@pytest.mark.slow
def test_c4_judges_every_backend_and_depends_on_one_that_flips(tmp_path):
    v = c4_of(tmp_path, 15.0, 30.0, slow_backend=("sedumi", 300.0))  # ours 300x slower on that backend
    assert v.verdict == "depends on sedumi"
    assert "reproduced in the main run, contradicted under sedumi" in v.evidence
    assert "sedumi: contradicted (ZS/OUR1" in v.evidence
    same = c4_of(tmp_path, 15.0, 30.0, slow_backend=("ecos", 1.0))
    assert same.verdict == "reproduced" and "ecos: reproduced" in same.evidence


@pytest.mark.slow
def test_c4_decides_on_cpu_time_with_wall_time_and_load_beside_it(tmp_path):
    """Wall time inflated by other processes (HD/ZS 3x/5x by the clock) but 15x/30x in CPU time: CPU decides
    (reproduced), the wall ratio and the load are listed; the reverse (CPU time misses) contradicts it."""
    busy = c4_of(tmp_path, 3.0, 5.0, cpu=(15.0, 30.0))
    assert busy.verdict == "reproduced", busy.evidence
    assert "data→X CPU = " in busy.evidence and "wall data→X 5" in busy.evidence
    assert "load (1-min average) median 1.50" in busy.evidence
    assert c4_of(tmp_path, 3.0, 5.0).verdict == "contradicted"  # the same wall times alone
    slow = c4_of(tmp_path, 15.0, 30.0, cpu=(3.0, 5.0))
    assert slow.verdict == "contradicted" and "data→X CPU = " in slow.evidence and "wall data→X" in slow.evidence


def test_c4_reports_the_cold_start_as_its_own_ratio(tmp_path):
    tasks = timing_tasks(tmp_path, 15.0, 30.0)
    cold = pd.DataFrame({"method": [OUR1, OUR2, HD, ZS], "solver": ["clarabel", "clarabel", "ipopt", "ipopt"],
                         "warmed_tasks": 1, "cold_s": [0.002, 0.002, 0.2, 0.1]})
    v = claims.c4(summary.timing_trials(tasks), None, cold)
    assert v.verdict == "reproduced"  # the cold start does not decide
    assert "HD/OUR1[clarabel] 100x (200 / 2 ms)" in v.evidence and "ZS/OUR2[clarabel] 50x" in v.evidence


# --- C5, C7 (real-data rows) -------------------------------------------------------------------------------


def real_rows(dataset, method, rot_scale, trans_scale, rng, select=None, n_fit=8, n_kept=None,
              residual_max=None, ok=1, study="real"):
    """One real-data row whose prediction means come from generated per-motion errors (6 predicted)."""
    rot = rot_scale * np.abs(rng.normal(1.0, 0.2, size=6))
    trans = trans_scale * np.abs(rng.normal(10.0, 2.0, size=6))
    return base(study, method, scenario=dataset, kind="dataset", select=select, n_fit=n_fit, n_pred=6,
                n_kept=n_kept, residual_max=residual_max, ok=ok, pred_rot_deg_mean=float(rot.mean()),
                pred_rot_deg_max=float(rot.max()), pred_trans_mm_mean=float(trans.mean()),
                pred_trans_mm_max=float(trans.max()))


def c5_of(tmp_path, factors):
    """factors: dataset → OUR2's error scale relative to HD's (rotation, translation)."""
    rng = np.random.default_rng(9)
    recs = []
    for ds, (fr, ft) in factors.items():
        recs += [real_rows(ds, HD, 1.0, 1.0, rng), real_rows(ds, OUR2, fr, ft, rng)]
    real = summary.real_table(stored(tmp_path, recs))
    return claims.c5(real[real["select"] == ""])


def test_c5_one_split_cannot_be_tested(tmp_path):
    v = c5_of(tmp_path, {"a": (0.5, 0.5)})
    assert v.verdict == "no data" and "means over 6 predicted motions, one split" in v.evidence
    assert claims.c5(pd.DataFrame()).verdict == "no data"


def c7_of(tmp_path, residual_scale, threshold, pred_factor, with_support=True):
    """Algorithm 1 on generated residuals of 8 motions: support mode keeps those <= threshold; the refit's
    residuals shrink a little and its prediction error is pred_factor × the plain fit's."""
    rng = np.random.default_rng(11)
    res = residual_scale * np.abs(rng.normal(size=8))
    kept = res[res <= threshold]
    recs = [real_rows("d", OUR2, 1.0, 1.0, np.random.default_rng(1), n_kept=8, residual_max=float(res.max()))]
    if with_support:
        recs.append(real_rows("d", OUR2, pred_factor, 1.0, np.random.default_rng(1), select="support",
                              n_kept=len(kept), residual_max=float(0.9 * kept.max()), study="real-select"))
    real = summary.real_table(stored(tmp_path, recs))
    return claims.c7(real[real["method"] == OUR2]), res


def test_c7_real_every_path(tmp_path):
    v, res = c7_of(tmp_path, 0.02, 0.02, 0.8)
    n_removed = int((res > 0.02).sum())
    assert 0 < n_removed < 8 and v.verdict == "reproduced"
    assert f"support removed {n_removed} of 8 motions" in v.evidence
    assert c7_of(tmp_path, 0.02, 0.02, 1.3)[0].verdict == "contradicted"  # residual down, prediction worse
    nothing, res = c7_of(tmp_path, 0.001, 0.02, 1.0)  # every residual already below e
    assert (res <= 0.02).all() and nothing.verdict == "no data"
    assert c7_of(tmp_path, 0.02, 0.02, 0.8, with_support=False)[0].verdict == "no data"


# --- C6 ----------------------------------------------------------------------------------------------------


DEFAULT_START = {HD: "daniilidis", ZS: "identity"}


def starts_tasks(tmp_path, fails, n=60, linf_fail=0):
    """start-* rows for HD and ZS (default, identity and random starts) and the L∞ methods on n trials per
    start; ``fails[(method, start)]`` trials are drawn into a wrong basin (error near 180°, objective twice
    the trial's global optimum)."""
    rng = np.random.default_rng(3)
    recs = []
    best = 1.0 + rng.random(n)  # the global optimum of each trial's cost

    def rows(study, m, start, k_fail, k_noanswer=0):
        bad = set(rng.choice(n, size=k_fail + k_noanswer, replace=False).tolist())
        noanswer = set(sorted(bad)[:k_noanswer])
        # as the matrix stores them: the start that ran, and the study's options say whether it was chosen
        ran = start or DEFAULT_START.get(m)
        options = json.dumps({"start": start} if start else {})
        for k in range(n):
            e = 180.0 - abs(rng.normal(0, 3)) if k in bad else abs(rng.normal(0, 2))
            ok = k not in noanswer
            obj = best[k] * (2.0 if k in bad else 1.0 + 1e-9 * rng.random())
            recs.append(base(study, m, scenario="starts", kind="synthetic", sigma=0.05, trial=k, start=ran,
                             options=options, ok=int(ok), e_R_deg=float(e) if ok else None,
                             objective=float(obj) if ok else None))

    for m in (OUR1, OUR2):
        rows("start-default", m, None, 0, linf_fail if m == OUR2 else 0)
    for m in (HD, ZS):
        rows("start-default", m, None, fails.get((m, "default"), 0))
        rows("start-identity", m, "identity", fails.get((m, "identity"), 0))
        rows("start-random", m, "random", fails.get((m, "random"), 0))
    return summary.starts_table(stored(tmp_path, recs))


@pytest.mark.slow
def test_c6_every_path(tmp_path):
    starts = starts_tasks(tmp_path, {(ZS, "identity"): 20, (ZS, "random"): 16, (HD, "random"): 30,
                                     (HD, "identity"): 10})
    v = claims.c6(starts)
    assert v.claim == "C6" and [p.label for p in v.parts] == ["HD fails", "ZS fails", "L∞ no failure"]
    assert v.verdict == "reproduced" and "36/120 = 30.0%" in v.evidence
    lo, hi = stats.proportion_interval(36, 120, 1 - 0.05 / 3)
    assert f"[98.3%: {lo:.1%}, {hi:.1%}]" in v.evidence
    # HD never fails: its interval lies below 10 %: contradicted; ZS fails: mixed
    never = claims.c6(starts_tasks(tmp_path, {(ZS, "random"): 60}))
    assert never.verdict == "mixed" and never.decided_by.startswith("HD fails contradicted")
    # rare failures (interval straddles 10 %): not significant
    rare = claims.c6(starts_tasks(tmp_path, {(ZS, "random"): 60, (HD, "random"): 12}))
    assert rare.verdict == "not reproduced" and "HD fails not significant" in rare.decided_by
    # L∞ fits failing often contradict "need no start"
    broken = claims.c6(starts_tasks(tmp_path, {(ZS, "random"): 60, (HD, "random"): 60}, linf_fail=30))
    assert broken.verdict == "mixed" and "L∞ no failure contradicted" in broken.decided_by
    # the criterion is the objective, not an angle: a wrong basin at a small angle still fails
    ang = starts.copy()
    ang.loc[ang["e_R_deg"] > 90, "e_R_deg"] = 5.0
    assert claims.c6(ang).verdict == v.verdict and "36/120" in claims.c6(ang).evidence
    assert "objective against the best start for" in v.evidence
    no_poor = starts[~starts["start"].isin(["identity", "random"])]
    assert claims.c6(no_poor).verdict == "no data"
    assert claims.c6(pd.DataFrame()).verdict == "no data"


def test_c6_uses_a_certificate_where_one_is_stored(tmp_path):
    starts = starts_tasks(tmp_path, {(HD, "identity"): 30})
    hd = starts["method"] == HD
    assert claims.c6(starts, HD).verdict == "reproduced"
    # a certificate overrides the objective: every HD fit certified globally optimal -> HD never fails
    cert = starts.assign(certified_global=pd.array([True if m == HD else None for m in starts.method],
                                                   dtype="boolean"))
    v = claims.c6(cert, HD)
    assert v.verdict == "mixed" and "SDP certificate for 120 fits" in v.evidence
    # and a negative certificate counts as a failure even with a small rotation error
    small = hd & (starts["e_R_deg"] < 10) & starts["start"].isin(["identity", "random"])
    flags = pd.array([None] * len(starts), dtype="boolean")
    flags[np.flatnonzero(small.to_numpy())[:2]] = False
    v = claims.c6(starts.assign(certified_global=flags), HD)
    assert "32/120" in v.evidence and "SDP certificate for 2 fits" in v.evidence
    failed = claims.start_failures(starts.assign(certified_global=flags))
    assert failed.loc[small[small].index[:2], "criterion"].eq("certificate").all()


def test_fig2_tables_have_medians_and_wrong_basin_counts(tmp_path):
    from handeye_bench.metrics import fro_to_deg

    tasks = fig2_tasks(tmp_path, {OUR1: (1.0, 1.0), ZS: (0.6, 0.6)})
    zs = (tasks.method == ZS) & tasks.trial.isin(range(0, N, 8)) & (tasks.sigma > 0)  # 5 of 40 trials
    tasks.loc[zs, "e_R_fro"] = 2.8
    tasks["e_R_deg"] = [fro_to_deg(v) for v in tasks["e_R_fro"]]
    curves = summary.fig2_curves(tasks, wrong_basin_deg=claims.WRONG_BASIN_DEG)
    assert curves["wrong_basin"][ZS].tolist() == [0, 5, 5, 5] and curves["wrong_basin"][OUR1].sum() == 0
    g = tasks.groupby(["sigma", "method"])
    assert np.allclose(curves["e_R_median"].stack(), g["e_R_fro"].median())
    assert np.allclose(curves["e_t_median"].stack(), g["e_t_rel"].median())
    assert np.allclose(curves["e_R"][ZS], g["e_R_fro"].agg(rms).unstack()[ZS])
    assert (curves["e_R"][ZS][0.02] > 10 * curves["e_R_median"][ZS][0.02])  # the RMS moves, the median not


@pytest.mark.slow
def test_c3_split_separates_the_wrong_basin_from_the_accuracy_at_the_optimum(tmp_path):
    """ZS is more accurate per trial but 5 of 40 fits are in a wrong basin: all fits -> ZS is worst in
    rotation (the RMS); among fits certified globally optimal -> ZS is better (contradicted); the table
    gives the wrong-basin rate."""
    tasks = fig2_tasks(tmp_path, {OUR1: (1.0, 1.0), OUR2: (1.0, 1.0), HD: (1.0, 1.0), ZS: (0.6, 0.6)})
    zs = (tasks.method == ZS) & tasks.trial.isin(range(0, N, 8)) & (tasks.sigma > 0)
    tasks.loc[zs, "e_R_fro"] = 2.8
    tasks["cert_global"] = np.where(tasks.method.isin([HD, ZS]), 1.0, np.nan)
    tasks.loc[zs, "cert_global"] = 0.0
    trials = summary.fig2_trials(tasks)
    assert all(p.outcome == "reproduced" for p in claims.c3(trials).parts if p.label.endswith("e_R"))
    v, table = claims.c3_split(trials)
    assert v.claim == "C3-global" and v.verdict == "contradicted"
    assert "ZS not certified global 15/120" in v.evidence
    row = table.set_index("method").loc["ZS"]
    lo, hi = stats.proportion_interval(15, 120)
    assert row["not certified global"] == 15 and row["not-global rate [95 %]"] == f"12.5% [{lo:.1%}, {hi:.1%}]"
    assert table.set_index("method").loc["HD", "not certified global"] == 0
    # no certificates: no split
    assert claims.c3_split(trials.assign(cert_global=np.nan))[0].verdict == "no data"


@pytest.mark.slow
def test_c3_depends_on_zs_start_when_a_c3_condition_flips_it(tmp_path):
    tasks = fig2_tasks(tmp_path, {OUR1: (1.0, 1.0), OUR2: (1.0, 1.0), HD: (1.0, 1.0), ZS: (2.0, 2.0)})
    zs = tasks[tasks.method == ZS].copy()
    zs["study"] = "c3-zs-daniilidis"
    zs["task_id"] = [f"c3{i:08d}" for i in range(len(zs))]
    zs[["e_R_fro", "e_t_rel"]] *= 0.25  # from a good start ZS is the most accurate
    tasks = pd.concat([tasks, zs], ignore_index=True)
    cond = summary.c3_condition_trials(tasks)
    assert list(cond) == ["zs-daniilidis"] and len(cond["zs-daniilidis"]) == len(summary.fig2_trials(tasks))
    main = claims.c3(summary.fig2_trials(tasks))
    assert main.verdict == "reproduced"
    v = claims.with_sensitivity(main, {c: claims.c3(t) for c, t in cond.items()})
    assert v.verdict == "depends on zs-daniilidis"
