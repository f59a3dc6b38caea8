"""The coverage study (bench/coverage.py): its config kind, the per-dataset coverage rule, the store table,
the report section and the KinHEC part, on real calibrations."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from handeye_bench.bench import coverage
from handeye_bench.bench.config import load_config
from handeye_bench.bench.parquet import export, report_tables
from handeye_bench.bench.report import coverage as section
from handeye_bench.bench.store import Store, load_coverage, save_coverage
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.bench.tasks import expand
from handeye_bench.formulations.errors import HandEyeError
from scipy.spatial.transform import Rotation

import handeye_bench
from tests.conftest import tiny_config

BASE = tiny_config({"name": "a", "scenarios": ["s"], "methods": ["tsai"]}, run={"seed": 3},
                   scenario={"name": "s", "sigma": [0.05], "trials": 1},
                   scenarios=[{"name": "cov", "sigma": [0.002, 0.05], "sigma_t_factor": 1.0, "n_motions": 10,
                               "trials": 3}])
COV = """
[[study]]
name = "uncertainty"
kind = "coverage"
scenarios = ["cov"]
methods = ["linf-dq"]
options = {opts}
"""
TINY = coverage.CoverageSpec(sigmas=(0.002, 0.05), sigma_ts=(0.002, 0.05), datasets=2, resamples=10)


def _cfg(tmp_path: Path, opts: str = "{ resamples = 10, seed = 5 }", extra: str = ""):
    p = tmp_path / "c.toml"
    p.write_text(BASE + extra + COV.format(opts=opts))
    return load_config(p)


def test_a_coverage_study_runs_no_tasks_and_gives_its_spec(tmp_path):
    cfg = _cfg(tmp_path)
    assert {t.inputs["study"] for t in expand(cfg)} == {"a"}  # the coverage study adds no task
    spec = coverage.spec_of(cfg)
    assert spec == coverage.CoverageSpec(sigmas=(0.002, 0.05), sigma_ts=(0.002, 0.05), datasets=3, n_poses=11,
                                         method="linf-dq", resamples=10, seed=5)
    p = tmp_path / "none.toml"
    p.write_text(BASE)
    assert coverage.spec_of(load_config(p)) is None


@pytest.mark.parametrize("opts, extra, match", [
    ("{ bootstrap = 10 }", "", "option 'bootstrap' does not apply to a coverage study"),
    ("{ resamples = 1 }", "", "must be >= 2"),
    ("{ resamples = 1.5 }", "", "must be an integer"),
])
def test_bad_coverage_options_are_one_error(tmp_path, opts, extra, match):
    with pytest.raises(HandEyeError, match=match):
        _cfg(tmp_path, opts, extra)


def test_a_second_coverage_study_is_refused(tmp_path):
    with pytest.raises(HandEyeError, match="kind 'coverage' is already the kind of study 'other-coverage'"):
        _cfg(tmp_path, extra=COV.format(opts="{}").replace('"uncertainty"', '"other-coverage"'))


def test_a_coverage_study_on_a_dataset_scenario_is_refused(tmp_path):
    p = tmp_path / "c.toml"
    text = (BASE + COV.format(opts="{}")).replace('scenarios = ["cov"]', 'scenarios = ["rec"]')
    p.write_text(text + '[[scenario]]\nname = "rec"\nkind = "dataset"\npath = "@datasets/moveit/pose_samples.json"'
                        '\nformat = "moveit-json"\nsetup = "eye-to-hand"\nn_poses = 15\n')
    with pytest.raises(HandEyeError, match="not synthetic"):
        load_config(p)


@pytest.mark.slow
def test_covered_says_yes_for_the_answer_and_no_far_outside_its_intervals():
    p = synthetic_poses(11, 0.01, 0.01, 7, "eye-in-hand")
    cal = handeye_bench.calibrate(p.hand, p.eye, bootstrap=10)
    u = cal.uncertainty
    assert coverage.covered(cal, cal.X) == (True, True, 1.0, 1.0)  # the answer lies within its own radii
    far = cal.X.copy()
    far[:3, :3] = cal.X[:3, :3] @ Rotation.from_rotvec([3 * u.rotation_deg + 1, 0, 0], degrees=True).as_matrix()
    far[:3, 3] += np.array([0.0, 0.0, 3 * u.translation_mm / 1e3 + 0.01])
    rot, trans, axes_r, axes_t = coverage.covered(cal, far)
    assert not rot and not trans and axes_r < 1.0 and axes_t < 1.0


@pytest.mark.slow
def test_study_rows_do_not_depend_on_the_workers_and_render_as_a_section(tmp_path):
    one = coverage.run_study(TINY, workers=1)
    two = coverage.run_study(TINY, workers=2)
    pd.testing.assert_frame_equal(one, two)
    assert list(one.columns) == list(coverage.COLUMNS) and len(one) == 4
    assert list(one["seed"]) == [19_000, 19_001, 119_000, 119_001] and (one["refused"] == 0).all()
    summary = coverage.summarise(one)
    assert list(summary["group"]) == ["σ = 0.002", "σ = 0.05"] and (summary["calibrated"] == 2).all()
    # stored like the scaling study, read back, and rendered with its numbers, method, resamples and seeds
    store = tmp_path / "s.sqlite"
    Store(store).close()
    save_coverage(store, one)
    back = load_coverage(store)
    pd.testing.assert_frame_equal(back, one, check_dtype=False)
    md = "\n".join(section.section(back))
    assert "bootstrap=10" in md and "seeds 19000–19001, 119000–119001 " in md
    assert "| synthetic | σ = 0.05 | 2 | 0 |" in md
    assert "KinHEC sequences: not run" in md and section.skipped(back)[0][2] == section.KINHEC_HINT
    assert section.section(None)[-2].startswith("No coverage rows")


def test_fraction_cell_marks_a_value_outside_the_band_only_when_its_interval_misses_it():
    assert section._frac(0.95, 200) == "0.950 [0.910, 0.976]"
    assert section._frac(0.5, 100).endswith("**outside**") and section._frac(1.0, 400).endswith("**outside**")
    assert section._frac(0.5, 4).endswith("(outside, too few datasets to tell)")
    assert section._frac(1.0, 40).endswith("(outside, too few datasets to tell)")
    assert "outside" not in section._frac(0.95, 40)


@pytest.mark.slow
def test_reproduce_step_stores_the_table_once_and_the_parquet_carries_it(tmp_path, capsys):
    cfg = _cfg(tmp_path, "{ resamples = 10, seed = 5 }")
    cfg = replace(cfg, scenarios={**cfg.scenarios, "cov": replace(cfg.scenarios["cov"], trials=1)})
    store = tmp_path / "r.sqlite"
    Store(store).close()
    coverage.reproduce(store, cfg, 1, None, False)
    assert "coverage: 2 datasets" in capsys.readouterr().out
    coverage.reproduce(store, cfg, 1, None, False)  # resume: the same study is stored already
    assert "coverage:" not in capsys.readouterr().out
    parquet = tmp_path / "r.parquet"
    export(store, parquet=parquet)
    pd.testing.assert_frame_equal(report_tables(parquet).coverage, load_coverage(store))


# --- the KinHEC part ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def kinhec_folder(tmp_path_factory) -> Path:
    """Two sequences of KinHEC's `noise` track (smoke tier), as `kinhec generate` writes them (~2 s)."""
    pytest.importorskip("kinhec")
    from kinhec.pipeline import generate_dataset

    root = tmp_path_factory.mktemp("kinhec")
    generate_dataset("smoke", root / "kinhec", workers=1, tracks=["noise"], limit=2, write_card=False,
                     work_dir=tmp_path_factory.mktemp("kinhec_work"))
    return root / "kinhec"


