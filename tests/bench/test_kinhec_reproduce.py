"""``reproduce``'s KinHEC step (bench/kinhec_solvers.py): with the kinhec package it runs KinHEC's benchmark
(its baselines and our methods) into the output folder and the report shows the leaderboard; without it,
or with ``--no-kinhec``, the report's Skipped section says so with what would add it."""

from __future__ import annotations

import importlib.util

import pandas as pd
import pytest
from handeye_bench.bench import kinhec_solvers as ks
from handeye_bench.bench.cli import main
from handeye_bench.bench.config import load_config
from handeye_bench.bench.report.render import render
from handeye_bench.bench.runner import run as run_matrix

INSTALLED = importlib.util.find_spec("kinhec") is not None


TINY = """
[run]
name = "quick"
seed = 1
warmup = false

[[scenario]]
name = "s"
kind = "synthetic"
sigma = [0.01]
sigma_t_factor = 0.1
n_motions = 10
trials = 1

[[study]]
name = "fig2"
kind = "fig2"
methods = ["park"]
"""


def _runs(command: str) -> pd.DataFrame:
    return pd.DataFrame({"command": [command]})


@pytest.fixture
def absent(monkeypatch):
    """The kinhec package hidden from the look-up the step makes (as in a plain install, which CI's venv is)."""
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "kinhec" else find_spec(name, *a))


def test_a_reproduce_report_without_the_package_names_the_section_and_the_extra_in_skipped(absent) -> None:
    (what, why, hint), = ks.skipped_rows(None, _runs("handeye-bench reproduce --quick --out r"))
    assert what.startswith("KinHEC leaderboard")
    assert why == "the kinhec package is not installed" and hint == "pip install 'handeye-bench[kinhec]'"


@pytest.mark.skipif(not INSTALLED, reason="the kinhec package is not installed")
def test_with_the_package_the_row_says_which_results_are_missing() -> None:
    (_, why, hint), = ks.skipped_rows(None, _runs("handeye-bench reproduce --quick --out r"))
    assert "kinhec-results/" in why and "--kinhec DIR" in hint
    (_, why, hint), = ks.skipped_rows(None, _runs("handeye-bench reproduce --no-kinhec --out r"))
    assert "--no-kinhec" in why and "without --no-kinhec" in hint


@pytest.mark.parametrize("command", ["handeye-bench run quick.toml --store s.sqlite",
                                     "handeye-bench reproduce --test-set small --out r", ""])
def test_no_skipped_row_where_no_leaderboard_was_expected_or_one_is_there(command, tmp_path) -> None:
    assert ks.skipped_rows(None, _runs(command)) == []
    assert ks.skipped_rows(tmp_path, _runs("handeye-bench reproduce --out r")) == []
    assert ks.skipped_rows(None, pd.DataFrame()) == []


def test_without_the_package_reproduce_skips_kinhec_with_a_note(absent, tmp_path, capsys) -> None:
    assert ks.reproduce_kinhec(tmp_path) is None
    assert "pip install 'handeye-bench[kinhec]'" in capsys.readouterr().err
    assert not (tmp_path / ks.RESULTS).exists()


def test_without_the_package_no_tier_is_generated_and_a_given_folder_is_passed_through(absent, tmp_path) -> None:
    with ks.kinhec_tier(None) as folder:
        assert folder is None
    with ks.kinhec_tier(tmp_path) as folder:
        assert folder == tmp_path


def test_a_folder_that_is_not_kinhecs_is_refused_before_any_work(tmp_path, capsys) -> None:
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "out"), "--kinhec", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "not a KinHEC folder (no sequences.parquet" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The first sequence of KinHEC's `noise` and `outliers` tracks (smoke tier), as `kinhec generate`
    writes them, with its tier noted as the step's own generation notes it."""
    pytest.importorskip("kinhec")
    from kinhec.pipeline import generate_dataset

    root = tmp_path_factory.mktemp("kh") / "smoke"
    generate_dataset("smoke", root, workers=1, tracks=["noise", "outliers"], limit=1, write_card=False,
                     progress=False, work_dir=tmp_path_factory.mktemp("kh_work"))
    (root / "TIER").write_text("smoke\n")
    return root


@pytest.mark.slow
@pytest.mark.timeout(900)  # KinHEC's 11 baselines and our 23 methods on 2 sequences, and a small matrix
def test_reproduce_runs_kinhecs_benchmark_and_renders_our_rows_beside_its_baselines(tiny, tmp_path) -> None:
    from kinhec.benchmark import SOLVERS

    out = tmp_path / "report"
    results = ks.reproduce_kinhec(out, tiny, progress=False)
    assert results == out / ks.RESULTS
    df = pd.read_parquet(results / "results.parquet")
    theirs = sorted(s for s in SOLVERS if not s.startswith(ks.PREFIX))
    assert len(theirs) == 11 and sorted(s for s in set(df["solver"]) if not s.startswith(ks.PREFIX)) == theirs
    assert {f"{ks.PREFIX}{m}" for m in ks.methods()} == {s for s in set(df["solver"]) if s.startswith(ks.PREFIX)}
    # the same method on both sides gives the same row (KinHEC's errors of X, per sequence)
    for ours, kh in (("park", "park_martin"), ("daniilidis", "daniilidis")):
        a = df[df["solver"] == f"hb-{ours}"].set_index("sequence_id").sort_index()
        b = df[df["solver"] == kh].set_index("sequence_id").sort_index()
        assert len(a) == len(b) == 2 and a["ok"].all() and b["ok"].all()
        for col in ("X_rot_err_deg", "X_trans_err_mm"):
            assert (a[col] - b[col]).abs().max() <= 1e-6 * (1 + b[col].abs().max()), (ours, col)
    md = "\n".join(ks.leaderboard_section(results))
    assert "`smoke` tier" in md and "### Track `noise`" in md and "### Track `outliers`" in md
    for name in ("hb-park", "hb-linf-dq", "hb-daniilidis", "park_martin", "daniilidis", "shah"):
        assert f"| {name} |" in md
    # resume: the same step again does not run KinHEC again
    stamp = (results / "results.parquet").stat().st_mtime_ns
    assert ks.reproduce_kinhec(out, tiny, progress=False) == results
    assert (results / "results.parquet").stat().st_mtime_ns == stamp

    # the report of a reproduce run: the section with the leaderboard, and no Skipped row for it
    cfg = tmp_path / "quick.toml"
    cfg.write_text(TINY)
    store = out / "quick.sqlite"
    run_matrix(load_config(cfg), store, workers=1, progress=False, command="handeye-bench reproduce --out report")
    report = render(store, tmp_path / "r", kinhec=results).read_text()
    section = report.split("## KinHEC")[1].split("\n## ")[0]
    assert "| hb-park |" in section and "| park_martin |" in section
    assert "KinHEC leaderboard" not in report.split("## 7. Skipped")[1]
    assert "KinHEC leaderboard" in render(store, tmp_path / "r2").read_text().split("## 7. Skipped")[1]
