"""Coverage of the 95 % intervals of X (:mod:`handeye_bench.uncertainty`) against the known truth.

A dataset is *covered* by an interval when the true X lies within it. Per dataset this module records, for
the answer of ``calibrate(hand, eye, method=M, bootstrap=R, bootstrap_seed=S)``: the rotation radius (the
angle between the answer's and the true rotation at most ``rotation_deg``), the translation radius
(‖t − t_true‖ at most ``translation_mm``), and the per-axis intervals (the fraction of the three axes of
rotation, and of translation, whose true value lies in its interval). Two sources of data:

- **synthetic**: seeded datasets of the ``calibrate --demo`` protocol (eye-in-hand, n_motions + 1 absolute
  poses, rotation noise σ rad and translation noise σ_t m on every pose) at each σ of the study's
  scenario; dataset i of level k has the seed ``seed + 100000 · k + i``;
- **KinHEC**: every sequence of a KinHEC folder (``kinhec generate --tier smoke --out DATA``; the
  ``[kinhec]`` extra; ``reproduce --kinhec DATA``, or ``kinhec/`` under the data root), its keyframe
  motions chained into eye-in-hand poses, against KinHEC's ground truth X, with the first
  ``kinhec_per_track`` sequences of each track.

A study of kind ``coverage`` in a config declares it (docs/configs.md): its scenario gives the levels,
the datasets per level (``trials``) and the poses; its single method is calibrated; ``options`` holds
``resamples``, ``seed``, ``bootstrap_seed`` and ``kinhec_per_track``. ``reproduce`` runs it
(:func:`run_study`) into the store's ``coverage`` table (one row per dataset, :func:`bench.store.save_coverage`)
and the report's coverage section (:mod:`bench.report.coverage`) aggregates it. Datasets that calibrate
refuses (κ_t below its threshold, a mistake found by the data doctor) are no calibration and are counted
apart (``refused``), not as misses.

``python -m handeye_bench.bench.coverage [--datasets 200] [--method linf-dq] [--resamples R] [--kinhec DIR]``
runs the same study from the command line and prints the table.
"""

from __future__ import annotations

import argparse
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from handeye_bench.bench.progress import Phase
from handeye_bench.bench.store import load_coverage, save_coverage
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.bench.testsets import kinhec
from handeye_bench.formulations.geometry import geodesic_deg
from scipy.spatial.transform import Rotation

import handeye_bench
from handeye_bench.pose_files import resolve_dataset
from handeye_bench.uncertainty import DEFAULT_BOOTSTRAP, DEFAULT_BOOTSTRAP_SEED, LEVEL

#: Rotation noise (rad; translation noise the same number in metres) of the three levels (CLI default).
LEVELS = (0.002, 0.01, 0.05)
N_POSES = 11
#: Seeds of the datasets: SEED0 + level index · 100000 + dataset index.
SEED0 = 19_000
SYNTHETIC, KINHEC = "synthetic", "KinHEC"
#: KinHEC tracks whose errors are random per pose (sensor noise, PnP pixel noise, motion design); the other
#: tracks add systematic errors a bootstrap over the motions cannot see (a clock offset, an unknown monocular
#: scale, uncalibrated robot kinematics, gross outliers, or a mix): the report shows the two apart.
RANDOM_TRACKS = ("noise", "motion", "pnp")
RANDOM_GROUP = "tracks with random errors only (noise, motion, pnp)"
SYSTEMATIC_GROUP = "tracks with systematic errors (the others)"
ALL_GROUP = "all tracks"
#: Columns of the store's ``coverage`` table (one row per dataset).
COLUMNS = ("source", "group", "sigma", "sigma_t", "dataset", "seed", "n_motions", "method", "resamples",
           "bootstrap_seed", "refused", "used", "rotation", "translation", "rotation_axes", "translation_axes",
           "error_deg", "error_mm", "radius_deg", "radius_mm")


