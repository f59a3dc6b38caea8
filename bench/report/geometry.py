"""The report's motion-geometry section: every method's accuracy under the motion geometries of the
``geometry`` study (docs/configs.md), one column per scenario (condition).

A condition is one synthetic scenario with its own motion geometry (``motion_deg``: the range of hand-motion
angles; ``motion_m``: the hand-translation scale; ``n_motions``): the paper's geometry, small motions (a few
degrees between poses, as a robot moving around a target), large translations (metres), few and many poses.
Every number is a median over the scenario's trials at every σ (the same trials for every method); a method
without an answer in a trial is counted, not dropped silently. The screw formulation (S) drops motions
rotating less than its ``theta_min`` (cot(θ/2) in its moment amplifies noise as θ → 0; docs/mathematics.md
§4), so its kept motions are listed too.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
from handeye_bench.bench.synthetic import ANGLE_RANGE, T_B_SCALE

from . import summary
from .markdown import table
from .paper import label

STUDY = "geometry"
#: Row order of the methods (others after them, by name).
METHOD_ORDER = ("linf-kron", "linf-dq", "linf-screw", "hd", "zs", "tsai", "park", "horaud", "andreff", "daniilidis")


def geometry_table(tasks: pd.DataFrame) -> pd.DataFrame:
    """One row per (scenario, method) of the geometry study: ``n`` trials, ``no_answer``, median rotation
    error ``e_R_deg`` (deg), median translation error ``e_t_mm`` (mm), median ``n_kept`` motions, and the
    scenario's geometry (``n_motions``, ``deg_lo``/``deg_hi``, ``motion_m``; the paper's where unset)."""
    cols = ["scenario", "method", "n", "no_answer", "e_R_deg", "e_t_mm", "n_kept", "n_motions", "deg_lo", "deg_hi",
            "motion_m"]
    df = summary.study(tasks, STUDY)
    if df.empty:
        return pd.DataFrame(columns=cols)
    df = summary._default_solver_rows(df)
    rows = []
    for (sc, m), g in df.groupby(["scenario", "method"]):
        data = json.loads(g["inputs"].iloc[0])["data"]
        lo, hi = data.get("motion_deg", [math.degrees(v) for v in ANGLE_RANGE])
        ok = g[g["ok"] == 1]
        e_t = pd.to_numeric(ok["e_t_abs"], errors="coerce")
        rows.append({"scenario": sc, "method": m, "n": len(g), "no_answer": int((g["ok"] != 1).sum()),
                     "e_R_deg": float(np.nanmedian(ok["e_R_deg"])) if len(ok) else np.nan,
                     "e_t_mm": float(np.nanmedian(e_t)) * 1e3 / _unit(data) if len(ok) else np.nan,
                     "n_kept": float(np.nanmedian(pd.to_numeric(ok["n_kept"], errors="coerce")))
                     if len(ok) and ok["n_kept"].notna().any() else np.nan,
                     "n_motions": int(data["n_motions"]), "deg_lo": float(lo), "deg_hi": float(hi),
                     "motion_m": float(data.get("motion_m", T_B_SCALE))})
    out = pd.DataFrame(rows, columns=cols)
    # the paper's geometry first (no motion keys, 10 motions), then by name; methods in the report's order
    paper = (out["deg_hi"].round(1) == round(math.degrees(ANGLE_RANGE[1]), 1)) & (out["motion_m"] == T_B_SCALE) & (
        out["n_motions"] == 10)
    rank = {m: k for k, m in enumerate(METHOD_ORDER)}
    out = out.assign(_p=~paper, _m=[rank.get(m, len(rank)) for m in out["method"]])
    return out.sort_values(["_p", "scenario", "_m", "method"]).drop(columns=["_p", "_m"]).reset_index(drop=True)


def _unit(data: dict) -> float:
    """Length units per metre of the scenario's data (e_t_abs is in the data's unit)."""
    return 1000.0 if data.get("unit") == "mm" else 1.0


def _condition(r: pd.Series) -> str:
    return (f"{r.scenario} ({r.n_motions} motions, {r.deg_lo:.3g}–{r.deg_hi:.3g}°, "
            f"translations {r.motion_m:g} m)")


def section(tasks: pd.DataFrame) -> list[str]:
    """The section's Markdown lines ([] when the store has no geometry study)."""
    df = geometry_table(tasks)
    if df.empty:
        return []
    conds = df.drop_duplicates("scenario")
    names = [_condition(r) for r in conds.itertuples()]
    order = list(dict.fromkeys(df["method"]))

    def cells(col: str, digits: str) -> list[tuple]:
        out = []
        for m in order:
            row = [label(m)]
            for sc in conds["scenario"]:
                r = df[(df["scenario"] == sc) & (df["method"] == m)]
                if r.empty:
                    row.append("–")
                    continue
                r = r.iloc[0]
                v = "–" if not np.isfinite(r[col]) else format(r[col], digits)
                row.append(v + (f" ({r.no_answer}/{r.n} no answer)" if r.no_answer else ""))
            out.append(tuple(row))
        return out

    best = []
    for sc, g in df.groupby("scenario", sort=False):  # already in the table's order
        g = g[np.isfinite(g["e_R_deg"])]
        if len(g):
            r = g.loc[g["e_R_deg"].idxmin()]
            best.append(f"{sc}: {label(r.method)} ({r.e_R_deg:.3g}°)")
    md = ["## Motion geometry", "",
          "Every method's accuracy under other motion geometries than the paper's (study `geometry`; "
          "`bench/report/geometry.py`): median over the trials of every σ, the same trials for every method; "
          "fits without an answer are counted in the cell. Columns: " + "; ".join(names) + ".", "",
          "Median rotation error (deg):", "",
          table(["method", *conds["scenario"]], cells("e_R_deg", ".3g")), "",
          "Median translation error (mm):", "",
          table(["method", *conds["scenario"]], cells("e_t_mm", ".3g")), ""]
    screw = df[df["method"] == "linf-screw"]
    if not screw.empty:
        md += ["The screw formulation S drops motions rotating less than its `theta_min` (0.05 rad ≈ 2.9°): "
               "the cot(θ/2) factor of its moment amplifies noise as θ → 0, so it refuses when fewer than 2 "
               "motions are left rather than return an answer it cannot vouch for. Median motions it kept: "
               + "; ".join(f"{r.scenario} {r.n_kept:.3g} of {r.n_motions}" + (
                   f" ({r.no_answer}/{r.n} refused)" if r.no_answer else "") for r in screw.itertuples()) + ".",
               ""]
        dq = df[df["method"] == "linf-dq"].set_index("scenario")["e_R_deg"]
        rel = [f"{r.scenario} {r.e_R_deg / dq[r.scenario]:.3g}" for r in screw.itertuples()
               if r.scenario in dq and np.isfinite(r.e_R_deg) and dq[r.scenario] > 0]
        if rel:
            md += ["S's median rotation error relative to OUR2's (the same dual-quaternion unknowns, rows weighted "
                   "by sin(θ/2) instead; > 1: S less accurate): " + "; ".join(rel) + ".", ""]
    md += ["Most accurate by median rotation error: " + "; ".join(best) + ".", ""]
    return md
