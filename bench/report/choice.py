"""The report's "which method and solver to use" section: accuracy against time on the real windows and on
the synthetic Fig. 2 trials, and a written rule that picks from them (every number from the store)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .markdown import table
from .paper import label

#: Two methods whose real-window RMS rotation errors differ by less than this (relative) count as equally
#: accurate; the faster is then preferred.
TIE = 0.05

RULE = ("Rule: a method is *recommended* when no other method is both at least as accurate on the real "
        "windows (RMS rotation prediction error over every window of every recording) and faster (median CPU time "
        "of a fit; wall time data → X for a store without CPU times); among those, the most accurate is named "
        f"first, methods within {TIE:.0%} of it count as equally "
        "accurate and the fastest of them is the pick. The backend of an L∞ method is the fastest backend of "
        "Table I's timing study for it. Synthetic accuracy (Fig. 2, σ > 0, median over trials) is shown beside, "
        "not deciding: the real windows are the use case.")


def choice_table(windows: pd.DataFrame, trials: pd.DataFrame, times: pd.DataFrame,
                 by_solver: pd.DataFrame) -> pd.DataFrame:
    """One row per method with real-window results: RMS rotation (deg) and translation (mm) prediction error
    over every window, the windows without an answer, the median synthetic errors, the median time (ms), the
    fastest backend, and ``front`` (not dominated in (real rotation error, time))."""
    if windows is None or windows.empty or times is None or times.empty:
        return pd.DataFrame()
    col = "cpu_s" if "cpu_s" in times and times["cpu_s"].notna().all() else "total_s"
    scol = "cpu_s" if by_solver is not None and "cpu_s" in by_solver and by_solver["cpu_s"].notna().all() \
        else "total_s"
    rows = []
    for m, g in windows.groupby("method"):
        if m not in times.index:
            continue
        rot, tr = g["pred_rot_deg_mean"].astype(float), g["pred_trans_mm_mean"].astype(float)
        syn = trials[(trials["method"] == m) & (trials["sigma"] > 0)] if trials is not None and len(trials) else None
        best = ""
        if by_solver is not None and len(by_solver) and m in by_solver.index.get_level_values(0):
            s = by_solver.loc[m][scol]
            best = f"{s.idxmin()}" if len(s) > 1 or m.startswith("linf-") else ""
        rows.append({"method": m, "real_rot_deg": float(np.sqrt(np.nanmean(rot ** 2))),
                     "real_trans_mm": float(np.sqrt(np.nanmean(tr ** 2))), "no_answer": int(rot.isna().sum()),
                     "windows": len(g),
                     "synth_e_R": float(syn["e_R_fro"].median()) if syn is not None and len(syn) else np.nan,
                     "synth_e_t": float(syn["e_t_rel"].median()) if syn is not None and len(syn) else np.nan,
                     "time_ms": float(times.loc[m, col] * 1e3), "backend": best})
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    front = []
    for r in df.itertuples():
        dominated = ((df["real_rot_deg"] <= r.real_rot_deg) & (df["time_ms"] <= r.time_ms)
                     & ((df["real_rot_deg"] < r.real_rot_deg) | (df["time_ms"] < r.time_ms))).any()
        front.append(not dominated)
    return df.assign(front=front).sort_values("real_rot_deg").reset_index(drop=True)


def pick(df: pd.DataFrame) -> str:
    """The rule's pick (:data:`RULE`): the fastest among the recommended methods within :data:`TIE` of the
    most accurate recommended one."""
    rec = df[df["front"]]
    if rec.empty:
        return ""
    best = rec["real_rot_deg"].min()
    near = rec[rec["real_rot_deg"] <= best * (1 + TIE)]
    return str(near.sort_values("time_ms").iloc[0]["method"])


def section(windows: pd.DataFrame, trials: pd.DataFrame, times: pd.DataFrame, by_solver: pd.DataFrame) -> list[str]:
    md = ["## Which method and solver to use", ""]
    df = choice_table(windows, trials, times, by_solver)
    if df.empty:
        return md + ["Needs the real-data windows (`real-windows`) and Table I's timings in the store.", ""]
    choice = pick(df)
    md += [RULE, "",
           table(["method", "real rot RMS (deg)", "real trans RMS (mm)", "windows (no answer)", "synthetic median "
                  "‖ΔR‖_F", "synthetic median e_t", "median time (ms)", "fastest backend", "recommended"],
                 [(label(r.method), r.real_rot_deg, r.real_trans_mm, f"{r.windows} ({r.no_answer})", r.synth_e_R,
                   r.synth_e_t, r.time_ms, r.backend or "–", "**pick**" if r.method == choice else
                   ("yes" if r.front else "no")) for r in df.itertuples()], digits=3), ""]
    if choice:
        r = df.set_index("method").loc[choice]
        md += [f"By this rule: **{label(choice)}**" + (f" on {r.backend}" if r.backend else "")
               + f" ({r.real_rot_deg:.3g}° RMS rotation prediction error on the real windows, "
               f"{r.time_ms:.3g} ms per fit on this machine).", ""]
    return md