@pytest.mark.slow
def test_kinhec_sequences_are_covered_against_kinhecs_truth(kinhec_folder):
    spec = replace(TINY, sigmas=(0.01,), sigma_ts=(0.01,), datasets=1)
    df = coverage.run_study(spec, workers=1, kinhec_index=kinhec_folder / "sequences.parquet")
    kin = df[df["source"] == coverage.KINHEC]
    assert len(kin) == 2 and set(kin["group"]) == {"noise"} and kin["seed"].isna().all()
    ok = kin[kin["refused"] == 0]
    # the truth is KinHEC's X in our cam2gripper frame: the answers are near it (an inverted frame: 80–100° off)
    assert len(ok) and (ok["error_deg"] < 30).all()
    groups = list(coverage.summarise(df)["group"])
    assert groups[-3:] == [coverage.RANDOM_GROUP, coverage.SYSTEMATIC_GROUP, coverage.ALL_GROUP]
    md = "\n".join(section.section(df))
    assert "| KinHEC | noise | 2 |" in md and "not run" not in md and section.skipped(df) == []


@pytest.mark.slow
def test_the_kinhec_part_reads_the_given_folder_or_the_data_roots(kinhec_folder, tmp_path, monkeypatch):
    index = kinhec_folder / "sequences.parquet"
    assert coverage.kinhec_index(str(kinhec_folder)) == index
    assert coverage.kinhec_index(str(tmp_path)) is None  # no index there
    monkeypatch.setenv("HANDEYE_DATASETS", str(kinhec_folder.parent))  # DATA put as kinhec/ under the root
    assert coverage.kinhec_index(None) == index
    monkeypatch.setenv("HANDEYE_DATASETS", str(tmp_path))
    assert coverage.kinhec_index(None) is None


@pytest.mark.slow
def test_a_calibrated_dataset_without_an_interval_is_counted_as_withheld_not_dropped():
    one = coverage.run_study(replace(TINY, sigmas=(0.002,), sigma_ts=(0.002,)), workers=1)
    assert len(one) == 2 and (one["used"] > 0).all()
    gap = one.copy()
    gap.loc[1, ["used", "rotation", "translation", "rotation_axes", "translation_axes"]] = [0, None, None, None, None]
    s = coverage.summarise(gap).iloc[0]
    assert (s["datasets"], s["refused"], s["withheld"], s["calibrated"]) == (2, 0, 1, 1)
    assert coverage.summarise(one).iloc[0]["withheld"] == 0
    md = "\n".join(section.section(gap))
    assert "| synthetic | σ = 0.002 | 2 | 0 | 1 |" in md and "withheld" in md
