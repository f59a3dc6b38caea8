"""The task table as one typed, zstd-compressed Parquet file that the report can be rendered from alone.

:func:`write_parquet` writes one row per task (sorted by task id). Integer columns are stored as integers
(nullable where a task has no value), reals as doubles, text as strings. The file's key-value metadata also
carries what the report needs beyond the task table: the ``runs`` table and the ``scaling`` table (each an
embedded Parquet table, so every dtype round-trips) and the results checksum of the full store.

The full table is what ``reproduce`` ships (every column of the store). ``compact=True`` keeps only
:data:`COMPACT_COLUMNS`: the columns that identify a task and every column the report reads (objective, X
and the per-task detail included: C6's real-window angles and C7's precision and recall are computed from
them), and of the JSON columns only the fields the report reads: :data:`INPUT_KEYS` of the task's inputs
(the Protocol section and the real-data windows) and :data:`CHECK_KEYS` of the independent check. It drops
the raw per-repeat timing arrays (``times``), timestamps and worker names. It keeps ``data_seed`` as an
exact integer (a trial is regenerated from it); ``method_seed`` is derivable from the task id
(``task_model.seed_of("method", task_id)``) and dropped.

:func:`read_parquet` gives back the tables in the dtypes :func:`bench.store.load_tasks` gives (dropped
columns come back as missing values), so ``handeye-bench report FILE.parquet`` renders the same text as the
store it came from (up to the file name in the first line).
"""

from __future__ import annotations

import base64
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from handeye_bench.bench.store import (
    SEED_COLUMNS,
    TASK_COLUMNS,
    load_coverage,
    load_runs,
    load_scaling,
    load_tasks,
    results_checksum,
)
from handeye_bench.formulations.errors import HandEyeError

#: Identity columns plus every column the report reads (bench/report/summary.py, render.py, claims.py).
COMPACT_COLUMNS = (
    "task_id", "study", "scenario", "kind", "method", "family", "solver", "profile", "sigma", "sigma_t",
    "n_motions", "trial", "dataset", "setup", "n_fit", "n_pred", "select", "start", "strategy", "status", "ok",
    "message", "e_R_fro", "e_R_deg", "e_t_rel", "pred_rot_deg_mean", "pred_rot_deg_max", "pred_trans_mm_mean",
    "pred_trans_mm_max", "residual_max", "n_kept", "check_ok", "check", "build_s", "solve_s", "total_s",
    "call_s", "cpu_s", "load_1m", "time_limit", "data_seed", "options", "inputs", "cert_lower_bound", "cert_gap",
    "cert_global",
    "objective", "X", "detail", "formulation",
)
#: Columns without which the report cannot be rendered faithfully (an export written before they were
#: kept is refused with a one-line error instead of rendering NaN or failing).
REQUIRED_COLUMNS = ("objective", "X", "detail")
INTEGER_COLUMNS = tuple(c for c, (t, _) in TASK_COLUMNS.items() if t.startswith("INTEGER"))
META_KEY = b"handeye_bench"
ZSTD_LEVEL = 19  # written once per run; reading is as fast as at any level


@dataclass(frozen=True, eq=False)
class ReportTables:
    """What a report is rendered from: tasks, runs, the scaling study (or None) and the results checksum
    (None: compute it from ``tasks``)."""

    tasks: pd.DataFrame
    runs: pd.DataFrame
    scaling: pd.DataFrame | None
    checksum: str | None = None
    coverage: pd.DataFrame | None = None  # the coverage study (bench.coverage), or None


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise HandEyeError("Parquet needs pyarrow (pip install 'handeye-bench[parquet]')") from None
    return pa, pq


def _embed(df: pd.DataFrame | None) -> str | None:
    if df is None:
        return None
    pa, pq = _pyarrow()
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), buf, compression="zstd")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _unembed(text: str | None) -> pd.DataFrame | None:
    if text is None:
        return None
    _, pq = _pyarrow()
    return pq.read_table(io.BytesIO(base64.b64decode(text))).to_pandas()


