"""The scaling study's rows live in the same SQLite store as the tasks (table ``scaling``), so the report
renders every number from the one store."""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import pandas as pd
from handeye_bench.bench.store import checkpoint, open_readonly
from handeye_bench.formulations.errors import HandEyeError


def save_scaling(store: str | Path, df: pd.DataFrame) -> None:
    """Replace the store's ``scaling`` table with ``df`` (one row per backend × strategy × N); the connection
    is closed and the write-ahead log folded into the ``.sqlite`` file before returning."""
    import sqlite3

    try:
        with closing(sqlite3.connect(store, timeout=30.0)) as db:
            with db:
                df.to_sql("scaling", db, if_exists="replace", index=False)
            checkpoint(db)
    except sqlite3.DatabaseError as exc:
        raise HandEyeError(f"{store}: cannot store the scaling study ({exc})") from None


def load_scaling(store: str | Path) -> pd.DataFrame | None:
    """The ``scaling`` table of a store, or None when the store has none."""
    with open_readonly(store) as db:
        have = db.execute("SELECT name FROM sqlite_master WHERE type='table' AND name='scaling'").fetchone()
        if not have:
            return None
        return pd.read_sql_query("SELECT * FROM scaling", db)
