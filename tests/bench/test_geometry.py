"""The motion-geometry condition: scenario keys, the synthetic draws it changes, its report section, and the
screw formulation at small angles (the cot(θ/2) of its moment)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from handeye_bench.bench.config import load_config
from handeye_bench.bench.report import geometry
from handeye_bench.bench.store import Store, load_tasks
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.bench.tasks import expand
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.screw import DEFAULT_THETA_MIN, plucker
from scipy.spatial.transform import Rotation

from handeye_bench import metrics
from handeye_bench.methods import estimate

CFG = """
[run]
seed = 3
[[scenario]]
name = "g"
sigma = [0.01]
trials = 2
{extra}
[[study]]
name = "geometry"
kind = "geometry"
scenarios = ["g"]
methods = ["linf-dq"]
"""


def cfg(tmp_path: Path, extra: str):
    p = tmp_path / "g.toml"
    p.write_text(CFG.format(extra=extra))
    return load_config(p)


def test_geometry_keys_enter_the_task_inputs_only_when_set(tmp_path):
    plain = expand(cfg(tmp_path, ""))[0].inputs["data"]
    assert "motion_deg" not in plain and "motion_m" not in plain  # the paper's geometry: ids as before
    small = expand(cfg(tmp_path, "motion_deg = [2, 6]\nmotion_m = 0.02"))[0].inputs["data"]
    assert small["motion_deg"] == [2.0, 6.0] and small["motion_m"] == 0.02


@pytest.mark.parametrize("extra, msg", [
    ("motion_deg = [6, 2]", "need 0 < lo <= hi <= 180"),
    ("motion_deg = [0, 5]", "need 0 < lo <= hi <= 180"),
    ("motion_deg = 5", "give [lo, hi]"),
    ("motion_m = 0", "must be > 0"),
])
def test_a_bad_geometry_key_is_one_error_naming_it(tmp_path, extra, msg):
    with pytest.raises(HandEyeError, match=re.escape(msg)) as exc:
        cfg(tmp_path, extra)
    assert "scenario" in str(exc.value) and extra.split(" ")[0] in str(exc.value)


def test_the_paper_geometry_draws_are_unchanged_and_a_range_scales_only_the_motions():
    default = synthetic_motions(10, 0.0, 0.0, seed=4)
    same = synthetic_motions(10, 0.0, 0.0, seed=4, angle_range=(0.3, 2.5), t_scale=0.3)
    assert np.array_equal(default.motions.RB, same.motions.RB) and np.array_equal(default.R_X, same.R_X)
    small = synthetic_motions(10, 0.0, 0.0, seed=4, angle_range=(np.radians(2), np.radians(6)), t_scale=0.02)
    theta = np.linalg.norm(metrics_rotvec(small.motions.RB), axis=1)
    assert np.all((theta >= np.radians(2) - 1e-12) & (theta <= np.radians(6) + 1e-12))
    assert np.allclose(small.R_X, default.R_X)  # X and the motion axes are the same draws
    assert np.abs(small.motions.tB).max() < 0.2 < np.abs(default.motions.tB).max()


def metrics_rotvec(R: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(R).as_rotvec()


def test_the_screw_moment_grows_as_cot_half_theta_and_small_motions_are_dropped_not_fitted():
    """S's moment m = ½(t×l + cot(θ/2) l×(t×l)): for a translation perpendicular to the axis its size is
    ½‖t‖·sqrt(1 + cot²(θ/2)) ≈ ‖t‖/θ, so translation noise is amplified ~1/θ. Motions below theta_min
    (0.05 rad) are dropped; with fewer than 2 left S refuses instead of answering."""
    for theta in (0.5, 0.1, 0.02):
        q = np.array([[np.cos(theta / 2), 0.0, 0.0, np.sin(theta / 2)]])
        t = np.array([1.0, 0.0, 0.0])  # perpendicular to the z axis
        tq = np.concatenate([[0.0], t])
        qd = 0.5 * _qmul(tq, q[0])[None, :]
        _, m, th = plucker(q, qd)
        assert th[0] == pytest.approx(theta)
        assert np.linalg.norm(m[0]) == pytest.approx(0.5 / np.sin(theta / 2), rel=1e-9)
    tiny = synthetic_motions(10, 0.001, 0.0001, seed=1, angle_range=(0.005, 0.04))
    with pytest.raises(HandEyeError, match=f"rotating by >= {DEFAULT_THETA_MIN:g} rad"):
        estimate(tiny.motions, "linf-screw")
    # just above the guard and noise-free, S is exact; the other motions of a mixed set are kept
    ok = synthetic_motions(10, 0.0, 0.0, seed=1, angle_range=(0.06, 0.1))
    est = estimate(ok.motions, "linf-screw")
    err = metrics.truth_errors(est.R, est.t, ok.R_X, ok.t_X)
    assert est.ok and err["e_R_deg"] < 1e-4 and err["e_t_abs"] < 1e-6


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def test_the_geometry_section_counts_fits_without_an_answer(tmp_path):
    recs = []
    k = 0
    for sc, extra in (("geom-paper", {}), ("geom-small", {"motion_deg": [2.0, 6.0], "motion_m": 0.02})):
        for m in ("linf-dq", "linf-screw"):
            for trial in range(3):
                ok = not (sc == "geom-small" and m == "linf-screw" and trial == 0)
                k += 1
                recs.append(dict(task_id=f"g{k:05d}", study="geometry", scenario=sc, kind="synthetic", method=m,
                                 family="linf", solver="clarabel", profile="default", sigma=0.01, trial=trial,
                                 ok=int(ok), status="optimal" if ok else "error",
                                 e_R_deg=(1.0 + trial) * (3 if sc == "geom-small" else 1) if ok else None,
                                 e_t_abs=0.001 * (1 + trial) if ok else None, n_kept=8 if ok else None,
                                 inputs=json.dumps({"data": {"n_motions": 10, **extra}})))
    path = tmp_path / "g.sqlite"
    with Store(path) as st:
        st.put(recs, "crafted")
    md = "\n".join(geometry.section(load_tasks(path)))
    assert "## Motion geometry" in md
    assert "geom-paper (10 motions, 17.2–143°, translations 0.3 m)" in md  # the paper's geometry first
    assert md.index("geom-paper (10") < md.index("geom-small (10 motions, 2–6°, translations 0.02 m)")
    assert "| S (linf-screw) | 2 | 7.5 (1/3 no answer) |" in md  # median of 6 and 9; the refusal counted
    assert "geom-small 8 of 10 (1/3 refused)" in md
    assert "relative to OUR2's" in md and "geom-paper 1; geom-small 1.25." in md  # 2/2 and 7.5/6
    assert geometry.section(load_tasks(path).iloc[0:0]) == []