def write_parquet(store: str | os.PathLike, path: str | os.PathLike, compact: bool = False) -> int:
    """Write the task table of ``store`` (one row per task, sorted by task id) to ``path``; returns rows."""
    pa, pq = _pyarrow()
    tasks = load_tasks(store)
    meta = {"format": 1, "compact": compact, "columns": list(TASK_COLUMNS),
            "results_checksum": results_checksum(tasks),
            "runs": _embed(load_runs(store).drop(columns=["env_info"])), "scaling": _embed(load_scaling(store)),
            "coverage": _embed(load_coverage(store))}
    df = tasks[list(COMPACT_COLUMNS)] if compact else tasks
    if compact:  # of the check's and the inputs' JSON, only the fields the report reads
        df = df.assign(check=[_slim(c, CHECK_KEYS) for c in df["check"]],
                       inputs=[_slim(i, INPUT_KEYS) for i in df["inputs"]])
    df = df.astype({c: "Int64" for c in INTEGER_COLUMNS if c in df and df[c].dtype.kind == "f"})
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), META_KEY: json.dumps(meta)})
    pq.write_table(table, path, compression="zstd", compression_level=ZSTD_LEVEL)
    return len(df)


#: The fields of the independent check's JSON that the compact export keeps (the report's residual columns).
CHECK_KEYS = ("success", "primal_res", "dual_res", "gap")


#: The fields of a task's inputs that the compact export keeps (the Protocol section and the window tables
#: read them; the rest is in the task's other columns, and its id is the hash of the full inputs).
INPUT_KEYS = ("data", "seed", "repeats", "options")


def _slim(raw, keys: tuple[str, ...]):
    if not isinstance(raw, str):
        return raw
    full = json.loads(raw)
    return json.dumps({k: full[k] for k in keys if k in full}, sort_keys=True)


def read_parquet(path: str | os.PathLike) -> ReportTables:
    """The tables of a Parquet file written by :func:`write_parquet`, in :func:`load_tasks`'s dtypes."""
    pa, pq = _pyarrow()
    p = Path(path)
    if not p.is_file():
        raise HandEyeError(f"{p}: Parquet export not found")
    try:
        table = pq.read_table(p)
    except (pa.ArrowException, OSError) as exc:
        raise HandEyeError(f"{p}: not a Parquet file ({str(exc).splitlines()[0][:120]})") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise HandEyeError(f"{p}: not a handeye-bench export (no {META_KEY.decode()} metadata)")
    meta = json.loads(raw)
    lacking = [c for c in REQUIRED_COLUMNS if c not in table.column_names]
    if lacking:
        raise HandEyeError(f"{p}: this export lacks the columns {', '.join(lacking)} that the report needs "
                           "(a compact export of an older version): export the store again with "
                           "`handeye-bench export STORE --parquet FILE`")
    df = table.to_pandas()
    for c in INTEGER_COLUMNS:  # SQLite gives integers with a NULL as floats: do the same (seeds stay Int64)
        if c in df and str(df[c].dtype) == "Int64" and c not in SEED_COLUMNS:
            df[c] = df[c].astype("float64") if df[c].isna().any() else df[c].astype("int64")
    for c in TASK_COLUMNS:
        if c not in df:
            df[c] = None
    tasks = df[list(TASK_COLUMNS)]
    runs = _unembed(meta.get("runs"))
    if runs is None:
        raise HandEyeError(f"{p}: the export lacks its runs table (not written by handeye-bench export)")
    runs["env_info"] = [json.loads(e) if isinstance(e, str) else None for e in runs["env"]]
    return ReportTables(tasks, runs, _unembed(meta.get("scaling")), meta.get("results_checksum"),
                        _unembed(meta.get("coverage")))


def report_tables(source: str | os.PathLike) -> ReportTables:
    """The report's tables from a results store (``.sqlite``) or from a Parquet export (``.parquet``)."""
    if Path(source).suffix.lower() == ".parquet":
        return read_parquet(source)
    return ReportTables(load_tasks(source), load_runs(source), load_scaling(source),
                        coverage=load_coverage(source))


def export(path: str | os.PathLike, csv: str | os.PathLike | None = None,
           parquet: str | os.PathLike | None = None, compact: bool = False) -> int:
    """Write the task table (one row per task, sorted by task id) to CSV and/or Parquet (typed, zstd; see
    :mod:`bench.parquet`, ``compact`` keeps only the report's columns); returns rows. The output folders
    must exist."""
    for f in (csv, parquet):
        if f is not None:
            parent = Path(f).parent
            if not parent.is_dir():
                raise HandEyeError(f"{f}: folder {parent} does not exist")
            if Path(f).is_dir():
                raise HandEyeError(f"{f}: is a directory, not a file name")
    n = 0
    if parquet is not None:
        n = write_parquet(path, parquet, compact=compact)
    if csv is not None:
        df = load_tasks(path)
        df.to_csv(csv, index=False)
        n = len(df)
    return n
