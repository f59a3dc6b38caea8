"""The scaling study's rows live in the same SQLite store as the tasks (table ``scaling``), so the report
renders every number from the one store."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pandas as pd


def save_scaling(store: str | Path, df: pd.DataFrame) -> None:
    """Replace the store's ``scaling`` table with ``df`` (one row per backend × strategy × N)."""
    with sqlite3.connect(store) as db:
        df.to_sql("scaling", db, if_exists="replace", index=False)


def load_scaling(store: str | Path) -> pd.DataFrame | None:
    with sqlite3.connect(f"file:{Path(store)}?mode=ro", uri=True) as db:
        have = db.execute("SELECT name FROM sqlite_master WHERE type='table' AND name='scaling'").fetchone()
        if not have:
            return None
        return pd.read_sql_query("SELECT * FROM scaling", db)
