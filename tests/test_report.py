"""Rendering a real store: deterministic, driven by the store's numbers, real PNG figures."""

import sqlite3
import subprocess
import sys

import pytest
from handeye_bench.bench.config import load_config
from handeye_bench.bench.report import render
from handeye_bench.bench.runner import run as run_matrix

from .conftest import REPO

CONFIG = """
[run]
name = "tiny"
seed = 7
time_limit = 10.0
repeats = 1
warmup = false

[[scenario]]
name = "fig2"
kind = "synthetic"
sigma = [0.0, 0.05]
sigma_t_factor = 0.1
n_motions = 10
trials = 3

[[study]]
name = "fig2"
methods = ["linf-kron", "linf-dq", "hd", "zs"]

[[study]]
name = "table1"
methods = ["linf-kron", "linf-dq", "hd", "zs"]

[[study]]
name = "backends"
methods = ["linf-dq"]
solvers = ["clarabel", "ecos"]
profiles = ["default", "high"]

[[study]]
name = "start-identity"
methods = ["hd"]
options = { start = "identity" }
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    cfg_path = d / "tiny.toml"
    cfg_path.write_text(CONFIG)
    path = d / "tiny.sqlite"
    run_matrix(load_config(cfg_path), path, workers=1, progress=False)
    return path


CLI = (sys.executable, "-m", "handeye_bench.bench.cli")
E_R, E_T = "**e_R (rotation, Frobenius)", "**e_t (translation, relative)"


def table(md: str, title: str) -> dict[str, list[str]]:
    """The Markdown table under the first line starting with ``title``: column header → cells, top to bottom."""
    lines = md.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith(title)) + 1
    while not lines[start].startswith("|"):
        start += 1
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    header, body = rows[0], rows[2:]  # rows[1] is the |---| separator
    return {h: [r[k] for r in body] for k, h in enumerate(header)}


def test_render_is_deterministic_and_store_driven(store, tmp_path):
    a = render(store, tmp_path / "a").read_text()
    b = render(store, tmp_path / "b").read_text()
    assert a == b
    for f in ("fig2_accuracy.png", "performance_profile.png", "accuracy_vs_time.png"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
    assert "## Claims ledger" in a and "| C1 |" in a and "| C7 |" in a
    with sqlite3.connect(store) as db:
        db.execute("UPDATE tasks SET e_R_fro = e_R_fro * 3 WHERE method = 'linf-dq' AND study = 'fig2'")
    try:
        c = render(store, tmp_path / "c").read_text()
        # the report's numbers come from the store: OUR2's e_R column of Fig. 2 triples, nothing beside it moves
        e_R_a, e_R_c = table(a, E_R), table(c, E_R)
        assert list(e_R_a) == list(e_R_c) and "OUR2 (linf-dq)" in e_R_a and len(e_R_a["σ"]) == 2
        for col, values in e_R_a.items():
            if col == "OUR2 (linf-dq)":  # printed to 3 significant digits
                assert [float(v) for v in e_R_c[col]] == pytest.approx([3 * float(v) for v in values], rel=5e-3)
            else:
                assert e_R_c[col] == values
        assert table(c, E_T) == table(a, E_T)
    finally:
        with sqlite3.connect(store) as db:
            db.execute("UPDATE tasks SET e_R_fro = e_R_fro / 3 WHERE method = 'linf-dq' AND study = 'fig2'")


def test_figures_are_png(store, tmp_path):
    render(store, tmp_path)
    for f in tmp_path.glob("*.png"):
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 5000


def test_report_cli_errors_and_success(store, tmp_path):
    r = subprocess.run([*CLI, "report", str(tmp_path / "none.sqlite"), "--out",
                        str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 2 and "results store not found" in r.stderr
    r = subprocess.run([*CLI, "report", str(store), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0 and (tmp_path / "o" / "report.md").exists()
