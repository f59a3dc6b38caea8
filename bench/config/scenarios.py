"""``[[scenario]]`` tables: synthetic noise sweeps and recorded pose files."""

from __future__ import annotations

import hashlib
from pathlib import Path

from handeye_bench.bench.synthetic import NOISE_MODELS, UNITS

from .model import Scenario
from .paths import resolve_data_path
from .readers import Ctx, boolean, check_keys, choice, integer, number, string

SYNTHETIC_KEYS = {"name", "kind", "sigma", "sigma_t_factor", "sigma_t", "n_motions", "trials", "noise", "unit",
                  "outliers", "outlier_deg", "outlier_m", "motion_deg", "motion_m"}
DATASET_KEYS = {"name", "kind", "path", "format", "setup", "n_poses", "fit_motions", "trials", "optional",
                "windows"}
FORMATS = ("auto", "opencv-yaml", "moveit-json", "csv")
SETUPS = ("eye-in-hand", "eye-to-hand")


def synthetic(ctx: Ctx, where: str, name: str, s: dict) -> Scenario:
    check_keys(ctx, where, s, SYNTHETIC_KEYS)
    if "sigma" not in s:
        ctx.fail(f"{where}.sigma", "missing: give a list of noise levels (rad) or {start, stop, num}")
    raw = s["sigma"]
    if isinstance(raw, dict):
        check_keys(ctx, f"{where}.sigma", raw, {"start", "stop", "num"})
        for k in ("start", "stop", "num"):
            if k not in raw:
                ctx.fail(f"{where}.sigma.{k}", "missing")
        lo = number(ctx, f"{where}.sigma.start", raw["start"])
        hi = number(ctx, f"{where}.sigma.stop", raw["stop"])
        num = integer(ctx, f"{where}.sigma.num", raw["num"], lo=1)
        sig = [lo + (hi - lo) * k / (num - 1) for k in range(num)] if num > 1 else [lo]
    elif isinstance(raw, list):
        if not raw:
            ctx.fail(f"{where}.sigma", "empty list")
        sig = [number(ctx, f"{where}.sigma[{k}]", v) for k, v in enumerate(raw)]
    else:
        sig = [number(ctx, f"{where}.sigma", raw)]
    sig = [round(float(v), 12) for v in sig]
    for k, v in enumerate(sig):
        if v < 0:
            ctx.fail(f"{where}.sigma[{k}]", f"noise level {v} < 0")
    if len(set(sig)) != len(sig):
        ctx.fail(f"{where}.sigma", "duplicate noise levels")
    if "sigma_t" in s and "sigma_t_factor" in s:
        ctx.fail(f"{where}.sigma_t",
                 "give either sigma_t (fixed, m) or sigma_t_factor (σ_t = factor·σ), not both")
    fixed = factor = None
    if "sigma_t" in s:
        fixed = number(ctx, f"{where}.sigma_t", s["sigma_t"])
        if fixed < 0:
            ctx.fail(f"{where}.sigma_t", f"noise level {fixed} < 0")
    else:
        factor = number(ctx, f"{where}.sigma_t_factor", s.get("sigma_t_factor", 0.1))
        if factor < 0:
            ctx.fail(f"{where}.sigma_t_factor", f"{factor} < 0")
    n = integer(ctx, f"{where}.n_motions", s.get("n_motions", 10), lo=2)
    trials = integer(ctx, f"{where}.trials", s.get("trials", 1), lo=1)

    noise = choice(ctx, f"{where}.noise", s.get("noise", "motion"), NOISE_MODELS)
    unit = choice(ctx, f"{where}.unit", s.get("unit", "m"), tuple(UNITS))
    outliers = integer(ctx, f"{where}.outliers", s.get("outliers", 0), lo=0)
    if outliers >= n - 1:
        ctx.fail(f"{where}.outliers", f"{outliers} outliers among {n} motions leave fewer than 2 inliers")
    odeg = number(ctx, f"{where}.outlier_deg", s.get("outlier_deg", 0.0), lo=0.0)
    om = number(ctx, f"{where}.outlier_m", s.get("outlier_m", 0.0), lo=0.0)
    if outliers and not (odeg or om):
        ctx.fail(f"{where}.outliers", "give outlier_deg and/or outlier_m (the outliers' gross error)")
    motion_deg = None
    if "motion_deg" in s:
        raw = s["motion_deg"]
        if not isinstance(raw, list) or len(raw) != 2:
            ctx.fail(f"{where}.motion_deg", "give [lo, hi]: the range of hand-motion angles in degrees")
        lo, hi = (number(ctx, f"{where}.motion_deg[{k}]", v) for k, v in enumerate(raw))
        if not 0 < lo <= hi <= 180:
            ctx.fail(f"{where}.motion_deg", f"need 0 < lo <= hi <= 180 degrees, got [{lo}, {hi}]")
        motion_deg = (float(lo), float(hi))
    motion_m = None
    if "motion_m" in s:
        motion_m = float(number(ctx, f"{where}.motion_m", s["motion_m"]))
        if motion_m <= 0:
            ctx.fail(f"{where}.motion_m", f"hand-motion translation scale {motion_m} m must be > 0")
    return Scenario(name, "synthetic", trials, tuple(sig), factor, fixed, n, noise=noise, unit=unit,
                    outliers=outliers, outlier_deg=odeg, outlier_m=om, motion_deg=motion_deg, motion_m=motion_m)


def dataset(ctx: Ctx, where: str, name: str, s: dict, cpath: Path) -> Scenario | None:
    check_keys(ctx, where, s, DATASET_KEYS)
    if "path" not in s:
        ctx.fail(f"{where}.path", "missing: the pose file of a dataset scenario")
    raw = string(ctx, f"{where}.path", s["path"])
    p = resolve_data_path(raw, cpath)
    optional = boolean(ctx, f"{where}.optional", s.get("optional", False))
    fmt = choice(ctx, f"{where}.format", s.get("format", "auto"), FORMATS)
    setup = choice(ctx, f"{where}.setup", s.get("setup", "eye-in-hand"), SETUPS)
    n_poses = s.get("n_poses")
    if n_poses is not None:
        n_poses = integer(ctx, f"{where}.n_poses", n_poses, lo=3)
    fit = integer(ctx, f"{where}.fit_motions", s.get("fit_motions", 8), lo=2)
    trials = integer(ctx, f"{where}.trials", s.get("trials", 1), lo=1)
    windows = boolean(ctx, f"{where}.windows", s.get("windows", False))
    if windows and n_poses is None:
        ctx.fail(f"{where}.windows", "needs n_poses (the window length in poses)")
    if not p.is_file():
        if optional:
            return None
        ctx.fail(f"{where}.path", f"dataset file not found: {p}")
    data = p.read_bytes()
    return Scenario(name, "dataset", trials, path=str(p.resolve()), format=fmt, setup=setup, n_poses=n_poses,
                    fit_motions=fit, sha256=hashlib.sha256(data).hexdigest(), windows=windows)


