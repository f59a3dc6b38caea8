"""The data of a task: synthetic motions from its seed, a recorded pose file split into fit and prediction
motions, or a problem of a test set (:mod:`bench.testsets`). Pose files and the arrays of the last few
synthetic trials are cached per process (consecutive tasks share their data)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from handeye_bench.bench.synthetic import ANGLE_RANGE, T_B_SCALE, UNITS, synthetic_motions, with_outliers
from handeye_bench.bench.task_model import Task
from handeye_bench.bench.testsets.data import motions_of
from handeye_bench.formulations.motions import Motions, motions_from_poses

from handeye_bench.pose_files import load_poses


@lru_cache(maxsize=16)
def load_poses_cached(path: str, fmt: str):
    return load_poses(path, fmt)


@dataclass
class TaskData:
    fit: Any  # Motions
    test: Any = None  # Motions (dataset) or None
    R_X: np.ndarray | None = None
    t_X: np.ndarray | None = None
    outliers: tuple[int, ...] = ()  # indices of injected gross outlier motions (synthetic)


@lru_cache(maxsize=4)
def _synthetic_arrays(n_motions: int, sigma: float, sigma_t: float, seed: int, noise: str = "motion",
                      unit: str = "m", outliers: tuple = (0, 0.0, 0.0), geometry: tuple | None = None):
    """Motions and truth of one synthetic trial; translations (and t_X) in ``unit`` (drawn in metres);
    ``outliers`` = (k, deg, m) gross outlier motions; ``geometry`` = ((lo, hi) motion angles in degrees,
    translation scale in m) or None for the paper's. Returns the arrays and the outliers' indices."""
    shape = {} if geometry is None else {"angle_range": (math.radians(geometry[0][0]), math.radians(geometry[0][1])),
                                          "t_scale": geometry[1]}
    s = synthetic_motions(n_motions, sigma, sigma_t, seed, noise, **shape)
    k_out, deg, m_out = outliers
    s = with_outliers(s, int(k_out), math.radians(deg), m_out)
    m = s.motions
    k = UNITS[unit]
    return m.RA, m.tA * k, m.RB, m.tB * k, s.R_X, s.t_X * k, s.outliers


def make_data(task: Task) -> TaskData:
    """The task's motions (fresh objects; the arrays of the last few trials are cached per process)."""
    p = task.inputs["data"]
    if p["kind"] == "testset":  # a problem of a test set (bench.testsets)

        fit, R_X, t_X = motions_of(p, task.labels.get("path"))
        return TaskData(fit, None, R_X, t_X)
    if p["kind"] == "synthetic":
        RA, tA, RB, tB, R_X, t_X, out = _synthetic_arrays(
            p["n_motions"], p["sigma"], p["sigma_t"], task.data_seed, p.get("noise", "motion"), p.get("unit", "m"),
            (p.get("outliers", 0), p.get("outlier_deg", 0.0), p.get("outlier_m", 0.0)), _geometry(p))
        return TaskData(Motions(RA.copy(), tA.copy(), RB.copy(), tB.copy()), None, R_X, t_X, out)

    ps = load_poses_cached(task.labels["path"], p["format"])
    w, n = p.get("window", 0), p["n_poses"]
    motions = motions_from_poses(ps.hand[w:w + n], ps.eye[w:w + n], p["setup"], "consecutive")
    k = p["fit_motions"]
    return TaskData(motions.subset(np.arange(k)), motions.subset(np.arange(k, motions.n)))


def _geometry(p: dict) -> tuple | None:
    """The trial's motion geometry ((lo, hi) deg, translation scale m) when the scenario sets one, else None
    (the paper's; such tasks' inputs carry no geometry keys, so their ids are those of before)."""
    if "motion_deg" not in p and "motion_m" not in p:
        return None
    lo, hi = p.get("motion_deg", [math.degrees(v) for v in ANGLE_RANGE])
    return (float(lo), float(hi)), float(p.get("motion_m", T_B_SCALE))


def dataset_size(path: str, fmt: str, n_poses: int | None) -> tuple[int, int, int]:
    """(poses used, their consecutive motions, poses in the file) of a pose file."""
    ps = load_poses_cached(path, fmt)
    n = ps.n if n_poses is None else min(n_poses, ps.n)
    return n, n - 1, ps.n