@dataclass(frozen=True)
class CoverageSpec:
    """What a coverage study runs: ``sigmas`` (rad) with ``sigma_ts`` (m), ``datasets`` per level of
    ``n_poses`` poses each, ``method`` calibrated with ``resamples`` bootstrap resamples from
    ``bootstrap_seed``, dataset seeds from ``seed``; the first ``kinhec_per_track`` sequences of each KinHEC
    track (None: all)."""

    sigmas: tuple[float, ...] = LEVELS
    sigma_ts: tuple[float, ...] = LEVELS
    datasets: int = 200
    n_poses: int = N_POSES
    method: str = "linf-dq"
    resamples: int = DEFAULT_BOOTSTRAP
    seed: int = SEED0
    bootstrap_seed: int = DEFAULT_BOOTSTRAP_SEED
    kinhec_per_track: int | None = None

    def __post_init__(self):
        if len(self.sigmas) != len(self.sigma_ts) or not self.sigmas:
            raise ValueError("sigmas and sigma_ts: one translation noise per rotation noise, at least one level")
        if self.datasets < 1 or self.n_poses < 3 or self.resamples < 2:
            raise ValueError("datasets >= 1, n_poses >= 3 and resamples >= 2")


def spec_of(cfg) -> CoverageSpec | None:
    """The :class:`CoverageSpec` of the config's study of kind ``coverage`` (None when it has none)."""
    study = next((s for s in cfg.studies if s.kind == "coverage"), None)
    if study is None or not study.scenarios or not study.methods:
        return None
    sc = cfg.scenarios[study.scenarios[0]]
    o = study.options
    return CoverageSpec(tuple(sc.sigmas), tuple(sc.sigma_t(s) for s in sc.sigmas), sc.trials, sc.n_motions + 1,
                        study.methods[0], int(o.get("resamples", DEFAULT_BOOTSTRAP)), int(o.get("seed", SEED0)),
                        int(o.get("bootstrap_seed", DEFAULT_BOOTSTRAP_SEED)), o.get("kinhec_per_track"))


def covered(cal, X_true: np.ndarray) -> tuple[bool, bool, float, float]:
    """(rotation radius, translation radius, per-axis rotation, per-axis translation) coverage of one answer."""
    u = cal.uncertainty
    R, t = cal.X[:3, :3], cal.X[:3, 3]
    rot = float(geodesic_deg(R, X_true[:3, :3])) <= u.rotation_deg
    trans = float(np.linalg.norm(t - X_true[:3, 3]) * 1e3) <= u.translation_mm
    delta = Rotation.from_matrix(R.T @ X_true[:3, :3]).as_rotvec(degrees=True)
    iv_r, iv_t = u.rotation_interval_deg, u.translation_interval_mm
    t_true = X_true[:3, 3] * 1e3
    axes_r = float(np.mean((iv_r[:, 0] <= delta) & (delta <= iv_r[:, 1])))
    axes_t = float(np.mean((iv_t[:, 0] <= t_true) & (t_true <= iv_t[:, 1])))
    return rot, trans, axes_r, axes_t


def one_dataset(hand: np.ndarray, eye: np.ndarray, X_true: np.ndarray, spec: CoverageSpec) -> dict:
    """The coverage columns of one dataset (eye-in-hand poses in metres; ``X_true`` = cam2gripper)."""
    row = {"refused": 0, "used": None, "rotation": None, "translation": None, "rotation_axes": None,
           "translation_axes": None, "error_deg": None, "error_mm": None, "radius_deg": None, "radius_mm": None}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            cal = handeye_bench.calibrate(hand, eye, method=spec.method, bootstrap=spec.resamples,
                                          bootstrap_seed=spec.bootstrap_seed)
        except handeye_bench.HandEyeError:  # refused data (κ_t, the data doctor): not a calibration
            return {**row, "refused": 1}
    u = cal.uncertainty
    if u is None:  # fewer than 2 resamples gave an answer: no interval
        return {**row, "used": 0}
    rot, trans, axes_r, axes_t = covered(cal, X_true)
    return {**row, "used": int(u.used), "rotation": float(rot), "translation": float(trans),
            "rotation_axes": axes_r, "translation_axes": axes_t,
            "error_deg": float(geodesic_deg(cal.X[:3, :3], X_true[:3, :3])),
            "error_mm": float(np.linalg.norm(cal.X[:3, 3] - X_true[:3, 3]) * 1e3),
            "radius_deg": float(u.rotation_deg), "radius_mm": float(u.translation_mm)}


