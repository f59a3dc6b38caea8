"""Summary tables of a results store, one function per report section (all numbers come from the store).

Studies are found by name: ``fig2`` (accuracy vs σ), ``table1`` (timings), ``backends`` (backend
comparison), ``start-*`` (nonlinear methods from poor and default starts, L∞ methods), ``real``
and ``real-select*`` (datasets without and with Algorithm 1). The built-in configs
(``bench/configs/paper.toml``, ``quick.toml``) use these names.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from handeye_bench import solvers
from handeye_bench.metrics import paper_e_R, rms

#: Shift of the shifted geometric mean (s), as in qpbenchmark-style solver comparisons.
SGM_SHIFT_S = 0.010


def study(tasks: pd.DataFrame, name: str) -> pd.DataFrame:
    return tasks[tasks["study"] == name]


def _default_solver_rows(df: pd.DataFrame) -> pd.DataFrame:
    """For conic methods keep one backend (the default backend of their problem class if present) and the
    default profile."""
    conic = df["family"].isin(["linf", "l2"])
    default = df["family"].map({"linf": solvers.default_solver("SOCP"), "l2": solvers.default_solver("QP")})
    keep = ~conic | ((df["solver"] == default) & (df["profile"] == "default"))
    if conic.any() and not keep[conic].any():  # no default-backend rows: take the first backend listed
        first = df.loc[conic, "solver"].iloc[0]
        keep = ~conic | ((df["solver"] == first) & (df["profile"] == "default"))
    return df[keep]


def fig2_curves(tasks: pd.DataFrame, wrong_basin_deg: float = 90.0) -> dict[str, pd.DataFrame]:
    """Paper eqs. 20–21 per (σ, method): e_R = sqrt(mean ‖R_X − R̃_X‖_F²), e_t = sqrt(mean ‖Δt‖²)/‖t_X‖;
    beside them the per-trial medians (``e_R_median``, ``e_t_median``) and the number of trials whose
    rotation error exceeds ``wrong_basin_deg`` degrees (``wrong_basin``: a different basin of the cost).

    Failed trials are excluded from the means and counted in ``failures``.
    """
    df = _default_solver_rows(study(tasks, "fig2"))
    if df.empty:
        return {}
    g = df[df["ok"] == 1].groupby(["sigma", "method"])
    # ‖t_X‖ is the same in every trial (bench.synthetic), so sqrt(mean ‖Δt‖²)/‖t_X‖ = rms of e_t_rel.
    e_R = g["e_R_fro"].agg(paper_e_R).unstack("method")
    e_t = g["e_t_rel"].agg(rms).unstack("method")
    # robust companions of the paper's RMS: per-trial medians, which a few wrong-basin trials do not move
    e_R_median = g["e_R_fro"].median().unstack("method")
    e_t_median = g["e_t_rel"].median().unstack("method")
    wrong = g["e_R_deg"].agg(lambda e: int((e > wrong_basin_deg).sum())).unstack("method")
    failures = df.assign(fail=df["ok"] != 1).groupby(["sigma", "method"])["fail"].sum().unstack("method")
    trials = df.groupby(["sigma", "method"]).size().unstack("method")
    return {"e_R": e_R, "e_t": e_t, "e_R_median": e_R_median, "e_t_median": e_t_median, "wrong_basin": wrong,
            "failures": failures, "trials": trials}


def fig2_trials(tasks: pd.DataFrame) -> pd.DataFrame:
    """Per-trial errors of the ``fig2`` study (default backend), the input of the paired statistics.

    One row per (method, σ, trial): ``scenario``, ``data_seed`` (the same for every method of one trial),
    ``ok``, and ``e_R_fro`` / ``e_t_rel`` (unitless; NaN for a trial without an answer); ``condition`` too
    when the store has that column (C1–C3 then judge each condition, see :mod:`bench.report.claims`).
    """
    df = _default_solver_rows(study(tasks, "fig2"))
    # condition (a stated modelling condition of a sensitivity run) is passed on when the store has it
    cols = ["method", "scenario", "sigma", "trial", "data_seed", "ok", "e_R_fro", "e_t_rel"] + (
        ["condition"] if "condition" in df else [])
    if df.empty:
        return pd.DataFrame(columns=cols)
    # the SDP certificate of a fit (1 global optimum of its own cost, 0 not, NULL not certified): C3's split
    cert = df["cert_global"] if "cert_global" in df else pd.Series(np.nan, index=df.index)
    df = df[cols].assign(cert_global=pd.to_numeric(cert, errors="coerce"))
    failed = df["ok"] != 1
    df.loc[failed, ["e_R_fro", "e_t_rel"]] = np.nan
    return df.reset_index(drop=True)


#: Studies ``c3-<condition>`` rerun some of C3's methods on Fig. 2's trials under another choice (e.g. ZS
#: from the Daniilidis start); their rows replace those methods' Fig. 2 rows in that condition.
C3_PREFIX = "c3-"
#: A method of a ``c3-*`` study that stands for one of C3's (the same cost, another optimizer).
C3_STANDS_FOR = {"zs-lm": "zs"}


def c3_condition_trials(tasks: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Per ``c3-*`` study (condition name without the prefix): Fig. 2's per-trial table with the methods that
    study reruns replaced by its rows (same scenario, σ and trials: the same data)."""
    fig2 = fig2_trials(tasks)
    out = {}
    for name in sorted({s for s in tasks["study"].unique() if s.startswith(C3_PREFIX)}):
        mine = fig2_trials(tasks.assign(study=np.where(tasks["study"] == name, "fig2", "")))
        mine["method"] = mine["method"].replace(C3_STANDS_FOR)
        if mine.empty or fig2.empty:
            continue
        out[name[len(C3_PREFIX):]] = pd.concat([fig2[~fig2["method"].isin(set(mine["method"]))], mine],
                                              ignore_index=True)
    return out


