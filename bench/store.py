"""The results store: one SQLite file (WAL journal), one row per task and one row per run.

Only the runner's parent process writes; every finished task is committed in a transaction as soon as
its result arrives, so a killed run loses at most the tasks that were still running. Rows are keyed by
the task id (``INSERT ... ON CONFLICT DO UPDATE``), so no task is ever stored twice; a retried task
(``--rerun-failed``) replaces its row and counts ``attempt``. The schema is documented in
``docs/store-schema.md`` and defined here by :data:`TASK_COLUMNS` and :data:`RUN_COLUMNS`.

Closing a :class:`Store` checkpoints the write-ahead log into the main file, so the ``.sqlite`` file alone
(copied without ``-wal``/``-shm``) holds every row. Every connection here is closed when its block ends
(``contextlib.closing``; a ``with sqlite3.connect(...)`` block alone only commits).

Readers: :func:`load_tasks` and :func:`load_runs` return pandas DataFrames (:func:`bench.parquet.export`
writes one row per task, sorted by task id, to CSV or Parquet, and :func:`load_export` reads such a file
back); :func:`results_checksum` is the sha256 of their accuracy columns. The scaling study's rows live in
the same file (table ``scaling``: :func:`save_scaling`, :func:`load_scaling`).

Seeds (:data:`SEED_COLUMNS`) are integers below 2**63 (SQLite INTEGER) and stay exact integers everywhere:
pandas would turn an INTEGER column with NULLs (``data_seed`` of dataset tasks) into float64 and round
seeds above 2**53, so they are read as text and typed as nullable ``Int64``.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
from collections.abc import Iterator
from contextlib import closing, contextmanager
from pathlib import Path

import pandas as pd
from handeye_bench.formulations.errors import HandEyeError

SCHEMA_VERSION = 1

#: name → (SQLite type, meaning). Order = column order of the table and of exports.
TASK_COLUMNS: dict[str, tuple[str, str]] = {
    "task_id": ("TEXT PRIMARY KEY", "sha256[:20] of the canonical JSON of `inputs`"),
    "run_id": ("TEXT", "run (runs.run_id) that stored this row"),
    "study": ("TEXT", "study name of the config"),
    "scenario": ("TEXT", "scenario name of the config"),
    "kind": ("TEXT", "'synthetic' or 'dataset'"),
    "method": ("TEXT", "method name (handeye_bench.methods.METHODS)"),
    "family": ("TEXT", "linf | l2 | nlp | nonlinear | closed-form | opencv"),
    "solver": ("TEXT", "backend (conic methods), else the method's own solver (ipopt, closed-form, opencv)"),
    "profile": ("TEXT", "settings profile: default | high | low"),
    "sigma": ("REAL", "rotation noise σ (rad); NULL for datasets"),
    "sigma_t": ("REAL", "translation noise σ_t (m); NULL for datasets"),
    "n_motions": ("INTEGER", "motions per trial (synthetic) or motions in the recording (dataset)"),
    "trial": ("INTEGER", "trial index 0..trials-1"),
    "dataset": ("TEXT", "pose file name (dataset scenarios)"),
    "dataset_sha256": ("TEXT", "sha256 of the pose file"),
    "setup": ("TEXT", "eye-in-hand | eye-to-hand (datasets)"),
    "n_fit": ("INTEGER", "motions fitted (datasets: motions 1..n_fit)"),
    "n_pred": ("INTEGER", "motions predicted (datasets)"),
    "options": ("TEXT", "JSON of the method options (start, select, threshold, strategy, ...)"),
    "select": ("TEXT", "options.select (Algorithm 1: batch | support) or NULL"),
    "start": ("TEXT", "start the local method ran from (its default when options.start is unset) or NULL"),
    "strategy": ("TEXT", "solve strategy that ran (conic methods; a selection's inner one): monolithic | "
                         "active-set, or NULL"),
    "formulation": ("TEXT", "JSON of the formulation build options"),
    "repeats": ("INTEGER", "timed estimates in this task"),
    "time_limit": ("REAL", "seconds per estimate (solver limit; kill after time_limit*repeats + grace)"),
    "data_seed": ("INTEGER", "seed of the synthetic data (config seed, n_motions, trial)"),
    "method_seed": ("INTEGER", "seed passed to the method (random starts), from the task id"),
    "status": ("TEXT", "optimal | inaccurate | infeasible | max_iter | time_limit | error"),
    "ok": ("INTEGER", "1 when status is optimal/inaccurate and X is finite"),
    "message": ("TEXT", "reason of a failure (exception, signal, time limit), else NULL"),
    "e_R_fro": ("REAL", "‖R_X − R̃_X‖_F against the truth (synthetic)"),
    "e_R_deg": ("REAL", "geodesic angle of R_Xᵀ R̃_X in degrees (synthetic)"),
    "e_t_abs": ("REAL", "‖t_X − t̃_X‖ in metres (synthetic)"),
    "e_t_rel": ("REAL", "e_t_abs / ‖t_X‖ (synthetic)"),
    "pred_rot_deg_mean": ("REAL", "datasets: mean geodesic error (deg) of Â_i = X B_i X⁻¹ over the "
                                  "predicted motions"),
    "pred_rot_deg_median": ("REAL", "datasets: median of the same"),
    "pred_rot_deg_max": ("REAL", "datasets: max of the same"),
    "pred_rot_fro_mean": ("REAL", "datasets: mean ‖R_Ai − R̂_Ai‖_F"),
    "pred_trans_mm_mean": ("REAL", "datasets: mean ‖t_Ai − t̂_Ai‖ in mm"),
    "pred_trans_mm_median": ("REAL", "datasets: median of the same"),
    "pred_trans_mm_max": ("REAL", "datasets: max of the same"),
    "pred_trans_rel_mean": ("REAL", "datasets: mean ‖t_Ai − t̂_Ai‖ / ‖t_Ai‖"),
    "X": ("TEXT", "JSON 4×4 X = C_T_E of A X = X B (exact float repr), NULL without an answer"),
    "objective": ("REAL", "solver objective (L∞: δ; L2: sum of squares), NULL when none"),
    "iterations": ("INTEGER", "solver iterations"),
    "residual_max": ("REAL", "max per-motion residual of the method's own formulation"),
    "residual_rms": ("REAL", "rms of the same"),
    "n_kept": ("INTEGER", "motions the method kept (Algorithm 1, screw drops θ≈0)"),
    "kappa": ("REAL", "κ_t of the fitted motions (docs/mathematics.md §9)"),
    "check_ok": ("INTEGER", "independent residual check (solvers.verify) passed: 1/0; NULL if none"),
    "check": ("TEXT", "JSON of the independent residual check"),
    "cert_lower_bound": ("REAL", "SDP lower bound on the method's L2 cost (sdp-*; hd/zs/nlp-* with study "
                                 "certify = true), else NULL"),
    "cert_gap": ("REAL", "cost of the answer minus cert_lower_bound (same units), else NULL"),
    "cert_global": ("INTEGER", "1 when the answer is certified globally optimal (gap within tolerance), 0 when "
                               "not, NULL when not certified"),
    "trusted": ("INTEGER", "1 when the answer can be vouched for by the rule of handeye_bench.verdict (check "
                           "passed, certified global, a closed form, or a backend without duals confirmed by "
                           "a second backend's task: bench.trust), 0 when not (NULL for the debug hooks)"),
    "confirmed_by": ("TEXT", "the backend whose task on the same instance confirmed an answer without duals "
                             "(bench.trust), else NULL"),
    "build_s": ("REAL", "median over repeats: problem construction (s)"),
    "solve_s": ("REAL", "median over repeats: solver-reported solve time (s)"),
    "total_s": ("REAL", "median over repeats: wall time data → X (s)"),
    "call_s": ("REAL", "median over repeats: wall time of the whole timed call (data → X and the method's own "
                       "checks; the span of cpu_s) (s)"),
    "cpu_s": ("REAL", "median over repeats: CPU time of the worker process over each timed call (the span "
                      "of call_s; one solving thread, BLAS/OpenMP pinned to 1) (s)"),
    "load_1m": ("REAL", "1-minute load average of the machine when the timed calls began (os.getloadavg)"),
    "wall_s": ("REAL", "wall time of the whole task in the worker (data, warm-up, repeats, metrics)"),
    "times": ("TEXT", "JSON: per-repeat build_s, solve_s, total_s, call_s and cpu_s lists"),
    "warmed": ("INTEGER", "1 when this task also ran the worker's untimed warm-up call"),
    "warnings": ("TEXT", "JSON list of warning messages raised by the timed calls"),
    "detail": ("TEXT", "JSON: per-motion prediction errors, kept motions, bounds (active-set)"),
    "worker": ("TEXT", "host:pid of the worker process"),
    "started_at": ("TEXT", "ISO-8601 UTC"),
    "finished_at": ("TEXT", "ISO-8601 UTC"),
    "attempt": ("INTEGER", "1, +1 per rerun (--rerun-failed)"),
    "inputs": ("TEXT", "canonical JSON of the hashed inputs"),
}

#: Nullable columns added to an existing store on opening (older stores lack them; NULL there).
ADDED_COLUMNS = ("cert_lower_bound", "cert_gap", "cert_global", "trusted", "call_s", "cpu_s", "load_1m",
                 "confirmed_by")

#: Columns that must be identical between runs of the same task (resume, executors, worker counts).
ACCURACY_COLUMNS = ("task_id", "status", "ok", "e_R_fro", "e_R_deg", "e_t_abs", "e_t_rel",
                    "pred_rot_deg_mean", "pred_rot_deg_max", "pred_trans_mm_mean", "pred_trans_mm_max", "X",
                    "objective", "iterations", "residual_max", "n_kept", "kappa")

#: Integer seed columns, read and exported as exact nullable Int64 (never float64).
SEED_COLUMNS = ("data_seed", "method_seed")

RUN_COLUMNS: dict[str, tuple[str, str]] = {
    "run_id": ("TEXT PRIMARY KEY", "UTC timestamp + random suffix"),
    "started_at": ("TEXT", "ISO-8601 UTC"),
    "finished_at": ("TEXT", "ISO-8601 UTC; NULL while running or when the run was killed"),
    "config_name": ("TEXT", "[run].name"),
    "config_path": ("TEXT", "config file"),
    "config_hash": ("TEXT", "sha256 of the normalised config"),
    "config_text": ("TEXT", "the config file's text"),
    "seed": ("INTEGER", "[run].seed"),
    "executor": ("TEXT", "process | dask"),
    "workers": ("INTEGER", "worker processes (dask: workers of the cluster)"),
    "scheduler": ("TEXT", "dask scheduler address, NULL for a local cluster / process pool"),
    "command": ("TEXT", "command line"),
    "n_tasks": ("INTEGER", "tasks in the matrix"),
    "n_skipped": ("INTEGER", "tasks already stored (skipped by resume)"),
    "n_done": ("INTEGER", "tasks run and stored by this run"),
    "n_failed": ("INTEGER", "of those, status not optimal/inaccurate"),
    "wall_s": ("REAL", "wall time of the run (s)"),
    "env": ("TEXT", "JSON environment record (bench.env_info): Python, solver versions, CPU, BLAS, git, ..."),
    "notes": ("TEXT", "JSON list: skipped scenarios/methods, warnings"),
}


def _create_sql(table: str, cols: dict[str, tuple[str, str]]) -> str:
    body = ", ".join(f'"{k}" {t}' for k, (t, _) in cols.items())
    return f"CREATE TABLE IF NOT EXISTS {table} ({body})"


class Store:
    """A results store opened for writing (runner parent process only)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        if self.path.is_dir():
            raise HandEyeError(f"{self.path}: is a directory, not a store file")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.db = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
        except sqlite3.Error as exc:
            raise HandEyeError(f"{self.path}: cannot open the results store ({_reason(exc)})") from None
        try:
            self._create()
            self._check_schema()
        except sqlite3.DatabaseError as exc:
            self.db.close()
            raise HandEyeError(f"{self.path}: not a results store ({_reason(exc)})") from None
        except BaseException:
            self.db.close()
            raise

    def _create(self) -> None:
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        with self.db:
            self.db.execute("BEGIN")
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.db.execute(_create_sql("tasks", TASK_COLUMNS))
            self.db.execute(_create_sql("runs", RUN_COLUMNS))
            self.db.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))

    def _check_schema(self) -> None:
        v = self.db.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()[0]
        if int(v) != SCHEMA_VERSION:
            raise HandEyeError(f"{self.path}: store schema version {v}, this version writes {SCHEMA_VERSION}")
        cols = [r[1] for r in self.db.execute("PRAGMA table_info(tasks)")]
        for c in ADDED_COLUMNS:  # nullable columns added after schema 1 stores were written: add them
            if c not in cols and "task_id" in cols:
                self.db.execute(f'ALTER TABLE tasks ADD COLUMN "{c}" {TASK_COLUMNS[c][0]}')
                cols.append(c)
        missing = [c for c in TASK_COLUMNS if c not in cols]
        if missing:
            raise HandEyeError(f"{self.path}: tasks table lacks columns {missing}: "
                               "not a store of this version")
        names = list(TASK_COLUMNS)
        quoted = ", ".join(f'"{c}"' for c in names)
        updates = ", ".join(f'"{c}"=excluded."{c}"' for c in names if c not in ("task_id", "attempt"))
        self._upsert = (f"INSERT INTO tasks ({quoted}) VALUES ({', '.join('?' * len(names))}) "
                        f"ON CONFLICT(task_id) DO UPDATE SET {updates}, attempt=tasks.attempt+1")
        self._names = names

    def close(self) -> None:
        """Fold the write-ahead log into the main file (so that the ``.sqlite`` file alone is complete, e.g.
        when copied without its ``-wal``), then close."""
        try:
            checkpoint(self.db)
        finally:
            self.db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def stored(self) -> dict[str, int]:
        """task_id → ok (1/0) of every stored task."""
        return dict(self.db.execute("SELECT task_id, ok FROM tasks"))

    def put(self, records: list[dict], run_id: str) -> None:
        """Store finished tasks in one transaction."""
        if not records:
            return
        rows = []
        for r in records:
            r = dict(r, run_id=run_id)
            rows.append(tuple(r.get(c) for c in self._names))
        with self.db:
            self.db.execute("BEGIN")
            self.db.executemany(self._upsert, rows)

    def begin_run(self, row: dict) -> None:
        names = [c for c in RUN_COLUMNS if c in row]
        with self.db:
            self.db.execute("BEGIN")
            self.db.execute(f"INSERT INTO runs ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                            [row[c] for c in names])

    def update_run(self, run_id: str, **values) -> None:
        with self.db:
            self.db.execute("BEGIN")
            self.db.execute(f"UPDATE runs SET {', '.join(f'{k}=?' for k in values)} WHERE run_id=?",
                            [*values.values(), run_id])


def checkpoint(db: sqlite3.Connection) -> None:
    """Copy every committed page of the write-ahead log into the database file and empty the log."""
    db.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchall()


def _reason(exc: BaseException) -> str:
    """The first line of SQLite's own reason, without the SQL text pandas puts in front (short, one line)."""
    inner = exc.__cause__ if isinstance(exc.__cause__, sqlite3.Error) else exc
    return str(inner).splitlines()[0][-120:] if str(inner) else type(inner).__name__


@contextmanager
def open_readonly(path: str | os.PathLike, table: str = "tasks") -> Iterator[sqlite3.Connection]:
    """A read-only connection to a results store that has ``table``, closed on exit. A missing file, a
    file that is not SQLite or a database without that table raise one short HandEyeError."""
    p = Path(path)
    if not p.is_file():
        raise HandEyeError(f"{p}: results store not found" if not p.is_dir() else
                           f"{p}: is a directory, not a results store")
    with closing(sqlite3.connect(f"file:{p}?mode=ro", uri=True)) as db:
        try:
            have = db.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name=?", (table,)).fetchone()
        except sqlite3.DatabaseError as exc:
            raise HandEyeError(f"{p}: not a results store ({_reason(exc)})") from None
        if not have:
            raise HandEyeError(f"{p}: not a results store (no {table} table)")
        yield db


def _read(path: str | os.PathLike, sql: str, table: str = "tasks"):
    with open_readonly(path, table) as db:
        try:
            return pd.read_sql_query(sql, db)
        except (sqlite3.DatabaseError, pd.errors.DatabaseError) as exc:
            raise HandEyeError(f"{Path(path)}: not a results store of this version ({_reason(exc)})") from None


def _exact_seeds(df):
    """Seed columns (read as text) as exact nullable Int64."""
    for c in SEED_COLUMNS:
        if c in df:
            df[c] = pd.array([None if v is None or v != v else int(v) for v in df[c]], dtype="Int64")
    return df


def load_tasks(path: str | os.PathLike):
    """Every task row of a store as a pandas DataFrame, sorted by task id (columns: TASK_COLUMNS; seeds as
    exact nullable Int64)."""
    with open_readonly(path) as db:
        have = {r[1] for r in db.execute("PRAGMA table_info(tasks)")}
    # a column added since the store was written (ADDED_COLUMNS) reads as NULL: SQLite would take a quoted
    # name that matches no column for a string literal
    cols = ", ".join(f'NULL AS "{c}"' if c not in have and c in ADDED_COLUMNS else
                     f'CAST("{c}" AS TEXT) AS "{c}"' if c in SEED_COLUMNS else f'"{c}"' for c in TASK_COLUMNS)
    return _exact_seeds(_read(path, f"SELECT {cols} FROM tasks ORDER BY task_id").reset_index(drop=True))


def load_export(path: str | os.PathLike):
    """A task table written by :func:`export` (``.csv`` or ``.parquet``), with exact Int64 seeds."""
    p = Path(path)
    if not p.is_file():
        raise HandEyeError(f"{p}: exported task table not found")
    try:
        if p.suffix.lower() == ".parquet":
            df = pd.read_parquet(p)
            for c in SEED_COLUMNS:
                if c in df and pd.api.types.is_float_dtype(df[c]):
                    # rounded beyond repair: a float64 seed above 2**53 is not the seed that was run
                    raise HandEyeError(f"{p}: column {c} is floating point (an export from before seeds were "
                                       "kept exact; seeds above 2**53 are rounded): export the store again")
            return df.astype({c: "Int64" for c in SEED_COLUMNS if c in df})
        # CSV: parse the seeds as nullable integers directly (through float64 they would be rounded)
        return pd.read_csv(p, dtype={c: "Int64" for c in SEED_COLUMNS})
    except ImportError as exc:
        raise HandEyeError("reading Parquet needs pyarrow (pip install 'handeye-bench[parquet]')") from exc
    except HandEyeError:
        raise
    except (ValueError, TypeError, OSError) as exc:
        raise HandEyeError(f"{p}: not an exported task table ({exc})") from exc


def load_runs(path: str | os.PathLike):
    """Every run row of a store (oldest first), with the parsed environment in column ``env_info``."""
    df = _read(path, "SELECT * FROM runs ORDER BY started_at, run_id", table="runs")
    df["env_info"] = [json.loads(e) if isinstance(e, str) else None for e in df["env"]]
    return df


# --- side tables: the scaling and coverage studies (the same store, so the report renders every number from one file)

def save_table(store: str | Path, name: str, df: pd.DataFrame, what: str) -> None:
    """Replace the store's side table ``name`` (``scaling``, ``coverage``) with ``df``; the connection is
    closed and the write-ahead log folded into the ``.sqlite`` file before returning; ``what`` names the
    study in the one-line error."""
    try:
        with closing(sqlite3.connect(store, timeout=30.0)) as db:
            with db:
                df.to_sql(name, db, if_exists="replace", index=False)
            checkpoint(db)
    except sqlite3.DatabaseError as exc:
        raise HandEyeError(f"{store}: cannot store {what} ({exc})") from None


def load_table(store: str | Path, name: str) -> pd.DataFrame | None:
    """The store's side table ``name``, or None when the store has none."""
    with open_readonly(store) as db:
        have = db.execute("SELECT name FROM sqlite_master WHERE type='table' AND name=?", (name,)).fetchone()
        if not have:
            return None
        return pd.read_sql_query(f'SELECT * FROM "{name}"', db)


def save_scaling(store: str | Path, df: pd.DataFrame) -> None:
    """Replace the store's ``scaling`` table with ``df`` (one row per backend × strategy × N)."""
    save_table(store, "scaling", df, "the scaling study")


def load_scaling(store: str | Path) -> pd.DataFrame | None:
    """The ``scaling`` table of a store, or None when the store has none."""
    return load_table(store, "scaling")


# --- the coverage study's table (bench.coverage: one row per dataset; the report's coverage section) -------

def save_coverage(store: str | Path, df: pd.DataFrame) -> None:
    """Replace the store's ``coverage`` table with ``df`` (:data:`bench.coverage.COLUMNS`)."""
    save_table(store, "coverage", df, "the coverage study")


def load_coverage(store: str | Path) -> pd.DataFrame | None:
    """The ``coverage`` table of a store, or None when the store has none."""
    return load_table(store, "coverage")


def results_checksum(tasks: pd.DataFrame) -> str:
    """sha256 over the accuracy columns of every task (sorted by task id, exact float repr)."""
    cols = [c for c in ACCURACY_COLUMNS if c in tasks]
    df = tasks.sort_values("task_id")[cols]
    h = hashlib.sha256()
    for row in df.itertuples(index=False):
        h.update(repr(tuple(row)).encode())
    return h.hexdigest()
