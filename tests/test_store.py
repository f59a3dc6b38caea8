"""The results store: schema, WAL, one row per task, upserts, the run record, export to CSV/Parquet."""

from __future__ import annotations

import re
import sqlite3

import pandas as pd
import pytest
from handeye_bench.bench import cli
from handeye_bench.bench.config import load_config
from handeye_bench.bench.runner import run
from handeye_bench.bench.store import ACCURACY_COLUMNS, RUN_COLUMNS, TASK_COLUMNS, Store, load_runs, load_tasks
from handeye_bench.bench.tasks import expand, failure_record
from handeye_bench.formulations.errors import HandEyeError

from .conftest import REPO

CONFIG = """
[run]
seed = 3
[[scenario]]
name = "s"
sigma = [0.0, 0.05]
trials = 4
[[study]]
name = "a"
methods = ["linf-dq", "tsai"]
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    d = tmp_path_factory.mktemp("store")
    (d / "c.toml").write_text(CONFIG)
    path = d / "s.sqlite"
    run(load_config(d / "c.toml"), path, workers=2, progress=False, command="test")
    return path


def test_schema_wal_and_rows(store):
    df = load_tasks(store)
    assert list(df.columns) == list(TASK_COLUMNS)
    assert len(df) == 16 and df.task_id.is_unique and df.task_id.is_monotonic_increasing
    assert set(df.status) == {"optimal"} and (df.ok == 1).all()
    zero = df[df.sigma == 0.0]
    assert (zero.e_R_fro < 1e-9).all() and (zero.e_t_rel < 1e-9).all() and (zero.e_R_deg < 1e-6).all()
    noisy = df[df.sigma == 0.05]
    assert (noisy.e_R_fro > 1e-4).all()
    assert df.total_s.notna().all() and df.build_s.notna().all() and df.worker.notna().all()
    assert df.started_at.notna().all() and (df.finished_at >= df.started_at).all()
    with sqlite3.connect(store) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_run_record_has_environment(store):
    runs = load_runs(store)
    assert list(runs.columns[:len(RUN_COLUMNS)]) == list(RUN_COLUMNS)
    r = runs.iloc[-1]
    assert r.n_tasks == 16 and r.n_done == 16 and r.n_failed == 0 and r.finished_at
    env = r.env_info
    for k in ("python", "solvers", "cpu_model", "logical_cores", "blas", "git", "config_hash", "seed",
              "packages"):
        assert k in env
    assert env["solvers"]["clarabel"] and env["seed"] == 3 and env["config_hash"] == r.config_hash
    assert env["thread_env"]["OPENBLAS_NUM_THREADS"] == "1"


def test_export_csv_parquet(store, tmp_path, capsys):
    csv, pq = tmp_path / "t.csv", tmp_path / "t.parquet"
    assert cli.main(["export", str(store), "--csv", str(csv), "--parquet", str(pq)]) == 0
    a, b, ref = pd.read_csv(csv), pd.read_parquet(pq), load_tasks(store)
    assert list(a.task_id) == sorted(ref.task_id) == list(b.task_id)
    pd.testing.assert_frame_equal(b, ref)
    assert cli.main(["export", str(store)]) == 2
    assert cli.main(["export", str(tmp_path / "none.sqlite"), "--csv", str(csv)]) == 2
    assert "results store not found" in capsys.readouterr().err


def test_upsert_keeps_one_row_and_counts_attempts(tmp_path):
    (tmp_path / "c.toml").write_text(CONFIG)
    task = expand(load_config(tmp_path / "c.toml"))[0]
    with Store(tmp_path / "s.sqlite") as st:
        st.put([failure_record(task, "error", "first", "w")], "r1")
        st.put([failure_record(task, "time_limit", "second", "w")], "r2")
        assert st.stored() == {task.task_id: 0}
    df = load_tasks(tmp_path / "s.sqlite")
    assert len(df) == 1 and df.attempt[0] == 2 and df.status[0] == "time_limit" and df.run_id[0] == "r2"


def test_not_a_store(tmp_path):
    p = tmp_path / "junk.sqlite"
    p.write_bytes(b"not sqlite at all" * 100)
    with pytest.raises(HandEyeError, match="not a results store"):
        Store(p)
    with pytest.raises(HandEyeError, match="not a results store"):
        load_tasks(p)


def test_schema_document_lists_every_column():
    text = (REPO / "docs" / "store-schema.md").read_text()
    documented = set(re.findall(r"^\| `([A-Za-z0-9_]+)` \|", text, flags=re.M))
    assert set(TASK_COLUMNS) <= documented and set(RUN_COLUMNS) <= documented
    assert set(ACCURACY_COLUMNS) <= set(TASK_COLUMNS)
