"""Accuracy versus time of every method and backend (issue 12 §10): per noise level σ (synthetic) and per
recording (real data), each (method, backend) is one point at its median data → X time per calibration
and its median error; the Pareto front (no other point both faster and more accurate) is marked.

Points come from the ``fig2``, ``table1`` and ``backends`` studies (synthetic; default settings profile)
and from ``real-windows`` (else ``real``) on recordings. A point pools the answered trials of that σ over
those studies, so different backends of one method may rest on different trials; the time is the timed
calls' median (warm, see Table I), not the cold start.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import figures
from .markdown import table
from .paper import label

SYNTHETIC_STUDIES = ("fig2", "table1", "backends")
#: The two error axes: (synthetic column, real-data column, axis label).
AXES = (("e_R_fro", "pred_rot_deg_mean", "rotation error (median; ‖ΔR‖_F, real: deg)"),
        ("e_t_rel", "pred_trans_mm_mean", "translation error (median; relative, real: mm)"))


def points(tasks: pd.DataFrame) -> pd.DataFrame:
    """One row per (panel, method, solver): panel (``σ = …`` or the recording), n, time_s, err_R, err_t."""
    ok = tasks[(tasks["ok"] == 1) & tasks["total_s"].notna()]
    ok = ok[ok["profile"].fillna("default") == "default"]
    out = []
    syn = ok[ok["study"].isin(SYNTHETIC_STUDIES) & (ok["sigma"].fillna(0) > 0)]
    if len(syn):
        g = syn.groupby(["sigma", "method", "solver"])
        df = pd.DataFrame({"n": g.size(), "time_s": g["total_s"].median(), "err_R": g["e_R_fro"].median(),
                           "err_t": g["e_t_rel"].median()}).reset_index()
        df["panel"] = [f"σ = {s:g}" for s in df["sigma"]]
        out.append(df)
    real = ok[ok["study"] == "real-windows"]
    if real.empty:
        real = ok[(ok["study"] == "real") & ok["select"].isna()]
    if len(real):
        g = real.groupby(["scenario", "method", "solver"])
        df = pd.DataFrame({"n": g.size(), "time_s": g["total_s"].median(),
                           "err_R": g["pred_rot_deg_mean"].median(),
                           "err_t": g["pred_trans_mm_mean"].median()}).reset_index()
        df["panel"] = df["scenario"]
        df["sigma"] = np.nan
        out.append(df)
    if not out:
        return pd.DataFrame(columns=["panel", "method", "solver", "n", "time_s", "err_R", "err_t"])
    df = pd.concat(out, ignore_index=True)
    df = df[np.isfinite(df["err_R"]) & np.isfinite(df["err_t"]) & (df["time_s"] > 0)]
    return df[["panel", "sigma", "method", "solver", "n", "time_s", "err_R", "err_t"]].reset_index(drop=True)


def front(time_s: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Mask of the Pareto-optimal points: no other point has time ≤ and error ≤ with one of them <."""
    t, e = np.asarray(time_s, float), np.asarray(err, float)
    le = (t[None, :] <= t[:, None]) & (e[None, :] <= e[:, None])
    lt = (t[None, :] < t[:, None]) | (e[None, :] < e[:, None])
    return ~np.any(le & lt, axis=1)


def _panels(df: pd.DataFrame, max_sigma_panels: int = 3) -> list[str]:
    sig = df.dropna(subset=["sigma"]).drop_duplicates("panel").sort_values("sigma")
    keep = sig["panel"].tolist()
    if len(keep) > max_sigma_panels:  # the smallest, a middle and the largest σ
        keep = [keep[0], keep[len(keep) // 2], keep[-1]]
    return keep + sorted(df.loc[df["sigma"].isna(), "panel"].unique())


def figure(df: pd.DataFrame, path: Path) -> str:
    panels = _panels(df)
    fig, axes = figures.plt.subplots(2, len(panels), figsize=(3.6 * len(panels), 6.4), squeeze=False)
    for j, p in enumerate(panels):
        d = df[df["panel"] == p]
        for i, (col, name) in enumerate((("err_R", AXES[0][2]), ("err_t", AXES[1][2]))):
            ax = axes[i, j]
            on = front(d["time_s"].to_numpy(), d[col].to_numpy())
            ax.scatter(d["time_s"] * 1e3, d[col], s=14, c=np.where(on, "tab:red", "tab:gray"))
            f = d[on].sort_values("time_s")
            ax.step(f["time_s"] * 1e3, f[col], where="post", color="tab:red", lw=1)
            for r in f.itertuples():
                ax.annotate(f"{label(r.method)}" + (f"/{r.solver}" if r.method.startswith(("linf-", "l2-"))
                                                     else ""), (r.time_s * 1e3, getattr(r, col)), fontsize=6)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.xaxis.set_minor_formatter(figures.matplotlib.ticker.NullFormatter())  # they overlap
            ax.tick_params(labelsize=7)
            ax.set_title(p, fontsize=9)
            ax.set_xlabel("median data → X time (ms)", fontsize=8)
            if j == 0:
                ax.set_ylabel(name, fontsize=8)
            ax.grid(True, which="major", alpha=0.3)
    # no tight_layout (it costs seconds on this many log axes); fixed margins and the shared fixed metadata
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.08, top=0.95, wspace=0.3, hspace=0.35)
    return figures.write_png(fig, path)


def section(tasks: pd.DataFrame, out: Path) -> list[str]:
    md = ["## Accuracy versus time", ""]
    df = points(tasks)
    if df.empty:
        return md + ["No timed answers in this store.", ""]
    name = figure(df, out / "pareto.png")
    rows = []
    for p in _panels(df):
        d = df[df["panel"] == p]
        for col, metric in (("err_R", "rotation"), ("err_t", "translation")):
            on = d[front(d["time_s"].to_numpy(), d[col].to_numpy())].sort_values("time_s")
            rows.append((p, metric, ", ".join(f"{label(r.method)}"
                                               + (f" ({r.solver})" if r.method.startswith(("linf-", "l2-")) else "")
                                               + f" {r.time_s * 1e3:.3g} ms / {getattr(r, col):.3g}"
                                               for r in on.itertuples()), len(d)))
    md += ["Every method and backend as one point per panel: median data → X time per calibration against the "
           "median error (σ > 0 of the `fig2`, `table1` and `backends` studies, default profile; real data: "
           "medians over windows, rotation in deg and translation in mm of the predicted motions). Red: the "
           "Pareto front (no other point is both faster and more accurate). A point pools the answered trials "
           "of its σ over those studies, so backends may rest on different trials.", "",
           f"![accuracy versus time]({name})", "",
           table(["panel", "error", "Pareto front (fastest first: time / error)", "points"], rows), ""]
    return md