def _synthetic(job: tuple[CoverageSpec, int, int]) -> dict:
    spec, k, i = job
    seed = spec.seed + 100_000 * k + i
    p = synthetic_poses(spec.n_poses, spec.sigmas[k], spec.sigma_ts[k], seed, "eye-in-hand")
    return {"source": SYNTHETIC, "group": f"σ = {spec.sigmas[k]:g}", "sigma": spec.sigmas[k],
            "sigma_t": spec.sigma_ts[k], "dataset": str(i), "seed": seed, "n_motions": spec.n_poses - 1,
            **one_dataset(p.hand, p.eye, p.X_true, spec)}


def _kinhec(job: tuple[CoverageSpec, str, dict]) -> dict:
    spec, index, seq = job
    m, R, t = kinhec.motions(index, seq["sequence_id"])
    eye, hand = m.absolute_poses()  # KinHEC's keyframe motions chained into poses (eye-in-hand chain)
    X_true = np.linalg.inv(np.block([[R, t[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]]))  # cam2gripper
    return {"source": KINHEC, "group": seq["track"], "sigma": None, "sigma_t": None,
            "dataset": seq["sequence_id"], "seed": None, "n_motions": m.n, **one_dataset(hand, eye, X_true, spec)}


def kinhec_sequences(index: Path, per_track: int | None) -> list[dict]:
    """The KinHEC sequences a study covers (every track; the first ``per_track`` of each)."""
    return kinhec.sequences(index, max_sequences=per_track)


def run_study(spec: CoverageSpec, workers: int = 1, kinhec_index: Path | None = None) -> pd.DataFrame:
    """One row per dataset (:data:`COLUMNS`): the synthetic levels, then the KinHEC sequences of
    ``kinhec_index`` (a folder's ``sequences.parquet``) when given. Datasets run on ``workers`` processes;
    every number depends only on the seeds, not on the worker count."""
    jobs: list = [(_synthetic, (spec, k, i)) for k in range(len(spec.sigmas)) for i in range(spec.datasets)]
    if kinhec_index is not None:
        jobs += [(_kinhec, (spec, str(kinhec_index), s)) for s in kinhec_sequences(kinhec_index, spec.kinhec_per_track)]
    fns, args = [j[0] for j in jobs], [j[1] for j in jobs]
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            rows = list(pool.map(_call, fns, args, chunksize=4))
    else:
        rows = [f(a) for f, a in zip(fns, args, strict=True)]
    df = pd.DataFrame(rows)
    df["method"], df["resamples"], df["bootstrap_seed"] = spec.method, spec.resamples, spec.bootstrap_seed
    return df[list(COLUMNS)]


def reproduce(store: Path, cfg, workers: int, kinhec_dir: str | None, progress: bool | None) -> None:
    """``reproduce``'s coverage step: the config's coverage study (none: nothing) into ``store``'s
    ``coverage`` table, with the KinHEC sequences of :func:`kinhec_index`; skipped when the stored table
    is that of the same study (resume)."""
    spec = spec_of(cfg)
    if spec is None:
        return
    index = kinhec_index(kinhec_dir)
    have = load_coverage(store)
    if have is not None and _same(have, spec, index):
        return
    t0 = time.perf_counter()
    with Phase("coverage", 1, progress) as phase:
        phase.step(f"{len(spec.sigmas)} × {spec.datasets} synthetic datasets"
                   + (", KinHEC sequences" if index is not None else ""))
        df = run_study(spec, workers, index)
    save_coverage(store, df)
    print(f"coverage: {len(df)} datasets in {time.perf_counter() - t0:.1f} s -> {store}")


def kinhec_index(kinhec_dir: str | None) -> Path | None:
    """The KinHEC index the coverage study reads: ``kinhec_dir``'s (``reproduce --kinhec DATA``), else the
    data root's ``kinhec/`` folder (``--data DIR`` / ``$HANDEYE_DATASETS``, where the ``kinhec`` test set
    reads it) when it holds one; None without the kinhec package or without a folder."""
    if not kinhec.available():
        return None
    index = Path(kinhec_dir) / kinhec.INDEX if kinhec_dir is not None else resolve_dataset(f"kinhec/{kinhec.INDEX}")
    return index if index.is_file() else None


def _same(have: pd.DataFrame, spec: CoverageSpec, index: Path | None) -> bool:
    """Whether a stored coverage table is the one ``spec`` (and the KinHEC part or not) would write."""
    syn = have[have["source"] == SYNTHETIC]
    want = sorted(spec.seed + 100_000 * k + i for k in range(len(spec.sigmas)) for i in range(spec.datasets))
    return (sorted(int(s) for s in syn["seed"]) == want and set(have["method"]) == {spec.method}
            and set(have["resamples"]) == {spec.resamples} and set(have["bootstrap_seed"]) == {spec.bootstrap_seed}
            and sorted(syn["sigma"].unique()) == sorted(spec.sigmas)
            and (have["source"] == KINHEC).any() == (index is not None))


def _call(fn, arg):
    return fn(arg)


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Per (source, group), and for KinHEC per kind of track (:data:`RANDOM_TRACKS` and the others) and
    over all: datasets, refused, calibrated (with an interval), withheld (calibrated, but calibrate gave no
    interval: counted, never dropped), the mean coverage of each interval over the calibrated
    datasets (the radii are 0/1 per dataset: the fraction covered) and the median ratio error / radius."""
    out = []
    groups = [(k, g) for k, g in df.groupby(["source", "group"], sort=False)]
    kin = df[df["source"] == KINHEC]
    if len(kin):
        random = kin["group"].isin(RANDOM_TRACKS)
        groups += [((KINHEC, RANDOM_GROUP), kin[random]), ((KINHEC, SYSTEMATIC_GROUP), kin[~random]),
                   ((KINHEC, ALL_GROUP), kin)]
    for (source, group), g in groups:
        ok = g[g["rotation"].notna()]
        out.append({"source": source, "group": group, "datasets": len(g), "refused": int(g["refused"].sum()),
                    "calibrated": len(ok), "withheld": int((g["used"] == 0).sum()),
                    "error_radius_deg": float((ok["error_deg"] / ok["radius_deg"]).median()) if len(ok) else None,
                    "error_radius_mm": float((ok["error_mm"] / ok["radius_mm"]).median()) if len(ok) else None,
                    **{c: (float(ok[c].mean()) if len(ok) else None)
                       for c in ("rotation", "translation", "rotation_axes", "translation_axes")}})
    return pd.DataFrame(out)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m handeye_bench.bench.coverage", description=__doc__.split("\n")[0])
    ap.add_argument("--datasets", type=int, default=200)
    ap.add_argument("--method", default="linf-dq")
    ap.add_argument("--resamples", type=int, default=DEFAULT_BOOTSTRAP)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--kinhec", default=None, metavar="DIR", help="a KinHEC folder (its sequences.parquet)")
    ap.add_argument("--kinhec-per-track", type=int, default=None)
    a = ap.parse_args(argv)
    spec = CoverageSpec(datasets=a.datasets, method=a.method, resamples=a.resamples,
                        kinhec_per_track=a.kinhec_per_track)
    t0 = time.perf_counter()
    df = run_study(spec, a.workers, Path(a.kinhec) / kinhec.INDEX if a.kinhec else None)
    print(f"coverage of the {LEVEL:.0%} intervals, {a.method}, {a.resamples} resamples per dataset "
          f"({time.perf_counter() - t0:.0f} s)")
    print("| source | group | datasets | refused | withheld | rotation radius | translation radius "
          "| rotation per axis | translation per axis |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in summarise(df).itertuples(index=False):
        f = [("–" if v is None or v != v else f"{v:.3f}") for v in (r.rotation, r.translation, r.rotation_axes,
                                                                   r.translation_axes)]
        print(f"| {r.source} | {r.group} | {r.datasets} | {r.refused} | {r.withheld} | " + " | ".join(f) + " |")


if __name__ == "__main__":
    main()
