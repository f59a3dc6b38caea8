"""Rendering a real store: deterministic, driven by the store's numbers, real PNG figures."""

import sqlite3
import subprocess
import sys

import pytest
from handeye_bench.bench.config import load_config
from handeye_bench.bench.report.render import render
from handeye_bench.bench.runner import run as run_matrix

from tests.conftest import REPO, tiny_config, write_config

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


@pytest.mark.slow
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


@pytest.mark.slow
def test_figures_are_png(store, tmp_path):
    render(store, tmp_path)
    for f in tmp_path.glob("*.png"):
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 5000


@pytest.mark.slow
def test_report_cli_errors_and_success(store, tmp_path):
    r = subprocess.run([*CLI, "report", str(tmp_path / "none.sqlite"), "--out",
                        str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 2 and "results store not found" in r.stderr
    r = subprocess.run([*CLI, "report", str(store), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0 and (tmp_path / "o" / "report.md").exists()


def _unavailable_solver() -> str | None:
    from handeye_bench import solvers

    return next((b.name for b in solvers.BACKENDS if not solvers.is_available(b.name)), None)


@pytest.fixture(scope="module")
def full_store(tmp_path_factory):
    """A store with a scaling table, ZS from its default start and from the same start by name, and (when
    some registered backend is not installed here) a skipped solver."""
    from handeye_bench.bench.scaling import scaling_study
    from handeye_bench.bench.store import save_scaling

    d = tmp_path_factory.mktemp("full")
    missing = _unavailable_solver()
    solvers_ = ["clarabel", missing] if missing else ["clarabel"]
    write_config(d, tiny_config(
        {"name": "start-default", "methods": ["linf-dq", "zs"]}, run={"seed": 5, "warmup": False},
        scenario={"name": "starts", "sigma": [0.0, 0.05], "trials": 2},
        studies=[{"name": "start-identity", "methods": ["zs"], "options": {"start": "identity"}},
                 {"name": "table1", "methods": ["linf-dq"], "solvers": solvers_, "skip_unavailable": True}]))
    path = d / "full.sqlite"
    run_matrix(load_config(d / "c.toml"), path, workers=1, progress=False)
    save_scaling(path, scaling_study(motions=(10, 20), solvers=("clarabel",), repeats=1, memory=False))
    return path, missing


@pytest.mark.slow
def test_store_file_alone_and_parquet_export_render_the_same_report(full_store, tmp_path):
    """No lost results: the ``.sqlite`` copied without ``-wal``/``-shm`` renders the same text (scaling
    section included), and so does the compact Parquet export alone (up to the file name it names)."""
    import shutil

    from handeye_bench.bench import cli

    store, _ = full_store
    ref = render(store, tmp_path / "ref").read_text()
    assert "## 6. Scaling" in ref and "No scaling rows" not in ref
    (tmp_path / "copy").mkdir()
    shutil.copyfile(store, tmp_path / "copy" / store.name)
    assert render(tmp_path / "copy" / store.name, tmp_path / "r1").read_text() == ref
    pq = tmp_path / f"{store.stem}.parquet"
    assert cli.main(["export", str(store), "--parquet", str(pq), "--compact"]) == 0
    assert cli.main(["report", str(pq), "--out", str(tmp_path / "r2")]) == 0
    again = (tmp_path / "r2" / "report.md").read_text()
    assert again == ref  # byte-identical: the report names the results' stem
    for f in ("scaling.png", "fig2_accuracy.png"):
        if (tmp_path / "ref" / f).exists():
            assert (tmp_path / "r2" / f).read_bytes() == (tmp_path / "ref" / f).read_bytes()


@pytest.mark.slow
def test_start_values_table_lists_each_start_once(full_store, tmp_path):
    text = render(full_store[0], tmp_path).read_text()
    section = text[text.index("## 5. Starting values"):text.index("## 6.")]
    zs_rows = [ln for ln in section.splitlines() if ln.startswith("| zs |")]
    assert len(zs_rows) == 1 and "identity (default)" in zs_rows[0], section


@pytest.mark.slow
def test_skipped_section_lists_what_the_run_skipped_with_a_hint(full_store, tmp_path):
    store, missing = full_store
    text = render(store, tmp_path).read_text()
    section = text[text.index("## 7. Skipped"):text.index("## 8.")]
    if missing is None:  # every registered backend is installed here: the section says so
        assert "Nothing" in section
        return
    row = next(ln for ln in section.splitlines() if f"`{missing}`" in ln)
    assert "not installed" in row and "table1" in row and "install" in row.split("|")[3]
    if missing == "sedumi":
        assert "handeye-bench[sedumi]" in row


@pytest.mark.slow
def test_report_out_existing_file_is_one_line(store, tmp_path, capsys):
    from handeye_bench.bench import cli

    f = tmp_path / "afile"
    f.write_text("x")
    assert cli.main(["report", str(store), "--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a file, not a folder" in err and str(f) in err


WRAPPED = CONFIG.split("[[study]]")[0] + """
[[study]]
name = "backends"
methods = ["linf-dq", "l2-dq"]
solvers = ["clarabel"]

[[study]]
name = "backends-wrapped"
methods = ["linf-dq", "l2-dq"]
solvers = ["cvxpy-clarabel", "cvxpy-osqp"]
skip_unavailable = true
"""


@pytest.mark.slow
def test_wrapped_backends_reach_the_backend_comparison(tmp_path):
    """The ``backends-wrapped`` study (SeDuMi, CVXPY routes) gets its own table in section 3, with
    success, sgm normalised to the best of both studies, residuals and gap."""
    from handeye_bench.bench.report import summary
    from handeye_bench.bench.store import load_tasks

    cfg_path = tmp_path / "w.toml"
    cfg_path.write_text(WRAPPED)
    store = tmp_path / "w.sqlite"
    run_matrix(load_config(cfg_path), store, workers=1, progress=False)
    bt = summary.backend_table(load_tasks(store))
    assert set(bt["study"]) == {"backends", "backends-wrapped"}
    wrapped = bt[bt["study"] == "backends-wrapped"]
    assert {(r.method, r.solver) for r in wrapped.itertuples()} == {
        ("linf-dq", "cvxpy-clarabel"), ("l2-dq", "cvxpy-clarabel"), ("l2-dq", "cvxpy-osqp")}
    assert (bt.groupby(["method", "profile"])["sgm_ratio"].min() == 1.0).all()
    assert wrapped["median_dual_residual"].notna().all() and wrapped["median_gap"].notna().all()
    text = (render(store, tmp_path / "out")).read_text()
    section = text.split("## 3. Backend comparison")[1].split("## 4.")[0]
    wrapped_part = section.split("**Wrapped backends**")[1]
    assert "| l2-dq | default | cvxpy-osqp | 6 |" in wrapped_part and "median dual residual" in wrapped_part


ROUND_TRIP = """
[run]
name = "roundtrip"
seed = 3
warmup = false

[[scenario]]
name = "fig2"
sigma = [0.0, 0.05]
trials = 5

[[scenario]]
name = "moveit-windows"
kind = "dataset"
path = "@datasets/moveit/pose_samples.json"
format = "moveit-json"
setup = "eye-to-hand"
n_poses = 46
fit_motions = 30
windows = true

[[scenario]]
name = "outliers-10deg"
sigma = [0.02]
n_motions = 12
outliers = 2
outlier_deg = 10.0
outlier_m = 0.05
trials = 4

[[study]]
name = "fig2"
scenarios = ["fig2"]
methods = ["linf-kron", "linf-dq", "hd", "zs"]

[[study]]
name = "start-default"
scenarios = ["moveit-windows"]
methods = ["linf-dq", "hd", "zs"]

[[study]]
name = "start-identity"
scenarios = ["moveit-windows"]
methods = ["hd", "zs"]
options = { start = "identity" }

[[study]]
name = "real-windows"
scenarios = ["moveit-windows"]
methods = ["linf-dq", "hd"]

[[study]]
name = "outliers-none"
scenarios = ["outliers-10deg"]
methods = ["linf-dq"]

[[study]]
name = "outliers-batch"
scenarios = ["outliers-10deg"]
methods = ["linf-dq"]
options = { select = "batch" }
sweep = { threshold = [0.02, 0.08] }
"""


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_parquet_export_re_renders_the_report_byte_identically(tmp_path):
    """store → Parquet → report equals store → report, on a small real run with real-data windows (whose
    C6 angles need X and the objective) and known outliers (whose precision and recall need the detail);
    an export without those columns is refused in one line, never a traceback."""
    import pyarrow.parquet as pq_
    from handeye_bench.bench import cli

    (tmp_path / "c.toml").write_text(ROUND_TRIP)
    store = tmp_path / "rt.sqlite"
    run_matrix(load_config(tmp_path / "c.toml"), store, workers=1, progress=False)
    ref = render(store, tmp_path / "ref").read_text()
    assert "nan" not in ref.split("## Claims ledger")[1].split("## 1.")[0]
    for compact in ([], ["--compact"]):
        pq = tmp_path / "x" / "rt.parquet"
        pq.parent.mkdir(exist_ok=True)
        assert cli.main(["export", str(store), "--parquet", str(pq), *compact]) == 0
        out = tmp_path / f"r{len(compact)}"
        assert cli.main(["report", str(pq), "--out", str(out)]) == 0
        assert (out / "report.md").read_text() == ref, compact
    # an export lacking X (as the compact exports of older versions did): one line, exit 2
    t = pq_.read_table(pq)
    pq_.write_table(t.drop_columns(["X"]), tmp_path / "old.parquet")
    r = subprocess.run([*CLI, "report", str(tmp_path / "old.parquet"), "--out", str(tmp_path / "r9")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "lacks the columns X" in r.stderr


def test_which_method_to_use_follows_its_written_rule():
    """The pick is the fastest method within 5 % of the most accurate non-dominated one; a method both less
    accurate and slower than another is not recommended."""
    import numpy as np
    import pandas as pd
    from handeye_bench.bench.report import choice

    def windows(errs):
        return pd.DataFrame([{"dataset": "d", "window": w, "method": m, "pred_rot_deg_mean": e,
                              "pred_trans_mm_mean": 10 * e} for m, e in errs.items() for w in range(4)])

    times = pd.DataFrame({"total_s": [0.002, 0.010, 0.030]}, index=["linf-dq", "linf-kron", "hd"])
    trials = pd.DataFrame({"method": ["hd"], "sigma": [0.05], "e_R_fro": [0.1], "e_t_rel": [0.2]})
    df = choice.choice_table(windows({"linf-dq": 1.03, "linf-kron": 1.0, "hd": 2.0}), trials, times, None)
    assert df.set_index("method")["front"].to_dict() == {"linf-kron": True, "linf-dq": True, "hd": False}
    assert choice.pick(df) == "linf-dq"  # within 5 % of the most accurate, and faster
    df = choice.choice_table(windows({"linf-dq": 1.5, "linf-kron": 1.0, "hd": 2.0}), trials, times, None)
    assert choice.pick(df) == "linf-kron"
    assert np.isnan(df.set_index("method").loc["linf-dq", "synth_e_R"])
    assert choice.section(pd.DataFrame(), trials, times, None)[2].startswith("Needs the real-data windows")
    # stored CPU times decide instead of wall times: by CPU linf-kron is the faster of the two within 5 %
    cpu = times.assign(cpu_s=[0.012, 0.003, 0.020])
    df = choice.choice_table(windows({"linf-dq": 1.03, "linf-kron": 1.0, "hd": 2.0}), trials, cpu, None)
    assert choice.pick(df) == "linf-kron" and df.set_index("method").loc["linf-kron", "time_ms"] == 3.0
