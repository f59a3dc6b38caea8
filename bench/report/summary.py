"""Summary tables of a results store, one function per report section (all numbers come from the store).

Studies are found by name: ``fig2`` (accuracy vs σ), ``table1`` (timings), ``backends`` (backend
comparison), ``start-*`` (nonlinear methods from poor and default starts, L∞ methods), ``real``
and ``real-select*`` (datasets without and with Algorithm 1). The built-in configs
(``bench/configs/paper.toml``, ``quick.toml``) use these names.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pandas as pd
from handeye_bench.bench.metrics import paper_e_R, rms
from handeye_bench.bench.store import ACCURACY_COLUMNS

#: Shift of the shifted geometric mean (s), as in qpbenchmark-style solver comparisons.
SGM_SHIFT_S = 0.010


def study(tasks: pd.DataFrame, name: str) -> pd.DataFrame:
    return tasks[tasks["study"] == name]


def _default_solver_rows(df: pd.DataFrame) -> pd.DataFrame:
    """For conic methods keep one backend (the default backend of their problem class if present) and the
    default profile."""
    from handeye_bench import solvers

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
    df = df[cols].copy()
    failed = df["ok"] != 1
    df.loc[failed, ["e_R_fro", "e_t_rel"]] = np.nan
    return df.reset_index(drop=True)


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
    ``all_solvers``): one row per (method, solver, σ, trial) with ``data_seed``, ``total_s`` (data → X) and
    ``solve_s``; the input of C4's paired ratios."""
    cols = ["method", "solver", "scenario", "sigma", "trial", "data_seed", "total_s", "solve_s"]
    return _timing_rows(tasks, all_solvers)[cols].reset_index(drop=True)


def timing_table(tasks: pd.DataFrame, all_solvers: bool = False) -> pd.DataFrame:
    """Median time per trial (s) per method: data → X (total), build, solve; and the largest build.

    Index: method (default backend only), or with ``all_solvers`` ``(method, solver)`` for every backend
    of the ``table1`` study (e.g. SeDuMi beside Clarabel and ECOS).
    """
    df = _timing_rows(tasks, all_solvers)
    if df.empty:
        return pd.DataFrame()
    g = df.groupby(["method", "solver"] if all_solvers else "method")
    return pd.DataFrame({
        "total_s": g["total_s"].median(),
        "build_s": g["build_s"].median(),
        "solve_s": g["solve_s"].median(),
        "max_build_s": g["build_s"].max(),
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
            "total_s"]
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
    # certified_global (a global-optimality certificate per fit) is passed on when the store has it (C6)
    cols = ["method", "start", "sigma", "trial", "ok", "e_R_deg", "e_t_rel"] + (
        ["certified_global"] if "certified_global" in df else [])
    return df[cols].reset_index(drop=True)


def results_checksum(tasks: pd.DataFrame) -> str:
    """sha256 over the accuracy columns of every task (sorted by task id, exact float repr)."""
    cols = [c for c in ACCURACY_COLUMNS if c in tasks]
    df = tasks.sort_values("task_id")[cols]
    h = hashlib.sha256()
    for row in df.itertuples(index=False):
        h.update(repr(tuple(row)).encode())
    return h.hexdigest()
