"""The results store: schema, WAL, one row per task, upserts, the run record, export to CSV/Parquet."""

from __future__ import annotations

import re
import sqlite3

import pandas as pd
import pytest
from handeye_bench.bench import cli
from handeye_bench.bench.config import load_config
from handeye_bench.bench.store import ACCURACY_COLUMNS, RUN_COLUMNS, TASK_COLUMNS, Store, load_runs, load_tasks
from handeye_bench.bench.task_record import failure_record
from handeye_bench.bench.tasks import expand
from handeye_bench.formulations.errors import HandEyeError

from tests.conftest import REPO, stored_run, tiny_config

CONFIG = tiny_config({"name": "a", "methods": ["linf-dq", "tsai"]}, run={"seed": 3},
                     scenario={"name": "s", "sigma": [0.0, 0.05], "trials": 4})


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return stored_run(tmp_path_factory.mktemp("store"), CONFIG, workers=2)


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
    from handeye_bench.bench.parquet import read_parquet

    a, b, ref = pd.read_csv(csv), read_parquet(pq).tasks, load_tasks(store)
    assert list(a.task_id) == sorted(ref.task_id) == list(b.task_id)
    pd.testing.assert_frame_equal(b, ref)
    assert str(pd.read_parquet(pq)["iterations"].dtype) == "Int64"  # typed for any Parquet reader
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


def test_an_older_store_gains_the_added_columns_and_reads_them_as_null(tmp_path):
    """A store written before cpu_s / call_s / load_1m existed: read-only it gives NULL there (not SQLite's
    string literal of an unknown quoted name); opened for writing it gains the columns, old rows NULL."""
    (tmp_path / "c.toml").write_text(CONFIG)
    task = expand(load_config(tmp_path / "c.toml"))[0]
    path = tmp_path / "old.sqlite"
    with Store(path) as st:
        st.put([failure_record(task, "error", "old", "w")], "r1")
    with sqlite3.connect(path) as db:
        for c in ("cpu_s", "call_s", "load_1m"):
            db.execute(f'ALTER TABLE tasks DROP COLUMN "{c}"')
    df = load_tasks(path)
    assert list(df.columns) == list(TASK_COLUMNS) and df["cpu_s"].isna().all() and df["load_1m"].isna().all()
    with Store(path) as st:
        st.put([dict(failure_record(task, "error", "new", "w"), cpu_s=0.5, load_1m=1.25)], "r2")
    df = load_tasks(path)
    assert df["cpu_s"].tolist() == [0.5] and df["load_1m"].tolist() == [1.25]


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


def test_store_file_alone_is_complete_after_close(store, tmp_path):
    """The runner closes the store with a checkpoint: the ``.sqlite`` file without its ``-wal`` holds every
    row (the ``-wal`` is empty), so copying the one file loses nothing."""
    import shutil

    wal = store.with_name(store.name + "-wal")
    assert not wal.exists() or wal.stat().st_size == 0
    copy = tmp_path / store.name
    shutil.copyfile(store, copy)
    pd.testing.assert_frame_equal(load_tasks(copy), load_tasks(store))
    assert len(load_runs(copy)) == len(load_runs(store))


def test_export_to_a_missing_folder_is_one_line(store, tmp_path, capsys):
    for opt in ("--csv", "--parquet"):
        assert cli.main(["export", str(store), opt, str(tmp_path / "no_such_dir" / "x.out")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "no_such_dir" in err and "does not exist" in err
    assert cli.main(["export", str(store), "--csv", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_non_database_store_is_one_short_line(tmp_path, capsys):
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not sqlite at all" * 100)
    empty_db = tmp_path / "empty.sqlite"
    sqlite3.connect(empty_db).close()
    for argv in (["export", str(junk), "--csv", str(tmp_path / "x.csv")], ["report", str(junk), "--out",
                 str(tmp_path / "r")], ["export", str(empty_db), "--csv", str(tmp_path / "y.csv")]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "not a results store" in err and len(err) < 200, err
        assert "SELECT" not in err


def test_parquet_is_typed_zstd_and_compact_drops_bulk(store, tmp_path):
    import pyarrow.parquet as pq
    from handeye_bench.bench.parquet import COMPACT_COLUMNS, read_parquet

    full, compact = tmp_path / "full.parquet", tmp_path / "compact.parquet"
    assert cli.main(["export", str(store), "--parquet", str(full)]) == 0
    assert cli.main(["export", str(store), "--parquet", str(compact), "--compact"]) == 0
    meta = pq.ParquetFile(full).metadata
    assert meta.row_group(0).column(0).compression == "ZSTD"
    schema = pq.read_schema(full)
    assert str(schema.field("trial").type) == "int64" and str(schema.field("n_kept").type) == "int64"
    assert str(schema.field("e_R_fro").type) == "double" and "string" in str(schema.field("method").type)
    assert pq.read_schema(compact).names == list(COMPACT_COLUMNS)
    names = pq.read_schema(compact).names  # bulk dropped; the inputs kept (the Protocol section reads them)
    # the compact export keeps what the report reads (objective, X and detail included: C7 and the C6 real-window
    # angles need them) and drops the bulk the report never reads
    assert "times" not in names and "worker" not in names and "inputs" in names and "X" in names
    back = read_parquet(full)
    pd.testing.assert_frame_equal(back.tasks, load_tasks(store))  # the dtypes of the store come back
    assert back.checksum is not None and len(back.runs) == len(load_runs(store))
    assert read_parquet(compact).tasks["X"].notna().all()


def test_writes_reach_the_file_while_another_connection_is_open(store, tmp_path):
    """With a reader holding the store open (a report being rendered, a database browser), closing a writer
    does not fold the log into the file by itself; the writers checkpoint, so the file alone is complete."""
    import shutil

    from handeye_bench.bench.store import load_scaling, save_scaling

    work = tmp_path / "s.sqlite"
    shutil.copyfile(store, work)
    reader = sqlite3.connect(work)
    try:
        reader.execute("SELECT count(*) FROM tasks").fetchone()
        save_scaling(work, pd.DataFrame({"solver": ["clarabel"], "motions": [10], "wall_median_s": [0.001]}))
        (tmp_path / "copy").mkdir()
        shutil.copyfile(work, tmp_path / "copy" / "s.sqlite")
        got = load_scaling(tmp_path / "copy" / "s.sqlite")
        assert got is not None and list(got["motions"]) == [10]
    finally:
        reader.close()


def test_report_of_a_foreign_or_broken_parquet_is_one_line(tmp_path, capsys):
    junk = tmp_path / "junk.parquet"
    junk.write_bytes(b"PAR1 not really" * 50)
    foreign = tmp_path / "foreign.parquet"
    pd.DataFrame({"a": [1, 2]}).to_parquet(foreign)
    for f, why in ((junk, "not a Parquet file"), (foreign, "not a handeye-bench export")):
        assert cli.main(["report", str(f), "--out", str(tmp_path / "r")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and why in err, err