def _timing_rows(tasks: pd.DataFrame, all_solvers: bool = False) -> pd.DataFrame:
    """Answered trials of the ``table1`` study (else ``fig2``), default backend unless ``all_solvers``."""
    df = study(tasks, "table1")
    if df.empty:
        df = study(tasks, "fig2")
    if not all_solvers:
        df = _default_solver_rows(df)
    return df[df["ok"] == 1]


def timing_trials(tasks: pd.DataFrame, all_solvers: bool = False) -> pd.DataFrame:
    """Per-trial times (s) of the rows behind :func:`timing_table` (default backend, or every backend with
    ``all_solvers``): one row per (method, solver, σ, trial) with ``data_seed``, ``total_s`` (data → X wall),
    ``solve_s``, ``call_s`` (wall time of the whole timed call), ``cpu_s`` (CPU time of the same calls) and
    ``load_1m`` (machine load as they began; NaN in stores from before they were recorded); the input of C4's
    paired ratios."""
    cols = ["method", "solver", "scenario", "sigma", "trial", "data_seed", "total_s", "solve_s", "call_s", "cpu_s",
            "load_1m"]
    return _with_cpu(_timing_rows(tasks, all_solvers))[cols].reset_index(drop=True)


def _with_cpu(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with float ``call_s``, ``cpu_s`` and ``load_1m`` columns (NaN where a store or export has none)."""
    return df.assign(**{c: pd.to_numeric(df[c], errors="coerce") if c in df else np.nan
                        for c in ("call_s", "cpu_s", "load_1m")})


def timing_table(tasks: pd.DataFrame, all_solvers: bool = False) -> pd.DataFrame:
    """Median time per trial (s) per method: data → X (total), build, solve; and the largest build.

    Index: method (default backend only), or with ``all_solvers`` ``(method, solver)`` for every backend
    of the ``table1`` study (e.g. SeDuMi beside Clarabel and ECOS).
    """
    df = _with_cpu(_timing_rows(tasks, all_solvers))
    if df.empty:
        return pd.DataFrame()
    g = df.groupby(["method", "solver"] if all_solvers else "method")
    return pd.DataFrame({
        "total_s": g["total_s"].median(),
        "build_s": g["build_s"].median(),
        "solve_s": g["solve_s"].median(),
        "max_build_s": g["build_s"].max(),
        "call_s": g["call_s"].median(),
        "cpu_s": g["cpu_s"].median(),
        "load_1m": g["load_1m"].median(),
        "trials": g.size(),
    })


#: The backend comparison's studies: the native backends at every profile, and the wrapped ones (SeDuMi,
#: every CVXPY route) at the default profile, on the same problems.
BACKEND_STUDIES = ("backends", "backends-wrapped")


def backend_table(tasks: pd.DataFrame, studies: tuple[str, ...] = BACKEND_STUDIES) -> pd.DataFrame:
    """Per (study, formulation method, profile, solver) of the backend studies: success rate, shifted
    geometric mean of wall time (failures charged the time limit) normalised to the best backend of the
    same method and profile over all the studies, median independent primal and dual residual and duality
    gap (data units, :mod:`solvers.verify`) and the failure statuses counted by kind."""
    df = tasks[tasks["study"].isin(studies)]
    if df.empty:
        return pd.DataFrame()
    success = (df["ok"] == 1) & (df["check_ok"].fillna(1) == 1)
    t = np.where(success, df["total_s"], df["time_limit"])
    df = df.assign(success=success, t_charged=t, primal=[_check_field(c, "primal_res") for c in df["check"]],
                   dual=[_check_field(c, "dual_res") for c in df["check"]],
                   gap=[_check_field(c, "gap") for c in df["check"]],
                   failure=np.where(success, "", np.where(df["ok"] == 1, "check", df["status"].astype(str))))
    rows = []
    for (name, method, profile, solver), g in df.groupby(["study", "method", "profile", "solver"]):
        sgm = float(np.exp(np.mean(np.log(g["t_charged"] + SGM_SHIFT_S))) - SGM_SHIFT_S)
        kinds = g.loc[~g["success"], "failure"].value_counts()
        rows.append({"study": name, "method": method, "profile": profile, "solver": solver, "runs": len(g),
                     "success_rate": float(g["success"].mean()), "sgm_s": sgm,
                     "median_total_s": float(g["total_s"].median()),
                     "median_primal_residual": _median(g["primal"]), "median_dual_residual": _median(g["dual"]),
                     "median_gap": _median(g["gap"]),
                     "median_e_R_fro": float(g["e_R_fro"].median()),
                     "failures": ", ".join(f"{k}: {n}" for k, n in kinds.items())})
    out = pd.DataFrame(rows)
    out["sgm_ratio"] = out["sgm_s"] / out.groupby(["method", "profile"])["sgm_s"].transform("min")
    return out.sort_values(["study", "method", "profile", "sgm_ratio"]).reset_index(drop=True)


def _median(v: pd.Series) -> float:
    return float(np.nanmedian(v)) if v.notna().any() else np.nan


def performance_ratios(tasks: pd.DataFrame) -> pd.DataFrame:
    """Dolan–Moré ratios: per problem instance (method, profile, σ, trial) time / best time; ∞ on failure."""
    df = study(tasks, "backends")
    if df.empty:
        return pd.DataFrame()
    success = (df["ok"] == 1) & (df["check_ok"].fillna(1) == 1)
    df = df.assign(t=np.where(success, df["total_s"], np.inf))
    key = ["method", "profile", "scenario", "sigma", "trial"]
    best = df.groupby(key)["t"].transform("min")
    return df.assign(ratio=df["t"] / best)[["solver", "method", "profile", "ratio"]]


def _check_field(check: object, key: str) -> float:
    if not isinstance(check, str):
        return np.nan
    try:
        v = json.loads(check).get(key)
    except (ValueError, AttributeError):
        return np.nan
    return float(v) if v is not None else np.nan


def real_table(tasks: pd.DataFrame) -> pd.DataFrame:
    """Real-data protocol per (dataset, method, select): prediction errors of motions after the fit."""
    df = tasks[(tasks["study"] == "real") | tasks["study"].str.startswith("real-select")]
    if df.empty:
        return pd.DataFrame()
    df = _default_solver_rows(df).copy()
    df["select"] = df["select"].fillna("")
    df["dataset"] = df["scenario"]
    cols = ["dataset", "method", "select", "ok", "n_fit", "n_pred", "n_kept", "residual_max",
            "pred_rot_deg_mean", "pred_rot_deg_max", "pred_trans_mm_mean", "pred_trans_mm_max", "message",
            "total_s", "removed", "screw_gap_deg"]
    # Algorithm 1's removed motions and the per-motion screw-congruence gap |θ_A − θ_B| (C7), from detail
    det = [json.loads(d) if isinstance(d, str) else {} for d in df.get("detail", pd.Series(None, index=df.index))]
    df["removed"] = [d.get("removed") for d in det]
    df["screw_gap_deg"] = [d.get("screw_gap_deg") for d in det]
    return df[cols].sort_values(["dataset", "select", "method"]).reset_index(drop=True)


def starts_table(tasks: pd.DataFrame) -> pd.DataFrame:
    """Per trial of the ``start-*`` studies: HD/ZS from identity or random starts and, in
    ``start-default``, the L∞ methods (which take no start) and HD/ZS from their default starts."""
    df = tasks[tasks["study"].str.startswith("start-")]
    if df.empty:
        return pd.DataFrame()
    df = _default_solver_rows(df).copy()
    # the store records the start that ran; the study's own options say whether it was the default
    chosen = ["start" in json.loads(o) if isinstance(o, str) else False for o in df["options"]]
    df["start"] = [s + ("" if c else " (default)") if isinstance(s, str) and s else ""
                   for s, c in zip(df["start"], chosen, strict=True)]
    # an L∞ method's "start" is its prior q̂: studies start-prior-<kind> run OUR2 with a poor one
    prior = df["study"].str.startswith(PRIOR_PREFIX).to_numpy()
    df.loc[prior, "start"] = "prior " + df.loc[prior, "study"].str[len(PRIOR_PREFIX):]
    if "kind" not in df:
        df["kind"] = "synthetic"
    df["window"] = [json.loads(i)["data"].get("window", 0) if isinstance(i, str) else 0
                    for i in df.get("inputs", pd.Series([None] * len(df), index=df.index))]
    real = (df["kind"] == "dataset").to_numpy()
    if real.any():
        df.loc[real, "e_R_deg"] = _angle_to_reference(df[real])
    # certified_global (a global-optimality certificate per fit) is passed on when the store has it (C6):
    # the store's cert_global (1/0, NULL where the fit was not certified: a study without certify = true)
    if "certified_global" not in df and "cert_global" in df and df["cert_global"].notna().any():
        df["certified_global"] = df["cert_global"].map(lambda v: None if pd.isna(v) else bool(v)).astype(object)
    cols = ["method", "start", "scenario", "kind", "window", "sigma", "trial", "ok", "e_R_deg", "e_t_rel",
            "objective"] + (
        ["certified_global"] if "certified_global" in df else [])
    return df[cols].reset_index(drop=True)


#: Studies ``start-prior-<kind>`` run OUR2 with a poor prior q̂ (identity, random) against its default.
PRIOR_PREFIX = "start-prior-"


def _rotation_of(x: object) -> np.ndarray | None:
    if not isinstance(x, str):
        return None
    return np.array(json.loads(x), dtype=float)[:3, :3]


def _angle_to_reference(df: pd.DataFrame) -> np.ndarray:
    """Real data have no truth: a fit's rotation error (deg) is its angle to a reference fit of the same
    method on the same window — for HD/ZS the answered fit of lowest objective among all starts (the best
    optimum found), for L∞ methods the fit with the default prior (start "")."""
    out = np.full(len(df), np.nan)
    pos = {k: i for i, k in enumerate(df.index)}
    for _, g in df.groupby(["method", "scenario", "window"]):
        ok = g[g["ok"] == 1]
        if ok.empty:
            continue
        linf = str(g["method"].iloc[0]).startswith("linf-")
        obj = pd.to_numeric(ok["objective"], errors="coerce")
        if not linf and obj.isna().all():  # no objective stored: no reference, the angles stay missing
            continue
        ref = ok[ok["start"] == ""] if linf else ok.loc[[obj.idxmin()]]
        if ref.empty or not isinstance(ref["X"].iloc[0], str):
            continue
        R0 = _rotation_of(ref["X"].iloc[0])
        for idx, x in zip(ok.index, ok["X"], strict=True):
            R = _rotation_of(x)
            if R is None:
                continue
            c = np.clip((np.trace(R0.T @ R) - 1) / 2, -1.0, 1.0)
            out[pos[idx]] = np.degrees(np.arccos(c))
    return out


#: Studies of the sensitivity study of C1–C3 are named ``sens-<condition>``; ``sens-base`` is the default
#: protocol at the sensitivity sample size, and lends its rows of the methods a condition does not rerun.
#: A condition may be split over studies ``sens-<condition>+<part>`` (e.g. HD/ZS with an option the L∞
#: methods do not take): their rows join the condition.
SENS_PREFIX, SENS_BASE, SENS_JOIN = "sens-", "sens-base", "+"
SENS_METHODS = ("linf-kron", "linf-dq", "hd", "zs")


def _sens_studies(tasks: pd.DataFrame) -> list[str]:
    """The sensitivity conditions of the store (``sens-base`` first), each as its main study name."""
    names = sorted({s.split(SENS_JOIN)[0] for s in tasks["study"].unique() if s.startswith(SENS_PREFIX)})
    return sorted(names, key=lambda s: s != SENS_BASE)


def _condition_rows(tasks: pd.DataFrame, name: str) -> pd.DataFrame:
    """The tasks of one condition: its study and every ``<study>+<part>`` study. A method run by a part
    study is taken from it only (a store resumed from an older config may also hold that method's rows in
    the main study)."""
    st = tasks["study"]
    parts = tasks[st.str.startswith(name + SENS_JOIN)]
    main = tasks[(st == name) & ~tasks["method"].isin(set(parts["method"]))]
    return pd.concat([main, parts]) if len(parts) else main


def sensitivity_trials(tasks: pd.DataFrame) -> pd.DataFrame:
    """Per-trial errors of the ``sens-*`` studies (as :func:`fig2_trials`) with a ``condition`` column (the
    study name without ``sens-``). A condition that reruns only some of OUR1, OUR2, HD, ZS (e.g. OUR2 with
    the gauge row) takes the others' rows from ``sens-base`` on the same scenario: the same trials, and
    methods the condition does not concern."""
    cols = ["condition", "method", "scenario", "sigma", "trial", "data_seed", "ok", "e_R_fro", "e_t_rel"]
    out = []
    base = tasks[tasks["study"] == SENS_BASE]
    for name in _sens_studies(tasks):
        df = _condition_rows(tasks, name)
        df = df[df["method"].isin(SENS_METHODS)]
        missing = set(SENS_METHODS) - set(df["method"])
        if missing and name != SENS_BASE:
            df = pd.concat([df, base[base["method"].isin(missing) & base["scenario"].isin(df["scenario"])]])
        df = _default_solver_rows(df).assign(condition=name[len(SENS_PREFIX):])
        out.append(df[cols])
    if not out:
        return pd.DataFrame(columns=cols)
    df = pd.concat(out, ignore_index=True)
    df.loc[df["ok"] != 1, ["e_R_fro", "e_t_rel"]] = np.nan
    return df


def sensitivity_conditions(tasks: pd.DataFrame) -> pd.DataFrame:
    """One row per ``sens-*`` condition, read from its tasks' stored inputs: unit, noise model, σ_t / σ,
    the σ levels and trials, the formulation and method options of the methods it reruns, and its fits
    without an answer (``no_answer``: counted, and missing from the pairs of the verdicts)."""
    rows = []
    for name in _sens_studies(tasks):
        df = _condition_rows(tasks, name)
        data = [json.loads(i)["data"] for i in df["inputs"]]
        noisy = [d for d in data if d.get("sigma")]
        ratio = sorted({round(d["sigma_t"] / d["sigma"], 6) for d in noisy})
        # what the condition sets on its methods: formulation options and method options
        forms = sorted({f"{m} {v}" for m, fo, o in zip(df["method"], df["formulation"], df["options"], strict=True)
                        for v in (fo, o) if v not in ("{}", None)})
        fails = df[df["ok"] != 1].groupby("method").size()
        rows.append({"condition": name[len(SENS_PREFIX):], "study": name,
                     "unit": data[0].get("unit", "m"), "noise": data[0].get("noise", "motion"),
                     "sigma_t_over_sigma": ", ".join(f"{r:g}" for r in ratio),
                     "sigmas": ", ".join(f"{s:g}" for s in sorted({d["sigma"] for d in data})),
                     "trials": int(df["trial"].nunique()), "methods": ", ".join(sorted(df["method"].unique())),
                     "formulation": "; ".join(forms) or "defaults",
                     "no_answer": ", ".join(f"{m} {int(k)}/{int((df['method'] == m).sum())}"
                                            for m, k in fails.items()) or "0"})
    return pd.DataFrame(rows)


def windows_table(tasks: pd.DataFrame, study_name: str = "real-windows") -> pd.DataFrame:
    """Per (recording, window, method) of the ``real-windows`` study (every window of ``n_poses``
    consecutive poses, fit on the first motions, predict the rest): ``window`` (first pose index) from the
    stored inputs, ``ok``, the mean prediction errors (deg, mm; NaN without an answer) and the times
    (``total_s``, ``call_s``, ``cpu_s``, ``load_1m``: the real-data speed claims C9, C10)."""
    cols = ["dataset", "window", "method", "ok", "n_fit", "n_pred", "pred_rot_deg_mean", "pred_trans_mm_mean",
            "total_s", "call_s", "cpu_s", "load_1m"]
    df = study(tasks, study_name)
    if df.empty:
        return pd.DataFrame(columns=cols)
    df = _with_cpu(_default_solver_rows(df))
    df["dataset"] = df["scenario"]
    df["window"] = [json.loads(i)["data"].get("window", 0) for i in df["inputs"]]
    df.loc[df["ok"] != 1, ["pred_rot_deg_mean", "pred_trans_mm_mean"]] = np.nan
    return df[cols].sort_values(["dataset", "window", "method"]).reset_index(drop=True)


#: Studies of the known-outlier experiment (C7) are named ``outliers-<rule>``: none (before), batch,
#: support (Algorithm 1) and ransac.
OUTLIER_PREFIX = "outliers-"


def outlier_table(tasks: pd.DataFrame) -> pd.DataFrame:
    """One row per task of the ``outliers-*`` studies: ``rule`` (none, batch, support, ransac), method,
    ``threshold`` (Algorithm 1's e or RANSAC's inlier threshold; NaN for none), scenario, trial, ok, the
    injected outliers and the removed motions (from ``detail``), ``precision`` (removed that are outliers /
    removed; NaN when nothing was removed) and ``recall`` (outliers removed / outliers), e_R_deg, e_t_rel."""
    cols = ["rule", "method", "threshold", "scenario", "trial", "ok", "n_outliers", "n_removed", "precision",
            "recall", "e_R_deg", "e_t_rel"]
    df = tasks[tasks["study"].str.startswith(OUTLIER_PREFIX)]
    if df.empty:
        return pd.DataFrame(columns=cols)
    df = _default_solver_rows(df).copy()
    df["rule"] = df["study"].str[len(OUTLIER_PREFIX):]
    opts = [json.loads(o) if isinstance(o, str) else {} for o in df["options"]]
    df["threshold"] = [o.get("threshold", o.get("inlier_threshold", np.nan)) for o in opts]
    det = [json.loads(d) if isinstance(d, str) else {} for d in df["detail"]]
    out = [set(d.get("outliers", [])) for d in det]
    rem = [set(d.get("removed", [])) for d in det]
    ok = (df["ok"] == 1).to_numpy()
    tp = np.array([len(o & r) for o, r in zip(out, rem, strict=True)], dtype=float)
    n_rem = np.array([len(r) for r in rem], dtype=float)
    n_out = np.array([len(o) for o in out], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        df["precision"] = np.where(ok & (n_rem > 0), tp / n_rem, np.nan)
        df["recall"] = np.where(ok & (n_out > 0), tp / n_out, np.nan)
    df["n_outliers"], df["n_removed"] = n_out, np.where(ok, n_rem, np.nan)
    df.loc[~ok, ["e_R_deg", "e_t_rel"]] = np.nan
    return df[cols].reset_index(drop=True)


def cold_start_table(tasks: pd.DataFrame) -> pd.DataFrame:
    """First-call (cold-start) cost per (method, solver), from the tasks that ran their worker's untimed
    warm-up call (``warmed`` = 1): ``cold_s`` = median over them of (wall_s − Σ timed call_s) minus the same
    median over tasks without a warm-up (the per-task overhead of data, metrics and bookkeeping). It holds a
    CasADi NLP build (HD, ZS) or a CVXPY compile; module imports happen at worker start and are not in it."""
    cols = ["method", "solver", "warmed_tasks", "cold_s"]
    df = tasks[tasks["kind"] == "synthetic"] if "kind" in tasks else tasks
    df = df[(df["ok"] == 1) & df["times"].notna() & df["wall_s"].notna()]
    if df.empty or "warmed" not in df:
        return pd.DataFrame(columns=cols)
    calls = np.array([sum(json.loads(t).get("call_s", [])) for t in df["times"]])
    df = df.assign(extra=df["wall_s"].to_numpy() - calls)
    rows = []
    for (m, s), g in df.groupby(["method", "solver"]):
        warm, plain = g[g["warmed"] == 1], g[g["warmed"] != 1]
        if warm.empty:
            continue
        base_s = float(plain["extra"].median()) if len(plain) else 0.0
        rows.append({"method": m, "solver": s, "warmed_tasks": len(warm),
                     "cold_s": max(float(warm["extra"].median()) - base_s, 0.0)})
    return pd.DataFrame(rows, columns=cols)


def certified_counts(tasks: pd.DataFrame) -> pd.DataFrame:
    """Per study, method, start and σ: fits with an SDP certificate (studies with ``certify = true``), how
    many were certified globally optimal (``global``) and how many were not (``not_global``: a gap above the
    rule's tolerance, :mod:`handeye_bench.certify`; the bound does not reach the cost, which proves the fit
    is not the global minimum where the relaxation is tight, and says nothing about it being a local
    minimum). Empty when the store holds no certificate."""
    if tasks.empty or "cert_global" not in tasks or tasks["cert_global"].isna().all():
        return pd.DataFrame()
    df = tasks[tasks["cert_global"].notna()].copy()
    df["start"] = df["start"].fillna("")
    df["sigma"] = df["sigma"].astype(float)
    g = df.groupby(["study", "method", "start", "sigma"], dropna=False)["cert_global"]
    out = g.agg(certified="size", global_=lambda v: int((v == 1).sum()),
                not_global=lambda v: int((v == 0).sum()))
    return out.reset_index().rename(columns={"global_": "global"})

