"""Render a results store as ``report.md`` plus PNG figures. Every number comes from the store.

Rendering is deterministic: the same store gives the same text and the same PNG bytes (no render-time
timestamps; figures are written with fixed metadata).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from handeye_bench.bench.backend_bench_page import find_test_set
from handeye_bench.bench.backend_results import recommendations, rows
from handeye_bench.bench.config.kinds import OTHER, implied_kind, kinds_of_text, report_name
from handeye_bench.bench.kinhec_solvers import leaderboard_section
from handeye_bench.bench.kinhec_solvers import skipped_rows as kinhec_skipped
from handeye_bench.bench.parquet import ReportTables, report_tables
from handeye_bench.bench.store import load_runs, load_tasks, results_checksum

from . import choice, claims, claims_real, figures, geometry, pareto, protocol, sensitivity, summary
from . import coverage as coverage_report
from . import outliers as outlier_report
from .markdown import fmt, table
from .paper import TABLE_I_S, label
from .paths import redact
from .skipped import skipped_rows

FIG2_ORDER = ["linf-kron", "linf-dq", "linf-screw", "hd", "zs"]


#: How many times :func:`render` calls its step callback (one progress step per section group).
RENDER_STEPS = 8


def render(store: str | Path, out: str | Path, step=None, testsets: str | Path | None = None,
           kinhec: str | Path | None = None, tables: ReportTables | None = None) -> Path:
    """Write ``out/report.md`` and its figures for ``store`` (a results store, or a Parquet export of one);
    returns the Markdown path. ``step(name)``, if given, is called before each section (progress).
    ``testsets``: a store of backend-benchmark test sets whose pages were written into ``out``
    (``reproduce`` does both): section 3 links the pages and shows the recommendations computed from it,
    and its skipped solvers and groups join the Skipped section. ``tables``: the store's tables when the
    caller has read them already (:func:`report_tables`)."""
    store, out = Path(store), Path(out)
    step = step or (lambda name: None)
    step("reading the store")
    data = tables if tables is not None else report_tables(store)
    out.mkdir(parents=True, exist_ok=True)
    # sections select rows by study kind: give each task its kind's report name (the checksum first: it
    # is of the stored rows)
    data = ReportTables(by_kind(data.tasks, data.runs), data.runs, data.scaling,
                        data.checksum or results_checksum(data.tasks), data.coverage)
    tasks, runs, scaling = data.tasks, data.runs, data.scaling
    md: list[str] = []
    curves = summary.fig2_curves(tasks, wrong_basin_deg=claims.WRONG_BASIN_DEG)
    trials = summary.fig2_trials(tasks)
    times = summary.timing_table(tasks)
    backends = summary.backend_table(tasks)
    real = summary.real_table(tasks)
    starts = summary.starts_table(tasks)

    real_plain = real[real["select"] == ""] if not real.empty else real
    sel = real[real["method"] == "linf-dq"] if not real.empty else real
    c4 = claims.c4(summary.timing_trials(tasks), summary.timing_trials(tasks, all_solvers=True),
                   summary.cold_start_table(tasks))
    per_condition = claims.sensitivity(summary.sensitivity_trials(tasks))
    # C3 is also judged with ZS's start (and any other c3-* choice) changed on Fig. 2's own trials
    c3_more = {c: claims.accuracy_claim("C3", t) for c, t in summary.c3_condition_trials(tasks).items()}
    if c3_more:
        per_condition["C3"] = {**per_condition.get("C3", {}), **c3_more}
    accuracy = [claims.with_sensitivity(claims.accuracy_claim(c, trials), per_condition.get(c))
                for c in claims.ACCURACY_CLAIMS]
    c5 = claims.c5(real_plain, summary.windows_table(tasks))
    outliers = summary.outlier_table(tasks)
    c3_global, c3_table = claims.c3_split(trials)
    ledger = [*accuracy, *([c3_global] if c3_global.verdict != claims.NO_DATA else []), c4, c5,
              *claims.c6_all(starts), claims.c7(sel, outliers),
              *claims_real.ledger_rows(summary.windows_table(tasks), summary.timing_trials(tasks))]

    cfg_name = runs["config_name"].iloc[-1] if len(runs) else "?"
    n_fail = int((tasks["ok"] != 1).sum())
    # the store's stem, not its file name: a store and its Parquet export render byte-identical reports
    md += [f"# handeye-bench report — `{cfg_name}`", "",
           f"Rendered from the results of `{store.stem}` (store or Parquet export): {len(tasks)} tasks "
           f"({n_fail} without an answer), "
           f"{len(runs)} run(s).", ""]

    md += _summary_section(ledger)
    md += _ledger_section(ledger)
    if not c3_table.empty:
        md += ["**C3 split** (Fig. 2's trials, σ > 0): each nonlinear fit by its SDP certificate; C3-global "
               "above judges C3 on the trials where HD and ZS are both certified globally optimal. \"Not certified "
               "global\": the cost is more than the tolerance above the proven lower bound (with these tight "
               "relaxations, proof that the fit is not the global minimum; not a proof that it is a local "
               "minimum).", "",
               table(list(c3_table.columns), [tuple(r) for r in c3_table.itertuples(index=False)]), ""]
    md += choice.section(summary.windows_table(tasks), trials, times, summary.timing_table(tasks, all_solvers=True))
    md += protocol.section(tasks)
    md += sensitivity.section(summary.sensitivity_conditions(tasks), per_condition)

    step("Fig. 2")
    md += _fig2_section(curves, out)
    step("Table I")
    md += _timing_section(times, summary.timing_table(tasks, all_solvers=True))
    step("accuracy versus time")
    md += pareto.section(tasks, out)
    step("backend comparison")
    md += _backend_section(backends, summary.performance_ratios(tasks), out)
    ts_runs = None
    if testsets is not None:
        md += _testsets_section(Path(testsets))
        ts_runs = load_runs(testsets)
    step("real data")
    md += _real_section(real, out)
    md += _starts_section(starts, summary.certified_counts(tasks))
    step("outliers")
    md += outlier_report.section(outliers)
    md += geometry.section(tasks)
    step("scaling")
    md += _scaling_section(scaling, out)
    md += coverage_report.section(data.coverage)
    if kinhec is not None:  # KinHEC's leaderboard with our methods (bench/kinhec_solvers.py)
        md += leaderboard_section(kinhec)
    missing = [] if testsets is not None else _missing_testsets(runs, store)
    md += _skipped_section(runs if ts_runs is None else pd.concat([runs, ts_runs], ignore_index=True), scaling,
                           [*missing, *_other_studies(tasks, runs), *kinhec_skipped(kinhec, runs),
                            *coverage_report.skipped(data.coverage)])
    md += _env_section(data)
    path = out / "report.md"
    path.write_text("\n".join(md) + "\n", encoding="utf-8")
    return path


#: The names the summary spells out.
NAMES = ("OUR1 = the paper's L∞ method on the Kronecker (matrix) form, `linf-kron`; OUR2 = its L∞ method on "
         "dual quaternions, `linf-dq`; S = the screw-motion L∞ form, `linf-screw`; HD = Horaud–Dornaika's "
         "nonlinear least squares, `hd`; ZS = Zhuang–Shiu's nonlinear least squares, `zs`")


def _summary_section(ledger: list[claims.Verdict]) -> list[str]:
    """The one-screen summary: claim, verdict, one number with its interval, one sentence."""
    rows = [(v.claim, v.statement, f"**{v.verdict}**", v.headline or "–", v.decided_by or "–") for v in ledger]
    return ["## Summary", "",
            f"Names: {NAMES}. Verdict words: reproduced, mixed (some parts reproduced, some contradicted), "
            "not reproduced (nothing contradicted, not everything shown), contradicted, depends on <condition> "
            "(a stated condition contradicts the main result), no data. The rules and the full evidence are in "
            "the Claims ledger below.", "",
            table(["claim", "the paper says", "verdict", "number [interval]", "decided by"], rows), ""]


def study_kinds(runs: pd.DataFrame) -> dict[str, str]:
    """{study name: kind} over the configs of every run of the store (the latest run's declaration wins)."""
    kinds: dict[str, str] = {}
    for text in runs.get("config_text", pd.Series(dtype=object)).dropna():
        kinds.update(kinds_of_text(str(text)))
    return kinds


def by_kind(tasks: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """``tasks`` with ``study`` replaced by its kind's report name (:mod:`bench.config.kinds`) and the
    declared name kept in ``study_name``: the sections choose their rows by kind, not by name."""
    kinds = study_kinds(runs)
    names = tasks["study"].astype(str)
    mapping = {}
    for n in names.unique():
        kind = kinds.get(n) or implied_kind(n)  # a store without a readable config: the built-in naming
        mapping[n] = n if n.startswith("testset-") else f"{OTHER}:{n}" if kind == OTHER else report_name(n, kind)
    return tasks.assign(study_name=names, study=names.map(mapping))


def expected_testsets(runs: pd.DataFrame) -> str | None:
    """The test-set store a ``reproduce`` run writes beside its results store (``testsets-quick.sqlite`` or
    ``testsets-main.sqlite``), from the last run's command; None for other runs (``run``, ``--no-test-sets``)."""
    if runs.empty or "command" not in runs:
        return None
    words = str(runs["command"].iloc[-1] or "").split()
    if len(words) < 2 or words[1] != "reproduce" or "--no-test-sets" in words or "--test-set" in words:
        return None
    if "--whole-test-sets" in words:
        return "testsets-whole.sqlite"
    return f"testsets-{'quick' if '--quick' in words else 'main'}.sqlite"


def _missing_testsets(runs: pd.DataFrame, store: Path) -> list[tuple[str, str, str]]:
    name = expected_testsets(runs)
    if name is None:
        return []
    return [(f"test-set store `{name}` (section 3's test sets)",
             f"the run (`reproduce`) wrote it beside `{store.name}`, but this report was rendered without it "
             "(not found there): no test-set results, pages or recommendations here",
             f"put `{name}` beside `{store.name}`, or pass `--testsets STORE`")]


def _other_studies(tasks: pd.DataFrame, runs: pd.DataFrame) -> list[tuple[str, str, str]]:
    """Skipped rows for the studies of kind ``other`` (declared or undeclared): they ran, but no section
    shows them."""
    names = sorted({n for n, r in zip(tasks["study_name"], tasks["study"], strict=True) if r == f"{OTHER}:{n}"})
    return [(f"study {n!r} (report sections)", "its kind is `other` (no `kind` declared and none implied by "
             "its name): it ran, but no section shows it", "declare `kind = ...` in its [[study]] table "
             "(see docs/configs.md)") for n in names]


def _ledger_section(ledger: list[claims.Verdict]) -> list[str]:
    md = ["## Claims ledger", "",
          "Each verdict is computed by a rule in `bench/report/claims.py` (C8–C10: `claims_real.py`) from the "
          "tables below; the evidence "
          "gives the numbers it rests on. The rules:", ""]
    md += [f"- **{name}**: {text}" for name, text in (*claims.RULES, *claims_real.RULES)] + [""]
    md += [table(["claim", "statement", "verdict", "decided by", "evidence"],
                 [(v.claim, v.statement, f"**{v.verdict}**", v.decided_by, v.evidence) for v in ledger]), ""]
    comps = [c for v in ledger for c in v.comparisons]
    if comps:
        rows = [(c.claim, f"{claims.SHORT.get(c.better, c.better)} < {claims.SHORT.get(c.worse, c.worse)}",
                 claims.METRICS[c.metric], c.sigma, c.stats.n, c.stats.rms.text(), c.stats.median.text(),
                 f"{c.stats.a_lower}/{c.stats.a_lower + c.stats.b_lower}", c.stats.sign_p,
                 c.outcome if c.tested else "not tested") for c in comps]
        md += ["<details><summary>Per-σ paired comparisons behind C1–C3 (one row per inequality, metric and σ; "
               "listed, not deciding)</summary>", "",
               "Ratio = claimed-better / other of the per-trial errors on the same trials; [95 % paired "
               "bootstrap percentile interval at that σ alone, no multiplicity correction]. Sign test: trials "
               "where the claimed-better method is lower, of those not tied, with the two-sided exact binomial "
               "p-value. The verdicts use one test per inequality over all σ (the ledger's parts).", "",
               table(["claim", "inequality", "metric", "σ", "pairs", "RMS ratio [95 %]", "median ratio [95 %]",
                      "better lower", "sign-test p", "per-σ interval"], rows, digits=3), "", "</details>", ""]
    return md


def _fig2_section(curves: dict[str, pd.DataFrame], out: Path) -> list[str]:
    md = ["## 1. Fig. 2: accuracy versus noise", ""]
    if not curves:
        return md + ["No `fig2` study in this store.", ""]
    order = [m for m in FIG2_ORDER if m in curves["e_R"].columns] + sorted(
        m for m in curves["e_R"].columns if m not in FIG2_ORDER)
    curves = {k: v[order] for k, v in curves.items()}
    name = figures.fig2(curves, out / "fig2_accuracy.png")
    trials = int(curves["trials"].max().max())
    md += [f"![Fig. 2 reproduction]({name})", "",
           f"Paper eqs. 20–21 over {trials} trials per noise level (10 motions; noise model in "
           "`bench/synthetic.py`: rotations perturbed by exp([ω]×), ω ~ N(0, σ²I) rad; translations by "
           "N(0, σ_t²I) m). Conic methods on Clarabel with default settings. The `opencv-*` methods take "
           "absolute poses and use every pair of them: on these motion-level data they get a chain of poses "
           "whose noise accumulates, so their curves are not like-for-like (compare them on the real data).", ""]
    for key, title in (("e_R", "e_R (rotation, Frobenius): RMS over trials, the paper's eq. 20"),
                       ("e_R_median", "‖R_X − R̃_X‖_F: median over trials"),
                       ("e_t", "e_t (translation, relative): RMS over trials, the paper's eq. 21"),
                       ("e_t_median", "‖t_X − t̃_X‖ / ‖t_X‖: median over trials")):
        c = curves[key]
        md += [f"**{title}**", "",
               table(["σ"] + [label(m) for m in c.columns],
                     [(float(s), *[float(v) for v in row]) for s, row in zip(c.index, c.to_numpy(), strict=True)],
                     digits=3), ""]
    wrong = curves["wrong_basin"].fillna(0).astype(int)
    wrong = wrong.loc[:, wrong.sum() > 0]
    if wrong.empty:
        md += [f"No trial has a rotation error above {claims.WRONG_BASIN_DEG:g}° (a wrong basin).", ""]
    else:
        md += [f"**Trials with a rotation error above {claims.WRONG_BASIN_DEG:g}° (a wrong basin; they dominate "
               "the RMS but not the median), of "
               f"{trials} per level** (methods with none omitted)", "",
               table(["σ"] + [label(m) for m in wrong.columns],
                     [(float(s), *[int(v) for v in row]) for s, row in zip(wrong.index, wrong.to_numpy(),
                                                                           strict=True)]), ""]
    fails = curves["failures"].fillna(0).to_numpy().sum()
    md += [f"Trials without an answer (excluded from the means): {int(fails)}.", ""]
    return md


def _timing_section(times: pd.DataFrame, by_solver: pd.DataFrame) -> list[str]:
    md = ["## 2. Table I: running time", ""]
    if times.empty:
        return md + ["No timing rows in this store.", ""]
    rows = []
    for (m, solver), r in by_solver.iterrows():
        rows.append((label(m), solver, r.get("cpu_s", np.nan) * 1e3, r.get("call_s", np.nan) * 1e3,
                     r.total_s * 1e3, r.build_s * 1e3,
                     r.solve_s * 1e3, r.max_build_s * 1e3, r.get("load_1m", np.nan), TABLE_I_S.get(m), int(r.trials)))
    md += ["Median per trial on this machine (ms; data → X = build + solve + recovery) beside the paper's "
           "average (s; MATLAB 7.6 + SeDuMi, Pentium 4): CPU time of the timed calls (what C4 decides on; the whole "
           "call, so for OUR1/OUR2 it includes their independent residual check, which data → X excludes), "
           "wall time of the same calls (data → X and the method's own checks), wall time data → X, and the "
           "machine's median 1-minute load while they ran. CasADi builds "
           "its NLP once per problem shape, so the "
           "median build of `hd`/`zs` is the cached cost (the first build happens in the untimed warm-up call of "
           "each worker, so 'max build' shows a build only where a timed call missed the cache).", "",
           table(["method", "solver", "CPU (ms)", "wall call (ms)", "wall data→X (ms)", "build (ms)", "solve (ms)",
                  "max build (ms)", "load", "paper (s)", "trials"], rows), ""]
    ratios = []
    for ours in ("linf-kron", "linf-dq"):
        for other in ("zs", "hd"):
            if ours in times.index and other in times.index:
                a, b = times.loc[ours], times.loc[other]
                paper = (TABLE_I_S[other] / TABLE_I_S[ours]) if ours in TABLE_I_S else np.nan
                ratios.append((f"{other} / {ours}", b.get("cpu_s", np.nan) / a.get("cpu_s", np.nan),
                               b.total_s / a.total_s, b.solve_s / a.solve_s, a.total_s / b.total_s, float(paper)))
    if ratios:
        md += ["Speed ratios with the default backend (Clarabel) (> 1: ours faster), both ways:", "",
               table(["ratio", "CPU (call)", "wall data→X (build+solve)", "solve only", "inverse (wall data→X)",
                      "paper"], ratios, digits=3), ""]
    return md


def _backend_section(bt: pd.DataFrame, ratios: pd.DataFrame, out: Path) -> list[str]:
    md = ["## 3. Backend comparison", ""]
    if bt.empty:
        return md + ["No `backends` study in this store.", ""]
    native = bt[bt["study"] == "backends"]
    wrapped = bt[bt["study"] != "backends"]
    md += ["Success = an answer whose independently recomputed residuals (`solvers/verify.py`) are within "
           "the profile's tolerance ×10. Shifted geometric mean of wall time (shift 10 ms; failures charged "
           "the time limit), normalised to the best backend of the same formulation and profile (over the "
           "native and the wrapped backends).", ""]
    if not native.empty:
        md += [table(["method", "profile", "solver", "runs", "success", "sgm (ms)", "sgm / best",
                      "median primal residual", "median ‖ΔR‖_F"],
                     [(r.method, r.profile, r.solver, int(r.runs), r.success_rate, r.sgm_s * 1e3, r.sgm_ratio,
                       r.median_primal_residual, r.median_e_R_fro) for r in native.itertuples()], digits=3), ""]
    if not wrapped.empty:
        md += ["**Wrapped backends** (study `backends-wrapped`: SeDuMi and every installed CVXPY route, same "
               "problems, default profile). CVXPY's compilation is part of the wall time; residuals and gap "
               "are the independent check's (data units); failed runs are counted by status (`check` = an "
               "answer the check rejected).", "",
               table(["method", "profile", "solver", "runs", "success", "sgm (ms)", "sgm / best",
                      "median primal residual", "median dual residual", "median gap", "median ‖ΔR‖_F",
                      "failures"],
                     [(r.method, r.profile, r.solver, int(r.runs), r.success_rate, r.sgm_s * 1e3, r.sgm_ratio,
                       r.median_primal_residual, r.median_dual_residual, r.median_gap, r.median_e_R_fro,
                       r.failures or "–") for r in wrapped.itertuples()], digits=3), ""]
    if not ratios.empty:
        md += [f"![performance profile]({figures.performance_profile(ratios, out / 'performance_profile.png')})",
               ""]
    picture = figures.accuracy_vs_time(native if not native.empty else bt, out / "accuracy_vs_time.png")
    md += [f"![accuracy vs time]({picture})", ""]
    return md


def _testsets_section(store: Path) -> list[str]:
    """Section 3's part on the test sets: links to their pages (written beside report.md), the problems
    run of each whole set, and the recommendations table, all from the test-set store."""
    df = rows(load_tasks(store))
    md = ["### Test sets of the backend benchmark", ""]
    if df.empty:
        return md + [f"No test-set results in `{store.name}`.", ""]
    runs = load_runs(store)
    items = []
    for name, g in df.groupby("testset"):
        ts = find_test_set(name, runs[runs["config_name"].str.startswith("testset-")])
        whole = "–" if ts is None else len(ts.problems)  # "–": a store from another version
        items.append((f"[`{name}`](testset-{name}.md)", g["pid"].nunique(), whole, len(g),
                      float(g["success"].mean())))
    rec = recommendations(df)
    md += [f"The test sets from `{store.name}` (whole with `reproduce --whole-test-sets`, else sized by each "
           "file's `[sizing]` table; the table below says how many problems of each ran); every results page "
           "is beside this report, with the recommendations over all of them in [testsets.md](testsets.md).", "",
           table(["test set", "problems run", "problems in the whole set", "runs", "success (all backends)"],
                 items, digits=3), "",
           "Recommended backend per problem class × size × profile (rule: highest success rate, then lowest "
           "wall-time sgm, then name):", "",
           table(["class", "size", "profile", "backend", "success", "sgm wall (ms)", "runner-up"],
                 [(r.class_, r.size, r.profile, r.backend, r.success, r.sgm_wall_ms, r.runner_up)
                  for r in rec.rename(columns={"class": "class_"}).itertuples()], digits=3), ""]
    return md


def _real_section(real: pd.DataFrame, out: Path) -> list[str]:
    md = ["## 4. Real data", ""]
    if real.empty:
        return md + ["No `real` study in this store (datasets absent?).", ""]
    md += ["Paper protocol: fit on consecutive motions 1..n_fit, predict Â_i = X B_i X⁻¹ for the following "
           "motions; errors are the geodesic rotation angle and the translation distance per predicted motion "
           "(mean and max). `+support` / `+batch` = with Algorithm 1.", "",
           table(["dataset", "method", "select", "kept/fit", "max residual", "rot mean (deg)", "rot max (deg)",
                  "trans mean (mm)", "trans max (mm)", "note"],
                 [(r.dataset, r.method, r.select or "–", f"{_i(r.n_kept)}/{_i(r.n_fit)}", r.residual_max,
                   r.pred_rot_deg_mean, r.pred_rot_deg_max, r.pred_trans_mm_mean, r.pred_trans_mm_max,
                   "" if r.ok == 1 else str(r.message)[:90]) for r in real.itertuples()], digits=3), ""]
    if (real["ok"] == 1).any():
        md += [f"![real data]({figures.real_data(real, out / 'real_data.png')})", ""]
    return md


def _i(v: object) -> str:
    return "–" if v is None or (isinstance(v, float) and np.isnan(v)) else str(int(v))


def _starts_section(starts: pd.DataFrame, certified: pd.DataFrame) -> list[str]:
    md = ["## 5. Starting values", ""]
    if starts.empty:
        return md + ["No `starts` study in this store.", ""]
    groups = dict(list(starts.groupby(["method", "start"])))
    for (m, s) in list(groups):  # a study of the default start by name (zs from identity) is not a new row
        twin = (m, f"{s} (default)")
        if twin in groups and _same_trials(groups[twin], groups[(m, s)]):
            del groups[(m, s)]
    rows = [(m, s or "(none needed)", int(len(x)), int((x["ok"] != 1).sum()), float(x["e_R_deg"].median()),
             float(x["e_R_deg"].max()), int((x["e_R_deg"] > claims.WRONG_BASIN_DEG).sum()))
            for (m, s), x in groups.items()]
    md += ["Rotation error of every trial of the `start-*` studies, by method and starting point "
           f"(without a global-optimality certificate, C6 counts a fit as failed above "
           f"{claims.WRONG_BASIN_DEG:g}°).", "",
           table(["method", "start", "trials", "no answer", "median e_R (deg)", "max e_R (deg)",
                  f"trials > {claims.WRONG_BASIN_DEG:g} deg"], rows, digits=3), ""]
    return md + _certified_section(certified)


def _certified_section(counts: pd.DataFrame) -> list[str]:
    """The fits of studies with ``certify = true``: certified global, and not certified global (the
    certificate's bound stays below the cost: that proves "not global" where the relaxation is tight, never
    "a local minimum")."""
    if counts.empty:
        return ["No study of this run recorded SDP certificates (`certify = true`).", ""]
    rows = [(r.study, r.method, r.start or "(default)", r.sigma, int(r.certified), int(r["global"]),
             int(r.not_global)) for _, r in counts.iterrows()]
    return ["**SDP certificates** (docs/mathematics.md §11; the rule is in `handeye_bench/certify.py`): per study, "
            "method, start and σ, "
            "the fits certified globally optimal for their own cost, and those not certified global (gap above "
            "tolerance: the lower bound does not reach the cost; with a tight relaxation the fit is not the "
            "global minimum). The certificate does not show that such a fit is a local minimum. "
            "C6 uses them where they exist.", "",
            table(["study", "method", "start", "σ (rad)", "certified fits", "certified global",
                   "not certified global"], rows, digits=3), ""]


def _same_trials(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    cols = ["sigma", "trial", "ok", "e_R_deg"]
    return a[cols].sort_values(cols[:2]).reset_index(drop=True).equals(b[cols].sort_values(cols[:2])
                                                                         .reset_index(drop=True))


def _scaling_section(df: pd.DataFrame | None, out: Path) -> list[str]:
    md = ["## 6. Scaling with the number of motions", ""]
    if df is None or df.empty:
        return md + ["No scaling rows in this store.", ""]
    name = figures.scaling(df, out / "scaling.png")
    cols = [c for c in ("solver", "strategy", "motions", "wall_median_s", "solver_median_s", "peak_mem_mib",
                        "rounds", "working_set_size") if c in df]
    md += [f"![scaling]({name})", "",
           table(cols, [tuple(r) for r in df[cols].itertuples(index=False)], digits=3), ""]
    return md


def _skipped_section(runs: pd.DataFrame, scaling: pd.DataFrame | None, extra=()) -> list[str]:
    md = ["## 7. Skipped", ""]
    rows = [tuple(redact(str(c)) for c in r) for r in [*skipped_rows(runs, scaling), *extra]]
    if not rows:
        return md + ["Nothing: every scenario, method and backend of the config ran.", ""]
    return md + ["What the run left out (recorded in the store's `runs.notes` and the scaling table), why, and "
                 "what would add it:", "", table(["skipped", "why", "to add it"], rows), ""]


def _env_section(data: ReportTables) -> list[str]:
    runs, tasks = data.runs, data.tasks
    md = ["## 8. Environment and provenance", ""]
    if runs.empty:
        return md + ["No run rows."]
    last = runs.iloc[-1]
    env = last["env_info"] or {}
    flat = []
    for k, v in sorted(env.items()):
        flat.append((k, json.dumps(v, sort_keys=True) if isinstance(v, (dict, list)) else v))
    md += [table(["key", "value"], flat), "",
           f"Runs: {len(runs)}; config `{last['config_name']}` (hash `{last['config_hash']}`), seed "
           f"{fmt(last['seed'])}; tasks {len(tasks)}.", "",
           f"Results checksum (sha256 of the accuracy columns of every task, by task id): "
           f"`{data.checksum or results_checksum(tasks)}`", "",
           "Config:", "", "```toml", str(last["config_text"]).strip(), "```"]
    return md
